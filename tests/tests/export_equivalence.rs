//! The controller exports against the plan: for every controller, its
//! files read by the independent model of that controller
//! (`gantrycomp_tests::controllers`: its documented reader, interpolation
//! and direction selection) shift every drive by the plan's offset of the
//! terms that controller can take — the runtime engine on the plan, in
//! both directions of every axis — within the bound the export prints,
//! over the whole travel; and what it cannot take is no larger than the
//! README says.
//!
//! Which terms a controller takes is decided here from the plan's terms
//! alone (which axis positions a term depends on), not by the exporter.

use gantrycomp::backend::export::{self, Report};
use gantrycomp::backend::templates::Templates;
use gantrycomp::backend::{self, RenderContext};
use gantrycomp::lower::RuntimePlan;
use gantrycomp::plan::{CompensationPlan, Source, Term};
use gantrycomp_runtime::{Engine, PlanView};
use gantrycomp_tests::controllers::{self as ctl, linuxcnc, sinumerik, tf5200, twincat_nc};
use std::collections::BTreeMap;
use std::sync::OnceLock;

use gantrycomp_tests::{export_cases, ExportCase as Case};

fn cases() -> Vec<Case> {
    let mut out = export_cases(&[3, 7, 11, 19]);
    for c in &mut out {
        c.machine.export.controllers = vec!["all".into()];
    }
    out
}

/// Files per controller folder (path inside it → text).
type Files = BTreeMap<String, BTreeMap<String, String>>;

/// Every case with its exports, built once for all tests.
fn exported() -> &'static [(Case, Files, Vec<Report>)] {
    static E: OnceLock<Vec<(Case, Files, Vec<Report>)>> = OnceLock::new();
    E.get_or_init(|| {
        cases()
            .into_iter()
            .map(|c| {
                let (f, r) = export(&c);
                (c, f, r)
            })
            .collect()
    })
}

/// The exported files per controller folder, and the reports.
fn export(case: &Case) -> (Files, Vec<Report>) {
    let templates = Templates::builtin().unwrap();
    let ctx = RenderContext::new(&case.model, &case.plan, &case.machine, &templates).unwrap();
    let mut files: Files = BTreeMap::new();
    let backends: Vec<&dyn backend::Backend> = backend::all()
        .iter()
        .copied()
        .filter(|b| export::CONTROLLERS.contains(&b.name()))
        .collect();
    for f in backend::render_all(&ctx, &backends).unwrap() {
        if let Some((dir, rest)) = f.path.split_once('/') {
            if export::CONTROLLERS.contains(&dir) {
                files
                    .entry(dir.to_string())
                    .or_default()
                    .insert(rest.to_string(), String::from_utf8(f.bytes).unwrap());
            }
        }
    }
    (files, export::reports(&ctx).unwrap())
}

/// The axis positions a term depends on.
fn deps(plan: &CompensationPlan, t: &Term) -> Vec<usize> {
    let mut d = Vec::new();
    if let Source::Table { table } = &t.source {
        d.push(plan.tables[*table].master.index());
    }
    if let Some(a) = t.lever.as_ref().and_then(|l| l.axis) {
        d.push(a.index());
    }
    d.sort();
    d.dedup();
    d
}

fn term(plan: &CompensationPlan, t: &Term, q: [f64; 3], dir: [i32; 3]) -> f64 {
    plan.term_um_in(t, q, dir.map(|d| d < 0))
}

fn term_mean(plan: &CompensationPlan, t: &Term, q: [f64; 3]) -> f64 {
    0.5 * (plan.term_um_in(t, q, [false; 3]) + plan.term_um_in(t, q, [true; 3]))
}

/// What a controller takes of a slave's offset, from the terms' axes.
#[derive(Clone, Copy)]
enum Takes {
    /// Terms of the drive's own axis (and constants), in each direction.
    OwnAxis,
    /// The same, as the mean of both directions.
    OwnAxisMean,
    /// Every term of at most one axis, in each direction.
    OneAxis,
    /// Own-axis terms in each direction, terms of one other axis as the
    /// mean: every other axis, or only the given one.
    OwnAndMean(Option<usize>),
    /// TF5200: own-axis terms in each direction; as the mean the terms of
    /// the cross master alone and every other term whose axes are both
    /// among the plane's two masters.
    CrossAndPlane(Option<usize>, Option<[usize; 2]>),
}

