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
        let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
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
        let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        let generic = PlanView::new(small::f64_path::PLAN).unwrap().raw_offsets(q, rev, &mut scratch).0;
        let compiled = small::f64_path::Compiled.raw_offsets(q, rev, &mut scratch).0;
        prop_assert_eq!(generic, compiled);
        let mut scratch32 = [0.0f32; gantrycomp_runtime::plan::SCRATCH_SLOTS];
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
        let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        let generic = PlanView::new(wide::f64_path::PLAN).unwrap().raw_offsets(q, [false; 3], &mut scratch).0;
        let compiled = wide::f64_path::Compiled.raw_offsets(q, [false; 3], &mut scratch).0;
        prop_assert_eq!(generic, compiled);
        let mut scratch32 = [0.0f32; gantrycomp_runtime::plan::SCRATCH_SLOTS];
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

// ---- format 2: periodic, 2-D and time tables, velocity and temperature inputs ----

use gantrycomp::lower::RuntimePlanF32;
use gantrycomp::plan::{Input, PlanInputs, Source, Term};
use gantrycomp_runtime::{bounds, Inputs, Offsets};

/// Unit roundoff of the f64 and the f32 path.
const EPS64: f64 = f64::EPSILON / 2.0;
const EPS32: f64 = f32::EPSILON as f64 / 2.0;

/// Largest |slope| between neighbouring values (value units per grid step
/// `h`), divided by `h`.
fn steepest(values: &[f64], h: f64) -> f64 {
    values
        .windows(2)
        .map(|w| ((w[1] - w[0]) / h).abs())
        .fold(0.0, f64::max)
}

/// |gain · lever · input| of a term at `x`: what its table value is multiplied by.
fn multiplier(t: &Term, x: &PlanInputs) -> f64 {
    let lever = t.lever.as_ref().map_or(1.0, |l| {
        1e-3 * (l.offset_mm + l.axis.map_or(0.0, |a| x.q_mm[a.index()]))
    });
    let input = match &t.input {
        None => 1.0,
        Some(Input::Velocity { axis }) => 1e-3 * x.v_mm_min[axis.index()],
        Some(Input::Temperature {
            sensor,
            reference_c,
        }) => x.temp_c[*sensor] - reference_c,
        // −1, 0 or +1, exact on both paths: at most 1.
        Some(Input::Direction { .. }) => 1.0,
    };
    (t.gain * lever * input).abs()
}

