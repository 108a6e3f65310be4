//! Properties of the generated campaigns, checked from the written files
//! (CSV and TOML text) with readers written here, so a defect in the
//! generator's own bookkeeping cannot hide itself.

mod common;

use common::*;
use gantrycomp_truth::{campaign, kinds, suite, Expect, Options};
use std::collections::{BTreeMap, BTreeSet};

#[test]
fn deterministic_unique_and_complete() {
    let a = suite(2, 7);
    let b = suite(2, 7);
    assert_eq!(a.len(), 2 * kinds().len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.calibration_csv, y.calibration_csv);
        assert_eq!(x.measured_csv, y.measured_csv);
        assert_eq!(x.machine_toml, y.machine_toml);
        assert_eq!(x.expect, y.expect);
    }
    let names: BTreeSet<&str> = a.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names.len(), a.len());
    assert!(names.contains("thermal_temp-01"));
    // Another seed gives other data; a case does not depend on the suite size.
    let c = suite(2, 8);
    assert_ne!(a[0].measured_csv, c[0].measured_csv);
    let big = suite(3, 7);
    assert_eq!(a[0].measured_csv, big[0].measured_csv);
    // The default suite has at least 24 controls.
    let controls = (0..24)
        .map(|i| campaign("control", i, 1, Options::default()))
        .filter(|c| c.expect == Expect::None)
        .count();
    assert_eq!(controls, 24);
}

#[test]
fn files_follow_the_contract() {
    for c in suite(3, 11) {
        let toml = toml_numbers(&c.machine_toml);
        let stroke = ["x", "y", "z"].map(|a| toml[&format!("axes.{a}.stroke_mm")]);
        let step = ["x", "y", "z"].map(|a| toml[&format!("axes.{a}.measurement_interval_mm")]);
        for a in 0..3 {
            let n = stroke[a] / step[a];
            assert!(
                (n - n.round()).abs() < 1e-9 && n >= 8.0,
                "{}: axis {a}",
                c.name
            );
        }
        // Both drives lie outside the Y travel.
        let l = toml["gantry.drive_spacing_mm"];
        let yc = toml["gantry.drive_centre_y_mm"];
        assert!(yc - l / 2.0 < 0.0 && yc + l / 2.0 > stroke[1], "{}", c.name);
        for (what, csv) in [("cal", &c.calibration_csv), ("real", &c.measured_csv)] {
            let rows = parse(csv);
            let mut runs: BTreeMap<&str, Vec<&Row>> = BTreeMap::new();
            for r in &rows {
                runs.entry(r.run.as_str()).or_default().push(r);
                for (p, s) in r.pos.iter().zip(stroke) {
                    assert!(*p >= 0.0 && *p <= s, "{} {what}: {r:?}", c.name);
                }
            }
            for (id, rs) in &runs {
                let r0 = rs[0];
                for r in rs {
                    assert_eq!(
                        (&r.component, &r.axis, r.direction, r.feed),
                        (&r0.component, &r0.axis, r0.direction, r0.feed),
                        "{} {what}: run {id} mixes conditions",
                        c.name
                    );
                }
                assert!(rs.windows(2).all(|w| w[0].time < w[1].time), "{id}");
                // Points in travel order: the moving axis runs with the direction.
                let a = ["x", "y", "z"]
                    .iter()
                    .position(|x| *x == r0.axis)
                    .unwrap_or(0);
                assert!(rs
                    .windows(2)
                    .all(|w| (w[1].pos[a] - w[0].pos[a]) * r0.direction > 0.0));
                if r0.component.contains('0') {
                    assert_eq!(rs.len(), 1);
                    assert_eq!(r0.pos, [0.0; 3]);
                }
            }
            if what == "cal" {
                // Every component once (or both ways), forward first, at one feed per axis.
                let comps: BTreeSet<&str> = rows.iter().map(|r| r.component.as_str()).collect();
                assert_eq!(comps.len(), 22, "{}", c.name);
                assert!(!comps.iter().any(|n| n.starts_with('T')));
            }
        }
        match &c.expect {
            Expect::Effect {
                components,
                period_mm,
                effect,
            } => {
                assert!(!components.is_empty(), "{}", c.name);
                assert_eq!(period_mm.is_some(), *effect == "pitch_periodic");
            }
            Expect::None => assert_eq!(c.kind, "control"),
            Expect::Unexplained => assert!(c.kind.starts_with("foreign")),
        }
    }
}

