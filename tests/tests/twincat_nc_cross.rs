//! `twincat-nc/` used with its block: the NC tables (read by the
//! independent model of `MC_TableBasedPositionCompensation`,
//! `gantrycomp_tests::controllers::twincat_nc`) plus the offsets of
//! `FB_<p>CrossComp` (its TwinCAT sources run by the ST interpreter) make
//! the whole plan's offsets (the plan's reference, checked against the
//! runtime engine) within the bound the README prints for the tables; and
//! no term is in both: the block alone equals the plan less the mean of the
//! own-axis terms, the part the NC tables hold.
//!
//! Which terms the NC tables take is decided here from the plan's terms
//! alone (a term of the drive's own axis position or a constant, read
//! without machine inputs), not by the exporter.

use gantrycomp::backend::export::{self, Report};
use gantrycomp::backend::templates::Templates;
use gantrycomp::backend::{self, RenderContext};
use gantrycomp::lower::RuntimePlan;
use gantrycomp::plan::{CompensationPlan, Source, Term};
use gantrycomp_runtime::{Engine, PlanView};
use gantrycomp_st_interp::{Program, Val};
use gantrycomp_tests::controllers::twincat_nc;
use gantrycomp_tests::tc_source_st;
use std::collections::BTreeMap;

use gantrycomp_tests::{export_cases, ExportCase as Case};

/// The built-in machine (one and both directions), the golden machines
/// and two random plans, exporting twincat-nc, with the plan's clamp and slew limit
/// lifted: the block's output is then its target in every cycle, so that
/// each sampled state is one cycle (the limits are supervision, not terms,
/// and neither the tables nor the terms depend on them).
fn cases() -> Vec<Case> {
    let mut out = export_cases(&[3, 7]);
    for c in &mut out {
        c.machine.export.controllers = vec!["twincat-nc".into()];
        c.plan.limits.max_offset_um = 1e9;
        c.plan.limits.max_step_um = 1e9;
    }
    out
}

/// The files of `twincat-nc/` (path inside it → text) and its report.
fn export(case: &Case) -> (BTreeMap<String, String>, Report) {
    let templates = Templates::builtin().unwrap();
    let ctx = RenderContext::new(&case.model, &case.plan, &case.machine, &templates).unwrap();
    let backends: Vec<&dyn backend::Backend> = backend::all()
        .iter()
        .copied()
        .filter(|b| b.name() == "twincat-nc")
        .collect();
    let files = backend::render_all(&ctx, &backends)
        .unwrap()
        .into_iter()
        .filter_map(|f| {
            let rest = f.path.strip_prefix("twincat-nc/")?.to_string();
            Some((rest, String::from_utf8(f.bytes).unwrap()))
        })
        .collect();
    let report = export::reports(&ctx)
        .unwrap()
        .into_iter()
        .find(|r| r.controller == "twincat-nc")
        .unwrap();
    (files, report)
}

/// Whether the NC table of the drive of master axis `own` takes the term:
/// a table or constant of the own axis position only (its table's axis and
/// its lever's, if any, are `own`), read without machine inputs.
fn nc_takes(plan: &CompensationPlan, t: &Term, own: usize) -> bool {
    let axes_own = match &t.source {
        Source::Table { table } => plan.tables[*table].master.index() == own,
        Source::Constant { .. } => true,
        _ => false,
    };
    let lever_own = t
        .lever
        .as_ref()
        .and_then(|l| l.axis)
        .is_none_or(|a| a.index() == own);
    t.input.is_none() && axes_own && lever_own
}

fn term_mean(plan: &CompensationPlan, t: &Term, q: [f64; 3]) -> f64 {
    0.5 * (plan.term_um_in(t, q, [false; 3]) + plan.term_um_in(t, q, [true; 3]))
}

/// Positions over the whole travel (x dense, y and z in other orders) and
/// every combination of directions.
fn samples(plan: &CompensationPlan, n: usize) -> Vec<([f64; 3], [i32; 3])> {
    let s = |k: usize| plan.masters[k].stroke_mm;
    let frac = |v: f64| v - v.floor();
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let q = [
                s(0) * t,
                s(1) * frac(k as f64 * 0.618_033_988_75 + 0.1),
                s(2) * frac(k as f64 * 0.414_213_562_37 + 0.3),
            ];
            let bits = k % 8;
            (
                q,
                [0, 1, 2].map(|b| if bits >> b & 1 == 1 { -1 } else { 1 }),
            )
        })
        .collect()
}

fn real(v: &Val) -> f64 {
    match v {
        Val::Real(x) => *x,
        other => panic!("not a real: {other:?}"),
    }
}

