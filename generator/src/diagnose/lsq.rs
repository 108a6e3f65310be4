//! Generalised least squares of the gap with folds: the baseline (one
//! offset per measured component plus the nuisance coefficients of the
//! simulation's uncertainty, with their prior precision) and one effect's
//! coefficients, fitted on all points or on all but one fold of runs.
//!
//! Everything is accumulated once per fold (normal equations), so that a
//! fit that leaves a fold out costs one factorisation, whatever the number
//! of points. The effect's coefficients are solved through the Schur
//! complement of the baseline block.

use crate::effects::Rows;
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// The baseline part of the problem.
pub struct Problem {
    /// Baseline columns.
    pub m0: usize,
    /// Baseline features per point (scaled by 1/σ).
    pub rows: Rows,
    /// The gap per point (scaled by 1/σ).
    pub r: Vec<f64>,
    /// Fold of each point.
    pub fold_of: Vec<usize>,
    /// Number of folds.
    pub folds: usize,
    g: Vec<DMatrix<f64>>,
    gv: Vec<DVector<f64>>,
    rr: Vec<f64>,
    g_total: DMatrix<f64>,
    gv_total: DVector<f64>,
    rr_total: f64,
    chol_total: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
}

/// One effect's accumulations.
pub struct Candidate {
    /// Columns.
    pub k: usize,
    c: Vec<DMatrix<f64>>,
    d: Vec<DMatrix<f64>>,
    e: Vec<DVector<f64>>,
}

/// The sums of one group's indicator column against the baseline (see
/// [`Problem::group_sums`]).
#[derive(Debug, Clone, Default)]
pub struct GroupSum {
    /// Σ rows·v over the group's points, sparse (baseline column, value).
    pub b: Vec<(u32, f64)>,
    /// Σ v².
    pub d: f64,
    /// Σ v·r.
    pub e: f64,
}

/// `G⁻¹v` for a symmetric positive (semi-)definite `G`: Cholesky, else the
/// pseudo-inverse by eigenvalues (directions without information get no
/// coefficient).
fn solve_spd(g: DMatrix<f64>, v: &DVector<f64>) -> DVector<f64> {
    if let Some(ch) = g.clone().cholesky() {
        return ch.solve(v);
    }
    let g = (&g + g.transpose()) * 0.5;
    let eig = g.symmetric_eigen();
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    let mut x = DVector::<f64>::zeros(v.len());
    for (j, &ev) in eig.eigenvalues.iter().enumerate() {
        if ev > 1e-12 * top.max(1e-300) {
            let u = eig.eigenvectors.column(j);
            x += u * (u.dot(v) / ev);
        }
    }
    x
}

/// A solution.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Baseline coefficients.
    pub c0: DVector<f64>,
    /// Effect coefficients (empty for the baseline alone).
    pub theta: DVector<f64>,
    /// Objective: residual sum of squares plus the prior penalty.
    pub objective: f64,
    /// Numerical rank of the effect's columns once the baseline is
    /// projected out.
    pub rank: usize,
    /// Covariance of the effect coefficients (the pseudo-inverse of the
    /// Schur complement), in the coefficients' units squared: the rows
    /// are scaled by 1/σ, so this is the coefficients' covariance when σ
    /// is right. Empty for the baseline alone.
    pub cov: DMatrix<f64>,
}

fn add_outer(m: &mut DMatrix<f64>, row: &[(u32, f64)]) {
    for &(a, va) in row {
        for &(b, vb) in row {
            m[(a as usize, b as usize)] += va * vb;
        }
    }
}

impl Problem {
    /// Accumulate the baseline. `prior` is the prior precision of the
    /// baseline columns (added once, to the total).
    pub fn new(
        m0: usize,
        rows: Rows,
        r: Vec<f64>,
        prior: DMatrix<f64>,
        fold_of: Vec<usize>,
        folds: usize,
    ) -> Problem {
        let mut g = vec![DMatrix::<f64>::zeros(m0, m0); folds];
        let mut gv = vec![DVector::<f64>::zeros(m0); folds];
        let mut rr = vec![0.0; folds];
        for i in 0..r.len() {
            let f = fold_of[i];
            let row = rows.row(i);
            add_outer(&mut g[f], row);
            for &(a, va) in row {
                gv[f][a as usize] += va * r[i];
            }
            rr[f] += r[i] * r[i];
        }
        let mut g_total = prior;
        let mut gv_total = DVector::<f64>::zeros(m0);
        for f in 0..folds {
            g_total += &g[f];
            gv_total += &gv[f];
        }
        // A tiny ridge keeps columns without data (or collinear) harmless.
        for d in 0..m0 {
            g_total[(d, d)] += 1e-12 * (1.0 + g_total[(d, d)]);
        }
        let rr_total = rr.iter().sum();
        let chol_total = g_total.clone().cholesky();
        Problem {
            m0,
            rows,
            r,
            fold_of,
            folds,
            g,
            gv,
            rr,
            g_total,
            gv_total,
            rr_total,
            chol_total,
        }
    }

