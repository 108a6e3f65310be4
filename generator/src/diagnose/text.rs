//! The diagnosis as text (`gantrycomp diagnose --format text`).

use super::{After, Report};
use std::fmt;

/// The gap, where it lies, the causes with their remedies, the held-out gap
/// after the top cause is added, and the calibration curves that lack fit.
impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let angular = self
            .noise_floor_urad
            .map_or(String::new(), |v| format!(", {v:.3} µrad"));
        writeln!(
            f,
            "gap: RMS {:.3} µm, max {:.3} µm over {} points (noise floor {:.3} µm{angular})",
            self.gap.rms_um, self.gap.max_um, self.gap.points, self.noise_floor_um
        )?;
        let u = &self.prediction_uncertainty;
        writeln!(
            f,
            "prediction uncertainty: RMS {:.3} µm, max {:.3} µm ({:.0} % from the angular curves \
             times their lever arms); expected spread of the points RMS {:.3} µm",
            u.rms_um,
            u.max_um,
            100.0 * u.angular_share,
            u.expected_spread_rms_um
        )?;
        writeln!(f, "where:")?;
        for w in &self.where_ {
            writeln!(
                f,
                "  {:>5.1} %  {} {} {} {} mm/min, {:.0} … {:.0} mm",
                100.0 * w.share,
                w.component,
                w.axis,
                w.direction,
                w.feed_mm_min,
                w.from_mm,
                w.to_mm
            )?;
        }
        writeln!(f, "cause:")?;
        for c in &self.cause {
            writeln!(f, "  {:<15} score {:.2}: {}", c.effect, c.score, c.evidence)?;
            if !c.remedy.is_empty() {
                writeln!(f, "  {:<15} what to do: {}", "", c.remedy)?;
            }
        }
        if let Some(a) = &self.after {
            let alone = if a.unpredictable_runs > 0 {
                format!(
                    "; {} run(s) alone show it and cannot be predicted",
                    a.unpredictable_runs
                )
            } else {
                String::new()
            };
            writeln!(
                f,
                "after adding {}: held-out RMS {:.3} µm (before {:.3} µm), max {:.3} µm, shrink \
                 {:.1} % ({}, {} folds, {}{alone})",
                a.effect,
                a.rms_um,
                a.before_rms_um,
                a.max_um,
                a.shrink_pct,
                a.scheme,
                a.folds,
                a.carrying(),
            )?;
        }
        if let Some(s) = &self.set {
            writeln!(
                f,
                "set: {} effect(s) explain {:.0} % of the gap above the noise floor; held-out \
                 RMS {:.3} µm (before {:.3} µm), joint shrink {:.1} % on {} run(s); left: RMS \
                 {:.3} µm, {:.2}× the expected spread",
                s.effects.len(),
                100.0 * s.explained,
                s.after_rms_um,
                s.before_rms_um,
                s.held_out_shrink_pct,
                s.held_out_runs,
                s.left_rms_um,
                s.left_over_floor
            )?;
            for e in &s.effects {
                let params: Vec<String> = e.parameters.iter().map(|p| p.to_string()).collect();
                let form = if e.form.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", e.form)
                };
                writeln!(
                    f,
                    "  {:<15} share {:>5.1} %, RMS {:.3} µm, held-out gain {:.1} %{form}: {}",
                    e.effect,
                    e.share_pct(),
                    e.rms_um,
                    e.held_out_gain_pct,
                    params.join(", ")
                )?;
            }
            for d in &s.indistinct {
                writeln!(
                    f,
                    "  the data cannot tell {} from {} (kept {}); to separate them: {}",
                    d.kept, d.alternative, d.kept, d.separate_by
                )?;
            }
            for r in &s.rejected {
                writeln!(f, "  not kept: {} — {}", r.effect, r.reason)?;
            }
        }
        for l in &self.lack_of_fit {
            writeln!(
                f,
                "lack of fit: the calibration polynomial of {} does not follow its data (F = \
                 {:.2}, p = {:.2e}; residual RMS {:.3}, max {:.3} {}): the simulation carries the \
                 residual table, a compensation from the polynomial keeps it",
                l.component,
                l.f,
                l.p,
                l.residual_rms,
                l.residual_max,
                l.component.unit()
            )?;
        }
        Ok(())
    }
}

impl After {
    /// "N runs that carry it" (the held-out runs), in the singular for one.
    pub fn carrying(&self) -> String {
        match self.held_out_runs {
            1 => "1 run that carries it".into(),
            n => format!("{n} runs that carry it"),
        }
    }
}
