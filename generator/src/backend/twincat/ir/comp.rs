//! `FB_<p>Comp`, the compensation of one cycle: the segment lookup of every
//! master axis and the sum of every slave, from the typed straight-line
//! program (`lower::Program`) with its numbers as ST literals, so that the
//! block performs the runtime's operations in the runtime's order.

use super::super::decl::{
    Block, Bound, Declaration, Kind, Section, Type, Var, BOOL, DINT, INT, LREAL, UDINT, WORD,
};
use super::super::identifiers::name;
use super::{StIr, Text, AXIS_NAMES};
use crate::core::error::Result;
use crate::lower::program::{Factor, FoldPart, Program};
use crate::plan::{CompensationPlan, Source, TableKind};
use gantrycomp_runtime as rt;
use serde::Serialize;

/// The master positions, inputs of the block.
pub(super) const ST_Q: [&str; 3] = ["fQx", "fQy", "fQz"];
/// The master velocities, inputs of the block.
pub(super) const ST_V: [&str; 3] = ["fVx", "fVy", "fVz"];

/// A master axis with tables, and its grid.
#[derive(Serialize)]
pub(super) struct Axis {
    /// Axis index (0 = X).
    pub(super) k: usize,
    name: &'static str,
    q: &'static str,
    /// Non-equidistant grid: the positions array and its fill statements.
    pub(super) positions: Option<String>,
    position_lines: Vec<String>,
    /// Last index of the grid.
    #[serde(skip)]
    pub(super) last: u32,
    /// Grid start, mm.
    #[serde(skip)]
    pub(super) start_mm: f64,
    /// 1 / spacing, 1/mm.
    #[serde(skip)]
    pub(super) inv_spacing: f64,
    /// Spacing, mm.
    #[serde(skip)]
    pub(super) spacing_mm: f64,
    /// Some table on this axis is a Hermite table: the segment length `h`
    /// is needed on every branch of the lookup.
    pub(super) hermite: bool,
}

/// One slave's sum.
#[derive(Serialize, Clone)]
pub(super) struct Slave {
    pub(super) index: usize,
    pub(super) name: String,
    pub(super) master: &'static str,
    /// The folded constant part, an ST expression.
    fold: String,
    terms: Vec<Term>,
    /// The terms of plan format 2, ST expressions added after `terms`.
    pub(super) extra: Vec<String>,
    /// NC cam of the own-axis table, in the NC-cam variant.
    pub(super) cam: Option<super::cam::Cam>,
    /// The slave's own-axis (inverse) table, by index.
    #[serde(skip)]
    pub(super) own_table: Option<usize>,
}

/// `fAcc := fAcc + t * factor`, with the reverse value for a
/// direction-dependent table.
#[derive(Serialize, Clone)]
struct Term {
    t: String,
    factor: String,
    rev: Option<RevTerm>,
}

#[derive(Serialize, Clone)]
struct RevTerm {
    /// The reverse-direction value (`t<i>r`).
    t: String,
    /// The direction flag of the table's master (`bRevX` …).
    flag: String,
}

/// The axes of `program` that have tables, with their grids (`hermite`
/// still to be set from the tables).
pub(super) fn axes(program: &Program<f64>, view: &rt::PlanView<'_, f64>, x: &Text) -> Vec<Axis> {
    let grids = view.def().grids;
    program
        .segments
        .iter()
        .map(|s| {
            let k = s.axis;
            let g = &grids[k];
            let positions = s
                .positions
                .as_ref()
                .map(|_| format!("aPos{}", AXIS_NAMES[k]));
            let position_lines = match (&positions, &s.positions) {
                (Some(n), Some(p)) => p
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| format!("{}{n}[{i}] := {};", x.tab, x.lit(v)))
                    .collect(),
                _ => Vec::new(),
            };
            Axis {
                k,
                name: AXIS_NAMES[k],
                q: ST_Q[k],
                positions,
                position_lines,
                last: g.len - 1,
                start_mm: g.start_mm,
                inv_spacing: g.inv_spacing,
                spacing_mm: g.spacing_mm,
                hermite: false,
            }
        })
        .collect()
}

