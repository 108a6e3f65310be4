//! ISO 230-2 style bidirectional runs: the stops of each axis's passes,
//! the positioning deviation a laser records there with a strategy, and a
//! bidirectional calibration of the drives with the plan it gives.

use super::{SimSettings, Strategy, Truth};
use crate::analysis::predict::Rng;
use crate::core::components::Component;
use crate::core::machine::Machine;
use crate::effects::State;
use crate::lower::RuntimePlan;
use crate::model::ErrorModel;
use crate::plan::CompensationPlan;
use crate::Result;
use gantrycomp_runtime as rt;

/// One stop of a bidirectional measurement pass.
struct Stop {
    /// Pass number.
    pass: usize,
    /// `+` or `-`.
    sign: &'static str,
    /// Where the machine stands, mm.
    q: [f64; 3],
    /// Its state (approach direction and feed, time).
    state: State,
}

/// The stops of `runs` bidirectional passes of `axis` (0 = X, 1 = Y, 2 = Z)
/// at its measurement targets, the other axes at X 0 / Y = y_c / Z 0,
/// forward then back, 10 s apart from `*t_s` on (which is advanced).
fn bidirectional_stops(
    machine: &Machine,
    axis: usize,
    runs: usize,
    feed_mm_min: f64,
    t_s: &mut f64,
) -> Vec<Stop> {
    let axis = axis.min(2);
    let cfg = [&machine.axes.x, &machine.axes.y, &machine.axes.z][axis];
    let n = (cfg.stroke_mm / cfg.measurement_interval_mm)
        .round()
        .max(1.0) as usize;
    let targets: Vec<f64> = (0..=n)
        .map(|i| cfg.stroke_mm * i as f64 / n as f64)
        .collect();
    let home = [
        0.0,
        machine
            .gantry
            .drive_centre_y_mm
            .clamp(0.0, machine.axes.y.stroke_mm),
        0.0,
    ];
    let mut out = Vec::new();
    for pass in 0..runs {
        for (dir, sign) in [(1.0, "+"), (-1.0, "-")] {
            let order: Vec<f64> = if dir > 0.0 {
                targets.clone()
            } else {
                targets.iter().rev().copied().collect()
            };
            for p in order {
                let mut q = home;
                q[axis] = p;
                let mut dirs = [1.0; 3];
                dirs[axis] = dir;
                let mut feeds = [0.0; 3];
                feeds[axis] = feed_mm_min;
                out.push(Stop {
                    pass,
                    sign,
                    q,
                    state: State {
                        pos_mm: q,
                        dir: dirs,
                        feed_mm_min: feeds,
                        time_s: *t_s,
                        temp_c: None,
                    },
                });
                *t_s += 10.0;
            }
        }
    }
    out
}

