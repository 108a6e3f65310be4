//! The terms of plan format 2 in `FB_<p>Comp`: periodic tables (the
//! position modulo one lead), two-dimensional tables (bilinear, held at the
//! edges), tables over the time since power-on, and the velocity and
//! temperature inputs that multiply a term.
//!
//! The runtime's layout ([`crate::lower`]) holds only the position terms, so
//! the block computes those as before (the runtime's straight-line program)
//! and then adds every term of format 2 — a term with a periodic, 2-D or
//! time table, or with an input — in plan order, each as the reference
//! [`CompensationPlan::term_um_at`] computes it: `((gain · v) · lever) ·
//! input`, with `v` the interpolation the reference performs (the same
//! operations in the same order), the factors that are exactly 1 left out
//! (`x · 1 = x`). So on the same inputs the block's offset is, bit for bit,
//! the runtime's offset of the position terms plus the reference's terms of
//! format 2 ([`WithTerms`] is that sum for the runtime's engine).
//!
//! A temperature reading that is not finite or lies outside its input's
//! range is replaced by the last valid one (initially the input's
//! `initial_c`) and sets the status bit `TemperatureHeld`; the test comes
//! before any arithmetic on the reading (TwinCAT stops on an operation on
//! NaN). The time since power-on is an input like a position: not finite,
//! the outputs are held with `NonFiniteInput`.

use super::super::decl::{Bound, GlobalRef, Type, LREAL};
use super::super::identifiers::{name, st_literal};
use super::comp::{ST_Q, ST_V};
use super::{Text, AXIS_NAMES};
use crate::core::error::Result;
use crate::core::machine::CamInterpolation;
use crate::plan::{CompensationPlan, Input, PlanInputs, Source, Term};
use gantrycomp_runtime as rt;
use serde::Serialize;

/// Whether the runtime's layout cannot hold term `t`: its value is a
/// periodic, 2-D or time table, or an input multiplies it.
pub fn is_format2(t: &Term) -> bool {
    t.input.is_some()
        || matches!(
            t.source,
            Source::Periodic { .. } | Source::Table2d { .. } | Source::TimeTable { .. }
        )
}

/// `plan` with its position terms only (the part the runtime's layout
/// holds): the terms of format 2 and their tables and inputs left out.
pub fn position_part(plan: &CompensationPlan) -> CompensationPlan {
    let mut p = plan.clone();
    for s in &mut p.slaves {
        s.terms.retain(|t| !is_format2(t));
    }
    p.temperatures.clear();
    p.periodic_tables.clear();
    p.tables_2d.clear();
    p.time_tables.clear();
    p
}

/// The runtime's offsets of the position part of a plan plus the
/// reference's terms of format 2 at fixed inputs (velocities, temperatures,
/// time since power-on): what `FB_<p>Comp` computes, as an
/// [`rt::Offsets`] for the runtime's engine (which adds the supervision).
/// A master outside a 2-D table counts as outside its tables.
pub struct WithTerms<'a> {
    /// The runtime's view of [`position_part`].
    pub view: rt::PlanView<'a, f64>,
    /// The whole plan.
    pub plan: &'a CompensationPlan,
    /// The inputs besides positions and directions (those come with each cycle).
    pub inputs: PlanInputs,
}

impl WithTerms<'_> {
    /// Whether `q_mm` lies outside a 2-D table of the plan (as the block
    /// tests it: the grid coordinate `(q − start) / spacing` below 0 or
    /// above the last node).
    pub fn outside_2d(plan: &CompensationPlan, q_mm: [f64; 3]) -> bool {
        plan.tables_2d.iter().any(|t| {
            (0..2).any(|k| {
                let u = (q_mm[t.masters[k].index()] - t.start_mm[k]) / t.spacing_mm[k];
                u < 0.0 || u > (t.len[k] - 1) as f64
            })
        })
    }
}

