//! The drift campaign: a warming machine whose non-delay tables stay as
//! calibrated or are re-planned before every move with the drift a
//! predictor expects, swapped in bumplessly through the runtime's standby
//! slot.

use super::{simulate_move_with, Move, SimSettings, Strategy, Truth};
use crate::analysis::predict::Rng;
use crate::core::components::Component;
use crate::core::machine::Machine;
use crate::effects::{Effect, State, ThermalDrift, ThermalWarmup};
use crate::lower::RuntimePlan;
use crate::model::ErrorModel;
use crate::plan::CompensationPlan;
use crate::Result;
use gantrycomp_runtime as rt;
use serde::Serialize;

/// How the non-delay tables follow a time-varying error in
/// [`drift_campaign`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Update {
    /// The plan of the calibration, never changed.
    Static,
    /// Re-planned before every move with the predicted drift.
    Predicted(crate::analysis::predict::Method),
}

impl Update {
    /// The strategies compared.
    pub const ALL: [Update; 5] = [
        Update::Static,
        Update::Predicted(crate::analysis::predict::Method::Last),
        Update::Predicted(crate::analysis::predict::Method::Linear),
        Update::Predicted(crate::analysis::predict::Method::Gm11),
        Update::Predicted(crate::analysis::predict::Method::GreyMarkov),
    ];

    /// Name in tables and CSV.
    pub fn name(self) -> &'static str {
        match self {
            Update::Static => "static",
            Update::Predicted(m) => m.name(),
        }
    }
}

/// Settings of [`drift_campaign`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Campaign {
    /// Thermal growth of both X drives, µm per metre of X per hour (the
    /// initial rate of a warm-up).
    pub um_per_m_per_h: f64,
    /// `None`: the growth goes on linearly in time; `Some(τ)`: a warm-up
    /// that approaches `rate · τ` exponentially with time constant τ (s).
    pub warmup_tau_s: Option<f64>,
    /// Number of moves.
    pub moves: usize,
    /// Time between moves (and between drift measurements), s.
    pub interval_s: f64,
    /// Noise of a drift measurement, µm.
    pub noise_um: f64,
    /// Measurements each prediction may use (the latest ones).
    pub window: usize,
    /// Feed of the moves (the calibration feed: no feed-dependent error), mm/min.
    pub feed_mm_min: f64,
}

impl Default for Campaign {
    fn default() -> Self {
        Campaign {
            um_per_m_per_h: 6.0,
            warmup_tau_s: None,
            moves: 12,
            interval_s: 1200.0,
            noise_um: 0.2,
            window: 6,
            feed_mm_min: 2000.0,
        }
    }
}

/// One update strategy's result over a campaign.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignRow {
    /// The strategy (`static`, `last`, `linear`, `gm11`, `grey-markov`).
    pub update: &'static str,
    /// End-point TX of every move, µm.
    pub end_tx_um: Vec<f64>,
    /// RMS and largest |TX| over the moves after the first four (every
    /// predictor has its history by then), µm.
    pub rms_um: f64,
    /// Largest |TX| over the same moves, µm.
    pub max_um: f64,
}

/// A warming machine: the X drives grow by `um_per_m_per_h · x · t` (the
/// truth's thermal drift) or approach `rate · τ · x` with time constant τ
/// (a warm-up), measured at the end of the stroke after every
/// move (a laser or probe check, with noise). Before each move the
/// non-delay tables are rebuilt with the drift the predictor expects at
/// that move (one step ahead of the measurements, a linear growth in x),
/// or left as calibrated (`static`). Every move is X 0 → stroke at
/// `y_c`; the result is its end-point TX. Predictors without enough history
/// yet fall back to the last value (or to no drift before the first
/// measurement).
pub fn drift_campaign(
    machine: &Machine,
    model: &ErrorModel,
    c: &Campaign,
    s: &SimSettings,
) -> Result<Vec<CampaignRow>> {
    let truth = warming_truth(model, c);
    let sx = machine.axes.x.stroke_mm;
    let yc = machine
        .gantry
        .drive_centre_y_mm
        .clamp(0.0, machine.axes.y.stroke_mm);
    let mv = Move {
        from: [0.0, yc, 0.0],
        to: [sx, yc, 0.0],
        feed_mm_min: c.feed_mm_min,
    };
    let static_plan = crate::plan::build_plan(model, machine)?;
    let measured = measured_drift(model, &truth, c, s, sx, yc);
    let mut rows = Vec::new();
    for update in Update::ALL {
        let plans = campaign_plans(machine, model, &static_plan, update, &measured, c)?;
        let end = run_campaign(machine, &truth, &plans, &mv, c, s)?;
        rows.push(campaign_row(update, end));
    }
    Ok(rows)
}

