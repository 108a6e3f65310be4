//! The plan as the runtime sees it: flat arrays of grids, tables, terms and
//! slaves ([`RuntimePlan`]) behind a [`rt::PlanDef`], and its binary image.

use crate::core::error::{LoweringError, Result};
use crate::core::machine::CamInterpolation;
use crate::plan::{CompensationPlan, Input, Lever, Source, Table};
use gantrycomp_runtime as rt;
use gantrycomp_runtime::plan::{EQUIDISTANT, NO_AXIS, NO_REVERSE};

/// Owned arrays behind a [`rt::PlanDef`].
#[derive(Debug, Clone, PartialEq)]
pub struct RuntimePlan {
    /// Grids of X, Y, Z.
    pub grids: [rt::Grid<f64>; 3],
    /// All table values.
    pub values: Vec<f64>,
    /// Tables.
    pub tables: Vec<rt::TableDef>,
    /// Terms.
    pub terms: Vec<rt::Term<f64>>,
    /// Slaves.
    pub slaves: Vec<rt::SlaveDef>,
    /// Limits.
    pub limits: rt::Limits<f64>,
    /// Slave names, parallel to `slaves`.
    pub slave_names: Vec<String>,
    /// Periodic tables (format 2).
    pub periodic: Vec<rt::PeriodicDef<f64>>,
    /// Two-dimensional tables (format 2).
    pub tables_2d: Vec<rt::Table2dDef<f64>>,
    /// Tables over the time since power-on (format 2).
    pub time_tables: Vec<rt::TimeTableDef<f64>>,
    /// Temperature inputs (format 2).
    pub temperatures: Vec<rt::TemperatureDef<f64>>,
    /// The input of each term, parallel to `terms`, or empty when no term
    /// has one (format 2).
    pub inputs: Vec<Option<rt::Input<f64>>>,
}

/// An equidistant runtime grid.
fn eq_grid(start: f64, spacing: f64, len: u32) -> rt::Grid<f64> {
    rt::Grid {
        start_mm: start,
        inv_spacing: 1.0 / spacing,
        spacing_mm: spacing,
        len,
        positions: EQUIDISTANT,
    }
}

/// `(start, spacing, explicit positions)` of an axis' grid: what every
/// table of the axis must share.
type GridKey = (f64, f64, Option<Vec<f64>>);

/// The grids, table definitions and the value array while tables are laid out.
struct Layout {
    grids: [rt::Grid<f64>; 3],
    grid_of: [Option<GridKey>; 3],
    values: Vec<f64>,
    tables: Vec<rt::TableDef>,
}

impl RuntimePlan {
    /// Flatten `plan`. All tables of one master must share one grid, which
    /// `build_plan` guarantees; a hand-edited plan that breaks it is refused.
    pub fn from_plan(plan: &CompensationPlan) -> Result<RuntimePlan> {
        let mut layout = Layout {
            grids: [rt::Grid {
                start_mm: 0.0,
                inv_spacing: 0.0,
                spacing_mm: 0.0,
                len: 0,
                positions: EQUIDISTANT,
            }; 3],
            grid_of: [None, None, None],
            values: Vec::new(),
            tables: Vec::new(),
        };
        for t in &plan.tables {
            layout.table(t)?;
        }
        let (periodic, tables_2d, time_tables) = layout.ext_tables(plan)?;
        let (terms, inputs, slaves) = terms_and_slaves(plan)?;
        let rp = RuntimePlan {
            periodic,
            tables_2d,
            time_tables,
            temperatures: plan
                .temperatures
                .iter()
                .map(|t| rt::TemperatureDef {
                    min_c: t.min_c,
                    max_c: t.max_c,
                    initial_c: t.initial_c,
                })
                .collect(),
            inputs,
            grids: layout.grids,
            values: layout.values,
            tables: layout.tables,
            terms,
            slaves,
            limits: rt::Limits {
                max_offset_um: plan.limits.max_offset_um,
                max_step_um: plan.limits.max_step_um,
                hysteresis_mm_min: plan.limits.direction_hysteresis_mm_min,
            },
            slave_names: plan.slaves.iter().map(|s| s.name.clone()).collect(),
        };
        rt::PlanView::with_ext(rp.def(), rp.ext()).map_err(LoweringError::Runtime)?;
        Ok(rp)
    }