#[test]
fn nc_tables_and_the_cross_block_make_the_whole_plan_and_share_no_term() {
    for case in cases() {
        let (files, report) = export(&case);
        let plan = &case.plan;
        let p = &case.machine.plc.prefix;
        let st = |path: String| {
            tc_source_st(
                files
                    .get(&path)
                    .unwrap_or_else(|| panic!("{}: no {path}", case.name)),
            )
            .unwrap_or_else(|e| panic!("{}: {path}: {e}", case.name))
            .1
        };
        let nc = twincat_nc::Machine {
            comps: twincat_nc::read(
                &st(format!("TwinCAT/GVLs/GVL_{p}NcComp.TcGVL")),
                &st(format!("TwinCAT/Tables/F_{p}NcCompFill.TcPOU")),
                &st(format!("TwinCAT/POUs/FB_{p}NcComp.TcPOU")),
            )
            .unwrap_or_else(|e| panic!("{}: {e}", case.name)),
        };
        // The block and what it needs: every TwinCAT source of the folder
        // but the NC's three (which need the NC).
        let block: Vec<(String, String)> = files
            .iter()
            .filter(|(k, _)| k.starts_with("TwinCAT/") && !k.contains(&format!("{p}NcComp")))
            .map(|(k, x)| tc_source_st(x).unwrap_or_else(|e| panic!("{k}: {e}")))
            .collect();
        let fb = format!("FB_{p}CrossComp");
        assert!(
            block.iter().any(|(n, _)| *n == fb),
            "{}: no {fb}",
            case.name
        );
        let mut prog =
            Program::load_twincat(&block).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let mut f = prog.instance(&fb).unwrap();
        let rp = RuntimePlan::from_plan(plan).unwrap();
        let mut engine = Engine::new(PlanView::new(rp.def()).unwrap());
        // Beyond the direction hysteresis: every cycle's direction is `dir`.
        let speed = 1000.0f64.max(10.0 * plan.limits.direction_hysteresis_mm_min);
        let n_slaves = plan.slaves.len();
        let (mut worst_sum, mut worst_block) = (vec![0.0f64; n_slaves], 0.0f64);
        let mut own_largest = vec![0.0f64; n_slaves];
        for (k, (q, dir)) in samples(plan, 600).into_iter().enumerate() {
            let rev = dir.map(|d| d < 0);
            let v = dir.map(|d| speed * f64::from(d));
            for (name, x) in ["fQx", "fQy", "fQz", "fVx", "fVy", "fVz"]
                .iter()
                .zip(q.iter().chain(&v))
            {
                prog.set(&mut f, name, Val::Real(*x)).unwrap();
            }
            prog.call(&fb, &mut f).unwrap();
            assert_eq!(
                prog.get(&f, "nErrorId").unwrap(),
                &Val::Int(0),
                "{}",
                case.name
            );
            let Val::Arr(out) = prog.get(&f, "aOffset_um").unwrap() else {
                panic!("aOffset_um is not an array")
            };
            let block_um: Vec<f64> = out.iter().map(real).collect();
            let total: Vec<f64> = plan
                .slaves
                .iter()
                .map(|s| plan.offset_um_in(s, q, rev))
                .collect();
            if k % 50 == 0 {
                let o = engine.cycle(q, v);
                for (a, b) in o.offsets_um.iter().zip(&total) {
                    assert!((a - b).abs() < 1e-9, "{}: engine {a}, plan {b}", case.name);
                }
            }
            for (i, s) in plan.slaves.iter().enumerate() {
                let own = s.master.index();
                let nc_part: f64 = s
                    .terms
                    .iter()
                    .filter(|t| nc_takes(plan, t, own))
                    .map(|t| term_mean(plan, t, q))
                    .sum();
                own_largest[i] = own_largest[i].max(nc_part.abs());
                let bound = report
                    .drives
                    .iter()
                    .find(|d| d.drive == s.name)
                    .unwrap()
                    .bound_um;
                let nc_um = nc.shift_um(&s.name, q, dir);
                // (a) the tables and the block together: the whole plan.
                let err = (nc_um + block_um[i] - total[i]).abs();
                worst_sum[i] = worst_sum[i].max(err);
                assert!(
                    err <= bound + 1e-6,
                    "{} {} at {q:?} moving {dir:?}: NC {nc_um} + block {} = {} µm, plan {} µm, \
                     |difference| {err} > bound {bound}",
                    case.name,
                    s.name,
                    block_um[i],
                    nc_um + block_um[i],
                    total[i]
                );
                // (b) the block holds no term the tables hold: it is the
                // plan less their part, to rounding.
                let err_block = (block_um[i] - (total[i] - nc_part)).abs();
                worst_block = worst_block.max(err_block);
                assert!(
                    err_block <= 1e-6,
                    "{} {} at {q:?} moving {dir:?}: block {} µm, plan less the own-axis mean {} µm",
                    case.name,
                    s.name,
                    block_um[i],
                    total[i] - nc_part
                );
            }
        }
        eprintln!(
            "{}: |NC + block − plan| per drive {worst_sum:?} µm, |block − (plan − NC part)| \
             {worst_block:.1e} µm, largest NC part per drive {own_largest:.1?} µm",
            case.name
        );
        // The check of (b) can fail: the NC part is far above its
        // tolerance, so a term counted in both (or in neither) shows.
        assert!(
            own_largest.iter().any(|&m| m > 1.0),
            "{}: the NC tables hold nothing",
            case.name
        );
    }
}
