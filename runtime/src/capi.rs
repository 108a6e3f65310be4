//! C API: the f32 engine with a double-buffered plan loaded from images, for
//! axis-card firmware written in C. The header is `runtime/include/gantrycomp.h`;
//! a test checks that it declares exactly these functions and this size.
//!
//! The caller provides the storage (`GC_ENGINE_SIZE` bytes, 8-byte aligned,
//! typically a static) and must not move it after `gc_engine_init`: the
//! active plan view points into it. The functions are not reentrant; call
//! them from one context (the control task), or guard them.

use crate::engine::Inputs;
use crate::engine::{Engine, RuntimeError};
use crate::image::{ImageError, PlanBuf};
use crate::plan::{PlanView, AXES, MAX_SLAVES, MAX_TEMPERATURES};
use core::mem::MaybeUninit;

/// Most tables an image may hold through the C API (`GC_MAX_TABLES`).
pub const GC_TABLES: usize = crate::image::CARD_MAX_TABLES;
/// Most terms (`GC_MAX_TERMS`).
pub const GC_TERMS: usize = crate::image::CARD_MAX_TERMS;
/// Most table values (`GC_MAX_VALUES`).
pub const GC_VALUES: usize = crate::image::CARD_MAX_VALUES;
/// Temperature inputs a plan may have (`GC_MAX_TEMPERATURES`).
pub const GC_TEMPERATURES: usize = MAX_TEMPERATURES;
/// Bytes the C side reserves for a [`GcEngine`] (the header's
/// `GC_ENGINE_SIZE`): an upper bound of its size on every target, checked at
/// compile time.
pub const GC_ENGINE_STORAGE: usize = 49152;
/// Size of [`GcEngine`] on this target.
pub const GC_ENGINE_SIZE: usize = core::mem::size_of::<GcEngine>();
const _: () = assert!(GC_ENGINE_SIZE <= GC_ENGINE_STORAGE);
const _: () = assert!(core::mem::align_of::<GcEngine>() <= 8);

type Buf = PlanBuf<f32, GC_TABLES, GC_TERMS, GC_VALUES>;
const NONE: u8 = 0xff;
const READY: u32 = 0x4743_454e; // "GCEN"

/// The engine state behind the C handle.
pub struct GcEngine {
    bufs: [Buf; 2],
    engine: MaybeUninit<Engine<f32, PlanView<'static, f32>>>,
    active: u8,
    standby: u8,
    ready: u32,
}

/// Error codes of the C API (negative), cycle faults (positive).
pub mod code {
    /// Success.
    pub const OK: i32 = 0;
    /// A pointer argument was null.
    pub const NULL: i32 = -1;
    /// `gc_engine_init` has not succeeded on this storage.
    pub const NOT_READY: i32 = -2;
    /// The image is shorter than its header or its declared length.
    pub const TRUNCATED: i32 = -11;
    /// The image does not start with "GCPL".
    pub const BAD_MAGIC: i32 = -12;
    /// An image format version this runtime does not read.
    pub const VERSION: i32 = -13;
    /// Declared length disagrees with the content.
    pub const LENGTH: i32 = -14;
    /// More tables, terms or values than `GC_TABLES`, `GC_TERMS`, `GC_VALUES`.
    pub const TOO_LARGE: i32 = -15;
    /// CRC mismatch: the image is corrupted.
    pub const CRC: i32 = -16;
    /// The content is not a valid plan.
    pub const INVALID_PLAN: i32 = -17;
    /// The standby plan drives other slaves than the active one.
    pub const PLAN_MISMATCH: i32 = -20;
    /// A cycle input was NaN or infinite (outputs held).
    pub const NON_FINITE_INPUT: i32 = 1;
    /// A cycle result was not finite (outputs held).
    pub const NON_FINITE_OFFSET: i32 = 2;
}

fn image_code(e: ImageError) -> i32 {
    match e {
        ImageError::Truncated => code::TRUNCATED,
        ImageError::BadMagic => code::BAD_MAGIC,
        ImageError::UnsupportedVersion(_) => code::VERSION,
        ImageError::Length => code::LENGTH,
        ImageError::TooLarge => code::TOO_LARGE,
        ImageError::Crc => code::CRC,
        _ => code::INVALID_PLAN,
    }
}

/// Borrow `len` bytes at `ptr`, or `None` for a null pointer.
///
/// # Safety
/// `ptr` must be null or point to `len` readable bytes that stay unchanged
/// for the duration of the call.
unsafe fn bytes<'b>(ptr: *const u8, len: usize) -> Option<&'b [u8]> {
    if ptr.is_null() {
        return None;
    }
    // SAFETY: non-null, and the caller guarantees `len` readable bytes.
    Some(unsafe { core::slice::from_raw_parts(ptr, len) })
}

