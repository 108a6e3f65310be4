//! Abbe: a lever the model lacks (a tool length, a measuring arm) times the
//! machine's angular errors.

use super::{Columns, Context, Definition, Design, EffectKind, Forward, Param, Rows, State, Texts};
use crate::core::components::{Axis, Component};

/// A lever `lever_mm` the model lacks, times an angular error about axis
/// `about` that varies along axis `along`: `Θ = urad + urad_per_mm·q[along]`
/// µrad; the tool centre moves by `Θ × lever` (µm: µrad·mm·10⁻³). (With a
/// constant angle it is a constant offset, which no data tell from a datum
/// shift: the angle must vary to be seen.)
#[derive(Debug, Clone, PartialEq)]
pub struct Abbe {
    /// The missing lever (tool offset), mm.
    pub lever_mm: [f64; 3],
    /// The axis the angular error turns about.
    pub about: Axis,
    /// Angle at `q[along] = 0`, µrad.
    pub urad: f64,
    /// Change of the angle per mm along `along`, µrad/mm.
    pub urad_per_mm: f64,
    /// The axis along which the angle changes.
    pub along: Axis,
}

/// `θ × ℓ·10⁻³`: the tool-centre error (µm) of a lever ℓ (mm) turned by θ
/// (µrad), to first order.
pub fn cross_um(theta_urad: [f64; 3], lever_mm: [f64; 3]) -> [f64; 3] {
    let [a, b, c] = theta_urad;
    let [l1, l2, l3] = lever_mm;
    [
        (b * l3 - c * l2) * 1e-3,
        (c * l1 - a * l3) * 1e-3,
        (a * l2 - b * l1) * 1e-3,
    ]
}

impl Forward for Abbe {
    fn tool_error_um(&self, s: &State) -> [f64; 3] {
        let mut theta = [0.0; 3];
        theta[self.about.index()] = self.urad + self.urad_per_mm * s.pos_mm[self.along.index()];
        cross_um(theta, self.lever_mm)
    }
}

/// The definition of `abbe`.
pub struct Def;

const LEVERS: [&str; 3] = ["lever x", "lever y", "lever z"];

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "abbe",
    what:
        "an offset the model lacks (tool length, measuring arm) times the calibrated angular errors",
    shows: "tool-centre errors following an angular curve, along any axis",
    parameters: "the missing lever along x, y and z, mm",
    remedy:
        "set the tool (or measuring-arm) offset in the machine configuration (`tool.offset_mm`)",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::Abbe
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        // Whether the beam's racking yaw turns the lever too depends on
        // what the calibrated yaw holds (an angular interferometer on the
        // beam sees the racking already): both forms are tried.
        let mut best: Option<(f64, Design)> = None;
        for with_racking in [false, true] {
            let mut cols = Columns::default();
            let mut rows = Rows::default();
            for (i, (o, th)) in ctx.obs.iter().zip(ctx.theta_urad).enumerate() {
                let k = match o.component {
                    Component::TX => Some(0),
                    Component::TY => Some(1),
                    Component::TZ => Some(2),
                    _ => None,
                };
                let mut th = *th;
                if with_racking {
                    th[2] += ctx.racking_urad[i];
                }
                if let Some(k) = k {
                    for (l, label) in LEVERS.iter().enumerate() {
                        let mut unit = [0.0; 3];
                        unit[l] = 1.0;
                        let v = cross_um(th, unit)[k];
                        if v != 0.0 {
                            let j = cols.col(label);
                            rows.push(j, v);
                        }
                    }
                }
                rows.end_row();
            }
            if !super::any_entry(&rows) {
                return None;
            }
            let d = Design {
                kind: EffectKind::Abbe,
                labels: cols.into_labels(),
                rows,
                chosen: Vec::new(),
                form: if with_racking {
                    "the lever turned by the carriages' angles and the beam's racking yaw".into()
                } else {
                    "the lever turned by the carriages' calibrated angles".into()
                },
                nonlinear: 0,
                subset: None,
                detrend: false,
                not_a_shape: false,
            };
            let s = score.score(&d);
            if best.as_ref().is_none_or(|(b, _)| s > *b) {
                best = Some((s, d));
            }
        }
        best.map(|(_, d)| d)
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        design
            .labels
            .iter()
            .zip(coef)
            .map(|(l, v)| Param {
                name: "lever",
                of: Some(l.trim_start_matches("lever ").to_string()),
                value: *v,
                unit: "mm",
                se: None,
            })
            .collect()
    }
    fn compensation(
        &self,
        _ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        let mut lever_mm = [0.0; 3];
        for (l, v) in design.labels.iter().zip(coef) {
            if let Some(k) = LEVERS.iter().position(|x| x == l) {
                lever_mm[k] = *v;
            }
        }
        vec![super::file::Compensation::Abbe { lever_mm }]
    }
    fn factor_label(&self, _design: &Design) -> String {
        "tool angle across the lever, µrad".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        // The angle that turns the measured direction with a lever
        // across it: about Y for TX (a vertical lever), about X for TY,
        // about X for TZ (a lever along y).
        let th = ctx.theta_urad[i];
        match ctx.obs[i].component {
            Component::TX => th[1],
            Component::TY | Component::TZ => th[0],
            _ => 0.0,
        }
    }
}
