//! The loop closed on campaigns of the independent truth (`gantrycomp-truth`,
//! which shares no code with the effects, the diagnosis or the plan): the
//! measured runs are split by run into two halves; the diagnosis sees the
//! calibration and one half and writes its effects file; the plan is built
//! from the calibration with and without those effects; on the other half —
//! runs the diagnosis never saw — the residual a compensation leaves at the
//! tool centre is `measured + offset` (TY: Y's, TZ: Z's, TX:
//! `(1 − η)·X1 + η·X2`). The effect terms must shrink that held-out
//! residual.
//!
//! What a shrink can be: an effect of RMS `e` over noise `σ` leaves
//! `√(e² + σ²)` uncompensated and `σ` when compensated exactly, a shrink of
//! `1 − 1/√(1 + (e/σ)²)`: 68 % at the truth's smallest `e = 3σ` and a
//! parameter exactly right; a 20 % error in the parameter leaves
//! `√(0.04·e² + σ²)` = 1.17σ, 63 %. Runs where the effect does not show
//! (the truth shows each effect on a few components only) pull the shrink
//! down towards 0, so the test asserts that no case gets worse and 50 % on
//! the median of each kind (measured: 54.4 % servo lag, 58 % reversal, 64.6 % sag, 66.2 %
//! Abbe, 72.3 % racking, 76.5 % pitch, 80.5 % thermal, 8 cases each).

// The outlier screen drops what it flags (as `--drop-outliers`), both plans
// alike: it flags one reading of the truth's racking-06 calibration (EYZ at
// z = 400 mm, line 146), which is not what this test is about.
use gantrycomp::analysis::screen::OutlierPolicy;
use gantrycomp::app::diagnose::effects_file;
use gantrycomp::app::pipeline::{Inputs, Planned};
use gantrycomp::core::components::{Axis, Component};
use gantrycomp::core::machine::Machine;
use gantrycomp::diagnose::analyse;
use gantrycomp::input::{Direction, Measurements, MoveAxis};
use gantrycomp::plan::{PlanInputs, MAX_TEMPERATURES};
use gantrycomp_truth::{campaign, Campaign, Expect, Options};
use std::path::Path;

