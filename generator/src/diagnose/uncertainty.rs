//! The prediction's own uncertainty and the expected spread of every
//! measured point.
//!
//! The simulation is the model fitted to the calibration; each fitted curve
//! is uncertain by its coefficients' standard errors (the nuisance priors
//! of [`super::nuisance`]: `(2j + 1)σ²/n` per Legendre coefficient, σ²/m
//! per mean of a residual table). A point's simulated value sees each curve
//! through its first-order weight (1 for its own component, the lever arm
//! for an angular curve in a tool-centre run, the position for
//! squareness), so its prediction variance is `Σ_j (row_j)² / prior_j`, in
//! units of the point's σ². The expected spread of the point is then
//! `σ·√(1 + u²)`. A gap within that spread is no evidence of an effect:
//! the calibration itself cannot predict the machine any closer.

use super::threshold;
use crate::core::components::{Component, Kind};
use crate::effects::Rows;
use nalgebra::DMatrix;
use serde::Serialize;

/// The prediction's variance at every point, in units of its σ², in all
/// and from the angular curves (and squareness) alone.
pub(super) struct Spread {
    /// `u²` per point.
    pub(super) u2: Vec<f64>,
    /// The part of `u²` from angular and squareness curves.
    pub(super) u2_angular: Vec<f64>,
}

/// The prediction's variance per point from the nuisance `rows` (scaled by
/// 1/σ) and their diagonal prior precision `prior` (1/σ²); `columns` names
/// each column's component. A column without prior (free) adds nothing:
/// it is no uncertainty of the calibration.
pub(super) fn spread(rows: &Rows, prior: &DMatrix<f64>, columns: &[Option<Component>]) -> Spread {
    let angular: Vec<bool> = columns
        .iter()
        .map(|c| c.is_some_and(|c| matches!(c.kind(), Kind::Angular | Kind::Squareness)))
        .collect();
    let mut u2 = Vec::with_capacity(rows.len());
    let mut u2a = Vec::with_capacity(rows.len());
    for i in 0..rows.len() {
        let (mut all, mut ang) = (0.0, 0.0);
        for &(j, v) in rows.row(i) {
            let j = j as usize;
            let p = prior[(j, j)];
            if p > 0.0 {
                all += v * v / p;
                if angular.get(j).copied().unwrap_or(false) {
                    ang += v * v / p;
                }
            }
        }
        u2.push(all);
        u2a.push(ang);
    }
    Spread {
        u2,
        u2_angular: u2a,
    }
}

/// The prediction's uncertainty in the report (extension
/// `prediction_uncertainty`).
#[derive(Debug, Clone, Serialize)]
pub struct PredictionUncertainty {
    /// RMS over the measured points of the prediction's standard
    /// deviation, µm (or µrad).
    pub rms_um: f64,
    /// Its largest value, µm.
    pub max_um: f64,
    /// RMS of every point's expected spread `σ·√(1 + u²)`, µm.
    pub expected_spread_rms_um: f64,
    /// Share of the prediction's variance from the angular curves and
    /// squareness (times their lever arms), 0 … 1.
    pub angular_share: f64,
}

impl Spread {
    /// The summary for the report; `sd` is each point's σ.
    pub(super) fn summary(&self, sd: &[f64]) -> PredictionUncertainty {
        let n = sd.len().max(1) as f64;
        let (mut s2, mut mx, mut e2, mut all, mut ang) = (0.0, 0.0f64, 0.0, 0.0, 0.0);
        for ((u2, a2), s) in self.u2.iter().zip(&self.u2_angular).zip(sd) {
            let v = s * s * u2;
            s2 += v;
            mx = mx.max(v.sqrt());
            e2 += s * s * (1.0 + u2);
            all += u2;
            ang += a2;
        }
        PredictionUncertainty {
            rms_um: (s2 / n).sqrt(),
            max_um: mx,
            expected_spread_rms_um: (e2 / n).sqrt(),
            angular_share: if all > 0.0 { ang / all } else { 0.0 },
        }
    }

