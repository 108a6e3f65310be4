//! Screening a measured profile for faulty readings: a value far from
//! what the other positions say (a slipped laser beam, a typo, a unit
//! mix-up) is not a geometric error, and a fit that took it in would plan a
//! different compensation without a word — the F-test can even drop every
//! term for it.
//!
//! Each position is judged by a fit that does not contain it, so that the
//! reading cannot bend the curve that judges it: the studentized deleted
//! residual (leave-one-out). For the least-squares polynomial of order `p`
//! through all `n` positions, with residual `eᵢ` and leverage `hᵢᵢ` at
//! position `i`, the same fit without position `i` predicts `yᵢ − dᵢ`
//! there, `dᵢ = eᵢ/(1 − hᵢᵢ)`, with the standard error `seᵢ =
//! s₍ᵢ₎/√(1 − hᵢᵢ)`, where `s₍ᵢ₎² = (SSE − eᵢ²/(1 − hᵢᵢ))/(n − p − 2)` is
//! the residual mean square of the fit without it. These identities are
//! exact, so every position gets its own leave-one-out fit in `O(n·p)`
//! (`n` refits would be `O(n²·p)`). A position is an outlier when
//! `|dᵢ| > OUTLIER_FACTOR·seᵢ + OUTLIER_FLOOR`.
//!
//! The order `p` is fixed by the number of positions, not chosen by the
//! F-test (which the outlier itself sways): the machine's highest fit order,
//! lowered so that the fit without a position keeps [`MIN_DF`] degrees of
//! freedom. A shape the polynomial cannot follow only widens `seᵢ`, making
//! the screen less sensitive, never a reason to refuse.
//!
//! Under normal noise `dᵢ/seᵢ` follows Student's t with `n − p − 2`
//! degrees of freedom: a position of good data exceeds 20 with a
//! probability below 5·10⁻⁵ at the fewest (4) and below 10⁻⁹ from 10 up.
//! One outlier is found whatever its size; several can mask each other
//! (each widens the others' `s₍ᵢ₎`), so they are found one at a time, the
//! worst first.

use super::fit::Basis;
use crate::core::components::{Axis, Component, Kind};
use crate::core::error::{show, Error, Result};
use crate::input::{Measurements, MoveAxis};
use std::fmt;

/// A deleted residual this many times its standard error (plus
/// [`OUTLIER_FLOOR`]) marks an outlier.
pub const OUTLIER_FACTOR: f64 = 20.0;
/// Deleted residuals below this (µm or µrad) are never outliers, however
/// closely the other values follow their curve: below the repeatability of
/// any laser measurement on a machine tool (synthetic data, values rounded
/// in their last printed digit).
pub const OUTLIER_FLOOR: f64 = 0.1;
/// Fewer positions than this are not screened: the spread of so few
/// residuals says little.
pub const MIN_POSITIONS: usize = 7;
/// Degrees of freedom every leave-one-out fit keeps (positions less the
/// polynomial's coefficients less the position left out).
pub const MIN_DF: usize = 4;
/// With `--drop-outliers`, at most this share of a component's readings
/// is dropped; more outliers than that are data that are wrong as a whole
/// (another unit, another axis), not single faulty readings: an error.
pub const MAX_DROPPED_SHARE: f64 = 0.25;

/// The worst outlier of a profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outlier {
    /// Index into the profile.
    pub index: usize,
    /// What the fit without this position predicts there, µm or µrad.
    pub expected: f64,
    /// The value less `expected` (the deleted residual), µm or µrad.
    pub deviation: f64,
    /// Standard error of `deviation` from the other positions' scatter
    /// about their own fit, µm or µrad.
    pub standard_error: f64,
    /// Order of the screening polynomial.
    pub order: usize,
}