    /// The runtime's borrowed view of the format-2 arrays.
    pub fn ext(&self) -> rt::PlanExt<'_, f64> {
        rt::PlanExt {
            periodic: &self.periodic,
            tables_2d: &self.tables_2d,
            time_tables: &self.time_tables,
            temperatures: &self.temperatures,
            inputs: &self.inputs,
        }
    }

    /// The runtime's borrowed view of the arrays.
    pub fn def(&self) -> rt::PlanDef<'_, f64> {
        rt::PlanDef {
            grids: self.grids,
            values: &self.values,
            tables: &self.tables,
            terms: &self.terms,
            slaves: &self.slaves,
            limits: self.limits,
        }
    }

    /// The validated view (validation already passed in `from_plan`).
    pub fn view(&self) -> Result<rt::PlanView<'_, f64>> {
        Ok(rt::PlanView::with_ext(self.def(), self.ext()).map_err(LoweringError::Runtime)?)
    }

    /// The binary image.
    /// Check that an axis card can load the image of this plan (the card's
    /// buffer sizes, `gantrycomp_runtime::image::CARD_MAX_*`); the error
    /// says which axis holds most table values.
    pub fn check_card(&self) -> Result<(), LoweringError> {
        use rt::image::{CARD_MAX_TABLES, CARD_MAX_TERMS, CARD_MAX_VALUES};
        let (tables, terms, values) = (self.tables.len(), self.terms.len(), self.values.len());
        if tables <= CARD_MAX_TABLES && terms <= CARD_MAX_TERMS && values <= CARD_MAX_VALUES {
            return Ok(());
        }
        // Values per master axis: every table of an axis has its grid's length.
        let mut per_axis = [0usize; 3];
        for t in &self.tables {
            let a = (t.master as usize).min(2);
            let len = self.grids[a].len as usize * (t.interp as usize + 1);
            per_axis[a] += len * if t.reverse == NO_REVERSE { 1 } else { 2 };
        }
        let worst = (0..3).max_by_key(|&a| per_axis[a]).unwrap_or(0);
        let axis = ["x", "y", "z"][worst];
        let hint = if values > CARD_MAX_VALUES {
            format!(
                "fewer table points: axis {axis} holds {} values in tables of {} points; a larger \
                 `axes.{axis}.cam_spacing_mm` (or fewer `cam_positions_mm`, a linear \
                 `cam_interpolation`) makes them fit",
                per_axis[worst], self.grids[worst].len
            )
        } else {
            "fewer tables or terms (`compensation.direction_tables = false` drops the reverse \
             tables)"
                .to_string()
        };
        Err(LoweringError::CardCapacity {
            tables,
            terms,
            values,
            max_tables: CARD_MAX_TABLES,
            max_terms: CARD_MAX_TERMS,
            max_values: CARD_MAX_VALUES,
            hint,
        })
    }

    /// Load the image of this plan as an axis card does: into buffers of
    /// the card's sizes, in f32.
    pub fn load_card_f32<'b>(
        &self,
        image: &[u8],
        buf: &'b mut rt::image::CardPlanBuf<f32>,
    ) -> Result<rt::PlanView<'b, f32>, LoweringError> {
        self.check_card()?;
        buf.load(image).map_err(|e| match e {
            rt::image::ImageError::TooLarge => LoweringError::Capacity {
                what: "axis card",
                source: e,
            },
            e => LoweringError::F32(e),
        })
    }

    /// The binary image of the plan (`runtime/plan.bin`, format 2).
    pub fn image(&self) -> Result<Vec<u8>> {
        let n = rt::image::image_len_ext(&self.def(), &self.ext());
        let mut out = vec![0u8; n];
        let used = rt::image::encode_ext(&self.def(), &self.ext(), &mut out)
            .map_err(LoweringError::Image)?;
        out.truncate(used);
        Ok(out)
    }
}

fn value_index(n: usize) -> Result<u32, LoweringError> {
    u32::try_from(n).map_err(|_| LoweringError::TooMany("values"))
}

