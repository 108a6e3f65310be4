//! Servo lag: a residual following error proportional to feed, signed by
//! direction, with its own gain per drive, or one gain for both X drives.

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
    what: "an error proportional to feed, signed by direction (residual following error), one gain per drive (or one for both X drives)",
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
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        // Two forms: a gain and a direction-signed offset per drive, and
        // the two X drives of the gantry with one gain and one offset (one
        // tuning for both, the common case). Runs that see the X drives
        // only together (tool-centre X at one feed and direction) cannot
        // tell their gains apart: per drive, one of them would take the
        // other's lag. The tied form is kept unless the separate gains
        // lower the gap by more than their two extra parameters cost
        // (ln n each, the criterion of the set).
        // Compacted first: a column without entries (a drive seen only at
        // the calibration's feed) is no column to tie or to pay for.
        let per_drive = lag_design(ctx, false)?.compact();
        let both = [TIED_X.0, TIED_X.1]
            .iter()
            .all(|c| per_drive.labels.iter().any(|l| l == c));
        if !both {
            return Some(per_drive);
        }
        let Some(tied) = lag_design(ctx, true).map(Design::compact) else {
            return Some(per_drive);
        };
        let ln_n = (ctx.obs.len().max(1) as f64).ln();
        let bic = |score: &mut super::Score<'_>, d: &Design| {
            score.score(d) - d.labels.len() as f64 * ln_n
        };
        if bic(score, &tied) >= bic(score, &per_drive) {
            Some(tied)
        } else {
            Some(per_drive)
        }
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        // A tied column gives each X drive the same parameter.
        design
            .labels
            .iter()
            .zip(coef)
            .flat_map(|(l, c)| {
                let (src, dir) = match l.strip_suffix(" dir") {
                    Some(src) => (src, true),
                    None => (l.as_str(), false),
                };
                components_of(src).map(move |of| {
                    if dir {
                        Param {
                            name: "B0",
                            of: Some(of.to_string()),
                            value: 2.0 * c,
                            unit: "µm",
                            se: None,
                        }
                    } else {
                        Param {
                            name: "k",
                            of: Some(of.to_string()),
                            value: -c,
                            unit: "µm per m/min",
                            se: None,
                        }
                    }
                })
            })
            .collect()
    }
    fn compensation(
        &self,
        ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        // The gap is c·(dir·f − r(dir))/1000 + c_d·(dir − d_ref), with
        // r(dir) = dir·f_cal for curves per direction and the calibration's
        // mean of dir·f otherwise: −k·v/1000 + β·dir + C with k = −c and
        //   per direction: β = k·f_cal/1000 + c_d, C = 0;
        //   pooled:        β = c_d, C = k·⟨dir·f⟩/1000 − c_d·⟨dir⟩;
        // where the runs give no c_d, C goes into β (below).
        // The file's form −k·(v − sign(v)·f_ref)/1000 + offset has
        // f_ref = 1000·β/k.
        let coef_of = |label: &str| design.coef_of(coef, label);
        let mut out = Vec::new();
        // The gain columns (a tied one stands for both X drives).
        let gains = design.labels.iter().filter(|l| !l.ends_with(" dir"));
        let drives = gains.flat_map(|l| {
            components_of(l)
                .filter_map(|c| c.parse::<crate::core::components::Component>().ok())
                .map(move |c| (l, c))
        });
        for (l, c) in drives {
            let (Some(drive), Some(cv)) = (Drive::of_component(c), coef_of(l)) else {
                continue;
            };
            let cd = coef_of(&format!("{l} dir"));
            let k = -cv;
            if k == 0.0 {
                continue;
            }
            let c_d = cd.unwrap_or(0.0);
            let (beta, offset) = match ctx.sources.get(&c) {
                Some(s) if s.directional => (k * s.feed_mm_min / 1000.0 + c_d, 0.0),
                Some(s) => (c_d, k * s.mean_dir_feed_mm_min / 1000.0 - c_d * s.mean_dir),
                None => (c_d, 0.0),
            };
            // Without a direction column (the measured runs of this drive
            // go one way) the data cannot tell a shared offset from the
            // direction-signed part: a lag flips with the direction, so it
            // is the latter (the calibration's feed in its direction).
            let (beta, offset) = if cd.is_none() {
                (beta + offset, 0.0)
            } else {
                (beta, offset)
            };
            out.push(super::file::Compensation::ServoLag {
                drive,
                um_per_m_min: k,
                reference_feed_mm_min: 1000.0 * beta / k,
                offset_um: offset,
            });
        }
        out
    }
    fn factor_label(&self, _design: &Design) -> String {
        "direction × feed, m/min".into()
    }
    fn factor(&self, ctx: &Context<'_>, _design: &Design, i: usize) -> f64 {
        ctx.obs[i].dir * ctx.obs[i].feed_mm_min / 1000.0
    }
}