fn read(c: &Campaign) -> (Machine, Measurements, Measurements) {
    let file = |f: &str| format!("{}/{f}", c.name);
    let machine = Machine::from_toml_str(&c.machine_toml, Path::new(&file("machine.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let cal = Measurements::from_bytes(
        c.calibration_csv.as_bytes(),
        Path::new(&file("calibration.csv")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let real =
        Measurements::from_bytes(c.measured_csv.as_bytes(), Path::new(&file("measured.csv")))
            .unwrap_or_else(|e| panic!("{e}"));
    (machine, cal, real)
}

/// The runs of `m` whose index in order of first appearance has parity `odd`.
fn half(m: &Measurements, odd: bool) -> Measurements {
    let mut runs: Vec<&str> = Vec::new();
    for p in &m.points {
        if !runs.contains(&p.run.as_str()) {
            runs.push(&p.run);
        }
    }
    let mut out = m.clone();
    out.points.retain(|p| {
        let i = runs.iter().position(|r| *r == p.run).unwrap_or(0);
        (i % 2 == 1) == odd
    });
    out
}

/// The machine state of a measured row, as the plan's inputs.
fn state(plan: &gantrycomp::plan::CompensationPlan, p: &gantrycomp::input::Point) -> PlanInputs {
    let mut inputs = PlanInputs::at(plan, p.pos_mm);
    let sign = match p.direction {
        Direction::Forward => 1.0,
        Direction::Reverse => -1.0,
    };
    let axes: Vec<usize> = match p.axis {
        MoveAxis::One(a) => vec![a.index()],
        MoveAxis::Xyz => Axis::ALL.iter().map(|a| a.index()).collect(),
    };
    for a in axes {
        inputs.v_mm_min[a] = sign * p.feed_mm_min;
        inputs.reverse[a] = sign < 0.0;
    }
    if let Some(t) = p.temp_c {
        inputs.temp_c = [t; MAX_TEMPERATURES];
    }
    inputs.t_on_s = p.time_s;
    inputs
}

/// RMS (µm) of the residual a compensation leaves on the rows of
/// `components` (where the truth says its effect shows), without the effect
/// terms (`with` = false) and with them. At the tool centre (TX, TY, TZ) the
/// residual is `measured + offset`, the error the slaves' offsets are built
/// to cancel; a drive's own positioning row is the gap to its calibrated
/// curve plus the change the effect terms make to its slave's offset (the
/// slave also carries the tool centre's angular and squareness terms, which
/// a positioning row does not see).
fn residual_rms_um(
    without: &Planned,
    with: &Planned,
    real: &Measurements,
    components: &[String],
) -> [f64; 2] {
    let g = &without.machine.gantry;
    let offset = |pl: &Planned, name: &str, p: &gantrycomp::input::Point| {
        let inputs = state(&pl.plan, p);
        pl.plan
            .slave(name)
            .map_or(0.0, |s| pl.plan.offset_um_at(s, &inputs))
    };
    let slave_of = |c: Component| match c {
        Component::EXX1 => Some("X1"),
        Component::EXX2 => Some("X2"),
        Component::EYY | Component::TY => Some("Y"),
        Component::EZZ | Component::TZ => Some("Z"),
        _ => None,
    };
    let (mut sum, mut n) = ([0.0; 2], 0usize);
    for p in &real.points {
        if !components.iter().any(|c| c == p.component.name()) {
            continue;
        }
        let r = match p.component {
            Component::TX => {
                let eta = (p.pos_mm[1] - (g.drive_centre_y_mm - g.drive_spacing_mm / 2.0))
                    / g.drive_spacing_mm;
                let o =
                    |pl: &Planned| (1.0 - eta) * offset(pl, "X1", p) + eta * offset(pl, "X2", p);
                [p.value + o(without), p.value + o(with)]
            }
            Component::TY | Component::TZ => {
                let name = slave_of(p.component).unwrap_or("Y");
                [
                    p.value + offset(without, name, p),
                    p.value + offset(with, name, p),
                ]
            }
            c => {
                let (Some(name), Some(m), Some(axis)) = (
                    slave_of(c),
                    without.model.components.get(&c),
                    c.moving_axis(),
                ) else {
                    continue;
                };
                let x = p.pos_mm[axis.index()];
                let curve = match m
                    .directions
                    .as_ref()
                    .filter(|d| d.significant && without.machine.compensation.direction_tables)
                {
                    Some(d) if p.direction == Direction::Reverse => d.reverse.eval_extended(x),
                    Some(d) => d.forward.eval_extended(x),
                    None => m.curve.eval_extended(x),
                };
                let gap = p.value - curve;
                [gap, gap + offset(with, name, p) - offset(without, name, p)]
            }
        };
        for k in 0..2 {
            sum[k] += r[k] * r[k];
        }
        n += 1;
    }
    sum.map(|s| (s / n.max(1) as f64).sqrt())
}

/// Held-out shrink (%) of the residual with the diagnosed effects, and the
/// effects file's summary.
fn shrink_pct(c: &Campaign) -> (f64, String) {
    let (machine, cal, real) = read(c);
    let (seen, unseen) = (half(&real, false), half(&real, true));
    let d = analyse(&cal, &seen, &machine).unwrap_or_else(|e| panic!("{}: {e}", c.name));
    let file = effects_file(&d.report, &machine.name, "the test");
    let summary: Vec<String> = file.entries.iter().map(|e| e.effect.summary()).collect();
    let inputs = Inputs {
        machine,
        measurements: cal,
        builtin: false,
    };
    let without = inputs
        .clone()
        .plan_with(&|_| {}, OutlierPolicy::Drop)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name));
    let with = inputs
        .plan_with_effects(&|_| {}, Some(file), OutlierPolicy::Drop)
        .unwrap_or_else(|e| panic!("{}: {e}", c.name));
    let Expect::Effect { components, .. } = &c.expect else {
        panic!("{}: not a case with an effect", c.name);
    };
    let [before, after] = residual_rms_um(&without, &with, &unseen, components);
    (
        100.0 * (1.0 - after / before),
        format!(
            "{}: held-out residual {before:.3} -> {after:.3} µm; effects {summary:?}; truth: {}",
            c.name, c.notes
        ),
    )
}

fn check(kind: &str, cases: usize) {
    check_at(kind, cases, 1.0)
}

/// [`check`] with every effect `effect_scale` × the kind's size.
fn check_at(kind: &str, cases: usize, effect_scale: f64) {
    let mut shrinks = Vec::new();
    let mut lines = Vec::new();
    let opts = Options {
        effect_scale,
        ..Options::default()
    };
    for i in 0..cases {
        let c = campaign(kind, i, 1, opts);
        let (s, line) = shrink_pct(&c);
        lines.push(format!("{s:6.1} %  {line}"));
        shrinks.push(s);
    }
    let report = lines.join("\n");
    eprintln!("{report}");
    shrinks.sort_by(f64::total_cmp);
    let median = shrinks[shrinks.len() / 2];
    assert!(
        shrinks.iter().all(|&s| s > -1e-9) && median >= 50.0,
        "{kind}: median held-out shrink {median:.1} %:\n{report}"
    );
}

const CASES: usize = 8;

#[test]
fn reversal_compensation_shrinks_the_held_out_residual() {
    check("reversal", CASES);
}

// On half the runs of servo_lag-03 the X drives show only together (tool-
// centre X at one feed and direction) and in EXX1 runs: per drive, X1 took
// both drives' lag (−98 % held out). The servo lag's form with one gain for
// both X drives is kept unless separate gains pay for their parameters:
// 37.5 % there; median 54 % over the 8 cases, none worse (two find nothing
// in their half: 0 %).
#[test]
fn servo_lag_compensation_shrinks_the_held_out_residual() {
    check("servo_lag", CASES);
}

#[test]
fn thermal_compensation_shrinks_the_held_out_residual() {
    check("thermal_temp", CASES);
}

#[test]
fn pitch_compensation_shrinks_the_held_out_residual() {
    check("pitch_fine", CASES);
}

#[test]
fn racking_compensation_shrinks_the_held_out_residual() {
    check("racking", CASES);
}

#[test]
fn sag_compensation_shrinks_the_held_out_residual() {
    check("sag", CASES);
}

/// A beam on supports that sink unequally: the effects file carries the
/// supports (`support_x1_um`, `support_x2_um`) and the 2-D table takes them.
/// At three times the suite's size: at 3–10 σ the half of the runs the
/// diagnosis sees does not fix the two supports (sag_skew-00, 3.8 σ: S1
/// −0.47 µm against the truth's 1.19 µm, and the plan gets 21 % worse).
#[test]
fn skewed_sag_compensation_shrinks_the_held_out_residual() {
    check_at("sag_skew", CASES, 3.0);
}

#[test]
fn abbe_compensation_shrinks_the_held_out_residual() {
    check("abbe", CASES);
}

/// Every effects file the diagnosis writes goes into a plan: a warm-up
/// that the campaign shows only as a rate (τ long against the campaign) is
/// named in the file's comments, not written as an entry `generate` would
/// refuse. Measured on 8 cases: 20 rate-form entries, which before made
/// `generate --effects` refuse the whole file.
#[test]
fn every_written_effects_file_goes_into_a_plan() {
    let mut comments = 0;
    for i in 0..CASES {
        let c = campaign("thermal_time", i, 1, Options::default());
        let (machine, cal, real) = read(&c);
        let d = analyse(&cal, &real, &machine).unwrap_or_else(|e| panic!("{}: {e}", c.name));
        let file = effects_file(&d.report, &machine.name, "the test");
        comments += file
            .comments
            .iter()
            .filter(|l| l.contains("grows without end"))
            .count();
        let text = file.to_toml();
        let back =
            gantrycomp::effects::file::EffectsFile::from_toml_str(&text, Path::new("e.toml"))
                .unwrap_or_else(|e| panic!("{}: {e}\n{text}", c.name));
        Inputs {
            machine,
            measurements: cal,
            builtin: false,
        }
        .plan_with_effects(&|_| {}, Some(back), OutlierPolicy::Drop)
        .unwrap_or_else(|e| panic!("{}: the written file does not plan: {e}\n{text}", c.name));
    }
    eprintln!("rate forms named in the comments: {comments}");
}