/// The position of the profile (positions `xs`, mm, distinct; values `ys`)
/// whose deleted residual exceeds [`OUTLIER_FACTOR`] times its standard
/// error plus [`OUTLIER_FLOOR`] the most, screened with a polynomial of at
/// most `max_order` (module documentation); `None` when there is none, and
/// for fewer than [`MIN_POSITIONS`] positions.
pub fn outlier(xs: &[f64], ys: &[f64], max_order: usize) -> Option<Outlier> {
    let n = xs.len();
    if n < MIN_POSITIONS || n != ys.len() {
        return None;
    }
    let order = max_order.clamp(1, n - 2 - MIN_DF);
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let h = (hi - lo) / (n - 1) as f64;
    if h.is_nan() || h <= 0.0 || ys.iter().any(|y| !y.is_finite()) {
        return None;
    }
    let xbar = xs.iter().sum::<f64>() / n as f64;
    let t: Vec<f64> = xs.iter().map(|x| (x - xbar) / h).collect();
    let basis = Basis::new(&t, order);
    let mut fitted = vec![0.0; n];
    let mut leverage = vec![0.0; n];
    for (pj, &norm) in basis.values.iter().zip(&basis.norms) {
        if norm.is_nan() || norm <= 0.0 {
            return None;
        }
        let beta = pj.iter().zip(ys).map(|(p, y)| p * y).sum::<f64>() / norm;
        for i in 0..n {
            fitted[i] += beta * pj[i];
            leverage[i] += pj[i] * pj[i] / norm;
        }
    }
    let e: Vec<f64> = ys.iter().zip(&fitted).map(|(y, f)| y - f).collect();
    let sse: f64 = e.iter().map(|v| v * v).sum();
    let df = (n - order - 2) as f64;
    let mut worst: Option<(f64, Outlier)> = None;
    for i in 0..n {
        let free = 1.0 - leverage[i];
        // A position the polynomial must pass through says nothing about
        // itself.
        if free.is_nan() || free <= 1e-9 {
            continue;
        }
        let d = e[i] / free;
        let s2 = ((sse - e[i] * d) / df).max(0.0);
        let se = (s2 / free).sqrt();
        let excess = d.abs() / (OUTLIER_FACTOR * se + OUTLIER_FLOOR);
        if excess > 1.0 && worst.is_none_or(|(w, _)| excess > w) {
            let o = Outlier {
                index: i,
                expected: ys[i] - d,
                deviation: d,
                standard_error: se,
                order,
            };
            worst = Some((excess, o));
        }
    }
    worst.map(|(_, o)| o)
}

/// What the screen does with an outlier.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum OutlierPolicy {
    /// An error naming the file, the row, the value and what the other
    /// positions expect.
    #[default]
    Refuse,
    /// Drop the reading (reported as [`Dropped`]) and screen again.
    Drop,
}

/// A reading that the screen dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct Dropped {
    /// Its component.
    pub component: Component,
    /// Its line in the file.
    pub line: u64,
    /// Its axis and position there, mm.
    pub axis: Axis,
    /// Position on `axis`, mm.
    pub position_mm: f64,
    /// Its value, µm or µrad.
    pub value: f64,
    /// What the fit of the other positions predicts there.
    pub expected: f64,
    /// The standard error of that prediction.
    pub standard_error: f64,
}

impl fmt::Display for Dropped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let unit = unit(self.component);
        write!(
            f,
            "{} at {} = {} mm: {} {unit} lies {:.3} {unit} from {:.3} {unit}, the value the \
             other positions' curve expects there (standard error {:.3} {unit}, more than {} \
             times that): a faulty reading, dropped (--drop-outliers)",
            self.component,
            self.axis,
            self.position_mm,
            show(self.value),
            (self.value - self.expected).abs(),
            self.expected,
            self.standard_error,
            OUTLIER_FACTOR
        )
    }
}

fn unit(c: Component) -> &'static str {
    if c.is_angle() {
        "µrad"
    } else {
        "µm"
    }
}

/// Whether the error model fits a curve to `c` (and so screens it): a
/// geometric component with a position.
pub fn screened(c: Component) -> bool {
    c.is_geometric() && c.kind() != Kind::Squareness && c.moving_axis().is_some()
}

/// Screen every component of `m` that the error model fits (its profile
/// over all runs, polynomials up to `max_order`): an outlier is an error at
/// its row, or with [`OutlierPolicy::Drop`] removed from `m` and returned.
pub fn screen(
    m: &mut Measurements,
    max_order: usize,
    policy: OutlierPolicy,
) -> Result<Vec<Dropped>> {
    let mut dropped = Vec::new();
    for c in m.components() {
        if screened(c) {
            dropped.extend(screen_component(m, c, None, max_order, policy)?);
        }
    }
    Ok(dropped)
}

