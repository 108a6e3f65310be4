//! Link-time proof that the runtime has no panic path: this firmware loads a
//! plan from an image and runs cycles on both number paths, and its panic
//! handler calls a function that does not exist. If any panic survived
//! optimisation anywhere in the runtime, the link would fail.
#![no_std]
#![no_main]

use core::hint::black_box as bb;
use cortex_m_rt::entry;
use gantrycomp_runtime::image::PlanBuf;
use gantrycomp_runtime::{Engine, PlanView};

include!("../../../../out/paper-machine/runtime/plan.rs");
mod effects {
    include!("../../../../tests/src/effects_plan.rs");
}
static IMAGE: &[u8] = include_bytes!("../../../../out/paper-machine/runtime/plan.bin");

static mut C_ENGINE: core::mem::MaybeUninit<gantrycomp_runtime::capi::GcEngine> =
    core::mem::MaybeUninit::uninit();

#[entry]
fn main() -> ! {
    // The C API too.
    // SAFETY: the static is only used here, by this one context.
    unsafe {
        use gantrycomp_runtime::capi::*;
        let e = core::ptr::addr_of_mut!(C_ENGINE).cast::<GcEngine>();
        let (mut off, mut st) = ([0.0f32; 4], 0u16);
        if gc_engine_init(e, IMAGE.as_ptr(), bb(IMAGE.len())) == 0 {
            bb(gc_engine_load_standby(e, IMAGE.as_ptr(), bb(IMAGE.len())));
            gc_engine_request_swap(e);
            gc_engine_acknowledge(e);
            bb(gc_engine_cycle(
                e,
                bb([1.0f32; 3]).as_ptr(),
                bb([0.0f32; 3]).as_ptr(),
                off.as_mut_ptr(),
                &mut st,
            ));
            bb(gc_engine_cycle_inputs(
                e,
                bb([1.0f32; 3]).as_ptr(),
                bb([0.0f32; 3]).as_ptr(),
                bb([20.0f32; 4]).as_ptr(),
                bb(1.0f32),
                off.as_mut_ptr(),
                &mut st,
            ));
            bb((off, st));
        }
    }
    let mut buf = PlanBuf::<f32, 16, 64, 1024>::new();
    let mut swap = PlanBuf::<f32, 16, 64, 1024>::new();
    if let (Ok(a), Ok(b)) = (buf.load(bb(IMAGE)), swap.load(bb(IMAGE))) {
        let mut e = Engine::new(a);
        let _ = e.load_standby(b);
        if let Ok(v) = PlanView::new(bb(plan::f64_path::PLAN)) {
            let mut e64 = Engine::new(v);
            let fx = effects::plan::f32_path::view();
            loop {
                if let Ok(v) = fx {
                    let x = gantrycomp_runtime::Inputs::new(bb([1.0, 2.0, 3.0]), bb([0.0; 3]))
                        .with_temperatures(bb([20.0; 4]))
                        .with_time_on(bb(1.0));
                    bb(Engine::new(v).cycle_with(&x));
                    bb(Engine::new(effects::plan::f32_path::Compiled).cycle_with(&x));
                }
                bb(e.cycle(bb([1.0, 2.0, 3.0]), bb([0.0; 3])));
                bb(e64.cycle(bb([1.0, 2.0, 3.0]), bb([0.0; 3])));
                if bb(false) {
                    e.request_swap();
                    e.acknowledge();
                }
            }
        }
    }
    loop {}
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    extern "Rust" {
        fn the_runtime_must_not_panic() -> !;
    }
    // SAFETY: never linked; a reference here is a link error by design.
    unsafe { the_runtime_must_not_panic() }
}