/// ISO 230-2 style bidirectional runs of one axis (0 = X, 1 = Y, 2 = Z) at
/// its measurement targets (static: the machine stops at each target, the
/// other axes at X 0 / Y = y_c / Z 0), `runs` passes each way at
/// `feed_mm_min`, as measurement CSV of the positioning component of that
/// axis (EXX1, EYY, EZZ): the tool-centre deviation along the axis that a
/// laser interferometer records with `strategy`. Noise of 0.2 µm.
#[allow(clippy::too_many_arguments)]
pub fn positioning_runs(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    strategy: Strategy,
    axis: usize,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> Result<String> {
    let rp = RuntimePlan::from_plan(plan)?;
    let view = rp.view()?;
    let mut d = *view.def();
    d.limits.max_step_um = 1e9;
    let settled = rt::PlanView::with_ext(d, *view.ext())
        .map_err(|e| crate::Error::Lowering(crate::core::error::LoweringError::Runtime(e)))?;
    let mut rng = Rng::new(s.seed ^ 0x1507 ^ axis as u64);
    let (component, axis_name) = [("EXX1", "x"), ("EYY", "y"), ("EZZ", "z")][axis.min(2)];
    let mut out = String::from(
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n",
    );
    let mut t = 0.0;
    for stop in bidirectional_stops(machine, axis, runs, feed_mm_min, &mut t) {
        let (q, state) = (stop.q, &stop.state);
        let offsets = match strategy {
            // The approach velocity selects the direction tables.
            Strategy::NonDelay => {
                let mut v = [0.0; 3];
                v[axis.min(2)] = state.dir[axis.min(2)] * feed_mm_min;
                rt::Engine::new(settled).cycle(q, v).offsets_um
            }
            // At a stop the delayed loop has converged on the scales.
            Strategy::Delayed => truth
                .drive_errors_um([q[0], q[0], q[1], q[2]], state)
                .map(|e| -e),
            Strategy::None => [0.0; 4],
        };
        let motor = [
            q[0] + offsets[0] * 1e-3,
            q[0] + offsets[1] * 1e-3,
            q[1] + offsets[2] * 1e-3,
            q[2] + offsets[3] * 1e-3,
        ];
        let dev = truth.tool_error_um(machine, q, motor, state)[axis.min(2)]
            + s.scale_noise_um.max(0.2) * rng.normal();
        let (sign, j, ts) = (stop.sign, stop.pass, state.time_s);
        out.push_str(&format!(
            "{sign}{j},{component},{axis_name},{sign},{feed_mm_min},{ts},,{},{},{},{dev}\n",
            q[0], q[1], q[2]
        ));
    }
    Ok(out)
}

/// A bidirectional calibration data set: the points of `m` except the
/// drives' positioning components, plus [`drive_calibration_runs`] at
/// `feed_mm_min` (measurement CSV with header).
pub fn bidirectional_calibration(
    m: &crate::input::Measurements,
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> String {
    use Component::*;
    let mut out = m.to_csv(|p| !matches!(p.component, EXX1 | EXX2 | EYY | EZZ));
    out.push_str(&drive_calibration_runs(
        machine,
        truth,
        feed_mm_min,
        runs,
        s,
    ));
    out
}

/// The plan a bidirectional calibration at `feed_mm_min` gives (3 passes
/// each way of every drive, [`bidirectional_calibration`]), with its CSV.
pub fn directional_plan(
    m: &crate::input::Measurements,
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    s: &SimSettings,
) -> Result<(CompensationPlan, String)> {
    let csv = bidirectional_calibration(m, machine, truth, feed_mm_min, 3, s);
    let cal = crate::input::Measurements::from_bytes(
        csv.as_bytes(),
        std::path::Path::new("<bidirectional calibration>"),
    )?;
    let model = ErrorModel::fit(&cal, machine)?;
    Ok((crate::plan::build_plan(&model, machine)?, csv))
}

/// Calibration runs of the four drives' own positioning errors (EXX1,
/// EXX2, EYY, EZZ) in both directions at `feed_mm_min`, as measurement CSV
/// rows without a header: what a laser interferometer on each drive records
/// on the uncompensated truth machine at the axis' measurement targets,
/// `runs` passes each way, with the scale noise (≥ 0.1 µm). The X drives
/// are measured with the saddle at `y_c`.
pub fn drive_calibration_runs(
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> String {
    let mut rng = Rng::new(s.seed ^ 0xca1b);
    let mut out = String::new();
    let mut t = 0.0;
    for (d, (component, axis_name, axis)) in [
        ("EXX1", "x", 0usize),
        ("EXX2", "x", 0),
        ("EYY", "y", 1),
        ("EZZ", "z", 2),
    ]
    .into_iter()
    .enumerate()
    {
        for stop in bidirectional_stops(machine, axis, runs, feed_mm_min, &mut t) {
            let q = stop.q;
            let e = truth.drive_errors_um([q[0], q[0], q[1], q[2]], &stop.state)[d]
                + s.scale_noise_um.max(0.1) * rng.normal();
            let (sign, j, ts) = (stop.sign, stop.pass, stop.state.time_s);
            out.push_str(&format!(
                "cal-{component}{sign}{j},{component},{axis_name},{sign},{feed_mm_min},{ts},,{},{},{},{e}\n",
                q[0], q[1], q[2]
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::Effect;
    use crate::sim::{bundled, paper_truth_effects};

    #[test]
    fn direction_tables_from_bidirectional_data_remove_the_reversal() {
        use crate::analysis::iso230::evaluate;
        use crate::input::Measurements;
        let (machine, model, plan) = bundled();
        // Servo lag of the X drives signed by direction (paper_truth_effects)
        // plus a backlash of 6 µm on X1 and of 4 µm on Y: the truth has
        // reversals the bundled data lack; Z has none.
        let mut effects = paper_truth_effects();
        for (drive, half_um) in [
            (crate::effects::Drive::X1, 3.0),
            (crate::effects::Drive::Y, 2.0),
        ] {
            effects.push(Effect::from(crate::effects::Reversal { drive, half_um }));
        }
        let truth = Truth {
            model: &model,
            effects,
        };
        let s = SimSettings::default();
        let bundled = Measurements::from_bytes(
            include_str!("../../data/paper-machine/measurements.csv").as_bytes(),
            std::path::Path::new("m.csv"),
        )
        .unwrap();
        let cal = bidirectional_calibration(&bundled, &machine, &truth, 3000.0, 3, &s);
        let cm = Measurements::from_bytes(cal.as_bytes(), std::path::Path::new("cal.csv")).unwrap();
        let cal_model = ErrorModel::fit(&cm, &machine).unwrap();
        for (c, reverses) in [
            (Component::EXX1, true),
            (Component::EXX2, true),
            (Component::EYY, true),
            (Component::EZZ, false),
        ] {
            let d = cal_model.components[&c].directions.as_ref().unwrap();
            assert_eq!(d.significant, reverses, "{c}: {d:?}");
        }
        // X1: servo lag 4.9 µm/(m/min) × (3000 − 2000)/1000 plus the backlash 3 µm,
        // each signed by direction: forward −4.9 + 3, reverse +4.9 − 3 about the
        // static curve, so reverse − forward = 2·(4.9 − 3) = 3.8 µm.
        let dx1 = cal_model.components[&Component::EXX1]
            .directions
            .as_ref()
            .unwrap();
        let diff = dx1.reverse.eval(1000.0) - dx1.forward.eval(1000.0);
        assert!((diff - 3.8).abs() < 0.3, "{diff}");
        let cal_plan = crate::plan::build_plan(&cal_model, &machine).unwrap();
        assert!(cal_plan.direction_dependent() && !plan.direction_dependent());
        // Turning the feature off gives a plan without reverse tables.
        let mut off = machine.clone();
        off.compensation.direction_tables = false;
        assert!(!crate::plan::build_plan(&cal_model, &off)
            .unwrap()
            .direction_dependent());
        let b = |p: &CompensationPlan, axis: usize, c: Component| {
            let csv =
                positioning_runs(&machine, &truth, p, Strategy::NonDelay, axis, 3000.0, 3, &s)
                    .unwrap();
            let m =
                Measurements::from_bytes(csv.as_bytes(), std::path::Path::new("r.csv")).unwrap();
            let r = evaluate(&m, c).unwrap();
            (r.reversal_um[0], r.accuracy_um[2])
        };
        for (axis, c) in [(0, Component::EXX1), (1, Component::EYY)] {
            let (b_static, a_static) = b(&plan, axis, c);
            let (b_dir, a_dir) = b(&cal_plan, axis, c);
            eprintln!(
                "axis {axis}: B {b_static:.2} -> {b_dir:.2} µm, A {a_static:.2} -> {a_dir:.2} µm"
            );
            assert!(
                b_dir < 0.3 * b_static,
                "axis {axis}: B {b_static} -> {b_dir}"
            );
            assert!(a_dir < a_static, "axis {axis}: A {a_static} -> {a_dir}");
        }
    }

    #[test]
    fn the_stops_go_out_and_back_ten_seconds_apart() {
        // Y: 1000 mm in 100 mm steps, 11 targets, 2 passes each way from
        // t = 5 s, X at 0 and Z at 0.
        let machine = Machine::builtin();
        let mut t = 5.0;
        let stops = bidirectional_stops(&machine, 1, 2, 3000.0, &mut t);
        assert_eq!(stops.len(), 2 * 2 * 11);
        assert_eq!(t, 5.0 + 10.0 * 44.0);
        for (i, st) in stops.iter().enumerate() {
            let (pass, back, k) = (i / 22, (i / 11) % 2 == 1, i % 11);
            let y = if back {
                1000.0 - 100.0 * k as f64
            } else {
                100.0 * k as f64
            };
            assert_eq!(st.pass, pass);
            assert_eq!(st.sign, if back { "-" } else { "+" });
            assert!((st.q[1] - y).abs() < 1e-9 && st.q[0] == 0.0 && st.q[2] == 0.0);
            assert_eq!(st.state.dir, [1.0, if back { -1.0 } else { 1.0 }, 1.0]);
            assert_eq!(st.state.feed_mm_min, [0.0, 3000.0, 0.0]);
            assert_eq!(st.state.time_s, 5.0 + 10.0 * i as f64);
        }
        // X runs with the saddle midway between the drives.
        let x = bidirectional_stops(&machine, 0, 1, 3000.0, &mut t);
        assert!(x.iter().all(|s| s.q[1] == machine.gantry.drive_centre_y_mm));
    }

    #[test]
    fn a_calibration_run_records_the_servo_lag_of_its_feed() {
        // Truth: the bundled model and the paper's servo lag; at 4000 mm/min
        // X1 lags 4.9·2 = 9.8 µm more than the curve moving +, 9.8 less
        // moving −. Three passes each way, noise 0.1 µm.
        let (machine, model, _) = bundled();
        let truth = Truth {
            model: &model,
            effects: paper_truth_effects(),
        };
        let s = SimSettings::default();
        let csv = drive_calibration_runs(&machine, &truth, 4000.0, 3, &s);
        let curve = &model.components[&Component::EXX1].curve;
        let (mut n, mut sum) = (0, [0.0; 2]);
        for line in csv.lines().filter(|l| l.contains(",EXX1,")) {
            let f: Vec<&str> = line.split(',').collect();
            let x: f64 = f[7].parse().unwrap();
            let v: f64 = f[10].parse().unwrap();
            let dir = usize::from(f[3] == "-");
            sum[dir] += v - curve.eval_extended(x);
            n += 1;
        }
        assert_eq!(n, 2 * 3 * 11);
        let mean = sum.map(|v| v / (n / 2) as f64);
        assert!(
            (mean[0] + 9.8).abs() < 0.1 && (mean[1] - 9.8).abs() < 0.1,
            "{mean:?}"
        );
    }
}