/// Screen the profile of `c` in `m` (of `run` only, if given), as
/// [`screen`] does for every component.
pub fn screen_component(
    m: &mut Measurements,
    c: Component,
    run: Option<&str>,
    max_order: usize,
    policy: OutlierPolicy,
) -> Result<Vec<Dropped>> {
    let Some(axis) = c.moving_axis() else {
        return Ok(Vec::new());
    };
    let ours = |p: &crate::input::Point| {
        p.component == c && p.axis != MoveAxis::Xyz && run.is_none_or(|r| r == p.run)
    };
    let readings = m.points.iter().filter(|p| ours(p)).count();
    let mut dropped = Vec::new();
    loop {
        let profile = m.profile(c, run)?;
        let xs: Vec<f64> = profile.iter().map(|p| p.pos_mm).collect();
        let ys: Vec<f64> = profile.iter().map(|p| p.value).collect();
        let Some(o) = outlier(&xs, &ys, max_order) else {
            return Ok(dropped);
        };
        let x = xs[o.index];
        // The row at that position farthest from the prediction (the
        // profile averages repeated passes), matched as the profile groups
        // targets, to 1 nm.
        let key = nm(x);
        let Some(i) = (0..m.points.len())
            .filter(|&i| ours(&m.points[i]) && nm(m.points[i].pos_mm[axis.index()]) == key)
            .max_by(|&a, &b| {
                (m.points[a].value - o.expected)
                    .abs()
                    .total_cmp(&(m.points[b].value - o.expected).abs())
            })
        else {
            return Ok(dropped);
        };
        let p = &m.points[i];
        let d = Dropped {
            component: c,
            line: p.line,
            axis,
            position_mm: x,
            value: p.value,
            expected: o.expected,
            standard_error: o.standard_error,
        };
        if policy == OutlierPolicy::Refuse {
            return Err(refusal(m, &d));
        }
        if (dropped.len() + 1) as f64 > MAX_DROPPED_SHARE * readings as f64 {
            return Err(Error::input(
                &m.file,
                Some(d.line),
                Some("value"),
                format!(
                    "{c}: {} of its {readings} readings are faulty by the screen, more than {}% \
                     (this one: {d}): these data are wrong as a whole (another unit, axis or \
                     component?), not single faulty readings",
                    dropped.len() + 1,
                    MAX_DROPPED_SHARE * 100.0
                ),
            ));
        }
        m.points.remove(i);
        dropped.push(d);
    }
}

/// The error for an outlier: file, row, value, and what was expected.
fn refusal(m: &Measurements, d: &Dropped) -> Error {
    let unit = unit(d.component);
    Error::input(
        &m.file,
        Some(d.line),
        Some("value"),
        format!(
            "{} at {} = {} mm: {} {unit}, where the curve fitted to the other positions expects \
             {:.3} {unit} (standard error {:.3} {unit}): {:.3} {unit} out, more than {} times \
             that — a faulty reading (a typo, a slipped beam, a unit mix-up), not a geometric \
             error; correct or remove it, or pass --drop-outliers to drop it",
            d.component,
            d.axis,
            d.position_mm,
            show(d.value),
            d.expected,
            d.standard_error,
            (d.value - d.expected).abs(),
            OUTLIER_FACTOR
        ),
    )
}