/// The derived rounding bound (µm) of slave `s` of `plan` at `x` on a path
/// of unit roundoff `eps`: `runtime::bounds::rounding_um` with the
/// argument part of every table term (its steepest slope times its
/// argument, times what multiplies it) and `bounds::input_rounding_um` of
/// every input.
fn path_bound(
    plan: &CompensationPlan,
    s: &gantrycomp::plan::Slave,
    x: &PlanInputs,
    eps: f64,
) -> f64 {
    let terms: Vec<f64> = s.terms.iter().map(|t| plan.term_um_at(t, x)).collect();
    let sum_abs = terms.iter().map(|v| v.abs()).sum::<f64>() + terms.iter().sum::<f64>().abs();
    let mut argument = 0.0;
    let mut inputs = 0.0;
    for t in &s.terms {
        let m = multiplier(t, x);
        let arg = match &t.source {
            Source::Constant { .. } => 0.0,
            Source::Table { table } => {
                let tab = &plan.tables[*table];
                let slope = std::iter::once(&tab.values)
                    .chain(tab.reverse.iter().map(|r| &r.values))
                    .map(|v| steepest(v, tab.spacing_mm))
                    .fold(0.0, f64::max);
                (x.q_mm[tab.master.index()] - tab.start_mm).abs() * slope
            }
            Source::Periodic { table } => {
                let p = &plan.periodic_tables[*table];
                let h = p.lead_mm / p.values.len() as f64;
                let mut closed = p.values.clone();
                closed.push(p.values[0]);
                let slope =
                    steepest(&closed, h).max(p.slopes.iter().fold(0.0, |a, d| a.max(d.abs())));
                (x.q_mm[p.master.index()] - p.origin_mm).abs() * slope
            }
            Source::Table2d { table } => {
                let d = &plan.tables_2d[*table];
                let (n0, n1) = (d.len[0], d.len[1]);
                let along0: Vec<f64> = (0..n1)
                    .map(|j| steepest(&d.values[j * n0..(j + 1) * n0], d.spacing_mm[0]))
                    .collect();
                let along1: Vec<f64> = (0..n0)
                    .map(|i| {
                        let col: Vec<f64> = (0..n1).map(|j| d.values[i + j * n0]).collect();
                        steepest(&col, d.spacing_mm[1])
                    })
                    .collect();
                let s0 = along0.iter().fold(0.0f64, |a, &b| a.max(b));
                let s1 = along1.iter().fold(0.0f64, |a, &b| a.max(b));
                (x.q_mm[d.masters[0].index()] - d.start_mm[0]).abs() * s0
                    + (x.q_mm[d.masters[1].index()] - d.start_mm[1]).abs() * s1
            }
            Source::TimeTable { table } => {
                let w = &plan.time_tables[*table];
                x.t_on_s.abs() * steepest(&w.values, w.spacing_s)
            }
        };
        argument += arg * m;
        // |value × gain × lever| per unit of input.
        let lever = t.lever.as_ref().map_or(1.0, |l| {
            1e-3 * (l.offset_mm + l.axis.map_or(0.0, |a| x.q_mm[a.index()]))
        });
        let value_lever = (source_value(plan, t, x) * t.gain * lever).abs();
        inputs += match &t.input {
            // A direction is exact (−1, 0, +1): no rounding of its own.
            None | Some(Input::Direction { .. }) => 0.0,
            Some(Input::Velocity { axis }) => bounds::input_rounding_um(
                eps,
                value_lever * 1e-3,
                x.v_mm_min[axis.index()].abs(),
                0.0,
            ),
            Some(Input::Temperature {
                sensor,
                reference_c,
            }) => bounds::input_rounding_um(
                eps,
                value_lever,
                x.temp_c[*sensor].abs(),
                reference_c.abs(),
            ),
        };
    }
    bounds::rounding_um(eps, sum_abs, s.terms.len(), argument) + inputs
}

/// The value of a term's source (before gain, lever and input) at `x`.
fn source_value(plan: &CompensationPlan, t: &Term, x: &PlanInputs) -> f64 {
    let bare = Term {
        gain: 1.0,
        lever: None,
        input: None,
        ..t.clone()
    };
    plan.term_um_at(&bare, x)
}

/// A machine state for the runtime and for the reference.
fn states(
    q: [f64; 3],
    v: [f64; 3],
    temp: [f64; 2],
    t_on: f64,
    rev: [bool; 3],
) -> (Inputs<f64>, PlanInputs) {
    let temp_c = [temp[0], temp[1], 0.0, 0.0];
    (
        Inputs::new(q, v)
            .with_temperatures(temp_c)
            .with_time_on(t_on),
        PlanInputs {
            q_mm: q,
            v_mm_min: v,
            reverse: rev,
            temp_c,
            t_on_s: t_on,
        },
    )
}

fn inputs32(x: &Inputs<f64>) -> Inputs<f32> {
    Inputs::new(x.q_mm.map(|v| v as f32), x.v_mm_min.map(|v| v as f32))
        .with_temperatures(x.temp_c.map(|v| v as f32))
        .with_time_on(x.t_on_s as f32)
}

