//! How far: cross-validation over runs. Folds of runs stratified by
//! condition, and the held-out gap before and after the top effect on the
//! runs that carry it.

use super::{lsq, score, After, Gls};
use crate::effects::{Obs, Rows, RunInfo};
use crate::input::{MoveAxis, Point};

/// How far: the held-out gap before and after the top effect `best`, by
/// cross-validation over the folds of runs.
pub(super) fn after_top(
    gls: &Gls<'_>,
    best: &score::Scored,
    nruns: usize,
    scheme: &str,
    folds: usize,
) -> After {
    let def = best.design.kind.definition();
    let cv = cross_validate(
        gls.problem,
        &best.cand,
        &best.scaled,
        &best.sol,
        gls.obs,
        nruns,
        gls.sd,
    );
    After {
        effect: def.name().into(),
        rms_um: cv.after_rms,
        max_um: cv.after_max,
        shrink_pct: if cv.before_rms > 0.0 {
            100.0 * (1.0 - cv.after_rms / cv.before_rms)
        } else {
            0.0
        },
        before_rms_um: cv.before_rms,
        scheme: scheme.to_string(),
        folds,
        held_out_runs: cv.runs,
        held_out_points: cv.points,
        unpredictable_runs: cv.unpredictable_runs,
    }
}

/// Folds of runs: `(fold of each point, folds, scheme)`.
pub(super) fn folds(
    pts: &[&Point],
    runs: &[RunInfo],
    run_of: &[usize],
) -> (Vec<usize>, usize, &'static str) {
    if runs.len() < 2 {
        return (
            (0..pts.len()).map(|i| i % 2).collect(),
            2,
            "alternate points",
        );
    }
    // Each run's stratum: component, axis, direction, feed, the other
    // axes' positions, then its time.
    let mut first: Vec<Option<&Point>> = vec![None; runs.len()];
    for (p, &k) in pts.iter().zip(run_of) {
        if first[k].is_none_or(|q| p.time_s < q.time_s) {
            first[k] = Some(p);
        }
    }
    let mut order: Vec<usize> = (0..runs.len()).collect();
    // Every run has a point (runs come from the points).
    let key = |k: usize| {
        let p = first[k]?;
        let other: Vec<i64> = (0..3)
            .filter(|&a| {
                p.component.moving_axis().is_none_or(|m| m.index() != a)
                    && !matches!(p.axis, MoveAxis::One(m) if m.index() == a)
            })
            .map(|a| p.pos_mm[a].round() as i64)
            .collect();
        Some((
            p.component,
            p.axis,
            p.direction,
            p.feed_mm_min.round() as i64,
            other,
        ))
    };
    order.sort_by(|&a, &b| {
        key(a).cmp(&key(b)).then(
            first[a]
                .map_or(0.0, |p| p.time_s)
                .total_cmp(&first[b].map_or(0.0, |p| p.time_s)),
        )
    });
    let folds = runs.len().min(10);
    let mut fold_of_run = vec![0; runs.len()];
    for (rank, &k) in order.iter().enumerate() {
        fold_of_run[k] = rank % folds;
    }
    let scheme = if folds == runs.len() {
        "leave-one-run-out"
    } else {
        "k-fold by run"
    };
    (
        run_of.iter().map(|&k| fold_of_run[k]).collect(),
        folds,
        scheme,
    )
}

struct Cv {
    /// Runs that carry the effect but that no other fold shows it in.
    unpredictable_runs: usize,
    before_rms: f64,
    after_rms: f64,
    after_max: f64,
    runs: usize,
    points: usize,
}

/// Held-out gap before and after the effect, on the runs that carry it
/// (where the effect fitted on all points contributes at least 30 % of its
/// largest run RMS), µm (or µrad). Before: the simulation; after: the
/// simulation plus the effect, fitted on the other folds together with the
/// calibration curves' re-fit within their uncertainty (the nuisance).
/// Points whose effect columns no other fold has (a run that alone shows
/// the effect) are left out: nothing could predict them.
fn cross_validate(
    problem: &lsq::Problem,
    cand: &lsq::Candidate,
    scaled: &Rows,
    full: &lsq::Solution,
    obs: &[Obs],
    nruns: usize,
    sd: &[f64],
) -> Cv {
    let n = obs.len();
    let mut run_ss = vec![(0.0, 0usize); nruns];
    for (i, o) in obs.iter().enumerate() {
        let v = lsq::predict(scaled, i, &full.theta);
        run_ss[o.run].0 += v * v;
        run_ss[o.run].1 += 1;
    }
    let run_rms: Vec<f64> = run_ss
        .iter()
        .map(|(s, c)| if *c > 0 { (s / *c as f64).sqrt() } else { 0.0 })
        .collect();
    let top = run_rms.iter().copied().fold(0.0, f64::max);
    let carries: Vec<bool> = run_rms
        .iter()
        .map(|&v| top > 0.0 && v >= 0.3 * top)
        .collect();
    // A held-out point is predictable only if every effect column it has
    // also has points in the other folds (a run that alone shows the
    // effect cannot be predicted from the others).
    let mut col_folds = vec![vec![0usize; problem.folds]; cand.k];
    for i in 0..n {
        for &(j, _) in scaled.row(i) {
            col_folds[j as usize][problem.fold_of[i]] += 1;
        }
    }
    // Per run: every column any of its points has must have points in
    // other folds.
    let mut run_ok = vec![true; nruns];
    for i in 0..n {
        let f = problem.fold_of[i];
        for &(j, _) in scaled.row(i) {
            let c = &col_folds[j as usize];
            if c.iter().sum::<usize>() <= c[f] {
                run_ok[obs[i].run] = false;
            }
        }
    }
    let supported: Vec<bool> = obs.iter().map(|o| run_ok[o.run]).collect();
    let mut before = vec![0.0; n];
    let mut after = vec![0.0; n];
    for f in 0..problem.folds {
        let a = problem.solve(Some(cand), Some(f));
        for i in 0..n {
            if problem.fold_of[i] != f {
                continue;
            }
            before[i] = sd[i] * problem.r[i];
            after[i] = sd[i]
                * (problem.r[i]
                    - problem.predict_base(i, &a.c0)
                    - lsq::predict(scaled, i, &a.theta));
        }
    }
    let (mut sb, mut sa, mut mx, mut pts) = (0.0, 0.0, 0.0f64, 0usize);
    let mut runs = std::collections::BTreeSet::new();
    for (i, o) in obs.iter().enumerate() {
        if carries[o.run] && supported[i] {
            runs.insert(o.run);
            sb += before[i] * before[i];
            sa += after[i] * after[i];
            mx = mx.max(after[i].abs());
            pts += 1;
        }
    }
    let pts_f = pts.max(1) as f64;
    Cv {
        before_rms: (sb / pts_f).sqrt(),
        after_rms: (sa / pts_f).sqrt(),
        after_max: mx,
        runs: runs.len(),
        points: pts,
        unpredictable_runs: carries.iter().filter(|&&c| c).count() - runs.len(),
    }
}