/// Load `image` into buffer `slot` of `e` and return a view that lives as
/// long as the storage.
///
/// # Safety
/// `e` points to valid, pinned storage, and no live view refers to buffer `slot`.
unsafe fn load_slot(
    e: *mut GcEngine,
    slot: u8,
    image: &[u8],
) -> Result<PlanView<'static, f32>, i32> {
    // SAFETY: `e` is valid and pinned. Only the chosen buffer is borrowed
    // (through a raw pointer, so the other buffer, which a live view may
    // borrow, is not touched); the caller guarantees nothing borrows this
    // one. The view borrows it for as long as the storage stays in place.
    let buf: &'static mut Buf = unsafe {
        let first = core::ptr::addr_of_mut!((*e).bufs).cast::<Buf>();
        &mut *first.add((slot & 1) as usize)
    };
    buf.load(image).map_err(image_code)
}

/// Size in bytes of the storage `gc_engine_init` needs.
#[no_mangle]
pub extern "C" fn gc_engine_size() -> usize {
    GC_ENGINE_SIZE
}

/// Initialise the storage at `e` with the plan image `image[0..len]`.
/// Returns 0 or a negative error code; on error the storage is not ready.
///
/// # Safety
/// `e` is null or points to `GC_ENGINE_SIZE` writable bytes aligned to 8
/// that are not moved afterwards; `image` is null or points to `len` bytes.
#[no_mangle]
pub unsafe extern "C" fn gc_engine_init(e: *mut GcEngine, image: *const u8, len: usize) -> i32 {
    if e.is_null() {
        return code::NULL;
    }
    // SAFETY: the caller guarantees the storage; all-zero bytes are a valid
    // `GcEngine` apart from the uninitialised engine, which `ready` guards.
    unsafe { core::ptr::write_bytes(e, 0, 1) };
    // SAFETY: as above; the caller guarantees `image`.
    let Some(img) = (unsafe { bytes(image, len) }) else {
        return code::NULL;
    };
    // SAFETY: freshly zeroed storage: nothing refers to buffer 0.
    match unsafe { load_slot(e, 0, img) } {
        Ok(view) => {
            // SAFETY: `e` is valid; writing the engine initialises it.
            unsafe {
                (*e).engine.write(Engine::new(view));
                (*e).active = 0;
                (*e).standby = NONE;
                (*e).ready = READY;
            }
            code::OK
        }
        Err(c) => c,
    }
}

/// The engine of ready storage, or `None`. Only the engine field is
/// borrowed, never the plan buffers that its views point into.
///
/// # Safety
/// `e` is null or points to storage passed to `gc_engine_init`.
unsafe fn engine<'e>(e: *mut GcEngine) -> Option<&'e mut Engine<f32, PlanView<'static, f32>>> {
    if e.is_null() {
        return None;
    }
    // SAFETY: `e` is valid by contract; read one field.
    if unsafe { core::ptr::addr_of!((*e).ready).read() } != READY {
        return None;
    }
    // SAFETY: `ready` is only set after the engine was written.
    Some(unsafe { (*core::ptr::addr_of_mut!((*e).engine)).assume_init_mut() })
}

/// Read or write the slot bookkeeping without borrowing the buffers.
///
/// # Safety
/// `e` points to valid storage.
unsafe fn slots(e: *mut GcEngine) -> (*mut u8, *mut u8) {
    // SAFETY: field pointers of valid storage.
    unsafe {
        (
            core::ptr::addr_of_mut!((*e).active),
            core::ptr::addr_of_mut!((*e).standby),
        )
    }
}

/// Load a plan image into the standby buffer; it becomes active at the
/// cycle after `gc_engine_request_swap`. A standby plan not yet swapped in
/// is replaced.
///
/// # Safety
/// As `gc_engine_init`, on storage it initialised.
#[no_mangle]
pub unsafe extern "C" fn gc_engine_load_standby(
    e: *mut GcEngine,
    image: *const u8,
    len: usize,
) -> i32 {
    // SAFETY: the caller guarantees `e`.
    let Some(engine) = (unsafe { engine(e) }) else {
        return if e.is_null() {
            code::NULL
        } else {
            code::NOT_READY
        };
    };
    // SAFETY: the caller guarantees `image`.
    let Some(img) = (unsafe { bytes(image, len) }) else {
        return code::NULL;
    };
    // The standby view refers to the free buffer; drop it before reloading.
    engine.clear_standby();
    // SAFETY: `e` is valid.
    let (active, standby) = unsafe { slots(e) };
    // SAFETY: valid field pointers.
    let slot = unsafe {
        standby.write(NONE);
        active.read() ^ 1
    };
    // SAFETY: the active plan uses the other buffer and the standby view was dropped.
    match unsafe { load_slot(e, slot, img) } {
        Ok(view) => match engine.load_standby(view) {
            Ok(()) => {
                // SAFETY: valid field pointer.
                unsafe { standby.write(slot) };
                code::OK
            }
            Err(_) => code::PLAN_MISMATCH,
        },
        Err(c) => c,
    }
}

