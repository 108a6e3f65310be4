//! The tables: their arrays in `GVL_<p>Tables` and the function that fills
//! each, the interpolations `FB_<p>Comp` evaluates, and in the NC-cam
//! variant the own-axis tables as TF5050 cam tables in `GVL_<p>CamTables`.

use super::super::decl::{Block, Bound, Declaration, GlobalRef, Kind, Section, Type, Var, BOOL};
use super::super::identifiers::{bound_text, name};
use super::{StIr, Text, AXIS_NAMES};
use crate::core::error::Result;
use crate::core::machine::CamInterpolation;
use crate::plan::{CompensationPlan, ReverseValues, Source, TableKind};
use serde::Serialize;

/// One table as the templates print it.
#[derive(Serialize)]
pub(super) struct Table {
    pub(super) index: usize,
    pub(super) name: String,
    pub(super) axis: usize,
    /// Name of the function that fills the table.
    pub(super) fill: String,
    /// `linear`, `cubic` or `quintic`.
    pub(super) interp: &'static str,
    /// Assignments `GVL_<p>Tables.aX[i] := v;` of the table's arrays.
    pub(super) lines: Vec<String>,
    /// The interpolations the block computes: forward into `t<i>`, reverse into `t<i>r`.
    pub(super) evals: Vec<Eval>,
    /// Name of the NC cam table.
    pub(super) cam_name: String,
    /// Assignments of the NC cam table (master mm, slave mm), own-axis
    /// tables in the NC-cam variant only.
    pub(super) cam_lines: Option<Vec<String>>,
    /// The arrays of the table in `GVL_<p>Tables`: values, slopes
    /// (Hermite), curvatures (quintic).
    #[serde(skip)]
    pub(super) arrays: Vec<String>,
    /// The same moving `−` (`_R`), if the table has reverse values.
    #[serde(skip)]
    pub(super) reverse_arrays: Vec<String>,
    /// The NC cam table's form, for the cam setup.
    #[serde(skip)]
    pub(super) cam: CamForm,
    /// Bound on |NC cam − this table's curve in the block|, µm, as text.
    #[serde(skip)]
    pub(super) cam_bound: String,
}

/// How an own-axis table is given to the NC.
#[derive(Debug, Clone, Copy)]
pub(super) struct CamForm {
    /// `MC_TABLETYPE_…`.
    pub(super) table_type: &'static str,
    /// Columns of the table (2 for position tables, 1 for motion functions).
    pub(super) columns: u32,
    /// Points.
    pub(super) points: usize,
}

impl CamForm {
    /// Whether the table is a motion function (needs Tc2_MC2_Camming types).
    pub(super) fn motion(self) -> bool {
        self.table_type == "MC_TABLETYPE_MOTIONFUNCTION"
    }
}

/// `out := interpolation of the arrays values / slopes / curvatures`.
#[derive(Serialize)]
pub(super) struct Eval {
    out: String,
    values: String,
    slopes: String,
    curvatures: String,
}

/// The tables of `plan`, in plan order.
pub(super) fn tables(
    plan: &CompensationPlan,
    prefix: &str,
    nc_cam: bool,
    x: &Text,
) -> Result<Vec<Table>> {
    (0..plan.tables.len())
        .map(|index| table(plan, index, prefix, nc_cam, x))
        .collect()
}

