//! The quick score of a design against one residual: how far the design
//! alone lowers it (a search's criterion, without the full fit).

use super::{Design, Obs, Scorer};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// The quick score ([`quick_score`]) against one residual.
pub(crate) struct Quick<'a> {
    /// The residual, scaled by 1/σ.
    pub(crate) r: &'a [f64],
    /// σ of each point.
    pub(crate) sd: &'a [f64],
    /// The observations.
    pub(crate) obs: &'a [Obs],
}

impl Scorer for Quick<'_> {
    fn score(&mut self, d: &Design) -> f64 {
        quick_score(d, self.r, self.sd, self.obs)
    }
    fn gap(&self) -> (&[f64], &[f64]) {
        (self.r, self.sd)
    }
}

/// `bᵀ(FᵀF)⁺b` with `b = Fᵀr0`: how far design `d` alone lowers the
/// baseline's residual `r0` (scaled by 1/σ), in units of σ². With
/// `d.detrend`, a quadratic along each run is taken out of features and
/// residual first (`FᵀF − FᵀB(BᵀB)⁻¹BᵀF` per run, likewise for `b`).
fn quick_score(d: &Design, r0: &[f64], sd: &[f64], obs: &[Obs]) -> f64 {
    let k = d.labels.len();
    if k == 0 {
        return 0.0;
    }
    let mut a = DMatrix::<f64>::zeros(k, k);
    let mut b = DVector::<f64>::zeros(k);
    // Per run: FᵀB, BᵀB and Bᵀr (B: 1, u, u² over the run's positions).
    struct Run {
        fb: DMatrix<f64>,
        bb: nalgebra::Matrix3<f64>,
        br: nalgebra::Vector3<f64>,
    }
    let mut runs: BTreeMap<usize, Run> = BTreeMap::new();
    let mut range: BTreeMap<usize, (f64, f64)> = BTreeMap::new();
    if d.detrend {
        for row_k in 0..d.rows.len() {
            let i = d.subset.as_ref().map_or(row_k, |s| s[row_k]);
            if d.rows.row(row_k).is_empty() {
                continue;
            }
            let x = obs[i].own_pos_mm();
            let e = range.entry(obs[i].run).or_insert((x, x));
            e.0 = e.0.min(x);
            e.1 = e.1.max(x);
        }
    }
    for row_k in 0..d.rows.len() {
        let i = d.subset.as_ref().map_or(row_k, |s| s[row_k]);
        let ri = r0[i];
        let row = d.rows.row(row_k);
        if row.is_empty() {
            continue;
        }
        for &(p, vp) in row {
            let vp = vp / sd[i];
            b[p as usize] += vp * ri;
            for &(q, vq) in row {
                a[(p as usize, q as usize)] += vp * vq / sd[i];
            }
        }
        if d.detrend {
            let (lo, hi) = range[&obs[i].run];
            let u = if hi > lo {
                2.0 * (obs[i].own_pos_mm() - lo) / (hi - lo) - 1.0
            } else {
                0.0
            };
            let basis = nalgebra::Vector3::new(1.0, u, u * u) / sd[i];
            let run = runs.entry(obs[i].run).or_insert_with(|| Run {
                fb: DMatrix::zeros(k, 3),
                bb: nalgebra::Matrix3::zeros(),
                br: nalgebra::Vector3::zeros(),
            });
            run.bb += basis * basis.transpose();
            run.br += basis * ri;
            for &(p, vp) in row {
                for c in 0..3 {
                    run.fb[(p as usize, c)] += vp / sd[i] * basis[c];
                }
            }
        }
    }
    if d.detrend {
        for run in runs.values() {
            let inv = run
                .bb
                .try_inverse()
                .unwrap_or_else(nalgebra::Matrix3::zeros);
            let fb = &run.fb;
            let fbg = fb * DMatrix::from_column_slice(3, 3, inv.as_slice());
            a -= &fbg * fb.transpose();
            let brv = DVector::from_column_slice(run.br.as_slice());
            b -= &fbg * brv;
        }
    }
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut s = 0.0;
    for (j, &ev) in eig.eigenvalues.iter().enumerate() {
        if ev > 1e-9 * top && ev > 0.0 {
            let v = eig.eigenvectors.column(j).dot(&b);
            s += v * v / ev;
        }
    }
    s
}