/// The truth machine of a campaign: `model` with both X drives growing
/// linearly in time or warming up, as `c` says.
fn warming_truth<'a>(model: &'a ErrorModel, c: &Campaign) -> Truth<'a> {
    use crate::effects::Drive;
    Truth {
        model,
        effects: [Drive::X1, Drive::X2]
            .into_iter()
            .map(|drive| match c.warmup_tau_s {
                None => Effect::from(ThermalDrift {
                    drive,
                    um_per_m_per_h: c.um_per_m_per_h,
                }),
                Some(tau_s) => Effect::from(ThermalWarmup {
                    drive,
                    um_per_m: c.um_per_m_per_h * tau_s / 3600.0,
                    tau_s,
                }),
            })
            .collect(),
    }
}

/// Drift of drives X1 and X2 (µm) measured after each move k at
/// x = stroke `sx` (mm), Y at `yc` (mm): the drives' error minus the
/// calibrated model, with noise (the same noise stream for every
/// strategy, so that they are compared on the same data).
fn measured_drift(
    model: &ErrorModel,
    truth: &Truth<'_>,
    c: &Campaign,
    s: &SimSettings,
    sx: f64,
    yc: f64,
) -> Vec<[f64; 2]> {
    let mut rng = Rng::new(s.seed ^ 0xd21f);
    (0..c.moves)
        .map(|k| {
            let t = k as f64 * c.interval_s;
            let state = State {
                pos_mm: [sx, yc, 0.0],
                dir: [1.0; 3],
                feed_mm_min: [c.feed_mm_min, 0.0, 0.0],
                time_s: t,
                temp_c: None,
            };
            let e = truth.drive_errors_um([sx, sx, 0.0, 0.0], &state);
            let stat = Truth {
                model,
                effects: Vec::new(),
            }
            .drive_errors_um([sx, sx, 0.0, 0.0], &state);
            [
                e[0] - stat[0] + c.noise_um * rng.normal(),
                e[1] - stat[1] + c.noise_um * rng.normal(),
            ]
        })
        .collect()
}

/// The plan of every move of the campaign under `update`. Measurements do
/// not depend on the compensation, so every move's plan can be built
/// before the campaign runs.
fn campaign_plans(
    machine: &Machine,
    model: &ErrorModel,
    static_plan: &CompensationPlan,
    update: Update,
    measured: &[[f64; 2]],
    c: &Campaign,
) -> Result<Vec<CompensationPlan>> {
    let mut plans = Vec::new();
    for k in 0..c.moves {
        plans.push(match update {
            Update::Static => static_plan.clone(),
            Update::Predicted(method) => {
                let drifted =
                    drifted_model(model, measured, k, method, c, machine.axes.x.stroke_mm)?;
                crate::plan::build_plan(&drifted, machine)?
            }
        });
    }
    Ok(plans)
}

/// `model` with the drift `method` predicts for move `k` from the
/// measurements up to it (at most `c.window` of them) added to EXX1 and
/// EXX2 as a linear growth in x, zero at x = 0 and the prediction at the
/// stroke `sx` (mm).
fn drifted_model(
    model: &ErrorModel,
    measured: &[[f64; 2]],
    k: usize,
    method: crate::analysis::predict::Method,
    c: &Campaign,
    sx: f64,
) -> Result<ErrorModel> {
    use crate::analysis::predict::{predict, Method};
    let mut drifted = model.clone();
    for (d, comp) in [Component::EXX1, Component::EXX2].into_iter().enumerate() {
        let first = (k + 1).saturating_sub(c.window.max(1));
        let series: Vec<f64> = measured[first..=k].iter().map(|m| m[d]).collect();
        let m = if series.len() >= method.min_len() {
            method
        } else {
            Method::Last
        };
        // Half a step ahead: the mean of the last fitted value
        // and the one-step forecast.
        let p = predict(&series, m, 1)?;
        let at_stroke = match m {
            Method::Last => series[series.len() - 1],
            _ => 0.5 * (p.fitted[series.len() - 1] + p.forecast[0]),
        };
        if let Some(cm) = drifted.components.get_mut(&comp) {
            // + a·x in the scaled coordinate x = centre + half·s.
            let a = at_stroke / sx;
            let (centre, half) = (cm.curve.centre_mm, cm.curve.half_span_mm);
            if cm.curve.coeffs.len() < 2 {
                cm.curve.coeffs.resize(2, 0.0);
            }
            cm.curve.coeffs[0] += a * centre;
            cm.curve.coeffs[1] += a * half;
        }
    }
    Ok(drifted)
}

/// Runs the moves of a campaign, move k with `plans[k]`: one engine takes
/// each new plan through its standby slot (a bumpless swap at the first
/// cycle of the move). The end-point TX of every move, µm.
fn run_campaign(
    machine: &Machine,
    truth: &Truth<'_>,
    plans: &[CompensationPlan],
    mv: &Move,
    c: &Campaign,
    s: &SimSettings,
) -> Result<Vec<f64>> {
    let rps: Vec<RuntimePlan> = plans
        .iter()
        .map(RuntimePlan::from_plan)
        .collect::<Result<_>>()?;
    let views: Vec<rt::PlanView<'_, f64>> =
        rps.iter().map(RuntimePlan::view).collect::<Result<_>>()?;
    let mut end = Vec::new();
    let Some(&first) = views.first() else {
        // A campaign of no moves measures nothing.
        return Ok(end);
    };
    let mut engine = rt::Engine::new(first);
    for (k, view) in views.iter().enumerate() {
        // The move at t_k + interval/2 uses measurements up to t_k.
        let t_move = k as f64 * c.interval_s + 0.5 * c.interval_s;
        if k > 0 {
            engine.load_standby(*view).map_err(crate::Error::Swap)?;
            engine.request_swap();
        }
        let r = simulate_move_with(
            machine,
            truth,
            &mut engine,
            Strategy::NonDelay,
            mv,
            s,
            t_move,
        )?;
        end.push(r.end_error_um[0]);
    }
    Ok(end)
}