impl rt::Offsets<f64> for WithTerms<'_> {
    fn slaves(&self) -> usize {
        self.view.slaves()
    }
    fn master_of(&self, s: usize) -> Option<usize> {
        self.view.master_of(s)
    }
    fn limits(&self) -> rt::Limits<f64> {
        self.view.limits()
    }
    fn direction_dependent(&self) -> bool {
        self.view.direction_dependent()
    }
    fn raw_offsets(
        &self,
        q: [f64; 3],
        reverse: [bool; 3],
        scratch: &mut [f64; rt::plan::SCRATCH_SLOTS],
    ) -> ([f64; rt::plan::MAX_SLAVES], bool) {
        let (mut raw, outside) = self.view.raw_offsets(q, reverse, scratch);
        let mut inputs = self.inputs;
        inputs.q_mm = q;
        inputs.reverse = reverse;
        for (r, s) in raw.iter_mut().zip(&self.plan.slaves) {
            for t in s.terms.iter().filter(|t| is_format2(t)) {
                *r += match t.source {
                    // A position table's value as the runtime reads it
                    // (the block's `t<i>`), in its master's direction (the
                    // cycle's scratch is its working memory, not a result).
                    Source::Table { table } => {
                        let m = self.view.def().tables[table].master as usize;
                        let v = self.view.table_value(table, q[m], reverse[m]).0;
                        self.plan.term_product(t, v, &inputs)
                    }
                    _ => self.plan.term_um_at(t, &inputs),
                };
            }
        }
        (raw, outside || Self::outside_2d(self.plan, q))
    }
}

/// A table of format 2 as its fill function prints it (the fields of the
/// position tables' fill functions that the template reads).
#[derive(Serialize, Clone)]
pub(super) struct Fill {
    /// The values array.
    pub(super) name: String,
    /// The fill function.
    pub(super) fill: String,
    /// Its assignments.
    pub(super) lines: Vec<String>,
    /// No NC cam (the template asks).
    cam_name: String,
    cam_lines: Option<Vec<String>>,
}

/// An array of a table of format 2 in `GVL_<p>Tables`, sized by a constant
/// of `GVL_<p>Param`.
pub(super) struct Array {
    pub(super) name: String,
    /// `nLast<table>`: its last index.
    pub(super) last: String,
    pub(super) last_value: i64,
    pub(super) note: Option<String>,
}

/// A periodic table's evaluation into `out`.
#[derive(Serialize)]
pub(super) struct Periodic {
    pub(super) index: usize,
    pub(super) name: String,
    out: String,
    values: String,
    /// The slopes array (cubic), empty for linear tables.
    slopes: String,
    cubic: bool,
    q: &'static str,
    axis: &'static str,
    origin: String,
    lead: String,
    /// `lead` as a plain number for the comment.
    lead_text: String,
    /// Points per lead.
    n: String,
    /// Segment length `lead / n`, mm.
    h: String,
    /// `GVL_<p>Param.nLast<table>` in the dialect.
    last: String,
}

/// A 2-D table's evaluation into `out`.
#[derive(Serialize)]
pub(super) struct Surface {
    pub(super) index: usize,
    pub(super) name: String,
    out: String,
    values: String,
    /// Per axis: master position, start, spacing, last node as a real and
    /// its constant.
    axes: Vec<SurfaceAxis>,
    /// The stride of the second index (nodes along the first axis), a
    /// constant expression.
    stride: String,
}

#[derive(Serialize)]
struct SurfaceAxis {
    q: &'static str,
    name: &'static str,
    start: String,
    spacing: String,
    last_real: String,
    last: String,
    /// `nBi` / `nBj` and `fBs` / `fBt`.
    index: &'static str,
    frac: &'static str,
}

/// A time table's evaluation into `out`.
#[derive(Serialize)]
pub(super) struct TimeTab {
    pub(super) index: usize,
    pub(super) name: String,
    out: String,
    values: String,
    spacing: String,
    last_real: String,
    last: String,
}

