//! The runtime on the host against the generator's plan semantics, for the
//! built-in machine: generic engine, generated straight-line code, image.

use gantrycomp::lower::RuntimePlan;
use gantrycomp::model::ErrorModel;
use gantrycomp::plan::CompensationPlan;
use gantrycomp_runtime::image::PlanBuf;
use gantrycomp_runtime::{Engine, PlanView};
use gantrycomp_tests::{golden, plan};
use proptest::prelude::*;

fn builtin_plan() -> &'static CompensationPlan {
    &gantrycomp_tests::builtin().plan
}

#[test]
fn committed_plan_matches_a_fresh_one() {
    let fresh = RuntimePlan::from_plan(builtin_plan()).unwrap();
    assert_eq!(fresh.values.as_slice(), plan::f64_path::PLAN.values);
    assert_eq!(fresh.terms.as_slice(), plan::f64_path::PLAN.terms);
}

#[test]
fn plan_json_round_trips() {
    let p = builtin_plan();
    let json = serde_json::to_string(p).unwrap();
    let back: CompensationPlan = serde_json::from_str(&json).unwrap();
    assert_eq!(p, &back);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn compiled_generic_image_and_reference_agree(
        x in -100.0f64..2100.0, y in -100.0f64..1100.0, z in -5.0f64..35.0,
    ) {
        let q = [x, y, z];
        let reference = builtin_plan();
        let rp = RuntimePlan::from_plan(reference).unwrap();
        let image = rp.image().unwrap();
        let mut buf = Box::new(PlanBuf::<f64, 16, 64, 1024>::new());
        let from_image = buf.load(&image).unwrap();
        let settle = |mut d: gantrycomp_runtime::PlanDef<'static, f64>| {
            d.limits.max_step_um = 1e9;
            d
        };
        let mut generic = Engine::new(PlanView::new(settle(plan::f64_path::PLAN)).unwrap());
        let mut image_engine = Engine::new(from_image);
        let mut compiled = Engine::new(plan::f64_path::Compiled);
        let g = generic.cycle(q, [0.0; 3]);
        let i = image_engine.cycle(q, [0.0; 3]);
        // The image engine has the plan's slew limit: compare its raw values.
        use gantrycomp_runtime::Offsets;
        let mut scratch = [0.0; gantrycomp_runtime::plan::MAX_TABLES];
        let raw_generic = PlanView::new(plan::f64_path::PLAN).unwrap().raw_offsets(q, [false; 3], &mut scratch).0;
        let raw_image = image_engine.plan().raw_offsets(q, [false; 3], &mut scratch).0;
        let raw_compiled = compiled.plan().raw_offsets(q, [false; 3], &mut scratch).0;
        prop_assert_eq!(raw_generic, raw_image);
        prop_assert_eq!(raw_generic, raw_compiled);
        let _ = (i, compiled.cycle(q, [0.0; 3]));
        for (k, s) in reference.slaves.iter().enumerate() {
            let want = reference.offset_um(s, q).clamp(-reference.limits.max_offset_um, reference.limits.max_offset_um);
            // Different but equivalent arithmetic (v·(a + b·q) against
            // gain·v·(offset + q)·10⁻³, (1−f)v₀ + f·v₁ against v₀ + f(v₁ − v₀)):
            // a few ulps of terms ≤ 250 µm.
            prop_assert!((g.offsets_um[k] - want).abs() <= 1e-9, "{}: {} vs {}", s.name, g.offsets_um[k], want);
        }
    }
}