    /// Whether the gap `r` (scaled by 1/σ) on the points `on` (those where
    /// the explanation the verdict judges shows) is within their expected
    /// spread: `Σ r²/(1 + u²)` at the χ² floor (F test at `alpha` with σ
    /// on `df_sigma` degrees of freedom), while against the noise alone it
    /// is not. Then the factor N by which the calibration's uncertainty
    /// would have to shrink for the excess to stand out of it
    /// (`N = √(Σu² / excess)`, at least 2).
    pub(super) fn within(&self, r: &[f64], on: &[bool], df_sigma: f64, alpha: f64) -> Option<f64> {
        let n = on.iter().filter(|b| **b).count() as f64;
        if n < 1.0 {
            return None;
        }
        let (mut chi_noise, mut chi_spread, mut u_sum) = (0.0, 0.0, 0.0);
        for ((ri, u2), _) in r.iter().zip(&self.u2).zip(on).filter(|(_, o)| **o) {
            chi_noise += ri * ri;
            chi_spread += ri * ri / (1.0 + u2);
            u_sum += u2;
        }
        let floor = threshold(n, df_sigma, alpha);
        (chi_spread <= floor && chi_noise > floor).then(|| {
            let excess = (chi_noise - n).max(1.0);
            (u_sum / excess).sqrt().ceil().max(2.0)
        })
    }
}

/// The points of the runs that carry a fitted explanation: where its
/// prediction (`rows` · `theta`) has a run RMS of at least 30 % of the
/// largest run's.
pub(super) fn carrying(
    rows: &Rows,
    theta: &nalgebra::DVector<f64>,
    run_of: impl Fn(usize) -> usize,
    nruns: usize,
) -> Vec<bool> {
    let mut ss = vec![(0.0, 0usize); nruns];
    for i in 0..rows.len() {
        let v = super::lsq::predict(rows, i, theta);
        let r = run_of(i);
        ss[r].0 += v * v;
        ss[r].1 += 1;
    }
    let rms: Vec<f64> = ss
        .iter()
        .map(|(s, c)| if *c > 0 { (s / *c as f64).sqrt() } else { 0.0 })
        .collect();
    let top = rms.iter().copied().fold(0.0, f64::max);
    (0..rows.len())
        .map(|i| top > 0.0 && rms[run_of(i)] >= 0.3 * top)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spread_of(u2: Vec<f64>) -> Spread {
        Spread {
            u2_angular: u2.clone(),
            u2,
        }
    }

    #[test]
    fn prediction_variance_is_the_sum_over_priors() {
        // Two columns, prior precision 4 and 1 (variance 1/4 and 1); a point
        // with features 2 and 1: u² = 4/4 + 1/1 = 2; a free column adds 0.
        let mut rows = Rows::default();
        rows.push(0, 2.0);
        rows.push(1, 1.0);
        rows.push(2, 5.0);
        rows.end_row();
        let mut prior = DMatrix::zeros(3, 3);
        prior[(0, 0)] = 4.0;
        prior[(1, 1)] = 1.0;
        let cols = [Some(Component::EAX), Some(Component::EXX1), None];
        let s = spread(&rows, &prior, &cols);
        assert!((s.u2[0] - 2.0).abs() < 1e-12);
        assert!((s.u2_angular[0] - 1.0).abs() < 1e-12);
        let sum = s.summary(&[0.5]);
        assert!((sum.rms_um - 0.5 * 2f64.sqrt()).abs() < 1e-12);
        assert!((sum.expected_spread_rms_um - 0.5 * 3f64.sqrt()).abs() < 1e-12);
        assert!((sum.angular_share - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_gap_at_the_expected_spread_is_within_it() {
        // 400 points with u² = 3: a gap of RMS 2σ is 4σ² per point against
        // the noise (far above the floor) but 1 against the spread.
        let n = 400;
        let r: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 2.0 } else { -2.0 })
            .collect();
        let s = spread_of(vec![3.0; n]);
        let all = vec![true; n];
        let f = s.within(&r, &all, 1e6, 0.001).expect("within");
        // Σu² = 1200, excess = 1600 − 400: N = √1 → at least 2.
        assert_eq!(f, 2.0);
        // The same gap with a small prediction uncertainty stands out.
        assert!(spread_of(vec![0.1; n])
            .within(&r, &all, 1e6, 0.001)
            .is_none());
        // Only the points where the explanation shows count: a large gap
        // on points of small uncertainty is not within it.
        let mut u2 = vec![3.0; n];
        u2[..100].iter_mut().for_each(|u| *u = 0.0);
        let on: Vec<bool> = (0..n).map(|i| i < 100).collect();
        assert!(spread_of(u2).within(&r, &on, 1e6, 0.001).is_none());
        // A gap at the noise floor is not "within the calibration's
        // uncertainty": nothing to explain there.
        let quiet: Vec<f64> = (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert!(s.within(&quiet, &all, 1e6, 0.001).is_none());
    }
}
