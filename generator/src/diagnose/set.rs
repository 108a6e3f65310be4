//! Attribution of the gap to a set of effects.
//!
//! `cause` rates each effect alone against the whole gap; a second effect is
//! never tested there on what the first leaves, so an effect that explains
//! the same gap a second time (a servo lag's direction-signed `B0` is a
//! reversal) can take second place. Here the effects are added one at a
//! time by greedy forward selection:
//!
//! 1. every effect not yet in the set is designed anew on what the set
//!    leaves (its non-linear parameters — a lead, a time constant, a form —
//!    chosen on that residual) and fitted jointly with the set and the
//!    baseline's nuisance;
//! 2. the one with the lowest criterion (`RSS/σ² + k·ln n`) whose drop is
//!    significant (F test at [`ALPHA`]) is the next candidate;
//! 3. it is kept only if the cross-validated held-out gap (folds of runs)
//!    shrinks by more than twice the shrink's own standard error (from the
//!    spread of the per-run gains);
//! 4. an effect whose criterion is within [`INDISTINCT_CRIT`] of the kept
//!    one's and that adds nothing significant once the kept one is in is
//!    the same gap explained twice: it is not kept, and the pair is named
//!    with the measurement that would separate them.
//!
//! The accepted set is reported in order of contribution, each effect with
//! its parameters (standard errors from the joint fit's covariance, scaled
//! up by the remaining misfit), its share of the set's fitted squared gap
//! and the held-out shrink it brought; with the joint held-out shrink and
//! what is left.

use super::{lsq, threshold, Gls, ALPHA};
use crate::effects::servo_lag::components_of;
use crate::effects::{Context, Definition, Design, EffectKind, Param, Rows};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// At most this many effects in a set.
const MAX_SET: usize = 4;
/// Two effects whose criteria (in units of σ²) differ by less than this,
/// and of which the second adds nothing once the first is in, are not told
/// apart by the data.
const INDISTINCT_CRIT: f64 = 10.0;
/// An effect is kept when its held-out gain exceeds this many of its
/// standard errors.
const GAIN_SE: f64 = 2.0;

/// One effect of the accepted set.
#[derive(Debug, Clone, Serialize)]
pub struct SetEffect {
    /// Effect name (the data contract's spelling).
    pub effect: String,
    /// Which form of it (empty: the only one).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub form: String,
    /// Its parameters in the joint fit, each with its standard error
    /// (`se`, same unit) where the fit gives one; the non-linear ones
    /// chosen (a lead, a span) without.
    pub parameters: Vec<Param>,
    /// Its share of the set's fitted squared gap over the measured points
    /// (0 … 1; the shares add up to 1).
    pub share: f64,
    /// RMS of its fitted contribution over every measured point, µm.
    pub rms_um: f64,
    /// `100·(1 − rms_after/rms_before)` of the held-out gap when it was
    /// added to the effects before it (on every measured point).
    pub held_out_gain_pct: f64,
    /// The effect, for code (not in the JSON).
    #[serde(skip)]
    pub kind: EffectKind,
    /// Its compensation from the joint fit, as the effects file holds it
    /// (not in the JSON: `diagnose --effects-out` writes it).
    #[serde(skip)]
    pub compensation: Vec<crate::effects::file::Compensation>,
}

impl SetEffect {
    /// Its share in per cent (the effects file's `share_pct`).
    pub fn share_pct(&self) -> f64 {
        100.0 * self.share
    }
}

/// Two effects the data cannot tell apart.
#[derive(Debug, Clone, Serialize)]
pub struct Indistinct {
    /// The one kept (it lowers the gap a little more).
    pub kept: String,
    /// The one that explains the same gap a second time.
    pub alternative: String,
    /// The measurement that would separate them.
    pub separate_by: String,
}

/// An effect tried for the set and not kept.
#[derive(Debug, Clone, Serialize)]
pub struct Rejected {
    /// Effect name.
    pub effect: String,
    /// Why, in words, with the figures.
    pub reason: String,
}

