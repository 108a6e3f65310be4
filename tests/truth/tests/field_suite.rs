//! Properties of the field suite (pairs of effects, the wide geometry, the
//! field-style calibration, racking of a non-rigid beam), checked from the
//! written files with the readers of `common`, not from the crate's own
//! bookkeeping.

mod common;

use common::*;
use gantrycomp_truth::{case, expect_json, suite_specs, CaseSpec, Geometry, Options, PAIR_KINDS};
use std::collections::BTreeMap;

fn spec(kind: &str, index: usize, seed: u64, geometry: Geometry) -> CaseSpec {
    CaseSpec {
        kind: kind.to_string(),
        index,
        seed,
        geometry,
    }
}

/// The contract effect name of a pair member.
fn contract(member: &str) -> &str {
    match member {
        "pitch" => "pitch_periodic",
        "thermal_temp" | "thermal_time" => "thermal_drift",
        m => m,
    }
}

/// Every pair: two library effects, the larger 1.5–4 × the smaller (RMS over
/// every real point), both at least 10 × the noise where they show, listed
/// larger first, and the expected top cause the larger.
#[test]
fn pairs_hold_two_effects_of_the_stated_sizes() {
    let mut n = 0;
    for g in Geometry::ALL {
        for kind in PAIR_KINDS {
            for i in 0..2 {
                let c = case(&spec(kind, i, 5, g), Options::default());
                let j = json(&expect_json(&c));
                let effects = j.get("effects").expect("effects").arr();
                assert_eq!(effects.len(), 2, "{}", c.name);
                let rms: Vec<f64> = effects
                    .iter()
                    .map(|e| e.get("rms_um").and_then(Json::num).expect("rms_um"))
                    .collect();
                let ratio = rms[0] / rms[1];
                assert!(
                    (1.5 - 1e-9..=4.0 + 1e-9).contains(&ratio),
                    "{}: larger/smaller {ratio}",
                    c.name
                );
                for e in effects {
                    let r = e.get("ratio_to_noise").and_then(Json::num).expect("ratio");
                    assert!(r >= 10.0 - 1e-9, "{}: {r} × noise", c.name);
                    let name = e.get("effect").and_then(Json::str).expect("effect");
                    assert!(
                        kind.split('+').any(|m| contract(m) == name),
                        "{}: {name} is not one of {kind}",
                        c.name
                    );
                }
                // The machine name is one the project's reader accepts.
                let name = c
                    .machine_toml
                    .lines()
                    .find_map(|l| l.strip_prefix("name = "))
                    .expect("a name")
                    .trim_matches('"');
                assert!(
                    (1..=64).contains(&name.len())
                        && name
                            .chars()
                            .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-'),
                    "{name}"
                );
                let top = effects[0]
                    .get("effect")
                    .and_then(Json::str)
                    .expect("effect");
                assert_eq!(j.get("effect").and_then(Json::str), Some(top), "{}", c.name);
                n += 1;
            }
        }
    }
    assert_eq!(n, 2 * 2 * PAIR_KINDS.len());
}

/// The wide machine: 3000 × 1600 × 400 mm, drives 2000 mm apart, both
/// outside the Y travel; its cases are named `wide-…`.
#[test]
fn wide_geometry_is_the_stated_gantry() {
    for kind in ["control", "sag", "reversal+abbe"] {
        let c = case(&spec(kind, 0, 3, Geometry::Wide), Options::default());
        assert!(c.name.starts_with("wide-"), "{}", c.name);
        let t = toml_numbers(&c.machine_toml);
        assert_eq!(t["axes.x.stroke_mm"], 3000.0);
        assert_eq!(t["axes.y.stroke_mm"], 1600.0);
        assert_eq!(t["axes.z.stroke_mm"], 400.0);
        assert_eq!(t["gantry.drive_spacing_mm"], 2000.0);
        let yc = t["gantry.drive_centre_y_mm"];
        assert!(yc - 1000.0 < 0.0 && yc + 1000.0 > 1600.0, "{}", c.name);
        // Every run's positions inside the strokes.
        for r in parse(&c.measured_csv)
            .iter()
            .chain(&parse(&c.calibration_csv))
        {
            for (a, s) in [3000.0, 1600.0, 400.0].iter().enumerate() {
                assert!((0.0..=*s).contains(&r.pos[a]), "{}: {r:?}", c.name);
            }
        }
    }
}