    /// Accumulate an effect's features (`rows`, scaled by 1/σ, `k` columns).
    pub fn candidate(&self, rows: &Rows, k: usize) -> Candidate {
        let mut c = vec![DMatrix::<f64>::zeros(self.m0, k); self.folds];
        let mut d = vec![DMatrix::<f64>::zeros(k, k); self.folds];
        let mut e = vec![DVector::<f64>::zeros(k); self.folds];
        for i in 0..self.r.len() {
            let fr = rows.row(i);
            if fr.is_empty() {
                continue;
            }
            let f = self.fold_of[i];
            for &(b, vb) in fr {
                let b = b as usize;
                for &(a, va) in self.rows.row(i) {
                    c[f][(a as usize, b)] += va * vb;
                }
                e[f][b] += vb * self.r[i];
            }
            add_outer(&mut d[f], fr);
        }
        Candidate { k, c, d, e }
    }

    /// Fit the baseline and, with `cand`, the effect, on every fold but
    /// `leave_out` (all points for `None`).
    pub fn solve(&self, cand: Option<&Candidate>, leave_out: Option<usize>) -> Solution {
        let mut g = self.g_total.clone();
        let mut gv = self.gv_total.clone();
        if let Some(f) = leave_out {
            g -= &self.g[f];
            gv -= &self.gv[f];
        }
        let rr = self.rr_total - leave_out.map_or(0.0, |f| self.rr[f]);
        let ch = match leave_out {
            None => self.chol_total.clone(),
            Some(_) => g.clone().cholesky(),
        };
        let lu = if ch.is_none() {
            Some(g.clone().lu())
        } else {
            None
        };
        let solve_g = |b: &DMatrix<f64>| -> DMatrix<f64> {
            match (&ch, &lu) {
                (Some(ch), _) => ch.solve(b),
                (None, Some(lu)) => lu.solve(b).unwrap_or_else(|| b * 0.0),
                (None, None) => b * 0.0,
            }
        };
        let gvm = DMatrix::from_column_slice(self.m0, 1, gv.as_slice());
        let x0 = solve_g(&gvm);
        let base_obj = rr - gv.dot(&x0.column(0));
        let Some(cand) = cand else {
            return Solution {
                c0: x0.column(0).into_owned(),
                theta: DVector::zeros(0),
                objective: base_obj,
                rank: 0,
                cov: DMatrix::zeros(0, 0),
            };
        };
        let k = cand.k;
        let sum = |parts: &[DMatrix<f64>]| -> DMatrix<f64> {
            let mut t = parts[0].clone();
            for p in &parts[1..] {
                t += p;
            }
            if let Some(f) = leave_out {
                t -= &parts[f];
            }
            t
        };
        let c = sum(&cand.c);
        let d = sum(&cand.d);
        let mut e = DVector::<f64>::zeros(k);
        for (f, ef) in cand.e.iter().enumerate() {
            if Some(f) != leave_out {
                e += ef;
            }
        }
        let gc = solve_g(&c);
        let s = &d - c.transpose() * &gc;
        let t = &e - c.transpose() * x0.column(0);
        // Pseudo-inverse of S by its eigenvalues: collinear or empty
        // columns get no coefficient.
        let s = (&s + s.transpose()) * 0.5;
        let eig = s.symmetric_eigen();
        let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        let mut theta = DVector::<f64>::zeros(k);
        let mut cov = DMatrix::<f64>::zeros(k, k);
        let mut rank = 0;
        for (j, &ev) in eig.eigenvalues.iter().enumerate() {
            if ev > 1e-9 * top.max(1e-300) && ev > 1e-12 {
                rank += 1;
                let v = eig.eigenvectors.column(j);
                theta += v * (v.dot(&t) / ev);
                cov += v * v.transpose() / ev;
            }
        }
        let delta = t.dot(&theta);
        let c0 = x0.column(0) - &gc * &theta;
        Solution {
            c0,
            theta,
            objective: base_obj - delta,
            rank,
            cov,
        }
    }

