//! Free descriptions of the gap (offsets, datum changes, shapes along the
//! travel) that no effect of the library models, and the tests of whether
//! they describe the gap better than an effect.

use super::baseline;
use super::lsq;
use super::{threshold, ALPHA};
use crate::core::components::Component;
use crate::effects::{Obs, Rows};
use nalgebra::DVector;
use std::collections::BTreeMap;

/// Free descriptions of the gap, per measured component: an offset against
/// the simulation (a datum difference), an offset per run (set-up changes
/// between runs), one offset of all runs from a time on (a datum change
/// between two runs, the time searched) and a smooth shape over its
/// positions (cubic splines, up to 8 pieces: a step, a bump). Each is a
/// χ² test against the baseline at 0.1 % overall (Bonferroni over the
/// tests).
pub(super) struct Free {
    /// Any test significant.
    pub(super) any: bool,
    /// Sum over components of the best significant gain less its expected
    /// gain on noise (its rank).
    pub(super) gain: f64,
    /// Per component: the best significant description: its drop of the
    /// objective, rank, what.
    per: Vec<(Component, f64, usize, String)>,
    /// Per component: its shape along the travel (rows, columns).
    shapes: Vec<(Component, Rows, usize)>,
}

/// A significant description of one component's gap: (gain less its
/// expected gain on noise, drop of the objective, rank, what), objective
/// in units of σ².
type Best = (f64, f64, usize, String);

/// The free descriptions of the gap against the baseline (see [`Free`]).
pub(super) fn free_descriptions(
    problem: &lsq::Problem,
    obs: &[Obs],
    sd: &[f64],
    rss_base: f64,
    df_sigma: f64,
) -> Free {
    let mut comps: BTreeMap<Component, Vec<usize>> = BTreeMap::new();
    for (i, o) in obs.iter().enumerate() {
        comps.entry(o.component).or_default().push(i);
    }
    let tests = 4.0 * comps.len() as f64;
    let alpha = ALPHA / tests;
    let mut free = Free {
        any: false,
        gain: 0.0,
        per: Vec::new(),
        shapes: Vec::new(),
    };
    for (c, idx) in &comps {
        let mut best: Option<Best> = None;
        let mut consider = |objective: f64, rank: usize, what: &str| {
            let delta = rss_base - objective;
            if rank > 0 && delta > threshold(rank as f64, df_sigma, alpha) {
                let gain = delta - rank as f64;
                if best.as_ref().is_none_or(|b| gain > b.0) {
                    best = Some((gain, delta, rank, what.to_string()));
                }
            }
        };
        let [datum, shape] = component_descriptions(obs, sd, idx);
        let (rows, k, what) = datum;
        let sol = problem.solve(Some(&problem.candidate(&rows, k)), None);
        consider(sol.objective, sol.rank, what);
        // An offset per run: as many columns as runs, profiled out in
        // the baseline's size (`solve_group_offsets`), never a dense
        // runs × runs candidate.
        let mut group: Vec<Option<usize>> = vec![None; obs.len()];
        let w: Vec<f64> = sd.iter().map(|s| 1.0 / s).collect();
        for &i in idx {
            group[i] = Some(obs[i].run);
        }
        let (objective, rank) = problem.solve_group_offsets(&group, &w);
        consider(objective, rank, "an offset per run");
        let (rows, k, what) = shape;
        if k > 0 {
            free.shapes.push((*c, rows.clone(), k));
            let sol = problem.solve(Some(&problem.candidate(&rows, k)), None);
            consider(sol.objective, sol.rank, what);
        }
        if let Some((delta, t0, breaks)) = datum_change(problem, obs, sd, idx, rss_base) {
            if delta > threshold(1.0, df_sigma, alpha / breaks.max(1) as f64) {
                let gain = delta - 1.0;
                if best.as_ref().is_none_or(|b| gain > b.0) {
                    best = Some((
                        gain,
                        delta,
                        1,
                        format!("a datum change between runs (at t = {t0:.0} s)"),
                    ));
                }
            }
        }
        if let Some((gain, delta, rank, what)) = best {
            free.any = true;
            free.gain += gain;
            free.per.push((*c, delta, rank, format!("{what} of {c}")));
        }
    }
    free
}