/// The gap explained by a set of effects (report extension `set`).
#[derive(Debug, Clone, Serialize)]
pub struct EffectSet {
    /// The accepted effects, largest contribution first.
    pub effects: Vec<SetEffect>,
    /// `100·(1 − rms_after/rms_before)` of the held-out gap with the whole
    /// set, on the runs that carry it (each run predicted by a fit that
    /// did not see it).
    pub held_out_shrink_pct: f64,
    /// Held-out RMS gap before (the simulation alone) on those runs, µm.
    pub before_rms_um: f64,
    /// Held-out RMS gap after the set on those runs, µm.
    pub after_rms_um: f64,
    /// Runs the joint shrink is measured on.
    pub held_out_runs: usize,
    /// What is left: RMS over every measured point of the gap less the
    /// set's fit, µm.
    pub left_rms_um: f64,
    /// What is left against the expected spread (noise and the
    /// simulation's uncertainty): `√(RSS/σ² / (n − k))`, 1 at the floor.
    pub left_over_floor: f64,
    /// Share of the gap's excess over the noise floor the set explains
    /// (0 … 1).
    pub explained: f64,
    /// Effects the data cannot tell apart (one of each pair kept).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub indistinct: Vec<Indistinct>,
    /// Effects tried and not kept, with why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rejected: Vec<Rejected>,
}

/// A member of a set during the search.
#[derive(Clone)]
struct Member {
    design: Design,
    /// Its features scaled by 1/σ.
    scaled: Rows,
    k: usize,
}

/// A set's joint fit.
pub(super) struct Joint {
    /// The members' scaled features side by side.
    pub(super) rows: Rows,
    pub(super) k: usize,
    pub(super) cand: lsq::Candidate,
    pub(super) sol: lsq::Solution,
    /// Column offset of each member.
    offsets: Vec<usize>,
    /// Every member is no static shape along the travel.
    pub(super) not_a_shape: bool,
}

use super::score::scale;

fn joint(gls: &Gls<'_>, members: &[&Member]) -> Joint {
    let mut rows = Rows::default();
    let mut offsets = Vec::with_capacity(members.len());
    let mut k = 0;
    for m in members {
        offsets.push(k);
        k += m.k;
    }
    for i in 0..gls.sd.len() {
        for (m, off) in members.iter().zip(&offsets) {
            for &(c, v) in m.scaled.row(i) {
                rows.push(off + c as usize, v);
            }
        }
        rows.end_row();
    }
    let cand = gls.problem.candidate(&rows, k.max(1));
    let sol = gls.problem.solve(Some(&cand), None);
    Joint {
        rows,
        k,
        cand,
        sol,
        offsets,
        not_a_shape: members.iter().all(|m| m.design.not_a_shape),
    }
}

/// What the fit leaves at every point, scaled by 1/σ (in-sample).
fn residual(gls: &Gls<'_>, j: Option<&Joint>) -> Vec<f64> {
    let p = gls.problem;
    match j {
        Some(j) => (0..p.r.len())
            .map(|i| p.r[i] - p.predict_base(i, &j.sol.c0) - lsq::predict(&j.rows, i, &j.sol.theta))
            .collect(),
        None => {
            let s = p.solve(None, None);
            (0..p.r.len())
                .map(|i| p.r[i] - p.predict_base(i, &s.c0))
                .collect()
        }
    }
}

/// The held-out residual of every point (scaled by 1/σ): each fold
/// predicted by the baseline and the set fitted on the other folds.
fn held_out(gls: &Gls<'_>, j: Option<&Joint>) -> Vec<f64> {
    let p = gls.problem;
    let mut out = vec![0.0; p.r.len()];
    for f in 0..p.folds {
        let s = p.solve(j.map(|j| &j.cand), Some(f));
        for (i, o) in out.iter_mut().enumerate() {
            if p.fold_of[i] == f {
                *o = p.r[i]
                    - p.predict_base(i, &s.c0)
                    - j.map_or(0.0, |j| lsq::predict(&j.rows, i, &s.theta));
            }
        }
    }
    out
}