/// The two X drives' positioning components, and the label of their tied
/// column (`EXX1=EXX2`).
const TIED_X: (&str, &str, &str) = ("EXX1", "EXX2", "EXX1=EXX2");

/// The components a column label stands for: one, or the tied X drives.
pub(crate) fn components_of(label: &str) -> impl Iterator<Item = &str> + '_ {
    label.split('=')
}

/// The servo lag's design: a gain column (`dir·feed` relative to what the
/// calibration absorbed) and a direction-signed column per drive, or with
/// the two X drives on one pair of columns (`tied`).
fn lag_design(ctx: &Context<'_>, tied: bool) -> Option<Design> {
    // The gap is −k·dir·feed relative to the static curve, less what the
    // calibration absorbed at its own feed and direction: a pooled curve
    // the mean of dir·feed over its values, curves per direction
    // dir·feed_cal in each. A direction-signed offset per drive (the lag's
    // reference need not be the calibration's, and friction adds one) is
    // fitted with it.
    let mut cols = super::Columns::default();
    let mut rows = super::Rows::default();
    for (i, o) in ctx.obs.iter().enumerate() {
        let mut x = [0.0; 2];
        for (c, w) in ctx.sources(i, &[Kind::Positioning], true) {
            let cal = ctx.sources.get(&c);
            let f_ref = cal.map_or(0.0, |s| s.dir_feed_reference(o.dir));
            let d_ref = cal.map_or(0.0, |s| s.dir_reference());
            let (vk, vd) = (
                w * (o.dir * o.feed_mm_min - f_ref) / 1000.0,
                w * (o.dir - d_ref),
            );
            if tied && (c.name() == TIED_X.0 || c.name() == TIED_X.1) {
                x[0] += vk;
                x[1] += vd;
                continue;
            }
            rows.push(cols.col(c.name()), vk);
            rows.push(cols.col(&format!("{} dir", c.name())), vd);
        }
        if x != [0.0; 2] {
            rows.push(cols.col(TIED_X.2), x[0]);
            rows.push(cols.col(&format!("{} dir", TIED_X.2)), x[1]);
        }
        rows.end_row();
    }
    super::any_entry(&rows).then(|| {
        let mut d = Design::fixed(EffectKind::ServoLag, cols.into_labels(), rows);
        if tied {
            d.form = "one lag for both X drives".into();
        }
        d
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(labels: &[&str]) -> Design {
        let labels = labels.iter().map(|l| l.to_string()).collect();
        Design::fixed(EffectKind::ServoLag, labels, super::super::Rows::default())
    }

    #[test]
    fn a_tied_column_gives_both_x_drives_its_parameters() {
        // Columns: the tied gain c = −k, the tied direction coefficient
        // c_d = B0/2, and Y's gain alone.
        let d = design(&["EXX1=EXX2", "EXX1=EXX2 dir", "EYY"]);
        let p = Def.fitted(&d, &[-0.4, 0.75, -0.9]);
        let got: Vec<(&str, String, f64)> = p
            .iter()
            .map(|p| (p.name, p.of.clone().unwrap_or_default(), p.value))
            .collect();
        assert_eq!(
            got,
            vec![
                ("k", "EXX1".to_string(), 0.4),
                ("k", "EXX2".to_string(), 0.4),
                ("B0", "EXX1".to_string(), 1.5),
                ("B0", "EXX2".to_string(), 1.5),
                ("k", "EYY".to_string(), 0.9),
            ]
        );
    }

    #[test]
    fn a_label_stands_for_its_components() {
        assert_eq!(
            components_of("EXX1=EXX2").collect::<Vec<_>>(),
            ["EXX1", "EXX2"]
        );
        assert_eq!(components_of("EYY").collect::<Vec<_>>(), ["EYY"]);
    }
}
