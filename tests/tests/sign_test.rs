//! The sign-test sets (`generate --sign-test`, `backend::export::sign_test`)
//! read back by the independent controller models
//! (`gantrycomp_tests::controllers`, which share no code with the
//! exporters): each model, reading the set as its controller does, shifts
//! the stated drive by exactly the stated correction (+10 µm, the drive
//! further in its positive direction) on the stated plateau around the
//! stated position of the input axis, by exactly 0 beyond the stated
//! stretch, never outside [0, 10] µm and monotonically between, shifts no
//! other drive, at any position of the other axes and in both directions;
//! with the sign constant flipped (the set built for −10 µm, which is what
//! flipping it writes) the model gives the opposite everywhere. The README
//! of every export has the "Sign check" section and states the numbers.

use gantrycomp::backend::export::sign_test::{self, Design, Kind, SignTest};
use gantrycomp::backend::export::{self, CONTROLLERS};
use gantrycomp::backend::templates::Templates;
use gantrycomp::backend::{self, RenderContext};
use gantrycomp::core::components::Axis;
use gantrycomp::core::machine::Machine;
use gantrycomp_tests::builtin;
use gantrycomp_tests::controllers::{heidenhain, linuxcnc, sinumerik, tf5200, twincat_nc};
use std::collections::BTreeMap;

use gantrycomp_tests::{export_cases, ExportCase as Case};

fn cases() -> Vec<Case> {
    let mut out = export_cases(&[3, 7]);
    for c in &mut out {
        c.machine.export.controllers = vec!["all".into()];
        c.machine.export.sign_test = true;
    }
    out
}

/// Files of one folder (path inside it → text).
type Files = BTreeMap<String, String>;

/// Every export backend's files of the case, by controller folder.
fn rendered(ctx: &RenderContext<'_>) -> BTreeMap<String, Files> {
    let backends: Vec<&dyn backend::Backend> = backend::all()
        .iter()
        .copied()
        .filter(|b| CONTROLLERS.contains(&b.name()))
        .collect();
    let mut out: BTreeMap<String, Files> = BTreeMap::new();
    for f in backend::render_all(ctx, &backends).unwrap() {
        if let Some((dir, rest)) = f.path.split_once('/') {
            out.entry(dir.to_string())
                .or_default()
                .insert(rest.to_string(), String::from_utf8(f.bytes).unwrap());
        }
    }
    out
}

fn texts(t: &SignTest) -> Files {
    t.files
        .iter()
        .map(|f| (f.path.clone(), String::from_utf8(f.bytes.clone()).unwrap()))
        .collect()
}

/// The file whose path starts with `prefix` (the TwinCAT files carry the
/// PLC prefix and an extension).
fn starting<'a>(f: &'a Files, prefix: &str) -> &'a str {
    f.iter()
        .find(|(k, _)| k.starts_with(prefix))
        .unwrap_or_else(|| panic!("no file {prefix}…: {:?}", f.keys().collect::<Vec<_>>()))
        .1
}

/// A controller model of a sign-test set: drive, q (mm), directions → µm.
type Model = Box<dyn Fn(&str, [f64; 3], [i32; 3]) -> f64>;