#[test]
fn the_effects_plan_has_every_format_2_part() {
    let p = gantrycomp_tests::effects_plan();
    assert_eq!(p.format_version, 2);
    assert_eq!(p.periodic_tables.len(), 1);
    assert_eq!(p.tables_2d.len(), 1);
    assert_eq!(p.time_tables.len(), 1);
    assert_eq!(p.temperatures.len(), 2);
    let inputs: Vec<&Input> = p
        .slaves
        .iter()
        .flat_map(|s| &s.terms)
        .filter_map(|t| t.input.as_ref())
        .collect();
    assert!(inputs.iter().any(|i| matches!(i, Input::Velocity { .. })));
    assert!(inputs.iter().any(|i| matches!(i, Input::Direction { .. })));
    assert!(inputs
        .iter()
        .any(|i| matches!(i, Input::Temperature { .. })));
    assert!(p.direction_dependent(), "the reversal gives reverse tables");
    // The committed statics are of this plan.
    let rp = RuntimePlan::from_plan(p).unwrap();
    assert_eq!(
        rp.values.as_slice(),
        gantrycomp_tests::effects::plan::f64_path::PLAN.values
    );
    assert!(rp.check_card().is_ok(), "an axis card loads it");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]
    /// The effects plan at random machine states: the generic engine, the
    /// generated straight-line code, the image and the generated statics
    /// agree bit for bit on each path, and both paths are within their
    /// derived rounding bounds of the plan's reference `offset_um_at`.
    #[test]
    fn format_2_terms_agree_on_every_path_and_with_the_reference(
        x in -50.0f64..2050.0, y in -50.0f64..1050.0, z in -2.0f64..32.0,
        v in proptest::array::uniform3(-6000.0f64..6000.0),
        temp in proptest::array::uniform2(5.0f64..45.0),
        t_on in 0.0f64..20000.0,
        rev in proptest::array::uniform3(any::<bool>()),
    ) {
        use gantrycomp_tests::effects::plan as fx;
        let plan = gantrycomp_tests::effects_plan();
        let (xs, pi) = states([x, y, z], v, temp, t_on, rev);
        let rp = RuntimePlan::from_plan(plan).unwrap();
        let view = rp.view().unwrap();
        let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        let generic = view.raw_offsets_at(&xs, rev, &mut scratch).0;
        let statics = fx::f64_path::view().unwrap().raw_offsets_at(&xs, rev, &mut scratch).0;
        let compiled = fx::f64_path::Compiled.raw_offsets_at(&xs, rev, &mut scratch).0;
        let image = rp.image().unwrap();
        let mut buf = Box::new(PlanBuf::<f64, 16, 64, 2048>::new());
        let from_image = buf.load(&image).unwrap().raw_offsets_at(&xs, rev, &mut scratch).0;
        prop_assert_eq!(generic, statics);
        prop_assert_eq!(generic, compiled);
        prop_assert_eq!(generic, from_image);
        let x32 = inputs32(&xs);
        let mut s32 = [0.0f32; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        let g32 = fx::f32_path::view().unwrap().raw_offsets_at(&x32, rev, &mut s32).0;
        let c32 = fx::f32_path::Compiled.raw_offsets_at(&x32, rev, &mut s32).0;
        let mut buf32 = Box::new(PlanBuf::<f32, 16, 64, 2048>::new());
        let i32_ = buf32.load(&image).unwrap().raw_offsets_at(&x32, rev, &mut s32).0;
        prop_assert_eq!(g32, c32);
        prop_assert_eq!(g32, i32_);
        for (k, s) in plan.slaves.iter().enumerate() {
            let want = plan.offset_um_at(s, &pi);
            let b64 = path_bound(plan, s, &pi, EPS64);
            prop_assert!((generic[k] - want).abs() <= b64, "f64 {}: {} vs {want} (bound {b64})", s.name, generic[k]);
            let b32 = path_bound(plan, s, &pi, EPS32);
            prop_assert!((g32[k] as f64 - want).abs() <= b32, "f32 {}: {} vs {want} (bound {b32})", s.name, g32[k]);
        }
    }
}