/// A temperature input: its reading `aTemp_C[index]`, the held value, the range.
#[derive(Serialize)]
pub(super) struct Temperature {
    pub(super) index: usize,
    pub(super) name: String,
    pub(super) held: String,
    #[serde(skip)]
    pub(super) initial_c: f64,
    pub(super) min: String,
    pub(super) max: String,
    #[serde(skip)]
    pub(super) min_c: f64,
    #[serde(skip)]
    pub(super) max_c: f64,
}

/// Everything of format 2 the block and its lists need.
#[derive(Serialize, Default)]
pub(super) struct Format2 {
    pub(super) periodic: Vec<Periodic>,
    pub(super) surfaces: Vec<Surface>,
    pub(super) time_tables: Vec<TimeTab>,
    pub(super) temperatures: Vec<Temperature>,
    /// The direction inputs the terms read, one per master axis.
    pub(super) directions: Vec<Direction>,
    /// The fill functions of the tables of format 2, in the order above.
    pub(super) fills: Vec<Fill>,
    /// `GVL_<p>Param.nLastTemperature` (empty: no temperature input).
    pub(super) last_temperature: String,
    /// Some periodic table is cubic (the Hermite locals).
    pub(super) any_periodic_cubic: bool,
    /// The arrays of the tables of format 2 in `GVL_<p>Tables`.
    #[serde(skip)]
    pub(super) arrays: Vec<Array>,
    /// Per slave, the terms of format 2 as ST expressions (µm), in plan order.
    #[serde(skip)]
    pub(super) terms: Vec<Vec<String>>,
}

/// The direction input of one master axis: `+1` above the hysteresis band,
/// `−1` below it, `0` inside (the reference's [`crate::plan::direction_input`]).
#[derive(Serialize)]
pub(super) struct Direction {
    /// The commanded velocity it reads (`fVx` …).
    pub(super) v: &'static str,
    /// The local it sets (`fDirVx` …).
    pub(super) out: String,
    /// `GVL_<p>Param.fHysteresis_mm_min`.
    pub(super) band: String,
    /// The literals of the three values `+1`, `−1`, `0`.
    pub(super) values: [String; 3],
}

/// The local of the direction input of axis `k`.
fn direction_local(k: usize) -> String {
    format!("fDir{}", ST_V[k].trim_start_matches('f'))
}

/// `GVL_<p>Param.nLast…` in the dialect.
fn param(x: &Text, n: &str) -> String {
    format!("{}{n}", x.par)
}

/// `TRUNC(e)` as a DINT in the dialect.
pub(super) fn trunc(x: &Text, e: &str) -> String {
    match x.dialect {
        super::super::decl::Dialect::TwinCat => format!("TRUNC({e})"),
        super::super::decl::Dialect::Iec => format!("LINT_TO_DINT(TRUNC({e}))"),
    }
}