fn table(
    plan: &CompensationPlan,
    index: usize,
    prefix: &str,
    nc_cam: bool,
    x: &Text,
) -> Result<Table> {
    let pt = &plan.tables[index];
    // Assignments, not initialiser lists: blark's grammar parses long
    // initialisers in superlinear time (101 values: 8 s), assignments in
    // linear time, which keeps the CI syntax check fast.
    let arr = |suffix: &str| name(&format!("a{}{suffix}", pt.name));
    let [base, slopes, curv, rev, rev_slopes, rev_curv] =
        ["", "_D", "_C", "_R", "_R_D", "_R_C"].map(arr);
    let (base, slopes, curv) = (base?, slopes?, curv?);
    let (rev, rev_slopes, rev_curv) = (rev?, rev_slopes?, rev_curv?);
    let cam_name = name(&format!("aCam{}", pt.name))?;
    let empty = Vec::new();
    let rv = |f: fn(&ReverseValues) -> &Vec<f64>| pt.reverse.as_ref().map_or(&empty, f);
    let mut lines = Vec::new();
    for (arr, vals) in [
        (&base, &pt.values),
        (&slopes, &pt.slopes),
        (&curv, &pt.curvatures),
        (&rev, rv(|r| &r.values)),
        (&rev_slopes, rv(|r| &r.slopes)),
        (&rev_curv, rv(|r| &r.curvatures)),
    ] {
        for (i, &v) in vals.iter().enumerate() {
            lines.push(format!("{}{arr}[{i}] := {};", x.tab, x.lit(v)));
        }
    }
    let reverse = pt.reverse.is_some();
    // The arrays the interpolation reads: slopes for Hermite, curvatures for quintic tables.
    let used = |v: &str, d: &str, c: &str| -> Vec<String> {
        let n = match pt.interpolation {
            CamInterpolation::Linear => 1,
            CamInterpolation::Cubic => 2,
            CamInterpolation::Quintic => 3,
        };
        [v, d, c][..n].iter().map(|s| s.to_string()).collect()
    };
    let arrays = used(&base, &slopes, &curv);
    let reverse_arrays = if reverse {
        used(&rev, &rev_slopes, &rev_curv)
    } else {
        Vec::new()
    };
    let evals = std::iter::once(Eval {
        out: format!("t{index}"),
        values: base.clone(),
        slopes,
        curvatures: curv,
    })
    .chain(reverse.then(|| Eval {
        out: format!("t{index}r"),
        values: rev,
        slopes: rev_slopes,
        curvatures: rev_curv,
    }))
    .collect();
    let cam = cam_form(pt);
    let (cam_lines, cam_bound) = match own_gain(plan, index).filter(|_| nc_cam) {
        Some(gain) => {
            let (l, b) = cam_lines(pt, gain, &format!("{}{cam_name}", x.cam), x);
            (Some(l), b)
        }
        None => (None, 0.0),
    };
    Ok(Table {
        index,
        name: base,
        axis: pt.master.index(),
        fill: name(&format!("F_{prefix}Fill{}", pt.name))?,
        interp: match pt.interpolation {
            CamInterpolation::Linear => "linear",
            CamInterpolation::Cubic => "cubic",
            CamInterpolation::Quintic => "quintic",
        },
        lines,
        evals,
        cam_name,
        cam_lines,
        arrays,
        reverse_arrays,
        cam,
        cam_bound: bound_text(cam_bound),
    })
}

/// The gain of the slave term whose own-axis (inverse) table `index` is.
fn own_gain(plan: &CompensationPlan, index: usize) -> Option<f64> {
    let pt = &plan.tables[index];
    plan.slaves.iter().find_map(|s| {
        s.terms.first().and_then(|term| {
            (term.component == pt.component
                && matches!(term.source, Source::Table { table } if table == index)
                && pt.kind == TableKind::Inverse)
                .then_some(term.gain)
        })
    })
}

fn cam_form(pt: &crate::plan::Table) -> CamForm {
    let points = pt.values.len();
    let (table_type, columns) = match (pt.interpolation, &pt.positions_mm) {
        (CamInterpolation::Linear, None) => ("MC_TABLETYPE_EQUIDISTANT", 2),
        (CamInterpolation::Linear, Some(_)) => ("MC_TABLETYPE_NONEQUIDISTANT", 2),
        _ => ("MC_TABLETYPE_MOTIONFUNCTION", 1),
    };
    CamForm {
        table_type,
        columns,
        points,
    }
}