#[test]
fn the_engine_holds_invalid_temperatures_and_times_as_the_reference_says() {
    let plan = gantrycomp_tests::effects_plan();
    let rp = RuntimePlan::from_plan(plan).unwrap();
    let mut d = rp.def();
    d.limits.max_step_um = 1e9;
    let mut e = Engine::new(gantrycomp_runtime::PlanView::with_ext(d, rp.ext()).unwrap());
    let q = [1500.0, 800.0, 25.0];
    let v = [3000.0, 0.0, 0.0];
    let check = |o: &gantrycomp_runtime::Output<f64>, temp: [f64; 2], t_on: f64, held: bool| {
        let (_, pi) = states(q, v, temp, t_on, [false; 3]);
        for (k, s) in plan.slaves.iter().enumerate() {
            let want = plan
                .offset_um_at(s, &pi)
                .clamp(-plan.limits.max_offset_um, plan.limits.max_offset_um);
            let b = path_bound(plan, s, &pi, EPS64);
            assert!(
                (o.offsets_um[k] - want).abs() <= b,
                "{}: {} vs {want}",
                s.name,
                o.offsets_um[k]
            );
        }
        assert_eq!(o.status.has(gantrycomp_runtime::Status::INPUT_HELD), held);
        assert_eq!(o.error, None);
    };
    // No reading: the initial temperatures (20 °C, the terms' reference) and t_on = 0.
    let o = e.cycle(q, v);
    check(&o, [20.0, 20.0], 0.0, true);
    let o = e.cycle_with(&states(q, v, [31.0, 27.5], 900.0, [false; 3]).0);
    check(&o, [31.0, 27.5], 900.0, false);
    // The X1 sensor fails, then reads out of range; the time jumps back.
    for bad in [f64::NAN, 75.0, -3.0] {
        let o = e.cycle_with(&states(q, v, [bad, 28.0], 950.0, [false; 3]).0);
        check(&o, [31.0, 28.0], 950.0, true);
    }
    let o = e.cycle_with(&states(q, v, [32.0, 28.0], -1.0, [false; 3]).0);
    check(&o, [32.0, 28.0], 950.0, true);
    // The velocity terms change sign with the velocity.
    let x = states(q, [-3000.0, 0.0, 0.0], [32.0, 28.0], 1000.0, [false; 3]).0;
    let back = e.cycle_with(&x);
    let (_, pi) = states(
        q,
        [-3000.0, 0.0, 0.0],
        [32.0, 28.0],
        1000.0,
        [true, false, false],
    );
    let s = &plan.slaves[0];
    assert!(
        (back.offsets_um[0] - plan.offset_um_at(s, &pi)).abs() <= path_bound(plan, s, &pi, EPS64)
    );
}

#[test]
fn format_1_plan_and_image_stay_readable() {
    // A plan.json and plan.bin written by the format-1 gantrycomp (copies
    // of the built-in machine's out/ before format 2).
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/format1");
    let json = std::fs::read_to_string(dir.join("plan.json")).unwrap();
    assert!(json.contains("\"format_version\": 1"));
    let old: CompensationPlan = serde_json::from_str(&json).unwrap();
    let image = std::fs::read(dir.join("plan.bin")).unwrap();
    assert_eq!(&image[4..6], &1u16.to_le_bytes());
    let fresh = builtin_plan();
    assert_eq!(
        old.tables, fresh.tables,
        "the format-1 tables read as today's"
    );
    assert_eq!(old.slaves, fresh.slaves);
    let rp = RuntimePlan::from_plan(&old).unwrap();
    let mut buf = Box::new(PlanBuf::<f64, 16, 64, 2048>::new());
    let from_image = buf.load(&image).unwrap();
    let mut buf32 = Box::new(PlanBuf::<f32, 16, 64, 2048>::new());
    let from_image32 = buf32.load(&image).unwrap();
    let view = rp.view().unwrap();
    let r32 = RuntimePlanF32::new(&rp);
    let view32 = r32.view(&rp).unwrap();
    let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
    let mut s32 = [0.0f32; gantrycomp_runtime::plan::SCRATCH_SLOTS];
    for q in gantrycomp::lower::test_positions(&old) {
        let a = view.raw_offsets(q, [false; 3], &mut scratch);
        let b = from_image.raw_offsets(q, [false; 3], &mut scratch);
        assert_eq!(a, b, "at {q:?}");
        let q32 = q.map(|v| v as f32);
        assert_eq!(
            view32.raw_offsets(q32, [false; 3], &mut s32),
            from_image32.raw_offsets(q32, [false; 3], &mut s32)
        );
        for (k, s) in old.slaves.iter().enumerate() {
            let want = old.offset_um(s, q);
            assert!((a.0[k] - want).abs() <= 1e-9);
        }
    }
    // eval reads the format-1 plan.json.
    let tmp = std::env::temp_dir().join(format!("gc-format1-{}.csv", std::process::id()));
    std::fs::write(&tmp, "x_mm,y_mm,z_mm\n1000,500,15\n").unwrap();
    let ev = gantrycomp::app::eval::eval(&gantrycomp::app::eval::EvalRequest {
        plan: &dir.join("plan.json"),
        positions: &tmp,
        path: gantrycomp::app::eval::NumberPath::F64,
        sequence: false,
    })
    .unwrap();
    let _ = std::fs::remove_file(&tmp);
    for (k, s) in old.slaves.iter().enumerate() {
        assert!((ev.rows[0].offsets_um[k] - old.offset_um(s, [1000.0, 500.0, 15.0])).abs() <= 1e-9);
    }
}