fn taken(plan: &CompensationPlan, slave: usize, how: Takes, q: [f64; 3], dir: [i32; 3]) -> f64 {
    let s = &plan.slaves[slave];
    let own = s.master.index();
    s.terms
        .iter()
        .map(|t| {
            let d = deps(plan, t);
            let own_axis = d.iter().all(|&a| a == own);
            match how {
                Takes::OwnAxis if own_axis => term(plan, t, q, dir),
                Takes::OwnAxisMean if own_axis => term_mean(plan, t, q),
                Takes::OneAxis if d.len() <= 1 => term(plan, t, q, dir),
                Takes::OwnAndMean(_) if own_axis => term(plan, t, q, dir),
                Takes::OwnAndMean(m) if d.len() == 1 && m.is_none_or(|m| d[0] == m) => {
                    term_mean(plan, t, q)
                }
                Takes::CrossAndPlane(_, _) if own_axis => term(plan, t, q, dir),
                Takes::CrossAndPlane(Some(c), _) if d == [c] => term_mean(plan, t, q),
                Takes::CrossAndPlane(_, Some(p)) if d.iter().all(|a| p.contains(a)) => {
                    term_mean(plan, t, q)
                }
                _ => 0.0,
            }
        })
        .sum()
}

/// Sample positions over the travel: x on a dense grid, y and z dense in
/// other orders; the direction of each axis alternating with its own
/// period, so that every axis is seen in both directions everywhere.
fn samples(plan: &CompensationPlan, n: usize) -> Vec<([f64; 3], [i32; 3])> {
    let s = |k: usize| plan.masters[k].stroke_mm;
    let frac = |v: f64| v - v.floor();
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let q = [
                s(0) * t,
                s(1) * if k == n {
                    1.0
                } else {
                    frac(k as f64 * 0.618_033_988_75)
                },
                s(2) * if k == n {
                    1.0
                } else {
                    frac(k as f64 * 0.414_213_562_37)
                },
            ];
            let bits = k % 8;
            let dir = [0, 1, 2].map(|b| if bits >> b & 1 == 1 { -1 } else { 1 });
            (q, dir)
        })
        .collect()
}

/// The runtime engine's offsets (before supervision) at `q` moving `dir`.
fn engine(plan: &CompensationPlan, q: [f64; 3], dir: [i32; 3]) -> Vec<f64> {
    let rp = RuntimePlan::from_plan(plan).unwrap();
    let mut def = rp.def();
    def.limits.max_step_um = 1e9;
    def.limits.max_offset_um = 1e9;
    let mut e = Engine::new(PlanView::new(def).unwrap());
    let o = e.cycle(q, dir.map(|d| 1000.0 * d as f64));
    o.offsets_um[..plan.slaves.len()].to_vec()
}

/// Check one controller model against the plan on `case`.
fn check(
    case: &Case,
    report: &Report,
    how: impl Fn(&str) -> Takes,
    shift: impl Fn(&str, [f64; 3], [i32; 3]) -> f64,
) {
    let plan = &case.plan;
    let mut worst_excess = f64::NEG_INFINITY;
    let mut left_seen = vec![0.0f64; plan.slaves.len()];
    let mut worst_ratio = vec![0.0f64; plan.slaves.len()];
    let pts = samples(plan, 3000);
    for (k, &(q, dir)) in pts.iter().enumerate() {
        // The plan's offsets are the engine's (checked on some points).
        let total: Vec<f64> = plan
            .slaves
            .iter()
            .map(|s| plan.offset_um_in(s, q, dir.map(|d| d < 0)))
            .collect();
        if k % 97 == 0 {
            for (a, b) in engine(plan, q, dir).iter().zip(&total) {
                assert!(
                    (a - b).abs() < 1e-9,
                    "{}: engine {a} vs plan {b}",
                    case.name
                );
            }
        }
        for (i, s) in plan.slaves.iter().enumerate() {
            let d = report
                .drives
                .iter()
                .find(|d| d.drive == s.name)
                .unwrap_or_else(|| panic!("{}: no drive {}", case.name, s.name));
            let want = taken(plan, i, how(&s.name), q, dir);
            let got = shift(&s.name, q, dir);
            let err = (got - want).abs();
            worst_excess = worst_excess.max(err - d.bound_um);
            worst_ratio[i] = worst_ratio[i].max(err);
            assert!(
                err <= d.bound_um + 1e-9,
                "{} {} {}: at {q:?} moving {dir:?}: controller {got} µm, plan {want} µm, \
                 |difference| {err} > bound {}",
                case.name,
                report.controller,
                s.name,
                d.bound_um
            );
            left_seen[i] = left_seen[i].max((total[i] - want).abs());
        }
    }
    eprintln!(
        "{} {}: largest |controller − plan| − bound {worst_excess:.5} µm",
        case.name, report.controller
    );
    for (i, s) in plan.slaves.iter().enumerate() {
        let d = report.drives.iter().find(|d| d.drive == s.name).unwrap();
        let listed: f64 = d.left.iter().map(|l| l.worst_um).sum();
        eprintln!(
            "    {}: largest |controller − plan| {:.5} µm, bound {:.5} µm",
            s.name, worst_ratio[i], d.bound_um
        );
        assert!(
            left_seen[i] <= listed + 1e-6,
            "{} {} {}: {} µm left uncompensated, the README lists {listed}",
            case.name,
            report.controller,
            s.name,
            left_seen[i]
        );
    }
}