/// The slaves of `program` (cams not yet assigned).
pub(super) fn slaves(
    program: &Program<f64>,
    plan: &CompensationPlan,
    x: &Text,
) -> Result<Vec<Slave>> {
    program
        .slaves
        .iter()
        .zip(&plan.slaves)
        .map(|(s, ps)| {
            let own_table = ps.terms.first().and_then(|t| match t.source {
                Source::Table { table } if plan.tables[table].kind == TableKind::Inverse => {
                    Some(table)
                }
                _ => None,
            });
            let fold: Vec<String> = s
                .fold
                .iter()
                .map(|part| match *part {
                    FoldPart::Constant(c) => x.operand(c),
                    FoldPart::Times { c, axis } => format!("{} * {}", x.operand(c), ST_Q[axis]),
                })
                .collect();
            let terms = s
                .terms
                .iter()
                .map(|t| {
                    let pt = &plan.tables[t.table];
                    Term {
                        t: format!("t{}", t.table),
                        factor: match t.factor {
                            Factor::Constant(a) => x.operand(a),
                            Factor::Lever { a, b, axis } => {
                                format!("({} + {} * {})", x.operand(a), x.operand(b), ST_Q[axis])
                            }
                        },
                        rev: pt.reverse.as_ref().map(|_| RevTerm {
                            t: format!("t{}r", t.table),
                            flag: format!("bRev{}", AXIS_NAMES[pt.master.index()]),
                        }),
                    }
                })
                .collect();
            Ok(Slave {
                index: s.index,
                name: name(&ps.name)?,
                master: AXIS_NAMES[ps.master.index()],
                fold: if fold.is_empty() {
                    x.operand(0.0)
                } else {
                    fold.join(" + ")
                },
                terms,
                extra: Vec::new(),
                cam: None,
                own_table,
            })
        })
        .collect()
}

/// `ARRAY[0..GVL_<p>Param.nLastSlave] OF LREAL`: one value per slave.
pub(super) fn per_slave(ir: &StIr) -> Type {
    LREAL.array(Bound::Lit(0), ir.last_slave_bound())
}

/// The declaration of `FB_<p>Comp`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let n = &ir.names;
    let mut inputs: Vec<Var> = ["X", "Y", "Z"]
        .iter()
        .zip(ST_Q)
        .map(|(a, q)| Var::new(q, LREAL).note(11, format!("master {a}, mm")))
        .collect();
    inputs.push(Var::new("fVx", LREAL).note(11, "master velocities, mm/min"));
    inputs.push(Var::new("fVy", LREAL));
    inputs.push(Var::new("fVz", LREAL));
    if !ir.f2.temperatures.is_empty() {
        let names: Vec<String> = ir
            .f2
            .temperatures
            .iter()
            .map(|t| format!("{} = {}", t.index, t.name))
            .collect();
        inputs.push(
            Var::new("aTemp_C", ir.f2.per_temperature(&n.gvl_param)).note(
                2,
                format!(
                    "temperatures, degC ({}): a reading that is not finite or outside its range \
                     is replaced by the last valid one",
                    names.join(" ")
                ),
            ),
        );
    }
    if ir.time_on {
        inputs.push(Var::new("fTimeOn_s", LREAL).note(8, "time since power-on, s"));
    }
    inputs.push(
        Var::new("bEnable", BOOL)
            .init(super::super::decl::Value::Bool(true))
            .note(3, "FALSE: the offsets ramp to 0 at the slew limit"),
    );
    if ir.nc_cam {
        inputs.push(Var::new("aCamPos_mm", per_slave(ir)).note(
            2,
            format!(
                "set position of each drive's NC cam axis ({}), 0 for none: subtracted, so that \
                 cam axis + aOffset_um is the compensation",
                n.fb_cam
            ),
        ));
    }
    inputs.push(Var::new("bAcknowledge", BOOL).note(6, "clears bError / nErrorId"));
    let order: Vec<String> = ir
        .slaves
        .iter()
        .map(|s| format!("{} = {}", s.index, s.name))
        .collect();
    let outputs = vec![
        Var::new("aOffset_um", per_slave(ir)).note(2, order.join(" ")),
        Var::new("nStatus", WORD),
        Var::new("stStatus", Type::named(&n.st_status)),
        Var::new("eError", Type::named(&n.e_error)).note(3, "fault of this cycle"),
        Var::new("bError", BOOL).note(12, "a fault since the last bAcknowledge"),
        Var::new("nErrorId", UDINT).note(9, "code of the last fault"),
    ];
    Declaration::new(
        &n.fb_comp,
        Kind::FunctionBlock { extends: None },
        vec![
            Block::new(Section::Input, inputs),
            Block::new(Section::Output, outputs),
            Block::new(Section::Local, locals(ir)),
        ],
    )
}

