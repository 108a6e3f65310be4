//! The plan as the runtime sees it: flat arrays of grids, tables, terms and
//! slaves ([`RuntimePlan`]) behind a [`rt::PlanDef`], and its binary image.

use crate::core::error::{LoweringError, Result};
use crate::core::machine::CamInterpolation;
use crate::plan::{CompensationPlan, Lever, Source, Table};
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
        let (terms, slaves) = terms_and_slaves(plan)?;
        let rp = RuntimePlan {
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
        rt::PlanView::new(rp.def()).map_err(LoweringError::Runtime)?;
        Ok(rp)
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
        Ok(rt::PlanView::new(self.def()).map_err(LoweringError::Runtime)?)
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

    /// The binary image of the plan (`runtime/plan.bin`).
    pub fn image(&self) -> Result<Vec<u8>> {
        let n = rt::image::image_len(
            self.slaves.len(),
            self.tables.len(),
            self.terms.len(),
            self.values.len(),
        );
        let mut out = vec![0u8; n];
        let used = rt::image::encode(&self.def(), &mut out).map_err(LoweringError::Image)?;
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

/// The runtime's terms `v·(a + b·q[axis])` and slaves of `plan`.
fn terms_and_slaves(
    plan: &CompensationPlan,
) -> Result<(Vec<rt::Term<f64>>, Vec<rt::SlaveDef>), LoweringError> {
    let count16 = |n: usize| u16::try_from(n).map_err(|_| LoweringError::TooMany("terms"));
    let mut terms = Vec::new();
    let mut slaves = Vec::new();
    for s in &plan.slaves {
        let first_term = count16(terms.len())?;
        for t in &s.terms {
            let source = match &t.source {
                Source::Table { table } => rt::Source::Table(
                    u16::try_from(*table).map_err(|_| LoweringError::TableIndex(*table))?,
                ),
                Source::Constant { value } => rt::Source::Constant(*value),
                Source::Periodic { .. } | Source::Table2d { .. } | Source::TimeTable { .. } => {
                    return Err(LoweringError::Unsupported {
                        target: "runtime",
                        what: "periodic, 2-D and time tables",
                    })
                }
            };
            if t.input.is_some() {
                return Err(LoweringError::Unsupported {
                    target: "runtime",
                    what: "velocity and temperature inputs",
                });
            }
            let (a, b, axis) = lever_factors(t.gain, t.lever.as_ref());
            terms.push(rt::Term { source, a, b, axis });
        }
        slaves.push(rt::SlaveDef {
            master: s.master.index() as u8,
            first_term,
            terms: count16(s.terms.len())?,
        });
    }
    Ok((terms, slaves))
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