fn report<'a>(reports: &'a [Report], name: &str) -> &'a Report {
    reports.iter().find(|r| r.controller == name).unwrap()
}

#[test]
fn linuxcnc_reproduces_the_plan() {
    for (case, files, reports) in exported() {
        let f = &files["linuxcnc"];
        let m = linuxcnc::Machine::read(f);
        // Every line of every comp file loads: three numbers, increasing,
        // at most 256, no message.
        for (j, c) in &m.comps {
            assert!(
                c.errors.is_empty(),
                "{}: joint {j}: {:?}",
                case.name,
                c.errors
            );
            let file = &linuxcnc::joints(&f["gantrycomp.ini"])[j].0;
            assert_eq!(c.entries, f[file].lines().count(), "{}: {file}", case.name);
            assert!(c.entries >= 1 && c.entries <= 256);
        }
        // The README names every comp file written and no other.
        let readme = &f["README.md"];
        for name in ["x1.comp", "x2.comp", "y.comp", "z.comp"] {
            assert_eq!(
                readme.contains(&format!("`{name}`")),
                f.contains_key(name),
                "{}: README and files disagree on {name}",
                case.name
            );
        }
        assert!(
            f["gantrycomp.ini"].contains("coordinates=XXYZ kinstype=BOTH"),
            "{}",
            case.name
        );
        check(
            case,
            report(reports, "linuxcnc"),
            |_| Takes::OwnAxis,
            |d, q, dir| m.shift_um(d, q, dir),
        );
    }
}

#[test]
fn sinumerik_lec_and_cec_reproduce_the_plan() {
    for (case, files, reports) in exported() {
        let m = sinumerik::Machine::read(
            &files["sinumerik-lec"]["AX_EEC.INI"],
            &files["sinumerik-cec"]["NC_CEC.INI"],
            1000,
            200,
        )
        .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        // Every LEC table is zero at the reference point (0 mm) to within
        // the rounding of its two neighbours and of the constant moved out.
        for (ax, (xs, vs)) in &m.lec {
            let at_ref = ctl::interp_hold(xs, vs, 0.0);
            assert!(
                at_ref.abs() <= 1e-6 + 1e-12,
                "{}: LEC table of {ax} is {at_ref} mm at the reference point",
                case.name
            );
        }
        // Both reports describe the same drives.
        assert_eq!(
            report(reports, "sinumerik-lec").drives,
            report(reports, "sinumerik-cec").drives
        );
        check(
            case,
            report(reports, "sinumerik-cec"),
            |_| Takes::OneAxis,
            |d, q, dir| m.shift_um(d, q, dir),
        );
    }
}

#[test]
fn twincat_nc_reproduces_the_plan() {
    for (case, files, reports) in exported() {
        let f = &files["twincat-nc"];
        let prefix = &case.machine.plc.prefix;
        // The three TwinCAT sources, as TwinCAT imports them.
        let st = |path: String| {
            gantrycomp_tests::tc_source_st(&f[&path])
                .unwrap_or_else(|e| panic!("{}: {path}: {e}", case.name))
                .1
        };
        let comps = twincat_nc::read(
            &st(format!("TwinCAT/GVLs/GVL_{prefix}NcComp.TcGVL")),
            &st(format!("TwinCAT/Tables/F_{prefix}NcCompFill.TcPOU")),
            &st(format!("TwinCAT/POUs/FB_{prefix}NcComp.TcPOU")),
        )
        .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let m = twincat_nc::Machine { comps };
        check(
            case,
            report(reports, "twincat-nc"),
            |_| Takes::OwnAxisMean,
            |d, q, dir| m.shift_um(d, q, dir),
        );
    }
}

