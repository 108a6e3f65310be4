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
    parameters: "γ, the yaw per metre of X travel, µrad/m; or c, the extra yaw as a multiple of the calibrated drive difference EXX2 − EXX1, 1",
    remedy: "match the x1/x2 servo gains, check the beam's stiffness; measure TX at several y to model the yaw",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::Racking
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        // Two forms: the rigid beam's yaw linear in x (γ), and a beam that
        // does not follow the rigid interpolation of the drives, whose
        // extra yaw is a multiple c of the calibrated drive difference
        // `EXX2 − EXX1` at x (the model's racking `(EXX1 − EXX2)/L` at the
        // point, µrad). The one that lowers the gap more is kept.
        let yc = ctx.machine.gantry.drive_centre_y_mm;
        let mut best: Option<(f64, Design)> = None;
        for form in [Form::Linear, Form::DriveDifference] {
            let mut cols = Columns::default();
            let mut rows = Rows::default();
            for (i, o) in ctx.obs.iter().enumerate() {
                if o.component == Component::TX {
                    let v = match form {
                        Form::Linear => -(o.pos_mm[0] / 1000.0) * (o.pos_mm[1] - yc) * 1e-3,
                        // η·(EXX2 − EXX1) = ((y − y_c)/L)·(−racking·L/1000).
                        Form::DriveDifference => -(o.pos_mm[1] - yc) * ctx.racking_urad[i] * 1e-3,
                    };
                    let j = cols.col(form.label());
                    rows.push(j, v);
                }
                rows.end_row();
            }
            if !super::any_entry(&rows) {
                continue;
            }
            let d = Design {
                kind: EffectKind::Racking,
                labels: cols.into_labels(),
                rows,
                chosen: Vec::new(),
                form: form.words().into(),
                nonlinear: 0,
                subset: None,
                detrend: false,
                not_a_shape: true,
            };
            let s = score.score(&d);
            if best.as_ref().is_none_or(|b| s > b.0) {
                best = Some((s, d));
            }
        }
        best.map(|b| b.1)
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        coef.iter()
            .zip(&design.labels)
            .map(|(v, l)| {
                if l == Form::DriveDifference.label() {
                    Param {
                        name: "c",
                        of: Some("EXX2 − EXX1".into()),
                        value: *v,
                        unit: "1",
                        se: None,
                    }
                } else {
                    Param {
                        name: "γ",
                        of: None,
                        value: *v,
                        unit: "µrad/m",
                        se: None,
                    }
                }
            })
            .collect()
    }
    fn compensation(
        &self,
        _ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        // The linear design's y_c is the machine's drive centre (`None`);
        // the drive-difference form's coefficient is the factor c.
        let drive_difference = Form::of(design) == Form::DriveDifference;
        coef.iter()
            .map(|&g| {
                if drive_difference {
                    super::file::Compensation::RackingDriveDifference { factor: g }
                } else {
                    super::file::Compensation::RackingLinear {
                        urad_per_m: g,
                        y_c_mm: None,
                    }
                }
            })
            .collect()
    }
    fn factor_label(&self, design: &Design) -> String {
        if Form::of(design) == Form::DriveDifference {
            "η·(EXX2 − EXX1), µm".into()
        } else {
            "x·(y − y_c), m²".into()
        }
    }
    fn factor(&self, ctx: &Context<'_>, design: &Design, i: usize) -> f64 {
        let o = &ctx.obs[i];
        let yc = ctx.machine.gantry.drive_centre_y_mm;
        match Form::of(design) {
            Form::DriveDifference => -(o.pos_mm[1] - yc) * ctx.racking_urad[i] * 1e-3,
            Form::Linear => o.pos_mm[0] / 1000.0 * (o.pos_mm[1] - yc) / 1000.0,
        }
    }
}

/// The two forms of racking the diagnosis fits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// Yaw linear in x: `−γ·(x/1000)·(y − y_c)·10⁻³` µm.
    Linear,
    /// A multiple of the calibrated drive difference:
    /// `c·η·(EXX2(x) − EXX1(x))` µm, `η = (y − y_c)/L` (the effects
    /// file's `RackingDriveDifference { factor: c }`).
    DriveDifference,
}

impl Form {
    /// The column label of the form.
    pub fn label(self) -> &'static str {
        match self {
            Form::Linear => "beam",
            Form::DriveDifference => "drive difference",
        }
    }
    /// The form in words (a design's `form`).
    pub fn words(self) -> &'static str {
        match self {
            Form::Linear => "yaw linear in X travel",
            Form::DriveDifference => {
                "a non-rigid beam: the extra yaw a multiple of the calibrated drive difference EXX2 − EXX1"
            }
        }
    }
    /// The form of a racking design.
    pub fn of(design: &Design) -> Form {
        if design
            .labels
            .iter()
            .any(|l| l == Form::DriveDifference.label())
        {
            Form::DriveDifference
        } else {
            Form::Linear
        }
    }
}