/// The assignments of the NC cam table `cam` of `pt` (gain applied, mm),
/// and the bound on |NC cam − the block's curve|, µm.
fn cam_lines(pt: &crate::plan::Table, gain: f64, cam: &str, x: &Text) -> (Vec<String>, f64) {
    let mut l = Vec::new();
    if pt.interpolation == CamInterpolation::Linear {
        for i in 0..pt.values.len() {
            let q = x.lit(pt.position_mm(i));
            let v = x.lit(gain * pt.values[i] * 1e-3);
            l.push(format!("{cam}[{i}, 0] := {q};"));
            l.push(format!("{cam}[{i}, 1] := {v};"));
        }
        return (l, 0.0);
    }
    let (points, bound) = motion_points(pt, gain);
    let n = points.len();
    for (i, [q, y, v, a]) in points.iter().enumerate() {
        let p = format!("{cam}[{}]", i + 1);
        l.push(format!("{p}.PointIndex := {};", i + 1));
        l.push(format!("{p}.FunctionType := MOTIONFUNCTYPE_POLYNOM5_MM;"));
        l.push(format!("{p}.PointType := MOTIONPOINTTYPE_MOTION;"));
        // The last point has no successor.
        let next = u32::from(i + 1 < n);
        l.push(format!("{p}.RelIndexNextPoint := {next};"));
        l.push(format!("{p}.MasterPos := {};", x.lit(*q)));
        l.push(format!("{p}.SlavePos := {};", x.lit(*y)));
        l.push(format!("{p}.SlaveVelo := {};", x.lit(*v)));
        l.push(format!("{p}.SlaveAcc := {};", x.lit(*a)));
        l.push(format!("{p}.SlaveJerk := {};", x.lit(0.0)));
    }
    (l, bound)
}

/// The largest value of the quintic Hermite basis functions that carry the
/// end accelerations, `t²(1−t)³/2` and `t³(1−t)²/2` on `[0, 1]` (both
/// `0.5·0.4²·0.6³ = 0.01728` at `t = 2/5` resp. `3/5`), rounded up.
const ACC_BASIS_MAX: f64 = 0.01729;

/// The NC motion-function points of an own-axis Hermite table (slave mm
/// over master mm, velocities mm/mm, accelerations mm/mm²), `gain` applied,
/// and the bound (µm) on |NC curve − Hermite curve the block evaluates|.
///
/// Every segment is `MOTIONFUNCTYPE_POLYNOM5_MM`: the quintic through both
/// points' position, velocity and acceleration. For a quintic table these
/// are the block's own values, so the curves agree up to rounding (bound
/// 0). A cubic Hermite segment has its own end accelerations (it is the
/// quintic through them), which differ from its neighbour's at a shared
/// point; the point gets their mean, and the quintic then departs from the
/// cubic by `h²·(Δa₀·t²(1−t)³ + Δa₁·t³(1−t)²)/2` — at most
/// `0.01729·h²·(|Δa₀| + |Δa₁|)` over the segment.
pub fn motion_points(pt: &crate::plan::Table, gain: f64) -> (Vec<[f64; 4]>, f64) {
    let n = pt.values.len();
    let mut acc = vec![0.0; n];
    let mut bound = 0.0f64;
    match pt.interpolation {
        CamInterpolation::Quintic => acc.clone_from(&pt.curvatures),
        _ => {
            // The cubic's second derivative at the left and right end of each segment.
            let ends: Vec<(f64, f64, f64)> = (0..n.saturating_sub(1))
                .map(|i| {
                    let h = pt.position_mm(i + 1) - pt.position_mm(i);
                    let (p0, p1) = (pt.values[i], pt.values[i + 1]);
                    let (d0, d1) = (pt.slopes[i], pt.slopes[i + 1]);
                    let left = (6.0 * (p1 - p0) / h - 4.0 * d0 - 2.0 * d1) / h;
                    let right = (-6.0 * (p1 - p0) / h + 2.0 * d0 + 4.0 * d1) / h;
                    (h, left, right)
                })
                .collect();
            for (k, a) in acc.iter_mut().enumerate() {
                let from_left = k.checked_sub(1).map(|i| ends[i].2);
                let from_right = ends.get(k).map(|e| e.1);
                *a = match (from_left, from_right) {
                    (Some(l), Some(r)) => 0.5 * (l + r),
                    (Some(l), None) => l,
                    (None, Some(r)) => r,
                    (None, None) => 0.0,
                };
            }
            for (i, &(h, left, right)) in ends.iter().enumerate() {
                let b =
                    ACC_BASIS_MAX * h * h * ((acc[i] - left).abs() + (acc[i + 1] - right).abs());
                bound = bound.max(b);
            }
        }
    }
    let points = (0..n)
        .map(|i| {
            [
                pt.position_mm(i),
                gain * pt.values[i] * 1e-3,
                gain * pt.slopes[i] * 1e-3,
                gain * acc[i] * 1e-3,
            ]
        })
        .collect();
    (points, bound)
}