impl Layout {
    /// Lay out one table: its grid (the first table of an axis sets it),
    /// then its forward and reverse arrays at the end of the value array.
    fn table(&mut self, t: &Table) -> Result<(), LoweringError> {
        let m = t.master.index();
        let n = t.values.len();
        let len = u32::try_from(n).map_err(|_| LoweringError::TableTooLong(t.name.clone()))?;
        if len < 2 || t.spacing_mm.is_nan() || t.spacing_mm <= 0.0 {
            return Err(LoweringError::TableShape(t.name.clone()));
        }
        let (interp, arrays) = match t.interpolation {
            CamInterpolation::Linear => (rt::Interp::Linear, vec![&t.values]),
            CamInterpolation::Cubic => (rt::Interp::Cubic, vec![&t.values, &t.slopes]),
            CamInterpolation::Quintic => (
                rt::Interp::Quintic,
                vec![&t.values, &t.slopes, &t.curvatures],
            ),
        };
        if arrays.iter().any(|a| a.len() != n)
            || t.positions_mm.as_ref().is_some_and(|p| p.len() != n)
        {
            return Err(LoweringError::ArrayLengths(t.name.clone()));
        }
        self.grid(t, len)?;
        let forward = value_index(self.values.len())?;
        for a in arrays {
            self.values.extend_from_slice(a);
        }
        let reverse = match &t.reverse {
            None => NO_REVERSE,
            Some(r) => {
                let rev = match interp {
                    rt::Interp::Linear => vec![&r.values],
                    rt::Interp::Cubic => vec![&r.values, &r.slopes],
                    rt::Interp::Quintic => vec![&r.values, &r.slopes, &r.curvatures],
                };
                if rev.iter().any(|a| a.len() != n) {
                    return Err(LoweringError::ReverseLengths(t.name.clone()));
                }
                let at = value_index(self.values.len())?;
                for a in rev {
                    self.values.extend_from_slice(a);
                }
                at
            }
        };
        self.tables.push(rt::TableDef {
            master: m as u8,
            forward,
            reverse,
            interp,
        });
        Ok(())
    }

    /// The periodic, 2-D and time tables of `plan`, their values at the end
    /// of the value array (a periodic table's values and slopes each closed
    /// by their first, so that the segment after the last point needs no
    /// wrap in the cycle).
    #[allow(clippy::type_complexity)]
    fn ext_tables(
        &mut self,
        plan: &CompensationPlan,
    ) -> Result<
        (
            Vec<rt::PeriodicDef<f64>>,
            Vec<rt::Table2dDef<f64>>,
            Vec<rt::TimeTableDef<f64>>,
        ),
        LoweringError,
    > {
        let len32 = |n: usize, name: &str| {
            u32::try_from(n).map_err(|_| LoweringError::TableTooLong(name.to_string()))
        };
        let mut periodic = Vec::new();
        for p in &plan.periodic_tables {
            let n = p.values.len();
            let (interp, arrays) = match p.interpolation {
                CamInterpolation::Linear => (rt::Interp::Linear, vec![&p.values]),
                CamInterpolation::Cubic => (rt::Interp::Cubic, vec![&p.values, &p.slopes]),
                CamInterpolation::Quintic => {
                    return Err(LoweringError::Unsupported {
                        target: "runtime",
                        what: "quintic periodic tables",
                    })
                }
            };
            let positive = p.lead_mm > 0.0 && p.lead_mm.is_finite();
            if n < 2 || !positive {
                return Err(LoweringError::TableShape(p.name.clone()));
            }
            if arrays.iter().any(|a| a.len() != n) {
                return Err(LoweringError::ArrayLengths(p.name.clone()));
            }
            let at = value_index(self.values.len())?;
            for a in arrays {
                self.values.extend_from_slice(a);
                self.values.push(a[0]);
            }
            periodic.push(rt::PeriodicDef {
                master: p.master.index() as u8,
                interp,
                origin_mm: p.origin_mm,
                inv_h: n as f64 / p.lead_mm,
                h_mm: p.lead_mm / n as f64,
                len: len32(n, &p.name)?,
                values: at,
            });
        }
        let mut tables_2d = Vec::new();
        for t in &plan.tables_2d {
            let ok = t.len.iter().all(|&n| n >= 2)
                && t.spacing_mm.iter().all(|&h| h > 0.0 && h.is_finite())
                && t.masters[0] != t.masters[1];
            if !ok {
                return Err(LoweringError::TableShape(t.name.clone()));
            }
            if t.values.len() != t.len[0] * t.len[1] {
                return Err(LoweringError::ArrayLengths(t.name.clone()));
            }
            let at = value_index(self.values.len())?;
            self.values.extend_from_slice(&t.values);
            tables_2d.push(rt::Table2dDef {
                masters: t.masters.map(|a| a.index() as u8),
                grids: [
                    eq_grid(t.start_mm[0], t.spacing_mm[0], len32(t.len[0], &t.name)?),
                    eq_grid(t.start_mm[1], t.spacing_mm[1], len32(t.len[1], &t.name)?),
                ],
                values: at,
            });
        }
        let mut time_tables = Vec::new();
        for t in &plan.time_tables {
            let positive = t.spacing_s > 0.0 && t.spacing_s.is_finite();
            if t.values.len() < 2 || !positive {
                return Err(LoweringError::TableShape(t.name.clone()));
            }
            let at = value_index(self.values.len())?;
            self.values.extend_from_slice(&t.values);
            time_tables.push(rt::TimeTableDef {
                grid: eq_grid(0.0, t.spacing_s, len32(t.values.len(), &t.name)?),
                values: at,
            });
        }
        Ok((periodic, tables_2d, time_tables))
    }

