//! The plan's arrays rounded to f32, as the single-precision path of the
//! runtime stores them (each number rounded to nearest once; the error
//! bound of the rounding is `gantrycomp_runtime::bounds::f32_rounding_um`).

use super::RuntimePlan;
use crate::core::error::{LoweringError, Result};
use gantrycomp_runtime as rt;

/// The f32 copies of a [`RuntimePlan`]'s numbers (tables and slaves are
/// shared with it: they hold indices only).
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimePlanF32 {
    /// Grids of X, Y, Z.
    pub grids: [rt::Grid<f32>; 3],
    /// All table values.
    pub values: Vec<f32>,
    /// Terms.
    pub terms: Vec<rt::Term<f32>>,
    /// Limits.
    pub limits: rt::Limits<f32>,
    /// Periodic tables.
    pub periodic: Vec<rt::PeriodicDef<f32>>,
    /// Two-dimensional tables.
    pub tables_2d: Vec<rt::Table2dDef<f32>>,
    /// Time tables.
    pub time_tables: Vec<rt::TimeTableDef<f32>>,
    /// Temperature inputs.
    pub temperatures: Vec<rt::TemperatureDef<f32>>,
    /// Term inputs (parallel to the terms, or empty).
    pub inputs: Vec<Option<rt::Input<f32>>>,
}

/// A grid rounded to f32.
fn grid32(g: &rt::Grid<f64>) -> rt::Grid<f32> {
    rt::Grid {
        start_mm: g.start_mm as f32,
        inv_spacing: g.inv_spacing as f32,
        spacing_mm: g.spacing_mm as f32,
        len: g.len,
        positions: g.positions,
    }
}

impl RuntimePlanF32 {
    /// Round every number of `rp` to f32.
    pub fn new(rp: &RuntimePlan) -> RuntimePlanF32 {
        let f = |v: f64| v as f32;
        RuntimePlanF32 {
            grids: rp.grids.map(|g| grid32(&g)),
            periodic: rp
                .periodic
                .iter()
                .map(|p| rt::PeriodicDef {
                    master: p.master,
                    interp: p.interp,
                    origin_mm: f(p.origin_mm),
                    inv_h: f(p.inv_h),
                    h_mm: f(p.h_mm),
                    len: p.len,
                    values: p.values,
                })
                .collect(),
            tables_2d: rp
                .tables_2d
                .iter()
                .map(|t| rt::Table2dDef {
                    masters: t.masters,
                    grids: [grid32(&t.grids[0]), grid32(&t.grids[1])],
                    values: t.values,
                })
                .collect(),
            time_tables: rp
                .time_tables
                .iter()
                .map(|t| rt::TimeTableDef {
                    grid: grid32(&t.grid),
                    values: t.values,
                })
                .collect(),
            temperatures: rp
                .temperatures
                .iter()
                .map(|t| rt::TemperatureDef {
                    min_c: f(t.min_c),
                    max_c: f(t.max_c),
                    initial_c: f(t.initial_c),
                })
                .collect(),
            inputs: rp
                .inputs
                .iter()
                .map(|i| {
                    i.map(|i| match i {
                        rt::Input::Velocity(k) => rt::Input::Velocity(k),
                        rt::Input::Direction(k) => rt::Input::Direction(k),
                        rt::Input::Temperature {
                            sensor,
                            reference_c,
                        } => rt::Input::Temperature {
                            sensor,
                            reference_c: f(reference_c),
                        },
                    })
                })
                .collect(),
            values: rp.values.iter().map(|&v| f(v)).collect(),
            terms: rp
                .terms
                .iter()
                .map(|t| rt::Term {
                    source: match t.source {
                        rt::Source::Table(i) => rt::Source::Table(i),
                        rt::Source::Constant(v) => rt::Source::Constant(f(v)),
                        rt::Source::Periodic(i) => rt::Source::Periodic(i),
                        rt::Source::Table2d(i) => rt::Source::Table2d(i),
                        rt::Source::TimeTable(i) => rt::Source::TimeTable(i),
                    },
                    a: f(t.a),
                    b: f(t.b),
                    axis: t.axis,
                })
                .collect(),
            limits: rt::Limits {
                max_offset_um: f(rp.limits.max_offset_um),
                max_step_um: f(rp.limits.max_step_um),
                hysteresis_mm_min: f(rp.limits.hysteresis_mm_min),
            },
        }
    }

    /// The runtime's view of the f32 arrays with the tables and slaves of `rp`.
    pub fn def<'a>(&'a self, rp: &'a RuntimePlan) -> rt::PlanDef<'a, f32> {
        rt::PlanDef {
            grids: self.grids,
            values: &self.values,
            tables: &rp.tables,
            terms: &self.terms,
            slaves: &rp.slaves,
            limits: self.limits,
        }
    }

    /// The runtime's view of the f32 format-2 arrays.
    pub fn ext(&self) -> rt::PlanExt<'_, f32> {
        rt::PlanExt {
            periodic: &self.periodic,
            tables_2d: &self.tables_2d,
            time_tables: &self.time_tables,
            temperatures: &self.temperatures,
            inputs: &self.inputs,
        }
    }

    /// The validated view (the rounding can make a plan invalid, e.g. a
    /// spacing that underflows).
    pub fn view<'a>(&'a self, rp: &'a RuntimePlan) -> Result<rt::PlanView<'a, f32>> {
        Ok(rt::PlanView::with_ext(self.def(rp), self.ext()).map_err(LoweringError::Runtime)?)
    }
}