/// The held-out gain of `after` over `before` (sums of squares, σ²) and its
/// standard error if the added effect predicted nothing real: with
/// `p = before − after` the change of the held-out prediction, the gain
/// `Σ(2·before·p − p²)` has, on noise of unit variance, the standard
/// deviation `2·√(Σp²)` (the per-run spread of a real gain, large where an
/// effect shows in a few runs only, is not what the test is about).
fn gain_and_se(before: &[f64], after: &[f64]) -> (f64, f64) {
    let (mut gain, mut pp) = (0.0, 0.0);
    for (b, a) in before.iter().zip(after) {
        gain += b * b - a * a;
        pp += (b - a) * (b - a);
    }
    (gain, 2.0 * pp.sqrt())
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// The fitted parameters of `design` from its coefficients `coef` with
/// covariance `cov`, each with its standard error: the parameters' Jacobian
/// by central differences at the coefficients' own standard errors (exact
/// for the linear maps of most effects), times `inflate` (≥ 1: the misfit
/// left, so that a set that does not describe everything does not claim
/// a precision it has not got). A parameter that does not move with the
/// coefficients (a chosen one) gets no standard error.
pub(super) fn fitted_with_se(
    def: &dyn Definition,
    design: &Design,
    coef: &[f64],
    cov: &DMatrix<f64>,
    inflate: f64,
) -> Vec<Param> {
    let mut params = def.fitted(design, coef);
    let k = coef.len();
    if cov.nrows() != k || k == 0 {
        return params;
    }
    let mut jac = vec![vec![0.0; k]; params.len()];
    for j in 0..k {
        let h = cov[(j, j)]
            .max(0.0)
            .sqrt()
            .max(1e-9 * coef[j].abs())
            .max(1e-12);
        let mut up = coef.to_vec();
        let mut down = coef.to_vec();
        up[j] += h;
        down[j] -= h;
        let pu = def.fitted(design, &up);
        let pd = def.fitted(design, &down);
        for (p, row) in jac.iter_mut().enumerate() {
            if let (Some(a), Some(b)) = (pu.get(p), pd.get(p)) {
                row[j] = (a.value - b.value) / (2.0 * h);
            }
        }
    }
    for (p, row) in params.iter_mut().zip(&jac) {
        if row.iter().all(|v| *v == 0.0) {
            continue;
        }
        let j = DVector::from_column_slice(row);
        let var = (j.transpose() * cov * &j)[(0, 0)];
        if var.is_finite() && var >= 0.0 {
            p.se = Some(var.sqrt() * inflate.max(1.0));
        }
    }
    params
}

/// The measurement that separates two effects the data cannot tell apart.
fn separate_by(a: EffectKind, b: EffectKind) -> String {
    use EffectKind::*;
    let pair = |x: EffectKind, y: EffectKind| (a == x && b == y) || (a == y && b == x);
    if pair(Reversal, ServoLag) {
        "runs at two or more feeds in each direction: a reversal does not change with the feed, a servo lag's direction-signed part B0 = k·f does".into()
    } else if pair(ServoLag, ThermalDrift) {
        "runs whose feed does not change with the time: repeat the calibration feed late in the campaign, or interleave the feeds".into()
    } else if pair(Reversal, ThermalDrift) {
        "runs in both directions at the same time, early and late in the campaign".into()
    } else if pair(Racking, Abbe) {
        "TX runs at several y with a second tool length, or the beam's yaw measured directly (EC at several y)".into()
    } else if pair(Sag, Abbe) {
        "TZ runs along y at two tool lengths or Z heights".into()
    } else {
        let (da, db) = (a.definition(), b.definition());
        format!(
            "runs where their forms differ: {} ({}) against {} ({})",
            da.name(),
            da.shows(),
            db.name(),
            db.shows()
        )
    }
}

/// A servo lag's drives whose feed coefficient `k` the data do not show
/// (|k| below 3 of its standard errors in the joint fit `j`, the design's
/// columns from `off`): their direction-signed part `B0` alone is a
/// reversal, which the reversal describes with fewer assumptions, so the
/// servo lag keeps only the drives that lag with the feed. The columns to
/// keep, if any is dropped.
fn bare_b0(design: &Design, j: &Joint, off: usize) -> Option<Vec<bool>> {
    let mut keep = vec![true; design.labels.len()];
    for (c, l) in design.labels.iter().enumerate() {
        let Some(d) = design.labels.iter().position(|x| *x == format!("{l} dir")) else {
            continue;
        };
        let var = j.sol.cov[(off + c, off + c)];
        let t = j.sol.theta[off + c] / var.max(0.0).sqrt().max(1e-300);
        if t.abs() < 3.0 {
            keep[c] = false;
            keep[d] = false;
        }
    }
    keep.iter().any(|k| !k).then_some(keep)
}

/// A reversal (or servo lag) `design` without the drives whose
/// direction-signed column the set's servo lag (or reversal) already has:
/// a reversal's `B` of a drive is the servo lag's `B0` of it. `None` when
/// nothing is shared.
fn without_shared_b0(design: &Design, set: &[Member]) -> Option<Design> {
    let other = match design.kind {
        EffectKind::Reversal => EffectKind::ServoLag,
        EffectKind::ServoLag => EffectKind::Reversal,
        _ => return None,
    };
    let m = set.iter().find(|m| m.design.kind == other)?;
    // A servo lag's column may stand for both X drives (`EXX1=EXX2`): it
    // shares a drive's feature when it stands for that drive (a reversal of
    // one X drive thus takes the tied direction column of both).
    let overlap = |a: &str, b: &str| components_of(a).any(|x| components_of(b).any(|y| x == y));
    let shared = |label: &str| match design.kind {
        EffectKind::Reversal => m.design.labels.iter().any(|l| {
            l.strip_suffix(" dir")
                .is_some_and(|src| overlap(src, label))
        }),
        _ => label
            .strip_suffix(" dir")
            .is_some_and(|c| m.design.labels.iter().any(|l| overlap(l, c))),
    };
    let keep: Vec<bool> = design.labels.iter().map(|l| !shared(l)).collect();
    keep.iter().any(|k| !k).then(|| restrict(design, &keep))
}

/// `design` with only the columns `keep`.
fn restrict(design: &Design, keep: &[bool]) -> Design {
    let mut map = vec![u32::MAX; keep.len()];
    let mut labels = Vec::new();
    for (c, k) in keep.iter().enumerate() {
        if *k {
            map[c] = labels.len() as u32;
            labels.push(design.labels[c].clone());
        }
    }
    let mut rows = Rows::default();
    for i in 0..design.rows.len() {
        for &(c, v) in design.rows.row(i) {
            if keep[c as usize] {
                rows.push(map[c as usize] as usize, v);
            }
        }
        rows.end_row();
    }
    Design {
        labels,
        rows,
        ..design.clone()
    }
}

/// A trial: an effect designed on what the set leaves and fitted with it.
struct Trial {
    member: Member,
    joint: Joint,
    crit: f64,
    delta: f64,
    significant: bool,
}

/// The trial of `design` joined to `set` (fitted as `fit`, objective
/// `obj`), or `None` when it adds no column the set lacks.
fn trial_of(
    design: Design,
    set: &[Member],
    fit: Option<&Joint>,
    obj: f64,
    gls: &Gls<'_>,
    ln_n: f64,
) -> Option<Trial> {
    let kind = design.kind;
    if design.labels.is_empty() {
        return None;
    }
    // A reversal's column of a drive and a servo lag's direction-signed
    // column of it are one feature: the one in the set keeps it.
    let design = match without_shared_b0(&design, set) {
        Some(d) if d.labels.is_empty() => return None,
        Some(d) => d,
        None => design,
    };
    let member = Member {
        scaled: scale(&design, gls.sd),
        k: design.labels.len(),
        design,
    };
    let mut all: Vec<&Member> = set.iter().collect();
    all.push(&member);
    let mut j = joint(gls, &all);
    let mut member = member;
    if kind == EffectKind::ServoLag {
        if let Some(keep) = bare_b0(&member.design, &j, j.k - member.k) {
            let design = restrict(&member.design, &keep);
            if design.labels.is_empty() {
                return None;
            }
            member = Member {
                scaled: scale(&design, gls.sd),
                k: design.labels.len(),
                design,
            };
            let mut all: Vec<&Member> = set.iter().collect();
            all.push(&member);
            j = joint(gls, &all);
        }
    }
    let prev_rank = fit.map_or(0, |f| f.sol.rank);
    let rank = j.sol.rank.saturating_sub(prev_rank);
    let kk = rank + member.design.nonlinear;
    let delta = obj - j.sol.objective;
    let significant = rank > 0 && delta > threshold(kk as f64, gls.df_sigma, ALPHA);
    let crit = j.sol.objective + (j.k + member.design.nonlinear) as f64 * ln_n;
    Some(Trial {
        member,
        joint: j,
        crit,
        delta,
        significant,
    })
}

/// The set attribution (see the module). `excess` is the gap's excess over
/// the noise floor (σ²); `first` every effect's design on the baseline's
/// residual (what the empty set leaves: the first step takes them as they
/// are instead of searching their non-linear parameters again). `None`
/// when no effect is kept.
pub(super) fn attribute(
    ctx: &Context<'_>,
    gls: &Gls<'_>,
    excess: f64,
    nruns: usize,
    first: Vec<Design>,
) -> Option<(EffectSet, Joint)> {
    let mut first = Some(first);
    let n = gls.sd.len();
    let ln_n = (n as f64).ln();
    let mut set: Vec<Member> = Vec::new();
    let mut fit: Option<Joint> = None;
    let mut obj = gls.rss_base;
    let mut ho = held_out(gls, None);
    let mut gains: Vec<f64> = Vec::new();
    let mut excluded: Vec<EffectKind> = Vec::new();
    let mut indistinct = Vec::new();
    let mut rejected = Vec::new();
    while set.len() < MAX_SET {
        let res = residual(gls, fit.as_ref());
        let designs: Vec<Design> = match first.take() {
            Some(d) => d,
            None => {
                let kinds: Vec<EffectKind> = EffectKind::ALL
                    .iter()
                    .filter(|k| !set.iter().any(|m| m.design.kind == **k) && !excluded.contains(k))
                    .copied()
                    .collect();
                super::score::designs_on(ctx, gls, &res, &kinds)
                    .into_iter()
                    .flatten()
                    .collect()
            }
        };
        // Each design's trial on its own thread (each alone: the same
        // trials in the same order).
        let mut trials: Vec<Trial> = crate::core::par::each(designs, |design| {
            trial_of(design, &set, fit.as_ref(), obj, gls, ln_n)
        })
        .into_iter()
        .flatten()
        .collect();
        trials.retain(|t| t.significant);
        trials.sort_by(|a, b| a.crit.total_cmp(&b.crit));
        let Some(best) = trials.first() else { break };
        let name = best.member.design.kind.name();
        let ho_new = held_out(gls, Some(&best.joint));
        let (gain, se) = gain_and_se(&ho, &ho_new);
        if gain <= GAIN_SE * se || gain <= 0.0 {
            rejected.push(Rejected {
                effect: name.into(),
                reason: format!(
                    "lowers the fitted gap by {:.1} σ² but the held-out gap by only {gain:.1} ± {se:.1} σ² (kept above {GAIN_SE}×its standard error)",
                    best.delta
                ),
            });
            break;
        }
        // The alternatives as good as it: do they add anything once it is in?
        let close: Vec<(EffectKind, f64)> = trials[1..]
            .iter()
            .filter(|t| t.crit - best.crit < INDISTINCT_CRIT)
            .map(|t| (t.member.design.kind, t.delta))
            .collect();
        let new_obj = best.joint.sol.objective;
        let new_rank = best.joint.sol.rank;
        let trial = trials.swap_remove(0);
        gains.push(100.0 * (1.0 - rms(&ho_new) / rms(&ho).max(1e-300)));
        set.push(trial.member);
        fit = Some(trial.joint);
        obj = new_obj;
        ho = ho_new;
        for (alt, _) in close {
            let res = residual(gls, fit.as_ref());
            let Some(design) = super::score::design_one(ctx, gls, &res, alt) else {
                continue;
            };
            let k = design.labels.len();
            let member = Member {
                scaled: scale(&design, gls.sd),
                design,
                k,
            };
            let mut all: Vec<&Member> = set.iter().collect();
            all.push(&member);
            let j = joint(gls, &all);
            let rank = j.sol.rank.saturating_sub(new_rank);
            let kk = rank + member.design.nonlinear;
            if rank == 0 || obj - j.sol.objective <= threshold(kk as f64, gls.df_sigma, ALPHA) {
                excluded.push(alt);
                indistinct.push(Indistinct {
                    kept: name.into(),
                    alternative: alt.name().into(),
                    separate_by: separate_by(set[set.len() - 1].design.kind, alt),
                });
            }
        }
    }
    let fit = fit?;
    // Contributions, shares and parameters from the joint fit.
    let inflate = (fit.sol.objective / (n.saturating_sub(fit.k).max(1)) as f64)
        .sqrt()
        .max(1.0);
    let mut effects: Vec<SetEffect> = Vec::with_capacity(set.len());
    let mut ss_total = 0.0;
    for ((m, off), gain) in set.iter().zip(&fit.offsets).zip(&gains) {
        let coef: Vec<f64> = (0..m.k).map(|c| fit.sol.theta[off + c]).collect();
        let cov = fit.sol.cov.view((*off, *off), (m.k, m.k)).into_owned();
        let theta = DVector::from_column_slice(&coef);
        let ss: f64 = (0..n)
            .map(|i| lsq::predict(&m.design.rows, i, &theta).powi(2))
            .sum();
        ss_total += ss;
        let def = m.design.kind.definition();
        let fitted = fitted_with_se(def, &m.design, &coef, &cov, inflate);
        // The chosen non-linear parameters first, unless the effect lists
        // them itself.
        let mut parameters: Vec<Param> = m
            .design
            .chosen
            .iter()
            .filter(|c| !fitted.iter().any(|f| f.name == c.name && f.of == c.of))
            .cloned()
            .collect();
        parameters.extend(fitted);
        effects.push(SetEffect {
            effect: def.name().into(),
            form: m.design.form.clone(),
            parameters,
            share: ss,
            rms_um: (ss / n as f64).sqrt(),
            held_out_gain_pct: *gain,
            kind: m.design.kind,
            compensation: def.compensation(ctx, &m.design, &coef),
        });
    }
    for e in &mut effects {
        e.share = if ss_total > 0.0 {
            e.share / ss_total
        } else {
            0.0
        };
    }
    effects.sort_by(|a, b| b.share.total_cmp(&a.share));
    // The joint shrink on the runs that carry the set.
    let mut run_ss = vec![(0.0, 0usize); nruns];
    for (i, o) in gls.obs.iter().enumerate() {
        let v = gls.sd[i] * lsq::predict(&fit.rows, i, &fit.sol.theta);
        run_ss[o.run].0 += v * v;
        run_ss[o.run].1 += 1;
    }
    let run_rms: Vec<f64> = run_ss
        .iter()
        .map(|(s, c)| if *c > 0 { (s / *c as f64).sqrt() } else { 0.0 })
        .collect();
    let top = run_rms.iter().copied().fold(0.0, f64::max);
    let (mut sb, mut sa, mut pts) = (0.0, 0.0, 0usize);
    let mut runs = std::collections::BTreeSet::new();
    for (i, o) in gls.obs.iter().enumerate() {
        if top > 0.0 && run_rms[o.run] >= 0.3 * top {
            runs.insert(o.run);
            let b = gls.sd[i] * gls.problem.r[i];
            let a = gls.sd[i] * ho[i];
            sb += b * b;
            sa += a * a;
            pts += 1;
        }
    }
    let p = pts.max(1) as f64;
    let (before, after) = ((sb / p).sqrt(), (sa / p).sqrt());
    let left = residual(gls, Some(&fit));
    let left_um: Vec<f64> = left.iter().zip(gls.sd).map(|(r, s)| r * s).collect();
    let set = EffectSet {
        effects,
        held_out_shrink_pct: if before > 0.0 {
            100.0 * (1.0 - after / before)
        } else {
            0.0
        },
        before_rms_um: before,
        after_rms_um: after,
        held_out_runs: runs.len(),
        left_rms_um: rms(&left_um),
        left_over_floor: (fit.sol.objective / (n.saturating_sub(fit.k).max(1)) as f64).sqrt(),
        explained: ((gls.rss_base - fit.sol.objective) / excess.max(1e-12)).clamp(0.0, 1.0),
        indistinct,
        rejected,
    };
    Some((set, fit))
}
