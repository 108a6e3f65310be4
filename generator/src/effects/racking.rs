//! Racking: beam yaw from the two X drives that the rigid model does not
//! hold (a beam that is not rigid, a mismatch while moving).

use super::{Columns, Context, Definition, Design, EffectKind, Forward, Param, Rows, State, Texts};
use crate::core::components::Component;

/// A beam yaw growing with X travel: tool-centre X changes by
/// `−γ·(x/1000)·(y − y_c)·10⁻³` µm.
#[derive(Debug, Clone, PartialEq)]
pub struct Racking {
    /// Yaw per metre of X travel γ, µrad/m.
    pub urad_per_m: f64,
    /// Centre of the drives, mm.
    pub y_c_mm: f64,
}

impl Forward for Racking {
    fn tool_error_um(&self, s: &State) -> [f64; 3] {
        let [x, y, _] = s.pos_mm;
        [
            -(self.urad_per_m * x / 1000.0) * (y - self.y_c_mm) * 1e-3,
            0.0,
            0.0,
        ]
    }
}

/// The definition of `racking`.
pub struct Def;

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "racking",
    what: "beam yaw from the two X drives that the model does not already hold (a beam that is not rigid, mismatch while moving)",
    shows: "tool-centre X, odd in y − y_c and growing with X travel",
    parameters: "γ, the yaw per metre of X travel, µrad/m",
    remedy: "match the x1/x2 servo gains, check the beam's stiffness; measure TX at several y to model the yaw",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::Racking
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, _score: &mut super::Score<'_>) -> Option<Design> {
        let yc = ctx.machine.gantry.drive_centre_y_mm;
        let mut cols = Columns::default();
        let mut rows = Rows::default();
        for o in ctx.obs {
            if o.component == Component::TX {
                let j = cols.col("beam");
                rows.push(j, -(o.pos_mm[0] / 1000.0) * (o.pos_mm[1] - yc) * 1e-3);
            }
            rows.end_row();
        }
        super::any_entry(&rows).then(|| Design {
            kind: EffectKind::Racking,
            labels: cols.into_labels(),
            rows,
            chosen: Vec::new(),
            form: String::new(),
            nonlinear: 0,
            subset: None,
            detrend: false,
            not_a_shape: true,
        })
    }
    fn fitted(&self, _design: &Design, coef: &[f64]) -> Vec<Param> {
        coef.iter()
            .map(|g| Param {
                name: "γ",
                of: None,
                value: *g,
                unit: "µrad/m",
            })
            .collect()
    }
    fn compensation(
        &self,
        _ctx: &Context<'_>,
        _design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        // The design's y_c is the machine's drive centre (`None`).
        coef.iter()
            .map(|&g| super::file::Compensation::RackingLinear {
                urad_per_m: g,
                y_c_mm: None,
            })
            .collect()
    }
    fn factor_label(&self, _design: &Design) -> String {
        "x·(y − y_c), m²".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        let o = &ctx.obs[i];
        o.pos_mm[0] / 1000.0 * (o.pos_mm[1] - ctx.machine.gantry.drive_centre_y_mm) / 1000.0
    }
}