/// `ARRAY[0..GVL_<p>Param.nLast<axis>] OF LREAL`: one value per point of an axis' grid.
pub(super) fn per_point(ir: &StIr, axis: usize) -> Type {
    super::super::decl::LREAL.array(Bound::Lit(0), ir.last_point(axis))
}

/// `GVL_<p>Tables`: `bReady`, the positions of non-equidistant grids, every table's arrays.
pub(super) fn gvl_tables(ir: &StIr) -> Declaration {
    let mut vars =
        vec![Var::new("bReady", BOOL).note(3, format!("TRUE once {} has run", ir.names.fill_all))];
    for a in &ir.axes {
        if let Some(p) = &a.positions {
            vars.push(Var::new(p, per_point(ir, a.k)));
        }
    }
    for t in &ir.tables {
        let ty = || per_point(ir, t.axis);
        vars.extend(t.arrays.iter().map(|a| Var::new(a, ty())));
        for (i, a) in t.reverse_arrays.iter().enumerate() {
            let v = Var::new(a, ty());
            vars.push(if i == 0 { v.note(3, "moving -") } else { v });
        }
    }
    for a in ir.f2.arrays.iter().filter(|a| !a.name.is_empty()) {
        let ty = super::super::decl::LREAL.array(
            Bound::Lit(0),
            Bound::Const(GlobalRef::new(&ir.names.gvl_param, &a.last), a.last_value),
        );
        let v = Var::new(&a.name, ty);
        vars.push(match &a.note {
            Some(n) => v.note(3, n.clone()),
            None => v,
        });
    }
    Declaration::new(
        &ir.names.gvl_tables,
        Kind::Gvl,
        vec![Block::new(Section::Global, vars)],
    )
    .attribute("qualified_only")
}

/// `GVL_<p>CamTables`: the NC cam tables of the slaves with one.
pub(super) fn gvl_cam_tables(ir: &StIr) -> Declaration {
    let vars = ir
        .tables
        .iter()
        .filter(|t| t.cam_lines.is_some())
        .map(|t| {
            let ty = if t.cam.motion() {
                Type::named("MC_MotionFunctionPoint")
                    .array(Bound::Lit(1), Bound::Lit(t.cam.points as i64))
            } else {
                Type::Array(
                    vec![
                        (Bound::Lit(0), ir.last_point(t.axis)),
                        (Bound::Lit(0), Bound::Lit(1)),
                    ],
                    Box::new(super::super::decl::LREAL),
                )
            };
            Var::new(&t.cam_name, ty).note(
                3,
                format!(
                    "NC cam of {}, within {} um of the curve {} evaluates",
                    t.name, t.cam_bound, ir.names.fb_comp
                ),
            )
        })
        .collect();
    Declaration::new(
        &ir.names.gvl_cam_tables,
        Kind::Gvl,
        vec![Block::new(Section::Global, vars)],
    )
    .attribute("qualified_only")
}

/// `FUNCTION F_<p>Fill<table> : BOOL`, and `F_<p>FillTables`.
pub(super) fn fill(name: &str) -> Declaration {
    Declaration::new(name, Kind::Function { returns: BOOL }, Vec::new())
}

impl StIr {
    /// `GVL_<p>Param.nLast<axis>`, the last index of every table of an axis.
    pub(super) fn last_point(&self, axis: usize) -> Bound {
        let last = self.axes.iter().find(|a| a.k == axis).map_or(0, |a| a.last);
        Bound::Const(
            GlobalRef::new(&self.names.gvl_param, format!("nLast{}", AXIS_NAMES[axis])),
            i64::from(last),
        )
    }
}