    /// The sums of an indicator design over groups of points: point `i`
    /// belongs to group `group_of(i)` (if any) with feature `v` (scaled
    /// by 1/σ like the rows). Linear in the points; each group keeps only
    /// the baseline columns its points touch.
    pub fn group_sums(
        &self,
        groups: usize,
        group_of: impl Fn(usize) -> Option<(usize, f64)>,
    ) -> Vec<GroupSum> {
        let mut out: Vec<GroupSum> = (0..groups).map(|_| GroupSum::default()).collect();
        let mut dense: Vec<BTreeMap<u32, f64>> = vec![BTreeMap::new(); groups];
        for i in 0..self.r.len() {
            let Some((g, v)) = group_of(i) else { continue };
            if v == 0.0 || !v.is_finite() {
                continue;
            }
            let s = &mut out[g];
            s.d += v * v;
            s.e += v * self.r[i];
            for &(a, va) in self.rows.row(i) {
                *dense[g].entry(a).or_insert(0.0) += va * v;
            }
        }
        for (s, m) in out.iter_mut().zip(dense) {
            s.b = m.into_iter().collect();
        }
        out
    }

    /// The fit on all points with one free coefficient per group of
    /// `groups` (an offset per run, say): the groups' coefficients are
    /// eliminated first (each is one point average), so that the cost is
    /// linear in the points and in the groups, never quadratic. Returns
    /// the objective and the number of groups that have points.
    pub fn solve_groups(&self, groups: &[GroupSum]) -> (f64, usize) {
        let mut g = self.g_total.clone();
        let mut gv = self.gv_total.clone();
        let mut rr = self.rr_total;
        let mut rank = 0;
        for s in groups.iter().filter(|s| s.d > 1e-300) {
            rank += 1;
            for &(a, va) in &s.b {
                gv[a as usize] -= va * s.e / s.d;
                for &(b, vb) in &s.b {
                    g[(a as usize, b as usize)] -= va * vb / s.d;
                }
            }
            rr -= s.e * s.e / s.d;
        }
        let x = solve_spd(g, &gv);
        (rr - gv.dot(&x), rank)
    }

    /// The fit on all points with one more column whose sums against the
    /// baseline are `c` (Σ rows·v), `d` (Σ v²) and `e` (Σ v·r): objective
    /// and rank (0 when the column is empty or within the baseline's).
    pub fn solve_column(&self, c: &DVector<f64>, d: f64, e: f64) -> (f64, usize) {
        let base = self.base();
        let gc = match &self.chol_total {
            Some(ch) => ch.solve(c),
            None => solve_spd(self.g_total.clone(), c),
        };
        let s = d - c.dot(&gc);
        let t = e - c.dot(&base.0);
        if s > 1e-12 && s > 1e-9 * d {
            (base.1 - t * t / s, 1)
        } else {
            (base.1, 0)
        }
    }

    /// The baseline alone on all points: its coefficients and objective.
    fn base(&self) -> (DVector<f64>, f64) {
        let x = match &self.chol_total {
            Some(ch) => ch.solve(&self.gv_total),
            None => solve_spd(self.g_total.clone(), &self.gv_total),
        };
        let obj = self.rr_total - self.gv_total.dot(&x);
        (x, obj)
    }

    /// Number of baseline columns.
    pub fn columns(&self) -> usize {
        self.m0
    }

    /// The baseline's prediction at point `i` (scaled by 1/σ).
    pub fn predict_base(&self, i: usize, c0: &DVector<f64>) -> f64 {
        self.rows
            .row(i)
            .iter()
            .map(|&(a, v)| v * c0[a as usize])
            .sum()
    }
}