#[test]
fn tf5200_reproduces_the_plan() {
    for (case, files, reports) in exported() {
        let m = tf5200::Machine::read(&files["tf5200"])
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let list = |drive: &str| {
            let nr = match drive {
                "X1" => 1,
                "X2" => 2,
                "Y" => 3,
                _ => 4,
            };
            m.lists.get(&nr)
        };
        // What each list holds, read from the list: the cross master and
        // the plane's masters.
        let takes = |drive: &str| {
            let l = list(drive);
            Takes::CrossAndPlane(
                l.and_then(|l| l.cross.as_ref())
                    .map(|c| tf5200::master_axis(c.0)),
                l.and_then(|l| l.plane.as_ref())
                    .map(|p| p.masters.map(tf5200::master_axis)),
            )
        };
        let r = report(reports, "tf5200");
        check(case, r, takes, |d, q, dir| m.shift_um(d, q, dir));
        // The built-in machine has no term of more than two axis positions
        // nor effect terms: the plane holds every term that LSEC and the
        // cross compensation leave.
        if case.name == "built-in" {
            for d in &r.drives {
                assert!(
                    d.left.is_empty(),
                    "built-in tf5200 {}: left {:?}",
                    d.drive,
                    d.left
                );
            }
        }
    }
}

#[test]
fn heidenhain_reproduces_the_plan() {
    for (case, files, reports) in exported() {
        let m = ctl::heidenhain::Machine::read(&files["heidenhain"], 256)
            .unwrap_or_else(|e| panic!("{}: {e}", case.name));
        check(
            case,
            report(reports, "heidenhain"),
            |_| Takes::OwnAndMean(None),
            |d, q, dir| m.shift_um(d, q, dir),
        );
    }
}

#[test]
fn every_readme_prints_each_tables_bound() {
    let (_, files, reports) = &exported()[0];
    for r in reports {
        let readme = &files[r.controller]["README.md"];
        for t in &r.tables {
            assert!(
                readme.contains(&format!("| {} |", export::um(t.bound_um))),
                "{}: {} {} bound not printed",
                r.controller,
                t.file,
                t.table
            );
        }
        assert!(readme.contains("Not confirmed"), "{}", r.controller);
    }
}

/// LinuxCNC's loading rules, on files written to break them.
mod linuxcnc_loading {
    use super::linuxcnc::load;

    #[test]
    fn a_header_loads_nothing() {
        let c = load("nominal forward reverse\n0 0.001 0.002\n", 1);
        assert_eq!(c.entries, 0);
    }

    #[test]
    fn loading_stops_at_the_first_line_that_is_not_three_numbers() {
        for bad in ["", "# a comment", "1, 2, 3", "4 5"] {
            let text = format!("0 0.001 0.002\n{bad}\n10 0.003 0.004\n");
            let c = load(&text, 1);
            assert_eq!(c.entries, 1, "{bad:?}");
        }
    }

    #[test]
    fn text_after_three_numbers_is_ignored() {
        let c = load("0 0.001 0.002 first point\n10 0.003 0.004\n", 1);
        assert_eq!(c.entries, 2);
        assert!((c.trim(5.0, false) - 0.002).abs() < 1e-9);
    }

    #[test]
    fn a_nominal_that_does_not_increase_is_skipped() {
        let c = load("0 0 0\n10 1 1\n10 5 5\n5 5 5\n20 2 2\n", 1);
        assert_eq!(c.entries, 3);
        assert_eq!(c.errors.len(), 2);
        assert!((c.trim(15.0, false) - 1.5).abs() < 1e-6);
    }

    #[test]
    fn at_most_256_entries_load() {
        let text: String = (0..300)
            .map(|i| format!("{i} {} 0\n", i as f64 * 1e-3))
            .collect();
        let c = load(&text, 1);
        assert_eq!(c.entries, 256);
        assert_eq!(c.errors.len(), 44);
        // The last trim holds past the last loaded nominal (255).
        assert!((c.trim(280.0, false) - 0.255).abs() < 1e-7);
    }

    #[test]
    fn ends_hold_and_type_0_holds_actual_positions() {
        let c = load("100 100.010 99.995\n200 200.020 199.990\n", 0);
        // trim = nominal − actual.
        assert!((c.trim(50.0, false) + 0.010).abs() < 1e-7);
        assert!((c.trim(50.0, true) - 0.005).abs() < 1e-7);
        assert!((c.trim(150.0, false) + 0.015).abs() < 1e-7);
        assert!((c.trim(250.0, true) - 0.010).abs() < 1e-7);
    }
}
