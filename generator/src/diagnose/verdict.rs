//! The verdict of the diagnosis, its rules in one place: `none` (at the
//! noise floor, or within the calibration's own uncertainty), the
//! `unexplained` verdicts on the top effect or the accepted set, and the
//! scored effects as causes — each with its evidence in words.

use super::baseline::Shape;
use super::free::{datum_explains, free_beats, static_shape_beyond, Free};
use super::lsq;
use super::score::Scored;
use super::set::{fitted_with_se, EffectSet, Joint};
use super::uncertainty::PredictionUncertainty;
use super::{correlation, threshold, After, Cause, Gap, Gls, ALPHA, MIN_SHRINK_PCT};
use crate::core::components::Component;
use crate::effects::{Design, EffectKind, Param, Rows};
use crate::input::Point;
use std::collections::BTreeMap;

const NONE_REMEDY: &str = "nothing: the model predicts the machine to within the noise floor";
const LACK_OF_FIT_REMEDY: &str = "nothing in the machine: the gap is the calibration polynomials' own lack of fit, which a compensation built from them keeps as well; allow a higher order (`fit.max_order`) or calibrate at more positions";
const UNEXPLAINED_REMEDY: &str = "look at the `where` cells and the plot: a set-up or datum change, a collision or a loose scale show as steps or offsets the library does not model";

/// An `unexplained` cause with its score and evidence.
fn unexplained(score: f64, evidence: String) -> Cause {
    Cause {
        effect: "unexplained".into(),
        score,
        evidence,
        remedy: UNEXPLAINED_REMEDY.into(),
        parameters: Vec::new(),
        form: String::new(),
        kind: None,
    }
}

/// The `none` cause: the gap is at the noise floor σ (`sigma`, µm), with
/// the calibration's residual shapes (`shapes`) in the simulation if any
/// lack fit; `r_poly` is the gap of the polynomials alone.
pub(super) fn none(
    shapes: &BTreeMap<Component, Shape>,
    r_poly: &[f64],
    gap: &Gap,
    sigma: f64,
) -> Cause {
    let rms = gap.rms_um;
    let n = gap.points;
    let lacking: Vec<(&Component, &Shape)> = shapes
        .iter()
        .filter(|(_, s)| s.lack_of_fit.significant)
        .collect();
    let (evidence, remedy) = if lacking.is_empty() {
        (
            format!(
                "the gap (RMS {rms:.3} µm over {n} points) is at the noise floor: σ = {sigma:.3} µm of measurement noise plus the calibration fits' own uncertainty (χ² test at 0.1 %), and no effect of the library lowers it significantly"
            ),
            NONE_REMEDY,
        )
    } else {
        let rms_poly = (r_poly.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
        let names: Vec<String> = lacking
            .iter()
            .map(|(c, s)| {
                format!(
                    "{c} (residual RMS {:.3} {}, F = {:.1}, p = {:.1e})",
                    s.lack_of_fit.residual_rms,
                    c.unit(),
                    s.lack_of_fit.statistic,
                    s.lack_of_fit.p
                )
            })
            .collect();
        (
            format!(
                "the gap is the calibration's own lack of fit: the polynomials of {} do not follow their data, and the real runs repeat that residual (gap RMS {rms_poly:.3} µm with the polynomials alone); with the calibration's residual shape in the simulation the gap (RMS {rms:.3} µm over {n} points) is at the noise floor σ = {sigma:.3} µm, and no effect of the library lowers it significantly",
                names.join(", ")
            ),
            LACK_OF_FIT_REMEDY,
        )
    };
    Cause {
        effect: "none".into(),
        score: 1.0,
        evidence,
        remedy: remedy.into(),
        parameters: Vec::new(),
        form: String::new(),
        kind: None,
    }
}

/// The `none` cause when the gap is above the noise floor σ (`sigma`, µm)
/// but within the expected spread of the points: the calibration's own
/// uncertainty (`spread`) would have to be `finer`× smaller to tell.
pub(super) fn within_uncertainty(
    gap: &Gap,
    sigma: f64,
    spread: &PredictionUncertainty,
    finer: f64,
) -> Cause {
    let what = if spread.angular_share >= 0.5 {
        "the angles"
    } else {
        "the calibration curves"
    };
    Cause {
        effect: "none".into(),
        score: 1.0,
        evidence: format!(
            "within the calibration's uncertainty: the gap (RMS {:.3} µm over {} points) is above the noise floor σ = {sigma:.3} µm but within the expected spread of the points (RMS {:.3} µm: the prediction's own uncertainty, RMS {:.3} µm, {:.0} % of it from the angular curves times their lever arms); {what} would have to be measured {finer:.0}× finer to tell",
            gap.rms_um,
            gap.points,
            spread.expected_spread_rms_um,
            spread.rms_um,
            100.0 * spread.angular_share
        ),
        remedy: format!(
            "nothing in the machine can be told from these data: calibrate {what} with {finer:.0}× less uncertainty (finer steps, more passes: {:.0}× the values, or a quieter set-up) before looking for an effect",
            finer * finer
        ),
        parameters: Vec::new(),
        form: String::new(),
        kind: None,
    }
}

/// The `unexplained` cause when the gap is above the noise floor σ
/// (`sigma`, µm) but no effect lowers it significantly; `rms` is the gap's
/// RMS, µm.
pub(super) fn no_effect(gls: &Gls<'_>, rms: f64, sigma: f64) -> Cause {
    let offsets_only = datum_explains(gls.problem, gls.obs, gls.sd, gls.df_sigma);
    unexplained(
        1.0,
        if offsets_only {
            format!(
                "the gap (RMS {rms:.3} µm) is a constant offset per component (a datum or set-up difference), which no effect of the library describes"
            )
        } else {
            format!(
                "the gap (RMS {rms:.3} µm) is above the noise floor σ = {sigma:.3} µm, and no effect of the library lowers it significantly"
            )
        },
    )
}

/// What the verdict judges: the top effect alone, or the accepted set of
/// two or more effects jointly.
pub(super) struct Judged<'a> {
    /// Name(s) in words.
    pub(super) name: String,
    /// Share of the gap's excess over the noise floor explained.
    pub(super) explained: f64,
    /// Its joint fit with the baseline.
    pub(super) sol: &'a lsq::Solution,
    /// Its features scaled by 1/σ.
    pub(super) scaled: &'a Rows,
    /// Its parameters.
    pub(super) k: usize,
    /// Its columns.
    pub(super) columns: usize,
    /// Every effect in it is no static shape.
    pub(super) not_a_shape: bool,
    /// Held-out shrink, %, and the runs it is measured on.
    pub(super) shrink_pct: f64,
    pub(super) held_out_runs: usize,
}