/// A position in nanometres, the key of a target.
fn nm(x_mm: f64) -> i64 {
    (x_mm * 1e6).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ±0.3 µm of alternating noise about −0.05 µm/mm on 11 targets.
    fn profile() -> (Vec<f64>, Vec<f64>) {
        let xs: Vec<f64> = (0..11).map(|i| 200.0 * i as f64).collect();
        let ys = xs
            .iter()
            .enumerate()
            .map(|(i, x)| -0.05 * x + if i % 2 == 0 { 0.3 } else { -0.3 })
            .collect();
        (xs, ys)
    }

    #[test]
    fn a_reading_far_beyond_the_others_is_an_outlier() {
        let (xs, mut ys) = profile();
        assert_eq!(outlier(&xs, &ys, 5), None);
        let good = ys[3];
        ys[3] = 1e6;
        let o = outlier(&xs, &ys, 5).unwrap();
        assert_eq!(o.index, 3);
        // Order min(5, 11 − 2 − 4) = 5. The fit without position 3 is the
        // fit of the other ten: its prediction there does not depend on the
        // value at 3. Checked by moving that value: the same prediction.
        assert_eq!(o.order, 5);
        ys[3] = -1e6;
        let o2 = outlier(&xs, &ys, 5).unwrap();
        assert!((o.expected - o2.expected).abs() < 1e-6, "{o:?} {o2:?}");
        assert!((o.standard_error - o2.standard_error).abs() < 1e-6);
        // … and that prediction lies near the good value (the noise is
        // ±0.3 µm): the outlier did not bend the curve that judged it.
        assert!((o.expected - good).abs() < 2.0, "{o:?} vs {good}");
        assert!((o.deviation - (1e6 - o.expected)).abs() < 1e-6);
    }

    #[test]
    fn leave_one_out_matches_refitting_without_the_point() {
        // Independent check of the identities: refit without position k by
        // plain normal equations in the monomials of (x − 1000)/1000, and
        // compare the prediction and the residual scatter.
        let (xs, mut ys) = profile();
        ys[7] += 40.0;
        let o = outlier(&xs, &ys, 2).unwrap();
        assert_eq!(o.index, 7);
        let k = 7;
        let (xr, yr): (Vec<f64>, Vec<f64>) = xs
            .iter()
            .zip(&ys)
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, (x, y))| ((x - 1000.0) / 1000.0, *y))
            .unzip();
        // Quadratic: 3×3 normal equations, solved by Cramer's rule.
        let mut a = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for (x, y) in xr.iter().zip(&yr) {
            let v = [1.0, *x, x * x];
            for r in 0..3 {
                b[r] += v[r] * y;
                for c in 0..3 {
                    a[r][c] += v[r] * v[c];
                }
            }
        }
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d0 = det(a);
        let coef: Vec<f64> = (0..3)
            .map(|c| {
                let mut m = a;
                for r in 0..3 {
                    m[r][c] = b[r];
                }
                det(m) / d0
            })
            .collect();
        let f = |x: f64| coef[0] + coef[1] * x + coef[2] * x * x;
        let xk = (xs[k] - 1000.0) / 1000.0;
        assert!(
            (o.expected - f(xk)).abs() < 1e-9,
            "{} vs {}",
            o.expected,
            f(xk)
        );
        // s² of the refit on 10 − 3 = 7 degrees of freedom; the standard
        // error of its prediction at x_k: s·√(1 + v(A⁻¹)v).
        let s2: f64 = xr
            .iter()
            .zip(&yr)
            .map(|(x, y)| (y - f(*x)).powi(2))
            .sum::<f64>()
            / 7.0;
        let v = [1.0, xk, xk * xk];
        // v·A⁻¹·v by solving A w = v (Cramer again).
        let w: Vec<f64> = (0..3)
            .map(|c| {
                let mut m = a;
                for r in 0..3 {
                    m[r][c] = v[r];
                }
                det(m) / d0
            })
            .collect();
        let q: f64 = v.iter().zip(&w).map(|(a, b)| a * b).sum();
        let se = (s2 * (1.0 + q)).sqrt();
        assert!(
            (o.standard_error - se).abs() < 1e-9 * se,
            "{} vs {se}",
            o.standard_error
        );
    }

    #[test]
    fn a_slip_the_least_squares_curve_absorbs_is_still_found() {
        // The defect of the median rule: one tenfold slip among eleven
        // values of a steep profile. The least-squares fit of all values,
        // pulled by it, leaves residuals of tens of µm everywhere; the
        // deleted residual is measured against the other positions only.
        let xs: Vec<f64> = (0..11).map(|i| 200.0 * i as f64).collect();
        let mut ys: Vec<f64> = xs
            .iter()
            .enumerate()
            .map(|(i, x)| -0.0345 * x + 1e-5 * x * x * 0.01 + [0.2, -0.1, 0.3][i % 3])
            .collect();
        let before = ys[3];
        ys[3] *= 10.0;
        let o = outlier(&xs, &ys, 5).unwrap();
        assert_eq!(o.index, 3);
        assert!((o.expected - before).abs() < 3.0, "{o:?} vs {before}");
    }

    #[test]
    fn normal_noise_smooth_shapes_and_few_positions_are_no_outliers() {
        // Values on two levels (a coarse resolution).
        let xs: Vec<f64> = (0..11).map(|i| i as f64).collect();
        let ys: Vec<f64> = (0..11)
            .map(|i| if i % 3 == 0 { 1.0 } else { 0.0 })
            .collect();
        assert_eq!(outlier(&xs, &ys, 5), None);
        // A sine the polynomial cannot follow: its residuals are spread
        // evenly.
        let xs: Vec<f64> = (0..41).map(|i| 50.0 * i as f64).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 2.0 * (x / 97.0).sin()).collect();
        assert_eq!(outlier(&xs, &ys, 5), None);
        // Exact data: deviations at rounding level are never outliers, nor
        // one below the floor.
        let xs: Vec<f64> = (0..11).map(|i| 200.0 * i as f64).collect();
        let mut ys: Vec<f64> = xs.iter().map(|x| -0.05 * x).collect();
        ys[4] += 0.09;
        assert_eq!(outlier(&xs, &ys, 5), None);
        ys[4] += 0.02;
        assert_eq!(outlier(&xs, &ys, 5).map(|o| o.index), Some(4));
        // Six positions are not screened.
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let ys = [0.0, 0.0, 1e6, 0.0, 0.0, 0.0];
        assert_eq!(outlier(&xs, &ys, 5), None);
    }
}