/// The offset a slave should get by the fitted curves themselves: every
/// table term evaluated from its curve (inverse terms by solving
/// `c + e(c)·10⁻³ = q`), no tables, no interpolation.
fn exact_offset_um(
    model: &ErrorModel,
    plan: &CompensationPlan,
    s: &gantrycomp::plan::Slave,
    q: [f64; 3],
) -> f64 {
    use gantrycomp::plan::{Source, TableKind};
    s.terms
        .iter()
        .map(|t| {
            let v = match &t.source {
                Source::Constant { value } => *value,
                Source::Table { table } => {
                    let tab = &plan.tables[*table];
                    let curve = &model.components[&tab.component].curve;
                    let x = q[tab.master.index()].clamp(0.0, tab.end_mm());
                    match tab.kind {
                        TableKind::Direct => curve.eval(x),
                        TableKind::Inverse => {
                            let mut c = x;
                            for _ in 0..80 {
                                c = x - curve.eval_extended(c) * 1e-3;
                            }
                            (c - x) * 1e3
                        }
                    }
                }
                Source::Periodic { .. } | Source::Table2d { .. } | Source::TimeTable { .. } => {
                    unreachable!("the built-in plan has no effect terms")
                }
            };
            let lever = t.lever.as_ref().map_or(1.0, |l| {
                1e-3 * (l.offset_mm + l.axis.map_or(0.0, |a| q[a.index()]))
            });
            t.gain * v * lever
        })
        .sum()
}

fn builtin_model() -> &'static ErrorModel {
    &gantrycomp_tests::builtin().model
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]
    /// Both number paths against the exact fitted curves over the full
    /// strokes, within the documented bounds: the plan's interpolation bound
    /// plus, for f32, `runtime::bounds::f32_rounding_um`.
    #[test]
    fn both_paths_are_within_their_bounds_of_the_exact_curves(
        x in 0.0f64..=2000.0, y in 0.0f64..=1000.0, z in 0.0f64..=30.0,
    ) {
        let q = [x, y, z];
        let plan = builtin_plan();
        let model = builtin_model();
        let settle = |mut d: gantrycomp_runtime::PlanDef<'static, f64>| { d.limits.max_step_um = 1e9; d };
        let settle32 = |mut d: gantrycomp_runtime::PlanDef<'static, f32>| { d.limits.max_step_um = 1e9; d };
        let o64 = Engine::new(PlanView::new(settle(plan::f64_path::PLAN)).unwrap()).cycle(q, [0.0; 3]);
        let q32 = q.map(|v| v as f32);
        let o32 = Engine::new(PlanView::new(settle32(plan::f32_path::PLAN)).unwrap()).cycle(q32, [0.0; 3]);
        for (k, s) in plan.slaves.iter().enumerate() {
            let exact = exact_offset_um(model, plan, s, q);
            let b64 = s.interp_bound_um + 1e-9;
            prop_assert!((o64.offsets_um[k] - exact).abs() <= b64, "f64 {}: {} vs {exact}", s.name, o64.offsets_um[k]);
            let sum_abs: f64 = s.terms.iter().map(|t| plan.term_um(t, q).abs()).sum();
            let b32 = s.interp_bound_um + plan::TOL_F32_UM[k].max(gantrycomp_runtime::bounds::f32_rounding_um(sum_abs, s.terms.len(), 2000.0 * 0.2));
            prop_assert!((o32.offsets_um[k] as f64 - exact).abs() <= b32, "f32 {}: {} vs {exact} (bound {b32})", s.name, o32.offsets_um[k]);
        }
    }
}