/// The fixed descriptions of the gap of one component (points `idx`,
/// ascending): a datum offset and a shape along its own positions, each as
/// (rows scaled by 1/σ, columns, what). (The offset per run is
/// [`lsq::Problem::solve_group_offsets`].)
fn component_descriptions(
    obs: &[Obs],
    sd: &[f64],
    idx: &[usize],
) -> [(Rows, usize, &'static str); 2] {
    let mut datum = Rows::default();
    // Shape over the component's own positions.
    let mut xs: Vec<f64> = idx.iter().map(|&i| obs[i].own_pos_mm()).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let spline = (xs.len() >= 4)
        .then(|| baseline::Spline::new(xs[0], xs[xs.len() - 1], (xs.len() - 3).min(8)));
    let mut shape = Rows::default();
    let mut next = 0;
    for (i, (o, s)) in obs.iter().zip(sd).enumerate() {
        if next < idx.len() && idx[next] == i {
            next += 1;
            datum.push(0, 1.0 / s);
            if let Some(sp) = &spline {
                let (j, b) = sp.basis(o.own_pos_mm());
                for (k, bk) in b.iter().enumerate() {
                    shape.push(j + k, bk / s);
                }
            }
        }
        datum.end_row();
        shape.end_row();
    }
    [
        (datum, 1, "an offset"),
        (
            shape,
            spline.as_ref().map_or(0, |s| s.len()),
            "a shape along the travel",
        ),
    ]
}

/// A datum change between two runs of one component (points `idx`,
/// ascending): one offset for every run from a time on, the time searched
/// over the runs' starts. The best as (drop of the objective in units of
/// σ², the time s, the number of times searched).
fn datum_change(
    problem: &lsq::Problem,
    obs: &[Obs],
    sd: &[f64],
    idx: &[usize],
    rss_base: f64,
) -> Option<(f64, f64, usize)> {
    let mut run_start: BTreeMap<usize, f64> = BTreeMap::new();
    for &i in idx {
        let e = run_start.entry(obs[i].run).or_insert(f64::INFINITY);
        *e = e.min(obs[i].time_s);
    }
    let mut times: Vec<f64> = run_start.values().copied().collect();
    times.sort_by(f64::total_cmp);
    let breaks = times.len().saturating_sub(1);
    // The step column from `t0` on is the sum of the runs' own columns
    // from `t0` on: each run's sums once, then suffix sums over the run
    // starts, latest first — linear in the points and runs, where one
    // candidate per start was runs × points.
    let mut per_start: BTreeMap<u64, (DVector<f64>, f64, f64)> = BTreeMap::new();
    let key = |t: f64| {
        // Total order of the starts as u64 (finite times ≥ 0 here, but any
        // sign sorts right).
        let b = t.to_bits();
        if t.is_sign_negative() {
            !b
        } else {
            b | (1 << 63)
        }
    };
    for &i in idx {
        let t = run_start[&obs[i].run];
        let b = 1.0 / sd[i];
        let acc = per_start
            .entry(key(t))
            .or_insert_with(|| (DVector::zeros(problem.m0), 0.0, 0.0));
        for &(a, va) in problem.rows.row(i) {
            acc.0[a as usize] += va * b;
        }
        acc.1 += b * b;
        acc.2 += b * problem.r[i];
    }
    let (x0, base_obj) = problem.base_solution();
    let mut from: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    let mut sum = (DVector::<f64>::zeros(problem.m0), 0.0, 0.0);
    for (&k, (c, d, e)) in per_start.iter().rev() {
        sum.0 += c;
        sum.1 += d;
        sum.2 += e;
        from.insert(
            k,
            problem.solve_column_with(&x0, base_obj, &sum.0, sum.1, sum.2),
        );
    }
    let mut step_best: Option<(f64, f64)> = None; // (delta, time)
    for &t0 in times.iter().skip(1) {
        let (objective, rank) = from[&key(t0)];
        let delta = rss_base - objective;
        if rank > 0 && step_best.as_ref().is_none_or(|b| delta > b.0) {
            step_best = Some((delta, t0));
        }
    }
    step_best.map(|(delta, t0)| (delta, t0, breaks))
}

/// The components an effect acts on: where its fitted contribution is at
/// least 30 % of its largest component RMS.
fn domain(sol: &lsq::Solution, scaled: &Rows, obs: &[Obs]) -> Vec<Component> {
    let mut ss: BTreeMap<Component, (f64, usize)> = BTreeMap::new();
    for (i, o) in obs.iter().enumerate() {
        let v = lsq::predict(scaled, i, &sol.theta);
        let e = ss.entry(o.component).or_default();
        e.0 += v * v;
        e.1 += 1;
    }
    let rms: BTreeMap<Component, f64> = ss
        .into_iter()
        .map(|(c, (s, k))| (c, (s / k.max(1) as f64).sqrt()))
        .collect();
    let top = rms.values().copied().fold(0.0, f64::max);
    rms.into_iter()
        .filter(|(_, v)| top > 0.0 && *v >= 0.3 * top)
        .map(|(c, _)| c)
        .collect()
}

/// Whether the free descriptions of the components the effect acts on
/// explain significantly more of the gap than the effect (an F test of
/// their extra drop of the objective on their rank) and by more than a
/// tenth of what the effect explains (an effect of the right kind whose
/// form is slightly off still wins); if so, what they are.
pub(super) fn free_beats(
    free: &Free,
    sol: &lsq::Solution,
    scaled: &Rows,
    obs: &[Obs],
    rss_base: f64,
    df_sigma: f64,
) -> Option<Vec<String>> {
    let on = domain(sol, scaled, obs);
    let (mut delta, mut rank, mut what) = (0.0, 0, Vec::new());
    for (c, d, r, w) in &free.per {
        if on.contains(c) {
            delta += d;
            rank += r;
            what.push(w.clone());
        }
    }
    let effect_delta = rss_base - sol.objective;
    let extra = delta - effect_delta;
    (!what.is_empty()
        && extra > threshold(rank as f64, df_sigma, ALPHA)
        && extra > 0.1 * effect_delta)
        .then_some(what)
}

/// For an effect that is no static shape along the travel: whether a free
/// static shape of the components it acts on, fitted on top of it,
/// explains significantly more of the gap (an F test of the extra drop of
/// the objective on the extra rank) and by more than a tenth of what the
/// effect explains; if so, those shapes (another cause that stays put).
#[allow(clippy::too_many_arguments)]
pub(super) fn static_shape_beyond(
    problem: &lsq::Problem,
    free: &Free,
    sol: &lsq::Solution,
    scaled: &Rows,
    k_effect: usize,
    obs: &[Obs],
    rss_base: f64,
    df_sigma: f64,
) -> Option<Vec<String>> {
    let on = domain(sol, scaled, obs);
    let on_domain = |c: &Component| on.contains(c);
    let chosen: Vec<(Component, &Rows, usize)> = free
        .shapes
        .iter()
        .filter(|(c, ..)| on_domain(c))
        .map(|(c, r, k)| (*c, r, *k))
        .collect();
    if chosen.is_empty() {
        return None;
    }
    let mut rows = Rows::default();
    let mut k = k_effect;
    let offsets: Vec<usize> = chosen
        .iter()
        .map(|(_, _, kc)| {
            let o = k;
            k += kc;
            o
        })
        .collect();
    for i in 0..obs.len() {
        for &(j, v) in scaled.row(i) {
            rows.push(j as usize, v);
        }
        for ((_, r, _), o) in chosen.iter().zip(&offsets) {
            for &(j, v) in r.row(i) {
                rows.push(o + j as usize, v);
            }
        }
        rows.end_row();
    }
    let cand = problem.candidate(&rows, k);
    let both = problem.solve(Some(&cand), None);
    let extra = sol.objective - both.objective;
    let extra_rank = both.rank.saturating_sub(sol.rank).max(1);
    let effect_delta = rss_base - sol.objective;
    (extra > threshold(extra_rank as f64, df_sigma, ALPHA) && extra > 0.1 * effect_delta).then(
        || {
            chosen
                .iter()
                .map(|(c, ..)| format!("a shape along the travel of {c}"))
                .collect()
        },
    )
}

/// Whether a datum offset per measured component alone brings the gap to
/// the noise floor.
pub(super) fn datum_explains(
    problem: &lsq::Problem,
    obs: &[Obs],
    sd: &[f64],
    df_sigma: f64,
) -> bool {
    let mut cols: BTreeMap<Component, usize> = BTreeMap::new();
    for o in obs {
        let k = cols.len();
        cols.entry(o.component).or_insert(k);
    }
    let mut rows = Rows::default();
    for (o, s) in obs.iter().zip(sd) {
        rows.push(cols[&o.component], 1.0 / s);
        rows.end_row();
    }
    let cand = problem.candidate(&rows, cols.len());
    let sol = problem.solve(Some(&cand), None);
    let n = obs.len();
    sol.objective <= threshold((n - sol.rank.min(n - 1)) as f64, df_sigma, ALPHA)
}