/// The independent model of controller `c` reading the set `f`; for
/// SINUMERIK CEC with the LEC file `lec` (none: LEC off).
fn model(c: &str, f: &Files, lec: Option<&str>) -> Result<Model, String> {
    Ok(match c {
        "linuxcnc" => {
            let m = linuxcnc::Machine::read(f);
            for (j, comp) in &m.comps {
                if !comp.errors.is_empty() {
                    return Err(format!("joint {j}: {:?}", comp.errors));
                }
                let file = &linuxcnc::joints(&f["gantrycomp.ini"])[j].0;
                if comp.entries != f[file].lines().count() {
                    return Err(format!("{file}: not every line loads"));
                }
            }
            Box::new(move |d, q, dir| m.shift_um(d, q, dir))
        }
        "sinumerik-cec" => {
            let m = sinumerik::Machine::read(
                lec.unwrap_or("%_N_AX_EEC_INI\nM17\n"),
                &f["NC_CEC.INI"],
                1000,
                200,
            )?;
            Box::new(move |d, q, dir| m.shift_um(d, q, dir))
        }
        "tf5200" => {
            let m = tf5200::Machine::read(f)?;
            Box::new(move |d, q, dir| m.shift_um(d, q, dir))
        }
        "heidenhain" => {
            let m = heidenhain::Machine::read(f, 256)?;
            Box::new(move |d, q, dir| m.shift_um(d, q, dir))
        }
        "twincat-nc" => {
            // The three TwinCAT sources, as TwinCAT imports them.
            let st = |dir: &str, prefix: &str| -> Result<String, String> {
                gantrycomp_tests::tc_source_st(starting(f, &format!("TwinCAT/{dir}/{prefix}")))
                    .map(|s| s.1)
            };
            let comps = twincat_nc::read(
                &st("GVLs", "GVL_")?,
                &st("Tables", "F_")?,
                &st("POUs", "FB_")?,
            )?;
            let m = twincat_nc::Machine { comps };
            Box::new(move |d, q, dir| m.shift_um(d, q, dir))
        }
        other => return Err(format!("no model of {other}")),
    })
}

/// Positions of the input axis: a dense grid over the stroke and the
/// design's edges, each with other axes' positions spread over their
/// strokes and the directions alternating.
fn samples(machine: &Machine, d: &Design) -> Vec<([f64; 3], [i32; 3])> {
    let stroke = |a: Axis| machine.axes.get(a).stroke_mm;
    let a = d.input.index();
    let (p, w, zb) = (d.position_mm, d.full_half_mm(), d.zero_beyond_mm());
    let mut xs: Vec<f64> = (0..=4000)
        .map(|k| stroke(d.input) * k as f64 / 4000.0)
        .collect();
    // The stretch itself, finely.
    xs.extend((0..=2000).map(|k| p - zb - 1.0 + (2.0 * zb + 2.0) * k as f64 / 2000.0));
    xs.extend([p, p - w, p + w, p - zb, p + zb, d.reference_mm()]);
    xs.retain(|x| (0.0..=stroke(d.input)).contains(x));
    let frac = |v: f64| v - v.floor();
    xs.iter()
        .enumerate()
        .map(|(k, &x)| {
            let mut q = [0.0; 3];
            for (i, axis) in Axis::ALL.into_iter().enumerate() {
                q[i] = stroke(axis) * frac(k as f64 * [0.618_034, 0.414_214, 0.732_051][i]);
            }
            q[a] = x;
            let bits = k % 8;
            (
                q,
                [0, 1, 2].map(|b| if bits >> b & 1 == 1 { -1 } else { 1 }),
            )
        })
        .collect()
}

/// The model reproduces the design: the stated correction on the plateau,
/// 0 beyond the stretch, within [0, offset] and monotone in between, no
/// other drive shifted. Returns the shifts of the stated drive.
fn check_design(what: &str, m: &Model, machine: &Machine, d: &Design) -> Vec<f64> {
    let a = d.input.index();
    let (p, w, zb) = (d.position_mm, d.full_half_mm(), d.zero_beyond_mm());
    assert!(w > 0.0, "no full plateau: {d:?}");
    let v = d.offset_um;
    let pts = samples(machine, d);
    let mut out = Vec::with_capacity(pts.len());
    // Per side of P: (distance, shift), to check the ramps are monotone.
    let mut sides: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    for &(q, dir) in &pts {
        let x = q[a];
        let got = m(d.drive, q, dir);
        let dist = (x - p).abs();
        let at = format!("{what}: {} at {q:?} moving {dir:?}", d.drive);
        if dist <= w {
            assert!(
                (got - v).abs() <= 1e-6,
                "{at}: {got} µm on the plateau, want {v}"
            );
        } else if dist >= zb {
            assert!(
                got.abs() <= 1e-9,
                "{at}: {got} µm beyond the stretch, want 0"
            );
        } else {
            let (lo, hi) = (v.min(0.0), v.max(0.0));
            assert!(
                got >= lo - 1e-6 && got <= hi + 1e-6,
                "{at}: {got} µm on a ramp, outside [{lo}, {hi}]"
            );
        }
        sides[usize::from(x > p)].push((dist, got));
        for other in ["X1", "X2", "Y", "Z"] {
            if other != d.drive {
                let o = m(other, q, dir);
                assert!(
                    o.abs() <= 1e-9,
                    "{what}: {other} shifted by {o} µm at {q:?}"
                );
            }
        }
        out.push(got);
    }
    for side in &mut sides {
        side.sort_by(|x, y| x.0.total_cmp(&y.0));
        for pair in side.windows(2) {
            assert!(
                pair[1].1.abs() <= pair[0].1.abs() + 1e-6,
                "{what}: the correction grows away from P: {pair:?}"
            );
        }
    }
    out
}

