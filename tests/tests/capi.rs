//! The C API: the header matches the Rust side, and a C program drives the engine.

use gantrycomp_runtime::capi;
use gantrycomp_runtime::{Engine, PlanView};
use gantrycomp_tests::plan;

const HEADER: &str = include_str!("../../runtime/include/gantrycomp.h");
const IMAGE: &[u8] = include_bytes!("../../out/paper-machine/runtime/plan.bin");

extern "C" {
    fn gc_c_test(image: *const u8, len: usize, expect_x1_settled: f32) -> i32;
    fn gc_c_test_inputs(
        image: *const u8,
        len: usize,
        q: *const f32,
        v: *const f32,
        temp: *const f32,
        t_on_s: f32,
        expect_valid: *const f32,
    ) -> i32;
}

// Referencing the functions keeps them in the test binary for the C object.
#[used]
static KEEP: [unsafe extern "C" fn(*mut capi::GcEngine); 2] =
    [capi::gc_engine_request_swap, capi::gc_engine_acknowledge];

#[test]
fn header_declares_the_rust_functions_and_size() {
    let define = |name: &str| -> i64 {
        let line = HEADER
            .lines()
            .find(|l| l.starts_with(&format!("#define {name} ")))
            .unwrap_or_else(|| panic!("{name} missing in the header"));
        let v = line
            .split_whitespace()
            .nth(2)
            .unwrap()
            .trim_matches(|c| c == '(' || c == ')');
        v.trim_end_matches('u').parse().unwrap_or_else(|_| {
            i64::from_str_radix(v.trim_start_matches("0x").trim_end_matches('u'), 16).unwrap()
        })
    };
    assert_eq!(define("GC_ENGINE_SIZE"), capi::GC_ENGINE_STORAGE as i64);
    assert_eq!(define("GC_MAX_TABLES"), capi::GC_TABLES as i64);
    assert_eq!(define("GC_MAX_TERMS"), capi::GC_TERMS as i64);
    assert_eq!(define("GC_MAX_VALUES"), capi::GC_VALUES as i64);
    assert_eq!(define("GC_MAX_TEMPERATURES"), capi::GC_TEMPERATURES as i64);
    for (n, v) in [
        ("GC_NULL", capi::code::NULL),
        ("GC_NOT_READY", capi::code::NOT_READY),
        ("GC_TRUNCATED", capi::code::TRUNCATED),
        ("GC_BAD_MAGIC", capi::code::BAD_MAGIC),
        ("GC_VERSION", capi::code::VERSION),
        ("GC_LENGTH", capi::code::LENGTH),
        ("GC_TOO_LARGE", capi::code::TOO_LARGE),
        ("GC_CRC", capi::code::CRC),
        ("GC_INVALID_PLAN", capi::code::INVALID_PLAN),
        ("GC_PLAN_MISMATCH", capi::code::PLAN_MISMATCH),
        ("GC_NON_FINITE_INPUT", capi::code::NON_FINITE_INPUT),
        ("GC_NON_FINITE_OFFSET", capi::code::NON_FINITE_OFFSET),
    ] {
        assert_eq!(define(n), v as i64, "{n}");
    }
    use gantrycomp_runtime::Status as S;
    for (n, v) in [
        ("GC_STATUS_FAULT", S::FAULT),
        ("GC_STATUS_CLAMPED", S::CLAMPED),
        ("GC_STATUS_SLEW_LIMITED", S::SLEW_LIMITED),
        ("GC_STATUS_OUT_OF_RANGE", S::OUT_OF_RANGE),
        ("GC_STATUS_SWAPPED", S::SWAPPED),
        ("GC_STATUS_STANDBY", S::STANDBY),
        ("GC_STATUS_FAULT_LATCHED", S::FAULT_LATCHED),
        ("GC_STATUS_INPUT_HELD", S::INPUT_HELD),
    ] {
        assert_eq!(define(n), v as i64, "{n}");
    }
    let rust = include_str!("../../runtime/src/capi.rs");
    for f in [
        "gc_engine_size",
        "gc_engine_init",
        "gc_engine_load_standby",
        "gc_engine_request_swap",
        "gc_engine_acknowledge",
        "gc_engine_cycle",
        "gc_engine_cycle_inputs",
    ] {
        assert!(HEADER.contains(&format!("{f}(")), "{f} not declared");
        assert!(
            rust.contains(&format!("extern \"C\" fn {f}(")),
            "{f} not defined"
        );
    }
}

#[test]
fn a_c_program_drives_the_engine() {
    let view = PlanView::new(plan::f32_path::PLAN).unwrap();
    let mut e = Engine::new(view);
    let mut o = e.cycle([1000.0, 500.0, 15.0], [0.0; 3]);
    for _ in 0..2000 {
        o = e.cycle([1000.0, 500.0, 15.0], [0.0; 3]);
    }
    let failed = unsafe { gc_c_test(IMAGE.as_ptr(), IMAGE.len(), o.offsets_um[0]) };
    assert_eq!(failed, 0, "{failed} checks failed in tests/c/capi_test.c");
    let _ = &KEEP;
}

#[test]
fn a_c_program_drives_a_format_2_plan_with_its_inputs() {
    use gantrycomp::lower::RuntimePlan;
    use gantrycomp_runtime::image::CardPlanBuf;
    use gantrycomp_runtime::Inputs;
    let rp = RuntimePlan::from_plan(gantrycomp_tests::effects_plan()).unwrap();
    let image = rp.image().unwrap();
    let (q, v) = ([1234.5f32, 678.9, 12.3], [3000.0f32, -500.0, 0.0]);
    let temp = [27.0f32, 24.0, 0.0, 0.0];
    let t_on = 1800.0f32;
    // The expected settled offsets from the Rust engine on the card's buffers.
    let mut buf = Box::new(CardPlanBuf::<f32>::new());
    let mut e = Engine::new(buf.load(&image).unwrap());
    let x = Inputs::new(q, v).with_temperatures(temp).with_time_on(t_on);
    let mut o = e.cycle_with(&x);
    for _ in 0..4000 {
        o = e.cycle_with(&x);
    }
    let failed = unsafe {
        gc_c_test_inputs(
            image.as_ptr(),
            image.len(),
            q.as_ptr(),
            v.as_ptr(),
            temp.as_ptr(),
            t_on,
            o.offsets_um.as_ptr(),
        )
    };
    assert_eq!(
        failed, 0,
        "{failed} checks failed in gc_c_test_inputs (tests/c/capi_test.c)"
    );
}
