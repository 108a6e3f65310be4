//! Servo lag: a residual following error proportional to feed, signed by
//! direction, with its own gain per drive.

use super::{Context, Definition, Design, Drive, EffectKind, Forward, Param, State, Texts};
use crate::core::components::Kind;

/// A residual following error of one drive, relative to the feed the model
/// was calibrated at: `−k·(feed − reference)/1000·direction` µm (the
/// carriage lags behind the command).
#[derive(Debug, Clone, PartialEq)]
pub struct ServoLag {
    /// The drive.
    pub drive: Drive,
    /// Gain k, µm per 1000 mm/min.
    pub um_per_m_min: f64,
    /// Feed of the calibration runs, mm/min (no extra error there).
    pub reference_feed_mm_min: f64,
}

impl Forward for ServoLag {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        let a = self.drive.axis();
        e[self.drive.index()] =
            -self.um_per_m_min * (s.feed_mm_min[a] - self.reference_feed_mm_min) / 1000.0
                * s.dir[a];
        e
    }
}

/// The definition of `servo_lag`.
pub struct Def;

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "servo_lag",
    what: "an error proportional to feed, signed by direction (residual following error), one gain per drive",
    shows: "a gap that grows with feed and flips with direction",
    parameters: "k, the lag of each drive, µm per m/min (positive: the carriage lags behind), and B0, its direction-signed offset at the reference feed, µm",
    remedy: "a residual following error: tune velocity feed-forward / Kv of the drive; a geometric table cannot follow the feed",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::ServoLag
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, _score: &mut super::Score<'_>) -> Option<Design> {
        // The gap is −k·dir·feed relative to the static curve, less what
        // the calibration absorbed at its own feed and direction: a
        // pooled curve the mean of dir·feed over its values, curves per
        // direction dir·feed_cal in each. A direction-signed offset per
        // drive (the lag's reference need not be the calibration's, and
        // friction adds one) is fitted with it.
        let mut cols = super::Columns::default();
        let mut rows = super::Rows::default();
        for (i, o) in ctx.obs.iter().enumerate() {
            for (c, w) in ctx.sources(i, &[Kind::Positioning], true) {
                let cal = ctx.sources.get(&c);
                let f_ref = cal.map_or(0.0, |s| s.dir_feed_reference(o.dir));
                let d_ref = cal.map_or(0.0, |s| s.dir_reference());
                let j = cols.col(c.name());
                rows.push(j, w * (o.dir * o.feed_mm_min - f_ref) / 1000.0);
                let j = cols.col(&format!("{} dir", c.name()));
                rows.push(j, w * (o.dir - d_ref));
            }
            rows.end_row();
        }
        super::any_entry(&rows).then(|| Design {
            kind: EffectKind::ServoLag,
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
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        design
            .labels
            .iter()
            .zip(coef)
            .map(|(l, c)| match l.strip_suffix(" dir") {
                Some(src) => Param {
                    name: "B0",
                    of: Some(src.to_string()),
                    value: 2.0 * c,
                    unit: "µm",
                    se: None,
                },
                None => Param {
                    name: "k",
                    of: Some(l.clone()),
                    value: -c,
                    unit: "µm per m/min",
                    se: None,
                },
            })
            .collect()
    }
    fn factor_label(&self, _design: &Design) -> String {
        "direction × feed, m/min".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        ctx.obs[i].dir * ctx.obs[i].feed_mm_min / 1000.0
    }
}
