//! Sag: the crossbeam's deflection with the saddle's position.

use super::{Columns, Context, Definition, Design, EffectKind, Forward, Param, Rows, State, Texts};
use crate::core::components::Component;

/// The shape of the deflection over the span, `u ∈ [0, 1]`, 1 at mid-span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SagShape {
    /// `4u(1 − u)`.
    Parabola,
    /// `16u²(1 − u)²`: a simply supported beam's deflection under a load
    /// at `u` (`∝ a²b²`).
    PointLoad,
}

impl SagShape {
    /// Every shape.
    pub const ALL: [SagShape; 2] = [SagShape::Parabola, SagShape::PointLoad];

    /// Its name in the effects file.
    pub fn key(self) -> &'static str {
        match self {
            SagShape::Parabola => "parabola",
            SagShape::PointLoad => "point_load",
        }
    }

    /// The shape of an effects-file name.
    pub fn from_key(key: &str) -> Option<SagShape> {
        SagShape::ALL.into_iter().find(|s| s.key() == key)
    }

    /// `max |d²shape/du²|` over the span.
    pub fn max_second_derivative(self) -> f64 {
        match self {
            // −8 everywhere.
            SagShape::Parabola => 8.0,
            // 16·(2 − 12u + 12u²): 32 at the ends, −16 at mid-span.
            SagShape::PointLoad => 32.0,
        }
    }

    /// `|d shape/du|` at the ends of the span: the slope jump where the
    /// shape is held beyond them.
    pub fn end_slope(self) -> f64 {
        match self {
            SagShape::Parabola => 4.0,
            SagShape::PointLoad => 0.0,
        }
    }

    /// The shape at `u` (clamped to the span).
    pub fn at(self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self {
            SagShape::Parabola => 4.0 * u * (1.0 - u),
            SagShape::PointLoad => 16.0 * u * u * (1.0 - u) * (1.0 - u),
        }
    }
    fn name(self) -> &'static str {
        match self {
            SagShape::Parabola => "4u(1 − u)",
            SagShape::PointLoad => "16u²(1 − u)² (a load moving on a supported beam)",
        }
    }
}

/// Crossbeam sag: tool-centre Z changes by `−sag·shape(u)`,
/// `u = (y − y0)/span`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sag {
    /// Deflection at mid-span, µm (positive: down).
    pub sag_um: f64,
    /// Start of the span, mm.
    pub y0_mm: f64,
    /// Length of the span, mm (> 0).
    pub span_mm: f64,
    /// Shape of the deflection.
    pub shape: SagShape,
}

impl Forward for Sag {
    fn tool_error_um(&self, s: &State) -> [f64; 3] {
        let u = (s.pos_mm[1] - self.y0_mm) / self.span_mm.max(1e-9);
        [0.0, 0.0, -self.sag_um * self.shape.at(u)]
    }
}

/// The definition of `sag`.
pub struct Def;

/// Column of the support at drive x1 sinking (µm at u = 0).
const SUPPORT_X1: &str = "support x1";
/// Column of the support at drive x2 sinking (µm at u = 1).
const SUPPORT_X2: &str = "support x2";
/// χ²(2) at 0.1 %: what the skewed form's two more columns must gain.
const SKEW_CHI2: f64 = 13.82;

