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
        let mut rank = 0;
        for (j, &ev) in eig.eigenvalues.iter().enumerate() {
            if ev > 1e-9 * top.max(1e-300) && ev > 1e-12 {
                rank += 1;
                let v = eig.eigenvectors.column(j);
                theta += v * (v.dot(&t) / ev);
            }
        }
        let delta = t.dot(&theta);
        let c0 = x0.column(0) - &gc * &theta;
        Solution {
            c0,
            theta,
            objective: base_obj - delta,
            rank,
        }
    }

    /// `G⁻¹·b` of the normal matrix over all points (Cholesky, else LU,
    /// else zero: as [`Problem::solve`]).
    fn solve_total(&self, b: &DVector<f64>) -> DVector<f64> {
        match &self.chol_total {
            Some(ch) => ch.solve(b),
            None => self
                .g_total
                .clone()
                .lu()
                .solve(b)
                .unwrap_or_else(|| b * 0.0),
        }
    }

    /// [`Problem::solve`] on all points with a one-column candidate given by
    /// its sums over all points — `c = Σ bᵢ·aᵢ` over the baseline columns,
    /// `d = Σ bᵢ²`, `e = Σ bᵢ·rᵢ` (`bᵢ` the column, scaled like the rows):
    /// `(objective, rank)`, in `O(m0²)` with
    /// no candidate matrices (a datum change searched over thousands of
    /// run starts); `x0` and `base_obj` are [`Problem::base_solution`].
    pub fn solve_column_with(
        &self,
        x0: &DVector<f64>,
        base_obj: f64,
        c: &DVector<f64>,
        d: f64,
        e: f64,
    ) -> (f64, usize) {
        let gc = self.solve_total(c);
        let s = d - c.dot(&gc);
        let t = e - c.dot(x0);
        // The rank rule of `solve` for one column: its eigenvalue is `s`.
        if s > 1e-12 {
            (base_obj - t * t / s, 1)
        } else {
            (base_obj, 0)
        }
    }

    /// The baseline's solution on all points and its objective.
    pub fn base_solution(&self) -> (DVector<f64>, f64) {
        let x0 = self.solve_total(&self.gv_total);
        let obj = self.rr_total - self.gv_total.dot(&x0);
        (x0, obj)
    }

    /// [`Problem::solve`] on all points with one offset per group as the
    /// candidate (column `group[i]` is `w[i]` at point `i`, no column for
    /// `None`): `(objective, rank)`. The offsets are profiled out instead of
    /// solved for: for fixed baseline coefficients each group's offset is
    /// its weighted mean residual, which leaves the normal matrix `G −
    /// Σ_g u_g·u_gᵀ/W_g` (`u_g = Σ wᵢ·aᵢ`, `W_g = Σ wᵢ²` over the group) of
    /// the baseline's size. Memory and time are linear in the points and
    /// independent of the number of groups (the candidate matrices of
    /// `solve` are groups × groups per fold: 26 GB for 18 000 runs).
    /// The rank of the offsets beyond the baseline is `groups − (m0 −
    /// rank(G'))` (the ranks of the two Schur complements of one matrix).
    pub fn solve_group_offsets(&self, group: &[Option<usize>], w: &[f64]) -> (f64, usize) {
        let m0 = self.m0;
        let mut order: Vec<usize> = (0..group.len()).filter(|&i| group[i].is_some()).collect();
        order.sort_by_key(|&i| group[i]);
        let mut g = self.g_total.clone();
        let mut gv = self.gv_total.clone();
        let mut rr = self.rr_total;
        let mut groups = 0usize;
        let mut start = 0;
        while start < order.len() {
            let id = group[order[start]];
            let mut end = start;
            let mut u = DVector::<f64>::zeros(m0);
            let (mut ww, mut q) = (0.0, 0.0);
            while end < order.len() && group[order[end]] == id {
                let i = order[end];
                let wi = w[i];
                for &(a, va) in self.rows.row(i) {
                    u[a as usize] += va * wi;
                }
                ww += wi * wi;
                q += wi * self.r[i];
                end += 1;
            }
            start = end;
            if ww.is_nan() || ww <= 0.0 {
                continue;
            }
            groups += 1;
            g.ger(-1.0 / ww, &u, &u, 1.0);
            gv.axpy(-q / ww, &u, 1.0);
            rr -= q * q / ww;
        }
        let g = (&g + g.transpose()) * 0.5;
        let eig = g.symmetric_eigen();
        let scale = (0..m0).map(|d| self.g_total[(d, d)]).fold(0.0, f64::max);
        let mut rank_g = 0;
        let mut fitted = 0.0;
        for (j, &ev) in eig.eigenvalues.iter().enumerate() {
            if ev > 1e-9 * scale.max(1e-300) && ev > 1e-12 {
                rank_g += 1;
                let v = eig.eigenvectors.column(j);
                fitted += v.dot(&gv).powi(2) / ev;
            }
        }
        ((rr - fitted), (groups + rank_g).saturating_sub(m0))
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

    /// A baseline of two columns (an offset, a slope with a prior) and
    /// points in `groups` groups with uneven weights.
    fn grouped(groups: usize) -> (Problem, Vec<Option<usize>>, Vec<f64>) {
        let n = 40;
        let mut base = Rows::default();
        let mut r = Vec::new();
        let mut group = Vec::new();
        let mut w = Vec::new();
        for i in 0..n {
            let x = i as f64 * 0.25;
            let wi = 1.0 + (i % 3) as f64 * 0.5;
            base.push(0, wi);
            base.push(1, wi * x);
            base.end_row();
            r.push(wi * (0.3 + 0.1 * x + ((i * 7 % 11) as f64 - 5.0) * 0.05 + (i % groups) as f64));
            // Point 5 in no group.
            group.push((i != 5).then_some(i % groups));
            w.push(wi);
        }
        let mut prior = DMatrix::zeros(2, 2);
        prior[(1, 1)] = 0.7;
        let folds: Vec<usize> = (0..n).map(|i| i % 4).collect();
        (Problem::new(2, base, r, prior, folds, 4), group, w)
    }

    #[test]
    fn group_offsets_equal_the_dense_candidate() {
        for groups in [1, 3, 7] {
            for all in [false, true] {
                let (p, mut group, w) = grouped(groups);
                if all {
                    group[5] = Some(5 % groups);
                }
                let mut rows = Rows::default();
                for (g, wi) in group.iter().zip(&w) {
                    if let Some(g) = g {
                        rows.push(*g, *wi);
                    }
                    rows.end_row();
                }
                let dense = p.solve(Some(&p.candidate(&rows, groups)), None);
                let (obj, rank) = p.solve_group_offsets(&group, &w);
                assert!(
                    (obj - dense.objective).abs() < 1e-6,
                    "{groups} {all}: {obj} vs {}",
                    dense.objective
                );
                // One column equal to the baseline's: its Schur complement
                // is the ridge (1e-12 relative), which the dense rule, with
                // nothing to compare it to, counts as rank 1.
                if groups > 1 || !all {
                    assert_eq!(rank, dense.rank, "{groups} {all}");
                }
                // With every point in a group the baseline's offset column
                // lies in the groups' span; point 5 outside takes it out.
                assert_eq!(rank, if all { groups - 1 } else { groups });
            }
        }
    }

    #[test]
    fn one_column_from_its_sums_equals_the_dense_candidate() {
        let (p, group, w) = grouped(3);
        let col: Vec<(usize, f64)> = (0..group.len())
            .filter(|&i| group[i] == Some(2))
            .map(|i| (i, w[i]))
            .collect();
        let mut rows = Rows::default();
        let mut next = col.iter().peekable();
        for i in 0..group.len() {
            if let Some(&&(j, v)) = next.peek() {
                if j == i {
                    rows.push(0, v);
                    next.next();
                }
            }
            rows.end_row();
        }
        let dense = p.solve(Some(&p.candidate(&rows, 1)), None);
        let mut c = DVector::<f64>::zeros(p.m0);
        let (mut d, mut e) = (0.0, 0.0);
        for &(i, b) in &col {
            for &(a, va) in p.rows.row(i) {
                c[a as usize] += va * b;
            }
            d += b * b;
            e += b * p.r[i];
        }
        let (x0, base_obj) = p.base_solution();
        let (obj, rank) = p.solve_column_with(&x0, base_obj, &c, d, e);
        assert!(
            (obj - dense.objective).abs() < 1e-9,
            "{obj} vs {}",
            dense.objective
        );
        assert_eq!(rank, dense.rank);
        assert_eq!(rank, 1);
    }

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
        }
    }
}