impl<'a> Judged<'a> {
    /// The top effect alone.
    pub(super) fn top(best: &'a Scored, after: &After) -> Judged<'a> {
        Judged {
            name: best.design.kind.name().into(),
            explained: best.explained,
            sol: &best.sol,
            scaled: &best.scaled,
            k: best.k,
            columns: best.design.labels.len(),
            not_a_shape: best.design.not_a_shape,
            shrink_pct: after.shrink_pct,
            held_out_runs: after.held_out_runs,
        }
    }
    /// The accepted set (of two or more effects).
    pub(super) fn set(s: &EffectSet, j: &'a Joint) -> Judged<'a> {
        let names: Vec<&str> = s.effects.iter().map(|e| e.effect.as_str()).collect();
        Judged {
            name: format!("the set {}", names.join(" + ")),
            explained: s.explained,
            sol: &j.sol,
            scaled: &j.rows,
            k: j.k,
            columns: j.k,
            not_a_shape: j.not_a_shape,
            shrink_pct: s.held_out_shrink_pct,
            held_out_runs: s.held_out_runs,
        }
    }
}

/// The `unexplained` verdict on what explains the gap best (the top effect
/// or the accepted set, `best`), if any: it leaves too much of the gap, a
/// free description beats it, or it does not predict held-out runs.
pub(super) fn top_verdict(
    gls: &Gls<'_>,
    free: &Free,
    best: &Judged<'_>,
    after: &After,
) -> Option<Cause> {
    let n = gls.obs.len();
    let remaining_ok = best.explained >= 0.65
        || best.sol.objective <= threshold((n - best.k.min(n - 1)) as f64, gls.df_sigma, ALPHA);
    let (scheme, folds) = (&after.scheme, after.folds);
    let evidence = if !remaining_ok {
        format!(
            "the best explanation ({}) explains only {:.0} % of the gap above the noise floor; {:.1}× the expected spread remains",
            best.name,
            100.0 * best.explained,
            (best.sol.objective / n as f64).sqrt()
        )
    } else if let Some(what) = beaten_by(gls, free, best) {
        format!(
            "the gap is better described by {} than by any effect of the library (the best, {}, explains {:.0} % of the gap above the noise floor): a change the library does not model",
            what.join(", "),
            best.name,
            100.0 * best.explained
        )
    } else if best.held_out_runs > 0 && best.shrink_pct < MIN_SHRINK_PCT {
        format!(
            "the best explanation ({}) fits the gap but does not predict runs it was not fitted on: held-out shrink {:.0} % ({scheme}, {folds} folds)",
            best.name,
            best.shrink_pct
        )
    } else {
        return None;
    };
    Some(unexplained(1.0 - best.explained, evidence))
}

/// The free descriptions that describe the gap better than `best`, or a
/// static shape beyond it when it is no shape.
fn beaten_by(gls: &Gls<'_>, free: &Free, best: &Judged<'_>) -> Option<Vec<String>> {
    free_beats(
        free,
        best.sol,
        best.scaled,
        gls.obs,
        gls.rss_base,
        gls.df_sigma,
    )
    .or_else(|| {
        best.not_a_shape
            .then(|| {
                static_shape_beyond(
                    gls.problem,
                    free,
                    best.sol,
                    best.scaled,
                    best.columns,
                    gls.obs,
                    gls.rss_base,
                    gls.df_sigma,
                )
            })
            .flatten()
    })
}

/// A cause per scored effect, in their order, with a warning where feed
/// and time of the points (`pts`) vary together and servo lag and thermal
/// drift may be confounded.
pub(super) fn effect_causes(scored: &[Scored], pts: &[&Point]) -> Vec<Cause> {
    // Confounding of feed and time.
    let corr = {
        let (f, t): (Vec<f64>, Vec<f64>) = pts.iter().map(|p| (p.feed_mm_min, p.time_s)).unzip();
        correlation(&f, &t)
    };
    let pair = [EffectKind::ServoLag, EffectKind::ThermalDrift];
    let mut out = Vec::with_capacity(scored.len());
    for s in scored {
        let d = s.design.kind.definition();
        let coef: Vec<f64> = s.sol.theta.iter().copied().collect();
        let n = pts.len();
        let inflate = (s.sol.objective / n.saturating_sub(s.k).max(1) as f64)
            .sqrt()
            .max(1.0);
        let params = fitted_with_se(d, &s.design, &coef, &s.sol.cov, inflate);
        let mut evidence = evidence_text(d, &s.design, &params);
        let other_close = scored.iter().any(|o| {
            pair.contains(&o.design.kind)
                && o.design.kind != s.design.kind
                && (o.crit - s.crit).abs() < 10.0
        });
        if pair.contains(&s.design.kind) && corr.abs() > 0.9 {
            evidence = if other_close {
                format!(
                    "feed and time vary together in these runs (correlation {corr:.2}): the data cannot separate servo_lag from thermal_drift; {evidence}"
                )
            } else {
                format!(
                    "feed and time vary together in these runs (correlation {corr:.2}); servo_lag and thermal_drift are told apart only by the direction flip and the position dependence of the gap; {evidence}"
                )
            };
        }
        out.push(Cause {
            effect: d.name().into(),
            score: s.explained,
            evidence,
            remedy: d.remedy().into(),
            parameters: params,
            form: s.design.form.clone(),
            kind: Some(s.design.kind),
        });
    }
    out
}

/// The evidence text of an effect: what it is, its form and its fitted
/// parameters (largest first, at most six).
fn evidence_text(d: &dyn crate::effects::Definition, design: &Design, params: &[Param]) -> String {
    let mut shown: Vec<&Param> = params.iter().filter(|p| p.of.is_some()).collect();
    shown.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
    shown.truncate(6);
    let mut list: Vec<String> = params
        .iter()
        .filter(|p| p.of.is_none())
        .map(|p| p.to_string())
        .collect();
    list.extend(shown.iter().map(|p| p.to_string()));
    let form = if design.form.is_empty() {
        String::new()
    } else {
        format!(", {}", design.form)
    };
    format!("{} ({}{form}): {}", d.what(), d.shows(), list.join(", "))
}