/// The small golden machine's plan, built fresh from its files.
fn small_plan() -> &'static CompensationPlan {
    &golden::case("small").plan
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]
    /// Direction-dependent tables: the generated straight-line code, the
    /// generic engine on the generated statics and the plan's own
    /// semantics agree in every combination of directions, on both paths.
    #[test]
    fn direction_tables_agree_in_every_direction(
        x in -5.0f64..105.0, y in -3.0f64..53.0, z in -1.0f64..11.0,
        rev in proptest::array::uniform3(any::<bool>()),
    ) {
        use gantrycomp_runtime::Offsets;
        use gantrycomp_tests::small::plan as small;
        let reference = small_plan();
        prop_assert!(reference.direction_dependent());
        let q = [x, y, z];
        let mut scratch = [0.0; gantrycomp_runtime::plan::MAX_TABLES];
        let generic = PlanView::new(small::f64_path::PLAN).unwrap().raw_offsets(q, rev, &mut scratch).0;
        let compiled = small::f64_path::Compiled.raw_offsets(q, rev, &mut scratch).0;
        prop_assert_eq!(generic, compiled);
        let mut scratch32 = [0.0f32; gantrycomp_runtime::plan::MAX_TABLES];
        let q32 = q.map(|v| v as f32);
        let g32 = PlanView::new(small::f32_path::PLAN).unwrap().raw_offsets(q32, rev, &mut scratch32).0;
        let c32 = small::f32_path::Compiled.raw_offsets(q32, rev, &mut scratch32).0;
        prop_assert_eq!(g32, c32);
        for (k, s) in reference.slaves.iter().enumerate() {
            let want = reference.offset_um_in(s, q, rev);
            prop_assert!((generic[k] - want).abs() <= 1e-9, "{} {:?}: {} vs {}", s.name, rev, generic[k], want);
            // The engine selects the same tables from the master velocities.
            let v = rev.map(|r| if r { -500.0 } else { 500.0 });
            let mut d = small::f64_path::PLAN;
            d.limits.max_step_um = 1e9;
            d.limits.max_offset_um = 1e9;
            let o = Engine::new(PlanView::new(d).unwrap()).cycle(q, v);
            prop_assert_eq!(o.offsets_um[k], generic[k]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// The wide golden machine (no Z tables, tool offset, drives far
    /// apart): generated straight-line code, generic engine and the plan's
    /// semantics agree, on both paths.
    #[test]
    fn the_wide_machine_compiled_generic_and_plan_agree(
        fx in -0.05f64..1.05, fy in -0.05f64..1.05, fz in -0.05f64..1.05,
    ) {
        use gantrycomp_runtime::Offsets;
        use gantrycomp_tests::wide::plan as wide;
        let reference = &golden::case("wide").plan;
        let q = [4000.0 * fx, 2500.0 * fy, 800.0 * fz];
        let mut scratch = [0.0; gantrycomp_runtime::plan::MAX_TABLES];
        let generic = PlanView::new(wide::f64_path::PLAN).unwrap().raw_offsets(q, [false; 3], &mut scratch).0;
        let compiled = wide::f64_path::Compiled.raw_offsets(q, [false; 3], &mut scratch).0;
        prop_assert_eq!(generic, compiled);
        let mut scratch32 = [0.0f32; gantrycomp_runtime::plan::MAX_TABLES];
        let q32 = q.map(|v| v as f32);
        let g32 = PlanView::new(wide::f32_path::PLAN).unwrap().raw_offsets(q32, [false; 3], &mut scratch32).0;
        let c32 = wide::f32_path::Compiled.raw_offsets(q32, [false; 3], &mut scratch32).0;
        prop_assert_eq!(g32, c32);
        for (k, s) in reference.slaves.iter().enumerate() {
            let want = reference.offset_um(s, q);
            prop_assert!((generic[k] - want).abs() <= 1e-9, "{}: {} vs {}", s.name, generic[k], want);
            // The documented f32 bound, with a slope of at most 0.2 µm/mm
            // (the steepest wide table is below 0.02).
            let sum_abs: f64 = s.terms.iter().map(|t| reference.term_um(t, q).abs()).sum();
            let arg = q.iter().map(|v| v.abs()).fold(0.0, f64::max) * 0.2;
            let b32 = gantrycomp_runtime::bounds::f32_rounding_um(sum_abs + want.abs(), s.terms.len(), arg);
            prop_assert!((g32[k] as f64 - want).abs() <= b32, "{} f32: {} vs {} (bound {})", s.name, g32[k], want, b32);
        }
    }
}