#[test]
fn tool_centre_runs_follow_the_first_order_relations() {
    let mut checked = 0;
    for kind in kinds() {
        for i in 0..3 {
            // Without the effect every case must be a consistent data set.
            let c = campaign(kind, i, 5, without_effect());
            let toml = toml_numbers(&c.machine_toml);
            let l = toml["gantry.drive_spacing_mm"];
            let yc = toml["gantry.drive_centre_y_mm"];
            let cal = cal_table(&c);
            let sq = |n: &str| cal[&(n.to_string(), 0)];
            for r in parse(&c.measured_csv) {
                if !r.component.starts_with('T') {
                    continue;
                }
                let [x, y, z] = r.pos;
                let at = |n: &str| {
                    let p = r.pos[own_axis(n)];
                    cal.get(&(n.to_string(), key(p))).copied()
                };
                let names = [
                    "EXX1", "EXX2", "EXY", "EXZ", "ECX", "EBX", "EBY", "EYX", "EYY", "EYZ", "EAX",
                    "EAY", "EZX", "EZY", "EZZ",
                ];
                let v: Option<Vec<f64>> = names.iter().map(|n| at(n)).collect();
                let Some(v) = v else { continue }; // a fine-stepped point off the grid
                let e: BTreeMap<&str, f64> = names.iter().copied().zip(v).collect();
                let eta = (y - yc) / l;
                let model = match r.component.as_str() {
                    "TX" => {
                        e["EXX1"] * (0.5 - eta) + e["EXX2"] * (0.5 + eta) + e["EXY"] + e["EXZ"]
                            - y * e["ECX"] * 1e-3
                            + z * (e["EBX"] + e["EBY"]) * 1e-3
                            - y * sq("EC0Y") * 1e-3
                            - z * sq("EB0Z") * 1e-3
                    }
                    "TY" => {
                        e["EYX"] + e["EYY"] + e["EYZ"]
                            - z * (e["EAX"] + e["EAY"]) * 1e-3
                            - z * sq("EA0Z") * 1e-3
                    }
                    _ => e["EZX"] + e["EZY"] + e["EZZ"] + y * e["EAX"] * 1e-3,
                };
                let _ = x;
                // Each file value is rounded to 0.0005; about ten of them add up.
                assert!(
                    (r.value - model).abs() < 0.006,
                    "{} {}: {} vs {model}",
                    c.name,
                    r.run,
                    r.value
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn effect_size_is_3_to_10_times_the_noise_where_it_shows() {
    for kind in kinds().iter().filter(|k| **k != "control") {
        for i in 0..4 {
            let (c, runs) = effect_by_run(kind, i, 3);
            let (mut ss, mut n) = (0.0, 0usize);
            for pts in runs.values() {
                if pts.iter().any(|(_, d)| d.abs() > 0.0015) {
                    ss += pts.iter().map(|(_, d)| d * d).sum::<f64>();
                    n += pts.len();
                }
            }
            let ratio = (ss / n as f64).sqrt() / c.noise_um;
            assert!((2.9..=10.3).contains(&ratio), "{}: {ratio}", c.name);
        }
    }
}

#[test]
fn effects_vanish_under_calibration_conditions() {
    // Every effect is defined relative to the calibration: the calibration
    // file is the same with or without it (pitch: the aligned grid sees only
    // the constant the truth curve absorbs).
    for kind in kinds() {
        for i in 0..3 {
            let a = campaign(kind, i, 9, noise_free());
            let b = campaign(kind, i, 9, without_effect());
            assert_eq!(a.calibration_csv, b.calibration_csv, "{}", a.name);
        }
    }
}

#[test]
fn signs_follow_actual_minus_commanded() {
    for i in 0..6 {
        // Backlash: travelling in −, the drive stops short of the target,
        // so actual − commanded is larger than in the calibration.
        let (c, runs) = effect_by_run("reversal", i, 4);
        let mut seen = 0;
        for pts in runs.values() {
            for (r, d) in pts {
                if d.abs() > 0.0015 {
                    assert!(r.direction < 0.0 && *d > 0.0, "{}: {r:?} {d}", c.name);
                    seen += 1;
                }
            }
        }
        assert!(seen > 0);
        // Following error: faster than the calibration feed, the drive lags
        // behind (negative travelling +, positive travelling −).
        let (c, runs) = effect_by_run("servo_lag", i, 4);
        let toml = toml_numbers(&c.machine_toml);
        let _ = toml;
        let cal = parse(&c.calibration_csv);
        let cal_feed = |axis: &str| {
            cal.iter()
                .find(|r| r.axis == axis && !r.component.contains('0'))
                .map(|r| r.feed)
                .unwrap_or(0.0)
        };
        let mut seen = 0;
        for pts in runs.values() {
            for (r, d) in pts {
                if d.abs() > 0.0015 {
                    let faster = r.feed > cal_feed(&r.axis);
                    assert_eq!(
                        *d < 0.0,
                        (r.direction > 0.0) == faster,
                        "{}: {r:?} {d}",
                        c.name
                    );
                    seen += 1;
                }
            }
        }
        assert!(seen > 0);
    }
}

#[test]
fn thermal_drift_follows_position_times_temperature_rise() {
    for i in 0..4 {
        let (c, runs) = effect_by_run("thermal_temp", i, 6);
        let t_cal = parse(&c.calibration_csv)[0]
            .temp
            .expect("calibration temperature");
        let mut ratios = Vec::new();
        for pts in runs.values() {
            for (r, d) in pts {
                let dt = r.temp.expect("temperature logged") - t_cal;
                let pos = if r.component == "EYY" || r.component == "TY" {
                    r.pos[1]
                } else {
                    r.pos[0]
                };
                let positioning = ["EXX1", "EXX2", "EYY"].contains(&r.component.as_str());
                if positioning && dt.abs() > 1.0 && pos > 300.0 && d.abs() > 0.05 {
                    ratios.push(d / (pos / 1000.0 * dt)); // α, µm/m/K
                }
            }
        }
        assert!(ratios.len() > 10, "{}", c.name);
        let m = ratios.iter().sum::<f64>() / ratios.len() as f64;
        for r in &ratios {
            assert!(
                (r - m).abs() < 0.05 * m.abs() + 0.01,
                "{}: {r} vs {m}",
                c.name
            );
        }
    }
}

/// Residual RMS of a least-squares polynomial of degree `deg` (positions
/// scaled to [−1, 1]; normal equations by Gaussian elimination).
fn poly_residual_rms(x: &[f64], y: &[f64], deg: usize) -> f64 {
    let (lo, hi) = (x[0], x[x.len() - 1]);
    let u: Vec<f64> = x.iter().map(|v| 2.0 * (v - lo) / (hi - lo) - 1.0).collect();
    let m = deg + 1;
    let mut a = vec![vec![0.0; m + 1]; m];
    for (ui, yi) in u.iter().zip(y) {
        let p: Vec<f64> = (0..m).map(|k| ui.powi(k as i32)).collect();
        for r in 0..m {
            for c in 0..m {
                a[r][c] += p[r] * p[c];
            }
            a[r][m] += p[r] * yi;
        }
    }
    for col in 0..m {
        let piv = (col..m)
            .max_by(|i, j| a[*i][col].abs().total_cmp(&a[*j][col].abs()))
            .unwrap_or(col);
        a.swap(col, piv);
        let pivot_row = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot_row[col];
                for (v, p) in row.iter_mut().zip(&pivot_row).skip(col) {
                    *v -= f * p;
                }
            }
        }
    }
    let coef: Vec<f64> = (0..m).map(|k| a[k][m] / a[k][k]).collect();
    let ss: f64 = u
        .iter()
        .zip(y)
        .map(|(ui, yi)| {
            let f: f64 = coef
                .iter()
                .enumerate()
                .map(|(k, c)| c * ui.powi(k as i32))
                .sum();
            (yi - f) * (yi - f)
        })
        .sum();
    (ss / x.len() as f64).sqrt()
}

#[test]
fn truth_curves_are_not_polynomials() {
    // The calibration's lack of fit must exist in controls too: in most
    // cases some positioning curve leaves a quintic residual above 0.1 µm.
    let mut with_lack = 0;
    let n = 24;
    for i in 0..n {
        let c = campaign("control", i, 1, without_effect());
        let rows = parse(&c.calibration_csv);
        let worst = ["EXX1", "EXX2", "EYY"]
            .iter()
            .map(|comp| {
                let pts: Vec<&Row> = rows
                    .iter()
                    .filter(|r| r.component == *comp && r.direction > 0.0)
                    .collect();
                let a = own_axis(comp);
                let x: Vec<f64> = pts.iter().map(|r| r.pos[a]).collect();
                let y: Vec<f64> = pts.iter().map(|r| r.value).collect();
                poly_residual_rms(&x, &y, 5)
            })
            .fold(0.0, f64::max);
        if worst > 0.1 {
            with_lack += 1;
        }
    }
    assert!(with_lack >= n * 3 / 4, "{with_lack} of {n}");
}

#[test]
fn fit_helper_is_exact_on_a_quintic() {
    let x: Vec<f64> = (0..12).map(|i| 100.0 * i as f64).collect();
    let y: Vec<f64> = x
        .iter()
        .map(|v| 1.0 + 1e-3 * v - 3e-15 * v.powi(5))
        .collect();
    assert!(poly_residual_rms(&x, &y, 5) < 1e-9);
    assert!(poly_residual_rms(&x, &y, 2) > 1e-3);
}

#[test]
fn calibration_grid_resolves_the_truth_curves() {
    // Fairness of the controls: the truth varies slowly enough between the
    // calibration targets that a spline through the (noise-free) calibration
    // predicts every real component run, also between the targets, to well
    // within the noise. What a polynomial misses is lack of fit the
    // calibration itself shows, not structure it could not see.
    use gantrycomp_truth::spline::Spline;
    for i in 0..12 {
        let c = campaign("control", i, 2, without_effect());
        let cal = parse(&c.calibration_csv);
        let mut worst: f64 = 0.0;
        for r in parse(&c.measured_csv) {
            if r.component.starts_with('T') || is_angular_name(&r.component) {
                continue;
            }
            let a = own_axis(&r.component);
            let pts: Vec<&Row> = cal
                .iter()
                .filter(|q| q.component == r.component && q.direction > 0.0)
                .collect();
            let s = Spline::new(
                pts.iter().map(|q| q.pos[a]).collect(),
                pts.iter().map(|q| q.value).collect(),
            );
            worst = worst.max((r.value - s.eval(r.pos[a])).abs());
        }
        assert!(worst < 0.2 * c.noise_um, "{}: {worst} µm", c.name);
    }
}

#[test]
fn sag_is_deepest_at_mid_span() {
    for i in 0..6 {
        let (c, runs) = effect_by_run("sag", i, 12);
        let toml = toml_numbers(&c.machine_toml);
        let yc = toml["gantry.drive_centre_y_mm"];
        let y_ref = parse(&c.calibration_csv)
            .iter()
            .find(|r| r.component == "EZX")
            .map(|r| r.pos[1])
            .unwrap_or(0.0);
        let mut seen = 0;
        for (r, d) in runs.values().flatten() {
            if d.abs() > 0.002 {
                assert!(r.component == "EZX" || r.component == "TZ", "{r:?}");
                // Closer to mid-span than the calibration's saddle: lower.
                let closer = (r.pos[1] - yc).abs() < (y_ref - yc).abs();
                assert_eq!(*d < 0.0, closer, "{}: {r:?} {d}", c.name);
                seen += 1;
            }
        }
        assert!(seen > 5, "{}", c.name);
    }
}

#[test]
fn racking_is_odd_about_the_drive_centre_and_grows_with_x() {
    for i in 0..6 {
        let (c, runs) = effect_by_run("racking", i, 13);
        let yc = toml_numbers(&c.machine_toml)["gantry.drive_centre_y_mm"];
        // d = ρ(x)·(y − y_c): one sign of d·(y − y_c), and ρ(x) ∝ x.
        let mut pts = Vec::new();
        for (r, d) in runs.values().flatten() {
            assert!(r.component == "TX" || d.abs() < 1e-9, "{r:?}");
            if r.component == "TX" {
                pts.push(((r.pos[1] - yc) * r.pos[0], *d));
            }
        }
        assert!(pts.len() > 10);
        let m = pts.iter().map(|(g, d)| g * d).sum::<f64>()
            / pts.iter().map(|(g, _)| g * g).sum::<f64>();
        assert!(m != 0.0);
        for (g, d) in &pts {
            // The file's rounding (0.0005 µm each side) is all that may differ.
            assert!((d - m * g).abs() < 0.0015, "{}: {d} vs {}", c.name, m * g);
        }
    }
}

#[test]
fn pitch_error_repeats_with_the_lead_and_hides_on_the_coarse_grid() {
    for kind in ["pitch_fine", "pitch_sparse"] {
        for i in 0..6 {
            let (c, runs) = effect_by_run(kind, i, 14);
            let Expect::Effect {
                period_mm: Some(lead),
                ..
            } = c.expect
            else {
                panic!("{}: no lead", c.name)
            };
            let mut periodic_pairs = 0;
            for pts in runs.values() {
                if pts.iter().all(|(_, d)| d.abs() < 0.002) {
                    continue;
                }
                let a = own_axis(&pts[0].0.component);
                let a = if pts[0].0.component.starts_with('T') {
                    ["x", "y", "z"]
                        .iter()
                        .position(|x| *x == pts[0].0.axis)
                        .unwrap_or(0)
                } else {
                    a
                };
                // A sinusoid of the lead plus a constant fits the gap exactly
                // (least squares on 1, sin, cos by Cramer's rule).
                let basis = |s: f64| {
                    let w = std::f64::consts::TAU * s / lead;
                    [1.0, w.sin(), w.cos()]
                };
                let mut ata = [[0.0; 3]; 3];
                let mut atb = [0.0; 3];
                for (r, d) in pts {
                    let g = basis(r.pos[a]);
                    for i in 0..3 {
                        for j in 0..3 {
                            ata[i][j] += g[i] * g[j];
                        }
                        atb[i] += g[i] * d;
                    }
                }
                if pts.len() >= 8 {
                    let k = solve3(ata, atb);
                    for (r, d) in pts {
                        let g = basis(r.pos[a]);
                        let f = k[0] * g[0] + k[1] * g[1] + k[2] * g[2];
                        assert!((d - f).abs() < 0.002, "{}: {r:?} {d} vs {f}", c.name);
                        periodic_pairs += 1;
                    }
                }
                // On the calibration grid (a multiple of the lead) the gap is 0.
                let step = toml_numbers(&c.machine_toml)
                    [&format!("axes.{}.measurement_interval_mm", ["x", "y", "z"][a])];
                assert!((step / lead - (step / lead).round()).abs() < 1e-9);
                for (r, d) in pts {
                    let on_grid = (r.pos[a] / step - (r.pos[a] / step).round()).abs() < 1e-9;
                    if on_grid {
                        assert!(d.abs() < 0.002, "{}: {r:?} {d}", c.name);
                    }
                }
            }
            assert!(periodic_pairs > 20, "{}", c.name);
        }
    }
}

#[test]
fn abbe_is_an_unknown_lever_times_the_calibrated_angular_curves() {
    for i in 0..8 {
        let (c, runs) = effect_by_run("abbe", i, 15);
        // Noise-free calibration of the same case (it carries the angular
        // curves at the size the effect uses).
        let cal = cal_table(&campaign("abbe", i, 15, noise_free()));
        // Fit t in δ = (ω × t)·10⁻³ by least squares over the tool-centre gaps.
        let mut ata = [[0.0; 3]; 3];
        let mut atb = [0.0; 3];
        let mut rows = Vec::new();
        for (r, d) in runs.values().flatten() {
            if !r.component.starts_with('T') {
                assert!(d.abs() < 1e-9);
                continue;
            }
            let om = |names: [&str; 3]| -> Option<f64> {
                names.iter().map(|n| cal_at(&cal, n, r.pos)).sum()
            };
            let (Some(wx), Some(wy), Some(wz)) = (
                om(["EAX", "EAY", "EAZ"]),
                om(["EBX", "EBY", "EBZ"]),
                om(["ECX", "ECY", "ECZ"]),
            ) else {
                continue;
            };
            // Coefficients of (tx, ty, tz).
            let g = match r.component.as_str() {
                "TX" => [0.0, -wz, wy],
                "TY" => [wz, 0.0, -wx],
                _ => [-wy, wx, 0.0],
            }
            .map(|v| v * 1e-3);
            for a in 0..3 {
                for b in 0..3 {
                    ata[a][b] += g[a] * g[b];
                }
                atb[a] += g[a] * d;
            }
            rows.push((g, *d));
        }
        let t = solve3(ata, atb);
        let worst = rows
            .iter()
            .map(|(g, d)| (g[0] * t[0] + g[1] * t[1] + g[2] * t[2] - d).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "{}: residual {worst}", c.name);
        let big: Vec<f64> = t.iter().copied().filter(|v| v.abs() > 1.0).collect();
        assert_eq!(big.len(), 1, "{}: lever {t:?}", c.name);
        assert!((49.0..=301.0).contains(&big[0].abs()), "{}: {t:?}", c.name);
    }
}

#[test]
fn foreign_effects_are_a_step_and_a_datum_change() {
    for i in 0..6 {
        // Datum: every shifted run by the same constant, all of them later
        // than every unshifted run of the same components.
        let (c, runs) = effect_by_run("foreign_datum", i, 16);
        let mut shifted = Vec::new();
        let mut shift = None;
        for pts in runs.values() {
            let nonzero = pts.iter().filter(|(_, d)| d.abs() > 0.002).count();
            assert!(nonzero == 0 || nonzero == pts.len(), "{}", c.name);
            if nonzero > 0 {
                for (_, d) in pts {
                    let s = *shift.get_or_insert(*d);
                    assert!((d - s).abs() < 0.002);
                }
                shifted.push((pts[0].0.component.clone(), pts[0].0.time));
            }
        }
        assert!(!shifted.is_empty());
        let comps: BTreeSet<&String> = shifted.iter().map(|s| &s.0).collect();
        let first = shifted.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        let before = runs
            .values()
            .filter(|pts| comps.contains(&pts[0].0.component))
            .filter(|pts| pts.iter().all(|(_, d)| d.abs() <= 0.002))
            .map(|pts| pts[0].0.time)
            .fold(f64::NEG_INFINITY, f64::max);
        assert!(
            before > 0.0 && before < first,
            "{}: {before} {first}",
            c.name
        );

        // Step: on the positioning component a jump beyond one position.
        let (c, runs) = effect_by_run("foreign_step", i, 16);
        for pts in runs.values() {
            let r0 = &pts[0].0;
            if !["EXX1", "EXX2", "EYY"].contains(&r0.component.as_str()) {
                continue;
            }
            let a = own_axis(&r0.component);
            let mut sorted: Vec<(f64, f64)> = pts.iter().map(|(r, d)| (r.pos[a], *d)).collect();
            sorted.sort_by(|p, q| p.0.total_cmp(&q.0));
            let jumps = sorted
                .windows(2)
                .filter(|w| (w[1].1 - w[0].1).abs() > 0.002)
                .count();
            assert!(jumps <= 1, "{}: {sorted:?}", c.name);
            assert!(sorted[0].1.abs() < 0.002, "{}", c.name);
        }
    }
}

#[test]
fn effect_scale_multiplies_the_effect_at_the_held_out_states() {
    // The effects whose size is one linear parameter (an Abbe case scales
    // the angular curves instead): the held-out error the effect adds grows
    // by the scale, and without the effect the machine is the same.
    let opts = |effect_scale: f64, effect: bool| Options {
        noise: false,
        effect,
        effect_scale,
        ..Options::default()
    };
    for kind in ["reversal", "servo_lag", "thermal_temp", "racking", "sag"] {
        let added = |k: f64| {
            let on = campaign(kind, 1, 4, opts(k, true)).uncompensated_um();
            let off = campaign(kind, 1, 4, opts(k, false)).uncompensated_um();
            assert_eq!(
                off,
                campaign(kind, 1, 4, opts(1.0, false)).uncompensated_um()
            );
            on.iter()
                .zip(&off)
                .flat_map(|(a, b)| (0..3).map(move |i| a[i] - b[i]))
                .collect::<Vec<f64>>()
        };
        let (one, three) = (added(1.0), added(3.0));
        let largest = one.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            largest > 0.1,
            "{kind}: the effect shows at the held-out states ({largest} µm)"
        );
        for (a, b) in one.iter().zip(&three) {
            assert!(
                (b - 3.0 * a).abs() <= 1e-9 * (1.0 + b.abs()),
                "{kind}: {b} against 3 × {a}"
            );
        }
    }
}