impl Format2 {
    /// The format-2 part of `plan` (empty for a plan without it).
    pub(super) fn new(plan: &CompensationPlan, prefix: &str, x: &Text) -> Result<Format2> {
        let mut f = Format2::default();
        let fill = |table: &str, arrays: &[(&String, &[f64])]| -> Result<Fill> {
            let mut lines = Vec::new();
            for (arr, vals) in arrays {
                for (i, &v) in vals.iter().enumerate() {
                    lines.push(format!("{}{arr}[{i}] := {};", x.tab, x.lit(v)));
                }
            }
            Ok(Fill {
                name: arrays[0].0.clone(),
                fill: name(&format!("F_{prefix}Fill{table}"))?,
                lines,
                cam_name: String::new(),
                cam_lines: None,
            })
        };
        let last_of = |arrays: &mut Vec<Array>, table: &str, n: usize, names: &[&String]| {
            let last = format!("nLast{table}");
            for (i, a) in names.iter().enumerate() {
                arrays.push(Array {
                    name: (*a).clone(),
                    last: last.clone(),
                    last_value: n as i64 - 1,
                    note: (i == 0).then(|| format!("table {table} of format 2")),
                });
            }
        };
        for (index, t) in plan.periodic_tables.iter().enumerate() {
            let values = name(&format!("a{}", t.name))?;
            let cubic = t.interpolation == CamInterpolation::Cubic;
            let slopes = if cubic {
                name(&format!("a{}_D", t.name))?
            } else {
                String::new()
            };
            let n = t.values.len();
            let mut arrays: Vec<(&String, &[f64])> = vec![(&values, &t.values)];
            if cubic {
                arrays.push((&slopes, &t.slopes));
            }
            f.fills.push(fill(&t.name, &arrays)?);
            let names: Vec<&String> = arrays.iter().map(|a| a.0).collect();
            last_of(&mut f.arrays, &t.name, n, &names);
            f.any_periodic_cubic |= cubic;
            f.periodic.push(Periodic {
                index,
                name: t.name.clone(),
                out: format!("fPer{index}"),
                values,
                slopes,
                cubic,
                q: ST_Q[t.master.index()],
                axis: AXIS_NAMES[t.master.index()],
                origin: x.operand(t.origin_mm),
                lead: x.operand(t.lead_mm),
                lead_text: st_literal(t.lead_mm),
                n: x.lit(n as f64),
                // The reference's `lead_mm / n`, computed the same way.
                h: x.operand(t.lead_mm / n as f64),
                last: param(x, &format!("nLast{}", t.name)),
            });
        }
        for (index, t) in plan.tables_2d.iter().enumerate() {
            let values = name(&format!("a{}", t.name))?;
            f.fills.push(fill(&t.name, &[(&values, &t.values)])?);
            last_of(&mut f.arrays, &t.name, t.values.len(), &[&values]);
            let mut axes = Vec::new();
            for (k, (index_var, frac)) in [("nBi", "fBs"), ("nBj", "fBt")].into_iter().enumerate() {
                let last = format!("nLast{}_{}", t.name, k);
                f.arrays.push(Array {
                    name: String::new(),
                    last: last.clone(),
                    last_value: t.len[k] as i64 - 1,
                    note: Some(format!(
                        "last node of {} along {}",
                        t.name,
                        AXIS_NAMES[t.masters[k].index()]
                    )),
                });
                axes.push(SurfaceAxis {
                    q: ST_Q[t.masters[k].index()],
                    name: AXIS_NAMES[t.masters[k].index()],
                    start: x.operand(t.start_mm[k]),
                    spacing: x.operand(t.spacing_mm[k]),
                    last_real: x.lit((t.len[k] - 1) as f64),
                    last: param(x, &last),
                    index: index_var,
                    frac,
                });
            }
            f.surfaces.push(Surface {
                index,
                name: t.name.clone(),
                out: format!("fSurf{index}"),
                values,
                stride: format!("({} + 1)", axes[0].last),
                axes,
            });
        }
        for (index, t) in plan.time_tables.iter().enumerate() {
            let values = name(&format!("a{}", t.name))?;
            f.fills.push(fill(&t.name, &[(&values, &t.values)])?);
            let n = t.values.len();
            last_of(&mut f.arrays, &t.name, n, &[&values]);
            f.time_tables.push(TimeTab {
                index,
                name: t.name.clone(),
                out: format!("fTime{index}"),
                values,
                spacing: x.operand(t.spacing_s),
                last_real: x.lit((n - 1) as f64),
                last: param(x, &format!("nLast{}", t.name)),
            });
        }
        for (index, t) in plan.temperatures.iter().enumerate() {
            let n = name(&t.name)?;
            f.temperatures.push(Temperature {
                index,
                held: format!("fTemp{index}_C"),
                initial_c: t.initial_c,
                min: param(x, &format!("fTempMin{n}_C")),
                max: param(x, &format!("fTempMax{n}_C")),
                min_c: t.min_c,
                max_c: t.max_c,
                name: n,
            });
        }
        if !plan.temperatures.is_empty() {
            f.last_temperature = param(x, "nLastTemperature");
        }
        for (k, v) in ST_V.iter().enumerate() {
            let used =
                plan.slaves.iter().flat_map(|s| &s.terms).any(
                    |t| matches!(t.input, Some(Input::Direction { axis }) if axis.index() == k),
                );
            if used {
                f.directions.push(Direction {
                    v,
                    out: direction_local(k),
                    band: param(x, "fHysteresis_mm_min"),
                    values: [x.lit(1.0), x.lit(-1.0), x.lit(0.0)],
                });
            }
        }
        f.terms = plan
            .slaves
            .iter()
            .map(|s| {
                s.terms
                    .iter()
                    .filter(|t| is_format2(t))
                    .map(|t| term(plan, t, x, &f.temperatures))
                    .collect()
            })
            .collect();
        Ok(f)
    }