/// The effect's prediction at point `i` (scaled like its rows).
pub fn predict(rows: &Rows, i: usize, theta: &DVector<f64>) -> f64 {
    rows.row(i)
        .iter()
        .map(|&(a, v)| v * theta[a as usize])
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schur_solution_equals_the_joint_least_squares() {
        // y = 1 + 2·x + noise-free, baseline column 1, effect column x,
        // three folds; leave-one-fold-out equals a direct fit on the rest.
        let xs: Vec<f64> = (0..12).map(|i| i as f64 * 0.5).collect();
        let ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| 1.0 + 2.0 * x + 0.01 * ((i * 7 % 5) as f64 - 2.0))
            .collect();
        let mut base = Rows::default();
        let mut eff = Rows::default();
        for x in &xs {
            base.push(0, 1.0);
            base.end_row();
            eff.push(0, *x);
            eff.end_row();
        }
        let folds: Vec<usize> = (0..12).map(|i| i % 3).collect();
        let p = Problem::new(1, base, ys.clone(), DMatrix::zeros(1, 1), folds.clone(), 3);
        let cand = p.candidate(&eff, 1);
        for leave in [None, Some(1)] {
            let s = p.solve(Some(&cand), leave);
            let pts: Vec<usize> = (0..12).filter(|&i| Some(folds[i]) != leave).collect();
            let n = pts.len() as f64;
            let (sx, sy) = pts
                .iter()
                .fold((0.0, 0.0), |(a, b), &i| (a + xs[i], b + ys[i]));
            let (mx, my) = (sx / n, sy / n);
            let sxy: f64 = pts.iter().map(|&i| (xs[i] - mx) * (ys[i] - my)).sum();
            let sxx: f64 = pts.iter().map(|&i| (xs[i] - mx).powi(2)).sum();
            let slope = sxy / sxx;
            let icpt = my - slope * mx;
            assert!((s.theta[0] - slope).abs() < 1e-9, "{leave:?}");
            assert!((s.c0[0] - icpt).abs() < 1e-9);
            let rss: f64 = pts
                .iter()
                .map(|&i| (ys[i] - icpt - slope * xs[i]).powi(2))
                .sum();
            assert!((s.objective - rss).abs() < 1e-9);
            assert_eq!(s.rank, 1);
            // The slope's variance with unit noise: 1/Σ(x − x̄)².
            assert!((s.cov[(0, 0)] - 1.0 / sxx).abs() < 1e-9 / sxx);
        }
    }

    #[test]
    fn groups_and_columns_equal_the_dense_fit() {
        // A baseline of two columns with a prior, points in 5 groups; an
        // offset per group and one column over groups 2…4 solved densely
        // and by elimination give the same objective.
        let n = 23;
        let mut base = Rows::default();
        let mut per_group = Rows::default();
        let mut tail = Rows::default();
        let group = |i: usize| i % 5;
        let mut r = Vec::new();
        for i in 0..n {
            let x = i as f64 / n as f64;
            base.push(0, 1.0 + 0.1 * x);
            base.push(1, x * x - 0.3);
            base.end_row();
            let w = 1.0 + 0.05 * (i % 3) as f64;
            per_group.push(group(i), w);
            per_group.end_row();
            if group(i) >= 2 {
                tail.push(0, w);
            }
            tail.end_row();
            r.push((i as f64 * 1.7).sin() + 0.3 * group(i) as f64);
        }
        let mut prior = DMatrix::zeros(2, 2);
        prior[(0, 0)] = 2.0;
        prior[(1, 1)] = 0.5;
        let folds: Vec<usize> = (0..n).map(|i| i % 3).collect();
        let p = Problem::new(2, base, r, prior, folds, 3);
        let dense = p.solve(Some(&p.candidate(&per_group, 5)), None);
        let sums = p.group_sums(5, |i| Some((group(i), 1.0 + 0.05 * (i % 3) as f64)));
        let (obj, rank) = p.solve_groups(&sums);
        assert!(
            (obj - dense.objective).abs() < 1e-9,
            "{obj} {}",
            dense.objective
        );
        assert_eq!(rank, 5);
        let dense = p.solve(Some(&p.candidate(&tail, 1)), None);
        let mut c = DVector::zeros(2);
        let (mut d, mut e) = (0.0, 0.0);
        for s in &sums[2..] {
            for &(j, v) in &s.b {
                c[j as usize] += v;
            }
            d += s.d;
            e += s.e;
        }
        let (obj, rank) = p.solve_column(&c, d, e);
        assert!((obj - dense.objective).abs() < 1e-9);
        assert_eq!(rank, 1);
    }
}
