//! Sampling a fitted curve into a table on the grid of its master axis.

use super::bounds::interpolation_bound;
use super::inverse::inverse_node;
use super::ir::{Table, TableKind};
use crate::analysis::poly::Poly;
use crate::core::components::{Axis, Component};
use crate::core::error::PlanError;
use crate::core::machine::{AxisConfig, CamInterpolation, Machine};

/// The least number of intervals of at most `spacing` over `stroke`.
fn intervals(stroke_mm: f64, spacing_mm: f64) -> usize {
    ((stroke_mm / spacing_mm) - 1e-9).ceil().max(1.0) as usize
}

pub(super) fn table_name(c: Component, kind: TableKind) -> String {
    match kind {
        TableKind::Direct => c.name().to_string(),
        TableKind::Inverse => format!("{}_INV", c.name()),
    }
}

/// The table positions of an axis (explicit, or equidistant at most
/// `cam_spacing_mm` apart) and the largest gap between them, mm.
fn grid(cfg: &AxisConfig) -> (Vec<f64>, f64) {
    match &cfg.cam_positions_mm {
        Some(p) => (
            p.clone(),
            p.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max),
        ),
        None => {
            let n = intervals(cfg.stroke_mm, cfg.cam_spacing_mm);
            let h = cfg.stroke_mm / n as f64;
            ((0..=n).map(|i| h * i as f64).collect(), h)
        }
    }
}

/// Value, slope and curvature of a direct table of `curve` at `q` (mm).
fn direct_node(curve: &Poly, q: f64) -> [f64; 3] {
    // At a node on (or within rounding of) the end of the fitted range, the
    // one-sided derivative from inside; past it the held curve has none (the
    // kink term of the bound covers that case).
    let inside = q >= curve.lo_mm() - 1e-9 && q <= curve.hi_mm() + 1e-9;
    let x = q.clamp(curve.lo_mm(), curve.hi_mm());
    [
        curve.eval(q),
        if inside { curve.deriv_extended(x) } else { 0.0 },
        if inside {
            curve.deriv2_extended(x)
        } else {
            0.0
        },
    ]
}

/// Build a table of `curve` over `[0, stroke]` of `axis`.
pub(super) fn build_table(
    c: Component,
    kind: TableKind,
    curve: &Poly,
    axis: Axis,
    machine: &Machine,
) -> Result<Table, PlanError> {
    let cfg = machine.axes.get(axis);
    let (positions, spacing) = grid(cfg);
    let interp = cfg.cam_interpolation;
    let interp_bound = interpolation_bound(c, kind, interp, curve, spacing, cfg.stroke_mm)?;
    let (mut values, mut slopes, mut curvatures) = (Vec::new(), Vec::new(), Vec::new());
    let (lo, hi) = (curve.lo_mm(), curve.hi_mm());
    let covers = lo <= 1e-9 && hi >= cfg.stroke_mm - 1e-9;
    for &q in &positions {
        let [v, d, dd] = match kind {
            TableKind::Direct => direct_node(curve, q),
            // Past the measured range the inverse holds its end value, like
            // a direct table: the drive equation is solved at the end of the
            // range, not on the polynomial continued far beyond its data.
            TableKind::Inverse if q < lo - 1e-9 || q > hi + 1e-9 => {
                let [v, _, _] = inverse_node(curve, q.clamp(lo, hi), c)?;
                [v, 0.0, 0.0]
            }
            TableKind::Inverse => inverse_node(curve, q, c)?,
        };
        values.push(v);
        slopes.push(d);
        curvatures.push(dd);
    }
    if interp == CamInterpolation::Linear {
        slopes.clear();
    }
    if interp != CamInterpolation::Quintic {
        curvatures.clear();
    }
    Ok(Table {
        name: table_name(c, kind),
        component: c,
        kind,
        master: axis,
        start_mm: 0.0,
        spacing_mm: spacing,
        positions_mm: cfg.cam_positions_mm.clone(),
        interpolation: interp,
        values,
        slopes,
        curvatures,
        interp_bound,
        reverse: None,
        measured_mm: (!covers).then_some([lo, hi]),
        effect_shift_um: None,
    })
}