    /// The grid of `t`'s axis: set by the first table of the axis (its
    /// explicit positions go into the value array), equal for the others.
    fn grid(&mut self, t: &Table, len: u32) -> Result<(), LoweringError> {
        let m = t.master.index();
        let this = (t.start_mm, t.spacing_mm, t.positions_mm.clone());
        match &self.grid_of[m] {
            None => {
                let mut g = rt::Grid {
                    start_mm: t.start_mm,
                    inv_spacing: 1.0 / t.spacing_mm,
                    spacing_mm: t.spacing_mm,
                    len,
                    positions: EQUIDISTANT,
                };
                if let Some(p) = &t.positions_mm {
                    g.positions = value_index(self.values.len())?;
                    self.values.extend_from_slice(p);
                }
                self.grids[m] = g;
                self.grid_of[m] = Some(this);
                Ok(())
            }
            Some(g) if g == &this && self.grids[m].len == len => Ok(()),
            Some(_) => Err(LoweringError::SharedGrid {
                table: t.name.clone(),
                axis: t.master.name(),
            }),
        }
    }
}

/// The runtime's terms `v·(a + b·q[axis])·x`, their inputs `x` (empty
/// when no term has one) and the slaves of `plan`. A velocity input's
/// 10⁻³ (mm/min → m/min) goes into `a` and `b`: the runtime multiplies by
/// the velocity in mm/min.
#[allow(clippy::type_complexity)]
fn terms_and_slaves(
    plan: &CompensationPlan,
) -> Result<
    (
        Vec<rt::Term<f64>>,
        Vec<Option<rt::Input<f64>>>,
        Vec<rt::SlaveDef>,
    ),
    LoweringError,
> {
    let count16 = |n: usize| u16::try_from(n).map_err(|_| LoweringError::TooMany("terms"));
    let index16 = |i: usize| u16::try_from(i).map_err(|_| LoweringError::TableIndex(i));
    let mut terms = Vec::new();
    let mut inputs = Vec::new();
    let mut slaves = Vec::new();
    for s in &plan.slaves {
        let first_term = count16(terms.len())?;
        for t in &s.terms {
            let source = match &t.source {
                Source::Table { table } => rt::Source::Table(index16(*table)?),
                Source::Constant { value } => rt::Source::Constant(*value),
                Source::Periodic { table } => rt::Source::Periodic(index16(*table)?),
                Source::Table2d { table } => rt::Source::Table2d(index16(*table)?),
                Source::TimeTable { table } => rt::Source::TimeTable(index16(*table)?),
            };
            let (mut a, mut b, axis) = lever_factors(t.gain, t.lever.as_ref());
            let input = match &t.input {
                None => None,
                Some(Input::Velocity { axis }) => {
                    a *= 1e-3;
                    b *= 1e-3;
                    Some(rt::Input::Velocity(axis.index() as u8))
                }
                Some(Input::Temperature {
                    sensor,
                    reference_c,
                }) => Some(rt::Input::Temperature {
                    sensor: u8::try_from(*sensor)
                        .map_err(|_| LoweringError::TooMany("temperatures"))?,
                    reference_c: *reference_c,
                }),
                Some(Input::Direction { axis }) => Some(rt::Input::Direction(axis.index() as u8)),
            };
            terms.push(rt::Term { source, a, b, axis });
            inputs.push(input);
        }
        slaves.push(rt::SlaveDef {
            master: s.master.index() as u8,
            first_term,
            terms: count16(s.terms.len())?,
        });
    }
    if inputs.iter().all(Option::is_none) {
        inputs.clear();
    }
    Ok((terms, inputs, slaves))
}

/// `gain · v · lever` as the runtime's `v · (a + b·q[axis])`: without a
/// lever `a = gain`; with one (`(offset_mm + q[axis])·10⁻³`) `a =
/// gain·offset_mm·10⁻³` and `b = gain·10⁻³` (0 for a constant lever).
fn lever_factors(gain: f64, lever: Option<&Lever>) -> (f64, f64, u8) {
    match lever {
        None => (gain, 0.0, NO_AXIS),
        Some(l) => (
            gain * l.offset_mm * 1e-3,
            if l.axis.is_some() { gain * 1e-3 } else { 0.0 },
            l.axis.map_or(NO_AXIS, |a| a.index() as u8),
        ),
    }
}