/// A plan of the built-in machine with random effect parameters: servo
/// lag on a random drive, a thermal growth with its own or the machine's
/// sensor, a warm-up, a pitch error of random lead and points per lead
/// (linear or cubic by the machine's interpolation), a sag.
#[allow(clippy::too_many_arguments)]
fn random_effects_plan(
    k_um_per_m_min: f64,
    lag_drive: usize,
    alpha: f64,
    own_sensor: bool,
    tau_s: f64,
    lead_mm: f64,
    points: u32,
    sag_um: f64,
) -> CompensationPlan {
    use gantrycomp::effects::file::{Compensation, Sensor};
    use gantrycomp::effects::{Drive, SagShape};
    use gantrycomp::plan::{build_plan_with, EffectSet};
    let drives = [Drive::X1, Drive::X2, Drive::Y, Drive::Z];
    let lag = drives[lag_drive % 4];
    let effects = [
        Compensation::ServoLag {
            drive: lag,
            um_per_m_min: k_um_per_m_min,
            reference_feed_mm_min: 2000.0,
            offset_um: 0.0,
        },
        Compensation::ThermalTemperature {
            drive: Drive::X2,
            um_per_m_per_k: alpha,
            reference_c: 21.0,
            position_ref_mm: 300.0,
            sensor: if own_sensor {
                Sensor::Drive(Drive::X2)
            } else {
                Sensor::Machine
            },
        },
        Compensation::ThermalWarmup {
            drive: Drive::Y,
            um_per_m: 30.0,
            tau_s,
            position_ref_mm: 0.0,
        },
        Compensation::Pitch {
            drive: Drive::X1,
            amplitude_um: 2.0,
            lead_mm,
            phase_rad: 1.1,
            points_per_lead: points,
        },
        Compensation::Sag {
            sag_um,
            y0_mm: 0.0,
            span_mm: 1000.0,
            shape: SagShape::Parabola,
            reference_y_mm: Some(500.0),
            sag_at_x_end_um: None,
            supports_um: [0.0, 0.0],
        },
    ];
    let b = gantrycomp_tests::builtin();
    let set = EffectSet {
        effects: &effects,
        temperature_range_c: [-10.0, 70.0],
    };
    build_plan_with(&b.model, &b.machine, &set).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Random plans with every format-2 term, each at random machine
    /// states: the generic engine and its image agree bit for bit, and the
    /// f64 and f32 paths are within their derived bounds of the reference.
    #[test]
    fn random_format_2_plans_agree_with_the_reference(
        k in 0.5f64..12.0, lag_drive in 0usize..4, alpha in -5.0f64..25.0, own_sensor in any::<bool>(),
        tau_s in 60.0f64..7200.0, lead_mm in 2.0f64..40.0, points in 3u32..16, sag_um in -20.0f64..20.0,
        states_in in proptest::collection::vec((
            proptest::array::uniform3(-0.05f64..1.05),
            proptest::array::uniform3(-8000.0f64..8000.0),
            proptest::array::uniform2(-10.0f64..70.0),
            0.0f64..50000.0,
            proptest::array::uniform3(any::<bool>()),
        ), 8),
    ) {
        let plan = random_effects_plan(k, lag_drive, alpha, own_sensor, tau_s, lead_mm, points, sag_um);
        prop_assert!(!plan.periodic_tables.is_empty() && !plan.tables_2d.is_empty() && !plan.time_tables.is_empty());
        let rp = RuntimePlan::from_plan(&plan).unwrap();
        let view = rp.view().unwrap();
        let r32 = RuntimePlanF32::new(&rp);
        let view32 = r32.view(&rp).unwrap();
        let image = rp.image().unwrap();
        let mut buf = Box::new(PlanBuf::<f64, 16, 64, 2048>::new());
        let from_image = buf.load(&image).unwrap();
        let strokes = [2000.0, 1000.0, 30.0];
        let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        let mut s32 = [0.0f32; gantrycomp_runtime::plan::SCRATCH_SLOTS];
        for (f, v, temp, t_on, rev) in states_in {
            let q = [f[0] * strokes[0], f[1] * strokes[1], f[2] * strokes[2]];
            let (xs, pi) = states(q, v, temp, t_on, rev);
            let g = view.raw_offsets_at(&xs, rev, &mut scratch).0;
            prop_assert_eq!(g, from_image.raw_offsets_at(&xs, rev, &mut scratch).0);
            let g32 = view32.raw_offsets_at(&inputs32(&xs), rev, &mut s32).0;
            for (k, s) in plan.slaves.iter().enumerate() {
                let want = plan.offset_um_at(s, &pi);
                let b64 = path_bound(&plan, s, &pi, EPS64);
                prop_assert!((g[k] - want).abs() <= b64, "f64 {}: {} vs {want} (bound {b64})", s.name, g[k]);
                let b32 = path_bound(&plan, s, &pi, EPS32);
                prop_assert!((g32[k] as f64 - want).abs() <= b32, "f32 {}: {} vs {want} (bound {b32})", s.name, g32[k]);
            }
        }
    }
}

