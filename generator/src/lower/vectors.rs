//! Test vectors for generated code: master positions in a fixed pattern,
//! the offsets the plan's reference semantics give there (before
//! supervision), and the tolerance of the f32 path.

use crate::core::components::Axis;
use crate::plan::CompensationPlan;
use gantrycomp_runtime as rt;

/// Master positions for test vectors: nodes, mid-segments, both ends and
/// outside each stroke, in a fixed pattern.
pub fn test_positions(plan: &CompensationPlan) -> Vec<[f64; 3]> {
    let stroke = |a: Axis| {
        plan.masters
            .iter()
            .find(|m| m.axis == a)
            .map_or(0.0, |m| m.stroke_mm)
    };
    let (sx, sy, sz) = (stroke(Axis::X), stroke(Axis::Y), stroke(Axis::Z));
    let fractions = [
        -0.01, 0.0, 0.013, 0.25, 0.3333, 0.5, 0.61803, 0.9, 0.999, 1.0, 1.02,
    ];
    let mut out = Vec::new();
    for (i, fx) in fractions.iter().enumerate() {
        for (j, fy) in fractions.iter().enumerate() {
            // A Latin-square pattern keeps the count small but covers every pair.
            let fz = fractions[(i + 2 * j) % fractions.len()];
            if (i + j) % 3 == 0 {
                out.push([fx * sx, fy * sy, fz * sz]);
            }
        }
    }
    out
}

/// One test vector: master positions (mm) and every slave's expected offset (µm).
#[derive(Debug, Clone, PartialEq)]
pub struct Vector {
    /// Master positions X, Y, Z, mm.
    pub q_mm: [f64; 3],
    /// Expected offset of each slave, µm, before supervision.
    pub offsets_um: Vec<f64>,
}

/// The test vectors of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct TestVectors {
    /// At [`test_positions`], every master moving `+`.
    pub forward: Vec<Vector>,
    /// The same positions with every master moving `−` (empty unless the
    /// plan has direction-dependent tables).
    pub reverse: Vec<Vector>,
    /// Largest allowed |f32 runtime − expected| per slave over all
    /// vectors, µm (`gantrycomp_runtime::bounds::f32_rounding_um`).
    pub tol_f32_um: Vec<f64>,
}

impl TestVectors {
    /// The vectors of `plan` from its own reference semantics.
    pub fn new(plan: &CompensationPlan) -> TestVectors {
        let positions = test_positions(plan);
        let mut out = TestVectors {
            forward: Vec::new(),
            reverse: Vec::new(),
            tol_f32_um: vec![0.0f64; plan.slaves.len()],
        };
        let directions: &[bool] = if plan.direction_dependent() {
            &[false, true]
        } else {
            &[false]
        };
        let slope = max_slope_um_per_mm(plan);
        for &rev in directions {
            let rev3 = [rev; 3];
            for q in &positions {
                let offsets: Vec<f64> = plan
                    .slaves
                    .iter()
                    .map(|s| plan.offset_um_in(s, *q, rev3))
                    .collect();
                for (k, s) in plan.slaves.iter().enumerate() {
                    let sum_abs: f64 = s
                        .terms
                        .iter()
                        .map(|t| plan.term_um_in(t, *q, rev3).abs())
                        .sum();
                    // Argument rounding: |q|·slope of the steepest table, ≤ |q| × 1 µm/mm.
                    let arg = q.iter().map(|v| v.abs()).fold(0.0, f64::max) * slope;
                    let b =
                        rt::bounds::f32_rounding_um(sum_abs + offsets[k].abs(), s.terms.len(), arg);
                    out.tol_f32_um[k] = out.tol_f32_um[k].max(b);
                }
                let v = Vector {
                    q_mm: *q,
                    offsets_um: offsets,
                };
                if rev {
                    out.reverse.push(v);
                } else {
                    out.forward.push(v);
                }
            }
        }
        out
    }
}

/// The steepest table of the plan, µm per mm (µrad per mm for angle
/// tables): position tables, periodic tables (between neighbours, the last
/// to the first, and their Hermite slopes) and 2-D tables along each axis.
/// (At the vectors' state, power-on, the time tables' argument is 0.)
fn max_slope_um_per_mm(plan: &CompensationPlan) -> f64 {
    let steep = |v: &[f64], h: f64| {
        v.windows(2)
            .map(|w| ((w[1] - w[0]) / h).abs())
            .fold(0.0, f64::max)
    };
    let periodic = plan.periodic_tables.iter().map(|p| {
        let h = p.lead_mm / p.values.len().max(1) as f64;
        let mut closed = p.values.clone();
        closed.extend(p.values.first());
        p.slopes
            .iter()
            .fold(steep(&closed, h), |a, d| a.max(d.abs()))
    });
    let two_d = plan.tables_2d.iter().map(|t| {
        let (n0, n1) = (t.len[0], t.len[1]);
        let rows = (0..n1).map(|j| steep(&t.values[j * n0..(j + 1) * n0], t.spacing_mm[0]));
        let cols = (0..n0).map(|i| {
            let c: Vec<f64> = (0..n1).map(|j| t.values[i + j * n0]).collect();
            steep(&c, t.spacing_mm[1])
        });
        rows.chain(cols).fold(0.0, f64::max)
    });
    let position = plan
        .tables
        .iter()
        .flat_map(|t| {
            std::iter::once(&t.values)
                .chain(t.reverse.iter().map(|r| &r.values))
                .flat_map(move |v| {
                    v.windows(2)
                        .map(move |w| ((w[1] - w[0]) / t.spacing_mm).abs())
                })
        })
        .fold(0.0, f64::max);
    periodic.chain(two_d).fold(position, f64::max)
}
