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
        let mut consider = |delta: f64, rank: usize, alpha: f64, what: String| {
            if rank > 0 && delta > threshold(rank as f64, df_sigma, alpha) {
                let gain = delta - rank as f64;
                if best.as_ref().is_none_or(|b| gain > b.0) {
                    best = Some((gain, delta, rank, what));
                }
            }
        };
        for (rows, k, what) in component_descriptions(obs, sd, idx) {
            if k == 0 {
                continue;
            }
            if what.starts_with("a shape") {
                free.shapes.push((*c, rows.clone(), k));
            }
            let cand = problem.candidate(&rows, k);
            let sol = problem.solve(Some(&cand), None);
            consider(rss_base - sol.objective, sol.rank, alpha, what.to_string());
        }
        // An offset per run: as many columns as runs, eliminated run by run.
        let runs = RunSums::new(problem, obs, sd, idx);
        let (objective, rank) = problem.solve_groups(&runs.sums);
        consider(
            rss_base - objective,
            rank,
            alpha,
            "an offset per run".into(),
        );
        if let Some((delta, t0, breaks)) = datum_change(problem, &runs, rss_base) {
            consider(
                delta,
                1,
                alpha / breaks.max(1) as f64,
                format!("a datum change between runs (at t = {t0:.0} s)"),
            );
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
/// (rows scaled by 1/σ, columns, what).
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

/// The runs of one component as groups of an indicator design: each
/// run's sums against the baseline, in order of start time, and the
/// distinct start times, s, with the index of the first run at each.
struct RunSums {
    sums: Vec<lsq::GroupSum>,
    times: Vec<(f64, usize)>,
}

impl RunSums {
    /// The runs of the points `idx` (ascending) of one component.
    fn new(problem: &lsq::Problem, obs: &[Obs], sd: &[f64], idx: &[usize]) -> RunSums {
        let mut col: BTreeMap<usize, usize> = BTreeMap::new();
        let mut start_s: Vec<f64> = Vec::new();
        let mut group = vec![usize::MAX; obs.len()];
        for &i in idx {
            let k = *col.entry(obs[i].run).or_insert_with(|| {
                start_s.push(f64::INFINITY);
                start_s.len() - 1
            });
            start_s[k] = start_s[k].min(obs[i].time_s);
            group[i] = k;
        }
        // Groups numbered in order of start time.
        let mut order: Vec<usize> = (0..start_s.len()).collect();
        order.sort_by(|&a, &b| start_s[a].total_cmp(&start_s[b]));
        let mut rank = vec![0; order.len()];
        for (r, &g) in order.iter().enumerate() {
            rank[g] = r;
        }
        let sums = problem.group_sums(start_s.len(), |i| {
            (group[i] != usize::MAX).then(|| (rank[group[i]], 1.0 / sd[i]))
        });
        let mut times: Vec<(f64, usize)> = Vec::new();
        for (r, &g) in order.iter().enumerate() {
            if times.last().is_none_or(|l| l.0 < start_s[g]) {
                times.push((start_s[g], r));
            }
        }
        RunSums { sums, times }
    }

    /// The sums of every run from break `b` on (`b` ≥ 1 indexes
    /// [`RunSums::times`]), for each break of `breaks` taken from the
    /// last backwards, given to `f`.
    fn suffixes(
        &self,
        m0: usize,
        breaks: impl Iterator<Item = usize>,
        mut f: impl FnMut(usize, &DVector<f64>, f64, f64),
    ) {
        let mut c = DVector::<f64>::zeros(m0);
        let (mut d, mut e) = (0.0, 0.0);
        let mut next = self.sums.len();
        for b in breaks {
            let from = self.times[b].1;
            while next > from {
                next -= 1;
                let s = &self.sums[next];
                for &(j, v) in &s.b {
                    c[j as usize] += v;
                }
                d += s.d;
                e += s.e;
            }
            f(b, &c, d, e);
        }
    }
}

/// Breaks evaluated in full when there are no more; with more, about this
/// many evenly spaced first, then every break next to the best of those.
const DATUM_COARSE: usize = 256;

/// A datum change between two runs of one component: one offset for every
/// run from a time on, the time searched over the runs' starts. The best
/// as (drop of the objective in units of σ², the time s, the number of
/// times searched). Linear in the points: the runs' sums are added up
/// from the last start backwards, and each break tried costs one solve of
/// the baseline's size (at most about 3·[`DATUM_COARSE`] of them).
fn datum_change(
    problem: &lsq::Problem,
    runs: &RunSums,
    rss_base: f64,
) -> Option<(f64, f64, usize)> {
    let n = runs.times.len();
    let breaks = n.saturating_sub(1);
    if breaks == 0 {
        return None;
    }
    let step = breaks.div_ceil(DATUM_COARSE).max(1);
    let mut best: Option<(f64, usize)> = None;
    let try_break = |best: &mut Option<(f64, usize)>, b: usize, c: &DVector<f64>, d, e| {
        let (objective, rank) = problem.solve_column(c, d, e);
        let delta = rss_base - objective;
        if rank > 0 && best.is_none_or(|x| delta > x.0) {
            *best = Some((delta, b));
        }
    };
    let m0 = problem.columns();
    runs.suffixes(m0, (1..n).rev(), |b, c, d, e| {
        if (b - 1) % step == 0 {
            try_break(&mut best, b, c, d, e);
        }
    });
    if step > 1 {
        // Every break between the neighbours of the best coarse one.
        let b0 = best.map_or(1, |x| x.1);
        let (lo, hi) = (b0.saturating_sub(step).max(1), (b0 + step).min(n - 1));
        runs.suffixes(m0, (lo..=hi).rev(), |b, c, d, e| {
            try_break(&mut best, b, c, d, e)
        });
    }
    best.map(|(delta, b)| (delta, runs.times[b].0, breaks))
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
