//! Scoring every effect of the library against the baseline.

use super::{lsq, threshold, Gls, Quick, ALPHA};
use crate::effects::{Context, Design, EffectKind, Rows, Scorer};

/// An effect that lowers the gap significantly, with its fit.
pub(super) struct Scored {
    /// `RSS/σ² + k·ln n` (BIC with known variance): lower is better.
    pub(super) crit: f64,
    /// Share of the gap's excess over the noise floor it explains (0 … 1).
    pub(super) explained: f64,
    /// Its parameters: the rank of its columns plus its non-linear ones.
    pub(super) k: usize,
    pub(super) design: Design,
    pub(super) cand: lsq::Candidate,
    pub(super) sol: lsq::Solution,
    /// Its features scaled by 1/σ.
    pub(super) scaled: Rows,
}

/// The effects that lower the gap significantly (F test at [`ALPHA`]),
/// best (lowest criterion) first, and every effect's design on `r0`. `r0` is the baseline's residual scaled
/// by 1/σ, for choosing the effects' non-linear parameters; `excess` the
/// gap's excess over the noise floor, in units of σ².
pub(super) fn score_effects(
    ctx: &Context<'_>,
    gls: &Gls<'_>,
    r0: &[f64],
    excess: f64,
) -> (Vec<Scored>, Vec<Design>) {
    // The quick score of a trial design: how far it lowers the baseline's
    // residual on its own (in units of σ²).
    let ln_n = (gls.sd.len() as f64).ln();
    let mut scored: Vec<Scored> = Vec::new();
    let mut designs: Vec<Design> = Vec::new();
    // Each effect designed and scored on its own thread.
    let each = crate::core::par::tasks(EffectKind::ALL.len(), |i| {
        let design = design_one(ctx, gls, r0, EffectKind::ALL[i])?;
        Some((design.clone(), score_one(gls, design, ln_n, excess)))
    });
    for (design, s) in each.into_iter().flatten() {
        designs.push(design);
        scored.extend(s);
    }
    scored.sort_by(|a, b| a.crit.total_cmp(&b.crit));
    (scored, designs)
}

/// The design of each of `kinds` on the residual `r` (scaled by 1/σ), in
/// the order of `kinds`; the kinds are designed on parallel threads (each
/// alone: the same designs on one thread or many).
pub(super) fn designs_on(
    ctx: &Context<'_>,
    gls: &Gls<'_>,
    r: &[f64],
    kinds: &[EffectKind],
) -> Vec<Option<Design>> {
    crate::core::par::tasks(kinds.len(), |i| design_one(ctx, gls, r, kinds[i]))
}

/// The design of `kind` on the residual `r` (scaled by 1/σ).
pub(super) fn design_one(
    ctx: &Context<'_>,
    gls: &Gls<'_>,
    r: &[f64],
    kind: EffectKind,
) -> Option<Design> {
    let quick = Quick {
        r,
        sd: gls.sd,
        obs: gls.obs,
    };
    let def = kind.definition();
    // The forms of these kinds share much with the baseline's own columns
    // (a static scale of a drive, the calibrated drive curves, the
    // squareness): scored alone on the baseline's residual, the form whose
    // columns lie least along them wins, not the one that fits (a warm-up of
    // τ = 0.35 × the campaign lost to a straight line that way, a rigid
    // racking to a multiple of the drive difference). The full fit with the
    // baseline refitted chooses the form as the final fit will judge it.
    // (The pitch search scores its leads from sufficient statistics of the
    // gap instead.)
    let full = matches!(
        kind,
        EffectKind::ThermalDrift
            | EffectKind::Racking
            | EffectKind::Sag
            | EffectKind::Abbe
            | EffectKind::ServoLag
    );
    let d = if full {
        def.design(ctx, &mut Full { gls, quick })
    } else {
        let mut quick = quick;
        def.design(ctx, &mut quick)
    };
    d.map(Design::compact)
}

/// The drop of the objective (σ²) when a design joins the baseline, every
/// baseline column refitted with it: what [`score_one`] tests.
struct Full<'a, 'g> {
    gls: &'a Gls<'g>,
    quick: Quick<'a>,
}

impl Scorer for Full<'_, '_> {
    fn score(&mut self, d: &Design) -> f64 {
        let k = d.labels.len();
        if k == 0 || d.subset.is_some() || d.detrend {
            return self.quick.score(d);
        }
        self.gls.rss_base - joined(self.gls, d).2.objective
    }
    fn gap(&self) -> (&[f64], &[f64]) {
        self.quick.gap()
    }
}

/// The features of `design` scaled by each point's 1/σ.
pub(super) fn scale(design: &Design, sd: &[f64]) -> Rows {
    let mut scaled = Rows::default();
    for (i, &sd_i) in sd.iter().enumerate() {
        for &(c, v) in design.rows.row(i) {
            scaled.push(c as usize, v / sd_i);
        }
        scaled.end_row();
    }
    scaled
}

/// `design` fitted with the baseline: its scaled features, its candidate
/// block and the joint solution.
fn joined(gls: &Gls<'_>, design: &Design) -> (Rows, lsq::Candidate, lsq::Solution) {
    let scaled = scale(design, gls.sd);
    let cand = gls.problem.candidate(&scaled, design.labels.len());
    let sol = gls.problem.solve(Some(&cand), None);
    (scaled, cand, sol)
}

/// One effect's fit together with the baseline, if it lowers the gap
/// significantly.
fn score_one(gls: &Gls<'_>, design: Design, ln_n: f64, excess: f64) -> Option<Scored> {
    if design.labels.is_empty() {
        return None;
    }
    let (scaled, cand, sol) = joined(gls, &design);
    let delta = gls.rss_base - sol.objective;
    let kk = sol.rank + design.nonlinear;
    if sol.rank == 0 {
        return None;
    }
    let significant = delta > threshold(kk as f64, gls.df_sigma, ALPHA);
    significant.then(|| Scored {
        crit: sol.objective + kk as f64 * ln_n,
        explained: (delta / excess).min(1.0),
        k: kk,
        design,
        cand,
        sol,
        scaled,
    })
}