/// The spans tried: the Y stroke, and the beam between the two X drives.
fn spans(ctx: &Context<'_>) -> [(SagShape, f64, f64, &'static str); 3] {
    let g = &ctx.machine.gantry;
    let stroke = ctx.machine.axes.y.stroke_mm;
    let y1 = g.drive_centre_y_mm - 0.5 * g.drive_spacing_mm;
    [
        (SagShape::Parabola, 0.0, stroke, "over the Y stroke"),
        (
            SagShape::Parabola,
            y1,
            g.drive_spacing_mm,
            "between the X drives",
        ),
        (
            SagShape::PointLoad,
            y1,
            g.drive_spacing_mm,
            "between the X drives",
        ),
    ]
}

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "sag",
    what: "crossbeam deflection with the saddle's position",
    shows: "EZX / TZ changing with y like a beam's deflection",
    parameters: "the sag at mid-span, µm (positive: down), and the shape of the deflection; with unequal supports also S1, S2, how far each drive's support sinks, µm",
    remedy: "measure EZX / TZ at several saddle positions y and add the deflection to the model",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::Sag
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        // The calibration of the beam's straightness EZX saw the sag at
        // its own saddle position: the gap is the change from there.
        let y_ref = ctx
            .sources
            .get(&Component::EZX)
            .map_or(ctx.machine.gantry.drive_centre_y_mm, |s| s.pos_mm[1]);
        let mut best: Option<(f64, Design)> = None;
        let g = &ctx.machine.gantry;
        let y1 = g.drive_centre_y_mm - 0.5 * g.drive_spacing_mm;
        // The forms: each span and shape alone, and the beam between the
        // drives on supports that sink unequally (each drive's support
        // under its share of the saddle's weight, `(1 − u)²` and `u²`):
        // a deflection that is not symmetric about mid-span. The skewed
        // form has two more columns; it is taken only when it lowers the
        // gap by more than a χ²(2) at 0.1 % beyond the best symmetric one.
        let skewed = (
            SagShape::PointLoad,
            y1,
            g.drive_spacing_mm,
            "between the X drives",
        );
        for (form, (shape, y0, span, where_)) in spans(ctx)
            .into_iter()
            .map(|s| (false, s))
            .chain([(true, skewed)])
        {
            let mut cols = Columns::default();
            let mut rows = Rows::default();
            let u = |y: f64| ((y - y0) / span.max(1e-9)).clamp(0.0, 1.0);
            let at = |y: f64| shape.at(u(y));
            for o in ctx.obs {
                if matches!(o.component, Component::TZ | Component::EZX) {
                    let j = cols.col("beam");
                    rows.push(j, -(at(o.pos_mm[1]) - at(y_ref)));
                    if form {
                        let (a, r) = (u(o.pos_mm[1]), u(y_ref));
                        let j = cols.col(SUPPORT_X1);
                        rows.push(j, -((1.0 - a).powi(2) - (1.0 - r).powi(2)));
                        let j = cols.col(SUPPORT_X2);
                        rows.push(j, -(a * a - r * r));
                    }
                }
                rows.end_row();
            }
            if !super::any_entry(&rows) {
                return None;
            }
            let d = Design {
                kind: EffectKind::Sag,
                labels: cols.into_labels(),
                rows,
                chosen: vec![
                    Param {
                        name: "y0",
                        of: None,
                        value: y0,
                        unit: "mm",
                        se: None,
                    },
                    Param {
                        name: "span",
                        of: None,
                        value: span,
                        unit: "mm",
                        se: None,
                    },
                ],
                form: if form {
                    format!(
                        "shape {} {where_}, on supports that sink unequally",
                        shape.name()
                    )
                } else {
                    format!("shape {} {where_}", shape.name())
                },
                nonlinear: 0,
                subset: None,
                detrend: false,
                not_a_shape: false,
            };
            let s = score.score(&d) - if form { SKEW_CHI2 } else { 0.0 };
            if best.as_ref().is_none_or(|(b, _)| s > *b) {
                best = Some((s, d));
            }
        }
        best.map(|(_, d)| d)
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        coef.iter()
            .zip(&design.labels)
            .map(|(s, l)| Param {
                name: match l.as_str() {
                    SUPPORT_X1 => "S1",
                    SUPPORT_X2 => "S2",
                    _ => "sag",
                },
                of: (l != "beam").then(|| l.clone()),
                value: *s,
                unit: "µm",
                se: None,
            })
            .collect()
    }
    fn compensation(
        &self,
        ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        let value = |name: &str| {
            design
                .chosen
                .iter()
                .find(|p| p.name == name)
                .map(|p| p.value)
        };
        let (Some(y0_mm), Some(span_mm), Some(&sag_um)) =
            (value("y0"), value("span"), coef.first())
        else {
            return Vec::new();
        };
        let Some(shape) = SagShape::ALL
            .into_iter()
            .find(|s| design.form.starts_with(&format!("shape {}", s.name())))
        else {
            return Vec::new();
        };
        // The saddle position of the EZX calibration, as the design has it.
        let reference_y_mm = ctx
            .sources
            .get(&Component::EZX)
            .map_or(ctx.machine.gantry.drive_centre_y_mm, |s| s.pos_mm[1]);
        // The skewed form's supports (its columns are −((1 − u)² − (1 − r)²)
        // and −(u² − r²), the file's form).
        let support = |label: &str| design.coef_of(coef, label).unwrap_or(0.0);
        vec![super::file::Compensation::Sag {
            sag_um,
            y0_mm,
            span_mm,
            shape,
            reference_y_mm: Some(reference_y_mm),
            sag_at_x_end_um: None,
            supports_um: [support(SUPPORT_X1), support(SUPPORT_X2)],
        }]
    }
    fn factor_label(&self, _design: &Design) -> String {
        "saddle position y, mm".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        ctx.obs[i].pos_mm[1]
    }
}