    /// `ARRAY[0..GVL_<p>Param.nLastTemperature] OF LREAL`.
    pub(super) fn per_temperature(&self, gvl_param: &str) -> Type {
        LREAL.array(
            Bound::Lit(0),
            Bound::Const(
                GlobalRef::new(gvl_param, "nLastTemperature"),
                self.temperatures.len() as i64 - 1,
            ),
        )
    }
}

/// The ST expression of one term of format 2: `((gain · v) · lever) ·
/// input` as the reference computes it, the factors exactly 1 left out.
fn term(plan: &CompensationPlan, t: &Term, x: &Text, temps: &[Temperature]) -> String {
    let table = |v: String| {
        if t.gain == 1.0 {
            v
        } else {
            format!("{} * {v}", x.operand(t.gain))
        }
    };
    let mut e = match &t.source {
        // The reference's `gain · value`, folded here with the same operation.
        Source::Constant { value } => x.operand(t.gain * value),
        Source::Table { table: i } => {
            // A position table the block already evaluates (the runtime's
            // evaluation), in the direction of its master.
            let pt = &plan.tables[*i];
            match &pt.reverse {
                Some(_) => table(format!("fDir{i}")),
                None => table(format!("t{i}")),
            }
        }
        Source::Periodic { table: i } => table(format!("fPer{i}")),
        Source::Table2d { table: i } => table(format!("fSurf{i}")),
        Source::TimeTable { table: i } => table(format!("fTime{i}")),
    };
    if let Some(l) = &t.lever {
        match l.axis {
            Some(a) => {
                e = format!(
                    "{e} * ({} * ({} + {}))",
                    x.lit(1e-3),
                    x.operand(l.offset_mm),
                    ST_Q[a.index()]
                )
            }
            // The reference's `10⁻³ · (offset + 0)`, folded the same way.
            None => e = format!("{e} * {}", x.operand(1e-3 * (l.offset_mm + 0.0))),
        }
    }
    match &t.input {
        None => {}
        Some(Input::Velocity { axis }) => {
            e = format!("{e} * ({} * {})", x.lit(1e-3), ST_V[axis.index()])
        }
        Some(Input::Temperature {
            sensor,
            reference_c,
        }) => {
            let held = temps.get(*sensor).map_or("fTemp0_C", |t| t.held.as_str());
            e = format!("{e} * ({held} - {})", x.operand(*reference_c))
        }
        Some(Input::Direction { axis }) => e = format!("{e} * {}", direction_local(axis.index())),
    }
    e
}

/// The direction selections `fDir<i>` the terms of format 2 read: `(table,
/// flag)` of every direction-dependent position table a term of format 2
/// multiplies by an input.
pub(super) fn direction_selections(plan: &CompensationPlan) -> Vec<(usize, String)> {
    let mut v: Vec<(usize, String)> = plan
        .slaves
        .iter()
        .flat_map(|s| &s.terms)
        .filter(|t| is_format2(t))
        .filter_map(|t| match t.source {
            Source::Table { table } => plan.tables[table].reverse.as_ref().map(|_| {
                (
                    table,
                    format!("bRev{}", AXIS_NAMES[plan.tables[table].master.index()]),
                )
            }),
            _ => None,
        })
        .collect();
    v.sort();
    v.dedup();
    v
}