/// `v` mm as the README prints it.
fn mm(v: f64) -> String {
    let t = format!("{v:.3}");
    t.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[test]
fn every_sign_test_set_reads_back_as_stated_and_flips_with_the_sign() {
    let templates = Templates::builtin().unwrap();
    for case in cases() {
        let ctx = RenderContext::new(&case.model, &case.plan, &case.machine, &templates).unwrap();
        let files = rendered(&ctx);
        for c in CONTROLLERS {
            let what = format!("{} {c}", case.name);
            let folder = &files[c];
            let readme = &folder["README.md"];
            assert!(
                readme.contains("\n## Sign check\n"),
                "{what}: no Sign check"
            );
            assert!(
                !readme.contains("\n## Check\n"),
                "{what}: the old Check section"
            );
            let t = sign_test::build(&ctx, c, sign_test::OFFSET_UM, true).unwrap();
            // The set written is the one built, under sign-test/.
            let set: Files = folder
                .iter()
                .filter_map(|(k, v)| {
                    k.strip_prefix(&format!("{}/", sign_test::FOLDER))
                        .map(|k| (k.to_string(), v.clone()))
                })
                .collect();
            assert_eq!(set, texts(&t), "{what}: the written set");
            // Deterministic.
            let again = sign_test::build(&ctx, c, sign_test::OFFSET_UM, true).unwrap();
            assert_eq!(texts(&again), set, "{what}: not deterministic");
            // What the README states without the files is the same set.
            let lite = sign_test::build(&ctx, c, sign_test::OFFSET_UM, false).unwrap();
            assert!(lite.files.is_empty(), "{what}");
            let mut names = lite.names.clone();
            names.sort();
            assert_eq!(
                (lite.design, lite.points, names),
                (t.design, t.points, set.keys().cloned().collect::<Vec<_>>()),
                "{what}: the README's set and the written one differ"
            );
            let Some(d) = t.design else {
                // Only LEC, whose sign K3 documents, has none.
                assert_eq!(c, "sinumerik-lec", "{what}: no sign test");
                assert!(set.is_empty(), "{what}");
                assert!(readme.contains("../sinumerik-cec/README.md"), "{what}");
                continue;
            };
            assert_eq!(d.offset_um, 10.0);
            assert_eq!(d.drive, "Y");
            assert_eq!(
                d.input,
                if d.kind == Kind::Cross {
                    Axis::X
                } else {
                    Axis::Y
                }
            );
            let cross = matches!(c, "sinumerik-cec" | "tf5200");
            assert_eq!(d.kind == Kind::Cross, cross, "{what}");
            // The README states the numbers the models are checked against.
            for s in [
                format!("= **{} mm**", mm(d.position_mm)),
                "**+10 µm**".to_string(),
                format!(
                    "{} … {} mm",
                    mm(d.position_mm - d.full_half_mm()),
                    mm(d.position_mm + d.full_half_mm())
                ),
                format!("≤ {} mm", mm(d.position_mm - d.zero_beyond_mm())),
            ] {
                assert!(readme.contains(&s), "{what}: the README does not say {s}");
            }
            for f in set.keys() {
                assert!(
                    readme.contains(&format!("`{}/{f}`", sign_test::FOLDER)),
                    "{what}: the README does not name {f}"
                );
            }
            let m = model(c, &set, None).unwrap_or_else(|e| panic!("{what}: {e}"));
            let shifts = check_design(&what, &m, &case.machine, &d);
            // The sign constant flipped: the model gives the opposite.
            let flipped = sign_test::build(&ctx, c, -sign_test::OFFSET_UM, true).unwrap();
            let fd = flipped.design.unwrap();
            assert_eq!(
                (fd.position_mm, fd.plateau_half_mm, fd.ramp_mm),
                (d.position_mm, d.plateau_half_mm, d.ramp_mm)
            );
            let fm = model(c, &texts(&flipped), None).unwrap_or_else(|e| panic!("{what}: {e}"));
            let fshifts = check_design(&format!("{what} flipped"), &fm, &case.machine, &fd);
            for (a, b) in shifts.iter().zip(&fshifts) {
                assert!((a + b).abs() <= 1e-9, "{what}: flipped {b} vs {a}");
            }
            assert!(
                shifts.iter().any(|s| (s - 10.0).abs() <= 1e-6),
                "{what}: the plateau was not sampled"
            );
        }
    }
}

/// The CEC check may leave LEC on (the README says so): with the real
/// `AX_EEC.INI` loaded, moving X from the reference position to P shifts Y
/// by the correction up to the LEC slope's factor: the encoder position `p`
/// solves `p + T(p) = x − C`, so a change of `C` moves `p` by it over
/// `1 + T′`, `|T′| ≤ k` the largest slope of Y's LEC table.
#[test]
fn the_cec_sign_test_holds_with_lec_on() {
    let templates = Templates::builtin().unwrap();
    for case in cases() {
        let ctx = RenderContext::new(&case.model, &case.plan, &case.machine, &templates).unwrap();
        let files = rendered(&ctx);
        let t = sign_test::build(&ctx, "sinumerik-cec", sign_test::OFFSET_UM, true).unwrap();
        let d = t.design.unwrap();
        let lec = &files["sinumerik-lec"]["AX_EEC.INI"];
        let m = model("sinumerik-cec", &texts(&t), Some(lec)).unwrap();
        let read = sinumerik::Machine::read(lec, "%_N_NC_CEC_INI\nM17\n", 1000, 200).unwrap();
        let k = read.lec.get("AX3").map_or(0.0, |(xs, vs)| {
            xs.windows(2)
                .zip(vs.windows(2))
                .map(|(x, v)| ((v[1] - v[0]) / (x[1] - x[0])).abs())
                .fold(0.0, f64::max)
        });
        assert!(k < 0.5, "{}: LEC slope {k}", case.name);
        let tol = d.offset_um * k / (1.0 - k) + 1e-9;
        for y in [0.1, 0.5, 0.9].map(|f| f * case.machine.axes.y.stroke_mm) {
            for dir in [[1, 1, 1], [-1, -1, 1]] {
                let at = |x: f64| m("Y", [x, y, 0.0], dir);
                let step = at(d.position_mm) - at(d.reference_mm());
                assert!(
                    (step - d.offset_um).abs() <= tol,
                    "{} y {y}: step {step} µm, want 10 ± {tol}",
                    case.name
                );
            }
        }
    }
}

/// Without `sign_test` the exports write no set, and the README says how
/// to produce it.
#[test]
fn without_the_option_no_set_is_written_and_the_readme_says_how() {
    let templates = Templates::builtin().unwrap();
    let b = builtin();
    let mut machine = b.machine.clone();
    machine.export.controllers = vec!["all".into()];
    machine.export.sign_test = false;
    let ctx = RenderContext::new(&b.model, &b.plan, &machine, &templates).unwrap();
    let files = rendered(&ctx);
    for c in CONTROLLERS {
        let f = &files[c];
        assert!(
            f.keys().all(|k| !k.starts_with(sign_test::FOLDER)),
            "{c}: a set written without the option"
        );
        let readme = &f["README.md"];
        assert!(readme.contains("\n## Sign check\n"), "{c}");
        if c != "sinumerik-lec" {
            assert!(readme.contains("`gantrycomp generate --sign-test`"), "{c}");
        }
    }
    // The reports are those of the real tables, not of a set.
    assert_eq!(
        export::reports(&ctx).unwrap().len(),
        CONTROLLERS.len(),
        "every controller reported once"
    );
}