/// The row of `update` from the end-point TX of every move (µm): RMS and
/// largest |TX| after the first four moves.
fn campaign_row(update: Update, end: Vec<f64>) -> CampaignRow {
    let tail = &end[4.min(end.len())..];
    let rms_um = (tail.iter().map(|v| v * v).sum::<f64>() / tail.len().max(1) as f64).sqrt();
    let max_um = tail.iter().map(|v| v.abs()).fold(0.0, f64::max);
    CampaignRow {
        update: update.name(),
        end_tx_um: end,
        rms_um,
        max_um,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::bundled;
    use crate::sim::profile::move_duration;

    #[test]
    fn predicted_tables_follow_a_warming_machine() {
        let (machine, model, _) = bundled();
        let s = SimSettings::default();
        let c = Campaign::default();
        let rows = drift_campaign(&machine, &model, &c, &s).unwrap();
        let row = |n: &str| rows.iter().find(|r| r.update == n).unwrap();
        // Both drives grow 6 µm/m/h · 2 m = 12 µm/h at the stroke end; the
        // move k ends at (k + ½)·1200 s + T, T = 60.07 s of travel (2000 mm
        // at 2000 mm/min, 500 mm/s²) + 2 × 1 s dwell. The static plan leaves
        // all of it (TX at y_c is the mean of the drives).
        let t = move_duration(2000.0, 2000.0 / 60.0, 500.0) + 2.0;
        for (k, tx) in row("static").end_tx_um.iter().enumerate() {
            let want = 12.0 * ((k as f64 + 0.5) * 1200.0 + t) / 3600.0;
            assert!((tx - want).abs() < 0.15, "static move {k}: {tx} vs {want}");
        }
        // The last value lags by half an interval plus the move: 12 µm/h ×
        // (600 s + T) = 2.21 µm, with the noise of one measurement.
        let lag = 12.0 * (600.0 + t) / 3600.0;
        assert!(
            (row("last").rms_um - lag).abs() < 0.3,
            "{}",
            row("last").rms_um
        );
        // A line through the last six measurements follows a linear growth
        // to the noise (and the 0.2 µm the machine grows during the move).
        assert!(row("linear").rms_um < 0.5 && row("linear").rms_um < row("last").rms_um / 4.0);
        // A warm-up (τ = 1.5 h): every predictor removes most of it.
        let w = Campaign {
            warmup_tau_s: Some(5400.0),
            ..c
        };
        let rows = drift_campaign(&machine, &model, &w, &s).unwrap();
        let stat = rows.iter().find(|r| r.update == "static").unwrap().rms_um;
        assert!(stat > 10.0, "{stat}");
        for r in rows.iter().filter(|r| r.update != "static") {
            assert!(
                r.rms_um < stat / 5.0,
                "{}: {} vs static {stat}",
                r.update,
                r.rms_um
            );
        }
    }

    #[test]
    fn the_drift_goes_in_as_a_line_through_the_prediction() {
        let (machine, model, _) = bundled();
        let sx = machine.axes.x.stroke_mm;
        let c = Campaign::default();
        let measured = [[1.0, -2.0], [1.5, -2.5], [2.0, -3.0]];
        let drifted = drifted_model(
            &model,
            &measured,
            2,
            crate::analysis::predict::Method::Last,
            &c,
            sx,
        )
        .unwrap();
        // The last values (2, −3 µm) at the stroke end, 0 at x = 0, linear.
        for (d, comp) in [Component::EXX1, Component::EXX2].into_iter().enumerate() {
            let before = &model.components[&comp].curve;
            let after = &drifted.components[&comp].curve;
            for (x, f) in [(0.0, 0.0), (0.25 * sx, 0.25), (sx, 1.0)] {
                let add = after.eval_extended(x) - before.eval_extended(x);
                assert!(
                    (add - f * measured[2][d]).abs() < 1e-9,
                    "{comp} at {x}: {add}"
                );
            }
        }
        // EYY is left alone.
        assert_eq!(
            drifted.components[&Component::EYY],
            model.components[&Component::EYY]
        );
    }

    #[test]
    fn rms_and_max_leave_out_the_first_four_moves() {
        let r = campaign_row(Update::Static, vec![100.0, 100.0, 100.0, 100.0, 3.0, -4.0]);
        assert!((r.rms_um - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((r.max_um, r.update), (4.0, "static"));
    }
}