/// The field-style calibration: angular noise 0.2–0.3 µrad, the angular
/// components at coarser steps than the linear ones on some axis, one or two
/// passes over every calibration condition (both occur in a suite), each
/// condition measured exactly `passes` times.
#[test]
fn field_calibration_has_coarse_angles_and_one_or_two_passes() {
    let mut seen = [false; 2];
    for s in suite_specs(2, 0, 9, &Geometry::ALL)
        .into_iter()
        .filter(|s| s.geometry == Geometry::Wide || s.kind == "racking_beam")
    {
        let c = case(&s, Options::default());
        let j = json(&expect_json(&c));
        let nu = j.get("noise_urad").and_then(Json::num).expect("noise_urad");
        assert!((0.2..=0.3).contains(&nu), "{}: {nu}", c.name);
        let cal = j.get("calibration").expect("calibration");
        let passes = cal.get("passes").and_then(Json::num).expect("passes") as usize;
        assert!(passes == 1 || passes == 2, "{}", c.name);
        seen[passes - 1] = true;
        let step: Vec<f64> = cal
            .get("step_mm")
            .expect("step")
            .arr()
            .iter()
            .filter_map(Json::num)
            .collect();
        let ang: Vec<f64> = cal
            .get("angular_step_mm")
            .expect("angular")
            .arr()
            .iter()
            .filter_map(Json::num)
            .collect();
        assert!(
            step.iter().zip(&ang).any(|(s, a)| *a >= 2.0 * s - 1e-9),
            "{}: {step:?} {ang:?}",
            c.name
        );
        // Each (component, direction, position) of the calibration: `passes` rows.
        let mut count: BTreeMap<(String, i64, [i64; 3]), usize> = BTreeMap::new();
        for r in parse(&c.calibration_csv) {
            *count
                .entry((r.component.clone(), r.direction as i64, r.pos.map(key)))
                .or_default() += 1;
        }
        for (k, n) in &count {
            assert_eq!(
                *n % passes,
                0,
                "{}: {k:?} {n} rows, {passes} passes",
                c.name
            );
        }
        assert!(count.values().any(|n| *n == passes), "{}", c.name);
        // The angular rows sit on the coarse grid of their own axis.
        for r in parse(&c.calibration_csv)
            .iter()
            .filter(|r| is_angular_name(&r.component) && r.component.len() == 3)
        {
            let a = own_axis(&r.component);
            let q = r.pos[a] / ang[a];
            assert!(
                (q - q.round()).abs() < 1e-6,
                "{}: {r:?} off the {} mm grid",
                c.name,
                ang[a]
            );
        }
    }
    assert!(
        seen[0] && seen[1],
        "one and two passes both occur: {seen:?}"
    );
}

/// Racking of a non-rigid beam: the TX change is `c·η·(EXX2 − EXX1)` with
/// the calibrated drive curves at x (read from the noise-free calibration
/// file) and `η = (y − y_c)/L`; nothing else changes.
#[test]
fn racking_beam_is_a_multiple_of_the_calibrated_drive_difference() {
    for i in 0..4 {
        let (c, runs) = effect_by_run("racking_beam", i, 17);
        let t = toml_numbers(&c.machine_toml);
        let (l, yc) = (t["gantry.drive_spacing_mm"], t["gantry.drive_centre_y_mm"]);
        let cal = cal_table(&c);
        let j = json(&expect_json(&c));
        let e = &j.get("effects").expect("effects").arr()[0];
        assert_eq!(e.get("form").and_then(Json::str), Some("drive-difference"));
        let cpar = e.get("parameters").expect("parameters").arr()[0]
            .get("value")
            .and_then(Json::num)
            .expect("c");
        let mut checked = 0;
        for (r, d) in runs.values().flatten() {
            if r.component != "TX" {
                assert!(d.abs() < 1e-9, "{}: {r:?} {d}", c.name);
                continue;
            }
            let (Some(a), Some(b)) = (cal_at(&cal, "EXX1", r.pos), cal_at(&cal, "EXX2", r.pos))
            else {
                continue;
            };
            let want = cpar * (r.pos[1] - yc) / l * (b - a);
            // Rounding of three file values (0.0005 µm each) and the c printed.
            assert!(
                (d - want).abs() < 0.003 + 1e-6 * want.abs(),
                "{}: {d} vs {want}",
                c.name
            );
            checked += 1;
        }
        assert!(
            checked > 5,
            "{}: {checked} TX points on the calibration grid",
            c.name
        );
    }
}

/// Controls of the field suite carry no effect and expect `none`.
#[test]
fn field_controls_have_no_effect() {
    for g in Geometry::ALL {
        for i in 0..4 {
            let c = case(&spec("control", i, 21, g), Options::default());
            let j = json(&expect_json(&c));
            assert_eq!(
                j.get("effect").and_then(Json::str),
                Some("none"),
                "{}",
                c.name
            );
            assert!(j.get("effects").expect("effects").arr().is_empty());
            let off = case(&spec("control", i, 21, g), without_effect());
            let on = case(&spec("control", i, 21, g), noise_free());
            assert_eq!(on.measured_csv, off.measured_csv, "{}", c.name);
        }
    }
}