/// The locals, each only where the block reads it: `h<k>` for Hermite
/// tables and non-equidistant grids, the binary search's for those grids,
/// the powers of `t` for Hermite tables (`fT4`, `fT5`, `fHH` quintic).
fn locals(ir: &StIr) -> Vec<Var> {
    let mut v = vec![Var::new("aRaw", per_slave(ir))];
    if ir.any_equidistant {
        v.push(Var::new("fU", LREAL));
    }
    for a in &ir.axes {
        let k = a.k;
        v.push(Var::new(format!("i{k}"), DINT));
        v.push(Var::new(format!("f{k}"), LREAL));
        if a.hermite || a.positions.is_some() {
            v.push(Var::new(format!("h{k}"), LREAL));
        }
        v.push(Var::new(format!("o{k}"), BOOL));
    }
    if ir.any_positions {
        for (n, ty) in [("nLo", DINT), ("nHi", DINT), ("nMid", DINT), ("n", INT)] {
            v.push(Var::new(n, ty));
        }
    }
    let powers: &[&str] = match (ir.any_hermite, ir.any_quintic) {
        (_, true) => &["fT", "fT2", "fT3", "fT4", "fT5", "fHH"],
        (true, false) => &["fT", "fT2", "fT3"],
        (false, false) => &[],
    };
    for n in powers {
        v.push(Var::new(*n, LREAL));
    }
    for t in &ir.tables {
        v.push(Var::new(format!("t{}", t.index), LREAL));
        if !t.reverse_arrays.is_empty() {
            v.push(Var::new(format!("t{}r", t.index), LREAL));
        }
    }
    v.extend(format2_locals(ir));
    if ir.direction_dependent {
        for d in &ir.dir_axes {
            v.push(Var::new(&d.flag, BOOL).note(
                3,
                format!(
                    "master {} moves - (kept while |v| <= fHysteresis_mm_min)",
                    d.name
                ),
            ));
        }
    }
    for (n, ty) in [
        ("fAcc", LREAL),
        ("fTarget", LREAL),
        ("fStep", LREAL),
        ("k", INT),
        ("bFinite", BOOL),
    ] {
        v.push(Var::new(n, ty));
    }
    v.push(Var::new("nCode", UDINT).note(3, "numeric value of eError"));
    v
}

/// The locals of the terms of format 2: the held temperatures (starting
/// at each input's initial value), the periodic, 2-D and time tables'
/// lookups and values, the direction selections.
fn format2_locals(ir: &StIr) -> Vec<Var> {
    use super::super::decl::Value;
    let f = &ir.f2;
    let mut v = Vec::new();
    for t in &f.temperatures {
        v.push(
            Var::new(&t.held, LREAL)
                .init(Value::Real(t.initial_c))
                .note(2, format!("last valid reading of {}, degC", t.name)),
        );
    }
    if !f.periodic.is_empty() {
        for n in ["fPh", "fPu", "fPt"] {
            v.push(Var::new(n, LREAL));
        }
        v.push(Var::new("nPk", DINT));
        v.push(Var::new("nPk1", DINT));
        if f.any_periodic_cubic {
            for n in ["fPd0", "fPd1", "fPa2", "fPa3"] {
                v.push(Var::new(n, LREAL));
            }
        }
    }
    if !f.surfaces.is_empty() {
        for n in ["fBu", "fBs", "fBt", "fBlo", "fBhi"] {
            v.push(Var::new(n, LREAL));
        }
        for n in ["nBi", "nBj", "nBk"] {
            v.push(Var::new(n, DINT));
        }
    }
    if !f.time_tables.is_empty() {
        v.push(Var::new("fTu", LREAL));
        v.push(Var::new("fTf", LREAL));
        v.push(Var::new("nTi", DINT));
    }
    for p in &f.periodic {
        v.push(Var::new(format!("fPer{}", p.index), LREAL));
    }
    for s in &f.surfaces {
        v.push(Var::new(format!("fSurf{}", s.index), LREAL));
    }
    for t in &f.time_tables {
        v.push(Var::new(format!("fTime{}", t.index), LREAL));
    }
    for d in &ir.dir_sel {
        v.push(Var::new(format!("fDir{}", d.i), LREAL));
    }
    for d in &f.directions {
        v.push(Var::new(d.out.clone(), LREAL).note(2, "direction of the command, 0 at rest"));
    }
    v
}

/// `F_<p>IsFinite(fValue) : BOOL`, the finiteness test of the IEC dialect
/// (its body: `(fValue - fValue) = 0`, see the template).
pub(super) fn is_finite(ir: &StIr) -> Declaration {
    Declaration::new(
        &ir.names.f_is_finite,
        Kind::Function { returns: BOOL },
        vec![Block::new(Section::Input, vec![Var::new("fValue", LREAL)])],
    )
}