/// Swap the standby plan in at the start of the next cycle.
///
/// # Safety
/// `e` is null or storage initialised by `gc_engine_init`.
#[no_mangle]
pub unsafe extern "C" fn gc_engine_request_swap(e: *mut GcEngine) {
    // SAFETY: the caller guarantees `e`; `engine` checks initialisation.
    if let Some(engine) = unsafe { engine(e) } {
        engine.request_swap();
    }
}

/// Clear the fault latch.
///
/// # Safety
/// `e` is null or storage initialised by `gc_engine_init`.
#[no_mangle]
pub unsafe extern "C" fn gc_engine_acknowledge(e: *mut GcEngine) {
    // SAFETY: as above.
    if let Some(engine) = unsafe { engine(e) } {
        engine.acknowledge();
    }
}

/// One control cycle: master positions `q_mm[3]` (mm) and velocities
/// `v_mm_min[3]` (mm/min) in; offsets `offsets_um[4]` (µm) and the status
/// word out. Returns 0, a positive fault code (outputs held) or a negative
/// error code. No temperature or time reading: a plan with temperature
/// inputs or time tables holds them (`GC_STATUS_INPUT_HELD`); see
/// [`gc_engine_cycle_inputs`].
///
/// # Safety
/// `e` as above; `q_mm` and `v_mm_min` point to 3 floats, `offsets_um` to 4,
/// `status` to one `uint16_t` (each may be null only to get `GC_NULL`).
#[no_mangle]
pub unsafe extern "C" fn gc_engine_cycle(
    e: *mut GcEngine,
    q_mm: *const f32,
    v_mm_min: *const f32,
    offsets_um: *mut f32,
    status: *mut u16,
) -> i32 {
    unsafe {
        gc_engine_cycle_inputs(
            e,
            q_mm,
            v_mm_min,
            core::ptr::null(),
            f32::NAN,
            offsets_um,
            status,
        )
    }
}

/// [`gc_engine_cycle`] with the format-2 inputs: `temp_c[4]` the
/// temperatures (°C, in the order of the plan's temperature inputs; null: no
/// reading) and `t_on_s` the time since power-on (s; NaN: no reading). A
/// reading that is NaN or outside its input's range is not used: the last
/// valid one holds and `GC_STATUS_INPUT_HELD` is set (not a fault).
///
/// # Safety
/// As [`gc_engine_cycle`]; `temp_c` is null or points to 4 floats.
#[no_mangle]
pub unsafe extern "C" fn gc_engine_cycle_inputs(
    e: *mut GcEngine,
    q_mm: *const f32,
    v_mm_min: *const f32,
    temp_c: *const f32,
    t_on_s: f32,
    offsets_um: *mut f32,
    status: *mut u16,
) -> i32 {
    if q_mm.is_null() || v_mm_min.is_null() || offsets_um.is_null() || status.is_null() {
        return code::NULL;
    }
    let Some(engine) = (unsafe { engine(e) }) else {
        return if e.is_null() {
            code::NULL
        } else {
            code::NOT_READY
        };
    };
    let (q, v) = unsafe {
        (
            (q_mm as *const [f32; AXES]).read(),
            (v_mm_min as *const [f32; AXES]).read(),
        )
    };
    let mut x = Inputs::new(q, v).with_time_on(t_on_s);
    if !temp_c.is_null() {
        x.temp_c = unsafe { (temp_c as *const [f32; MAX_TEMPERATURES]).read() };
    }
    let o = engine.cycle_with(&x);
    if o.status.has(crate::Status::SWAPPED) {
        unsafe {
            let (active, standby) = slots(e);
            if standby.read() != NONE {
                active.write(standby.read());
                standby.write(NONE);
            }
        }
    }
    unsafe {
        (offsets_um as *mut [f32; MAX_SLAVES]).write(o.offsets_um);
        status.write(o.status.0);
    }
    match o.error {
        None => code::OK,
        Some(RuntimeError::NonFiniteInput) => code::NON_FINITE_INPUT,
        Some(_) => code::NON_FINITE_OFFSET,
    }
}
