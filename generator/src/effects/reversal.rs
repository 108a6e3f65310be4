//! Reversal: a direction-dependent offset of one drive or guide
//! (backlash, friction, a following error at constant feed).

use super::{
    per_source, Context, Definition, Design, Drive, EffectKind, Forward, Param, State, Texts,
};
use crate::core::components::Kind;

/// A reversal of one drive: `+half_um` moving forward, `−half_um` moving
/// back (the reversal value B is `2·half_um`).
#[derive(Debug, Clone, PartialEq)]
pub struct Reversal {
    /// The drive.
    pub drive: Drive,
    /// Half the reversal value, µm.
    pub half_um: f64,
}

impl Forward for Reversal {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        e[self.drive.index()] = self.half_um * s.dir[self.drive.axis()];
        e
    }
}

/// The definition of `reversal`.
pub struct Def;

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "reversal",
    what: "a direction-dependent offset of one drive (backlash, friction)",
    shows: "runs of one direction against the other, at any feed",
    parameters: "B, the reversal value (+ run minus − run) of each drive, µm",
    remedy: "measure the drives in both directions; `gantrycomp generate` then builds reverse tables that the runtime selects by the master velocity",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::Reversal
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, _score: &mut super::Score<'_>) -> Option<Design> {
        // The drives of the moving axis reverse (backlash, friction in the
        // screw and the nut); the tool centre sees each with its weight.
        // Relative to what the calibration absorbed in its own direction.
        let (labels, rows) = per_source(ctx, &[Kind::Positioning], true, |i, c| {
            let reference = ctx.sources.get(&c).map_or(0.0, |s| s.dir_reference());
            Some(ctx.obs[i].dir - reference)
        });
        super::any_entry(&rows).then(|| Design::fixed(EffectKind::Reversal, labels, rows))
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        design
            .labels
            .iter()
            .zip(coef)
            .map(|(l, b)| Param {
                name: "B",
                of: Some(l.clone()),
                value: 2.0 * b,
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
        // The gap is b·(dir − dir_ref): B = 2b, and −b·dir_ref is what both
        // directions share beyond the calibrated curve.
        design
            .labels
            .iter()
            .zip(coef)
            .filter_map(|(l, &b)| {
                let c: crate::core::components::Component = l.parse().ok()?;
                let drive = Drive::of_component(c)?;
                let reference = ctx.sources.get(&c).map_or(0.0, |s| s.dir_reference());
                Some(super::file::Compensation::Reversal {
                    drive,
                    b_um: 2.0 * b,
                    offset_um: -b * reference,
                })
            })
            .collect()
    }
    fn factor_label(&self, _design: &Design) -> String {
        "direction of travel (+1 / −1)".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        ctx.obs[i].dir
    }
}