/// A thermal rate with `until_s` (what `diagnose` writes for a drift that
/// only grows within the data): the plan follows `r·q/1000·t/3600` up to
/// `until_s` and holds the value it reached after it, on the reference and
/// the runtime alike; without `until_s` the plan refuses it.
#[test]
fn a_thermal_rate_follows_its_rate_and_holds_after_until_s() {
    use gantrycomp::effects::file::Compensation;
    use gantrycomp::effects::Drive;
    use gantrycomp::plan::{build_plan_with, EffectSet};
    let (r, until_s) = (1.8, 20_000.0);
    let b = gantrycomp_tests::builtin();
    let with = |until_s: Option<f64>| {
        let effects = [Compensation::ThermalRate {
            drive: Drive::X2,
            um_per_m_per_h: r,
            until_s,
        }];
        let set = EffectSet {
            effects: &effects,
            temperature_range_c: [0.0, 60.0],
        };
        build_plan_with(&b.model, &b.machine, &set)
    };
    assert!(with(None).is_err());
    let plan = with(Some(until_s)).unwrap();
    let rp = RuntimePlan::from_plan(&plan).unwrap();
    let view = rp.view().unwrap();
    let x2 = plan.slaves.iter().position(|s| s.name == "X2").unwrap();
    let mut scratch = [0.0; gantrycomp_runtime::plan::SCRATCH_SLOTS];
    for (q, t) in [
        (0.0, 5000.0),
        (1234.5, 0.0),
        (1234.5, 7200.0),
        (1800.0, 20_000.0),
        (1800.0, 90_000.0),
    ] {
        let mut at = |t_on: f64| {
            let (xs, pi) = states([q, 400.0, 10.0], [0.0; 3], [20.0, 20.0], t_on, [false; 3]);
            let g = view.raw_offsets_at(&xs, [false; 3], &mut scratch).0[x2];
            (plan.offset_um_at(&plan.slaves[x2], &pi), g)
        };
        let ((ref0, rt0), (ref1, rt1)) = (at(0.0), at(t));
        // The compensation subtracts the drift: −r·q/1000·min(t, until)/3600.
        let want = -r * q / 1000.0 * t.min(until_s) / 3600.0;
        assert!(
            (ref1 - ref0 - want).abs() <= 1e-9,
            "reference at {q} mm, {t} s: {} vs {want}",
            ref1 - ref0
        );
        assert!(
            (rt1 - rt0 - want).abs() <= 1e-9,
            "runtime at {q} mm, {t} s: {} vs {want}",
            rt1 - rt0
        );
    }
}
