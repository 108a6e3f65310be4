//! The compensation strategies and what the PLC does in each of its
//! cycles: nothing, the scale-measured error after the transport delay, or
//! the plan's offsets at the commanded position through the runtime.

use super::servo::motor_positions;
use super::{DriveSim, SimSettings, Truth};
use crate::analysis::predict::Rng;
use crate::effects::State;
use gantrycomp_runtime as rt;
use serde::Serialize;

/// How the drives are compensated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// No compensation.
    None,
    /// Scale-measured error applied after the transport delay.
    Delayed,
    /// The plan's offsets in the same cycle.
    NonDelay,
}

impl Strategy {
    /// All strategies.
    pub const ALL: [Strategy; 3] = [Strategy::None, Strategy::Delayed, Strategy::NonDelay];
    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::None => "none",
            Strategy::Delayed => "delayed",
            Strategy::NonDelay => "non-delay",
        }
    }
}

/// The PLC side of one simulated move: the offsets it applies to the
/// drives (µm, x1, x2, y, z) and, for the delayed strategy, the scale
/// readings still in transit and the noise of the scales.
pub(super) struct Compensation<'s> {
    /// How the drives are compensated.
    strategy: Strategy,
    /// Scale and delay settings.
    s: &'s SimSettings,
    /// Offsets applied, µm.
    pub(super) offsets: [f64; 4],
    /// Delayed strategy: measured errors of past PLC cycles, µm.
    history: std::collections::VecDeque<[f64; 4]>,
    /// Noise of the scales.
    rng: Rng,
}

impl<'s> Compensation<'s> {
    /// No offsets yet, nothing in transit, the noise seeded from `s`.
    pub(super) fn new(strategy: Strategy, s: &'s SimSettings) -> Compensation<'s> {
        Compensation {
            strategy,
            s,
            offsets: [0.0f64; 4],
            history: std::collections::VecDeque::new(),
            rng: Rng::new(s.seed),
        }
    }

    /// One PLC cycle at `state` (the commanded position and the block's
    /// feed and direction in it): updates the offsets.
    pub(super) fn plc_cycle(
        &mut self,
        engine: &mut rt::Engine<f64, rt::PlanView<'_, f64>>,
        truth: &Truth<'_>,
        drives: &[DriveSim],
        state: &State,
    ) {
        let q = state.pos_mm;
        let s = self.s;
        match self.strategy {
            Strategy::None => {}
            Strategy::NonDelay => {
                // The programmed feed of the block, signed by its direction
                // and held at its end point: what the non-delay scheme
                // knows before the axis moves, and what the truth's
                // feed-dependent error depends on (through the dwell too).
                // An axis the block does not move gets 0 (at rest).
                let v = [0, 1, 2].map(|i| state.dir[i] * state.feed_mm_min[i]);
                let o = engine.cycle(q, v);
                self.offsets = o.offsets_um;
            }
            Strategy::Delayed => {
                let motor = motor_positions(drives);
                let e = truth.drive_errors_um(motor, state);
                // scale − encoder, quantised, noisy.
                let measured = e.map(|x| {
                    let n = x + s.scale_noise_um * self.rng.normal();
                    (n / s.scale_resolution_um).round() * s.scale_resolution_um
                });
                self.history.push_back(measured);
                if self.history.len() > s.delay_cycles {
                    if let Some(old) = self.history.pop_front() {
                        self.offsets = old.map(|x| -x);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::components::Component;
    use crate::sim::{bundled, simulate_move, Move};

    #[test]
    fn delayed_compensation_lags_by_d_cycles() {
        let (machine, model, plan) = bundled();
        let truth = Truth {
            model: &model,
            effects: vec![],
        };
        let d = 3;
        let s = SimSettings {
            delay_cycles: d,
            scale_noise_um: 0.0,
            scale_resolution_um: 1e-9,
            trace_every: 4, // one sample per PLC cycle (1 ms at 4 kHz)
            dwell_s: 0.05,
            ..SimSettings::default()
        };
        let mv = Move {
            from: [100.0, 500.0, 0.0],
            to: [400.0, 500.0, 0.0],
            feed_mm_min: 6000.0,
        };
        let r = simulate_move(&machine, &truth, &plan, Strategy::Delayed, &mv, &s).unwrap();
        let e1 = |x: f64| model.components[&Component::EXX1].curve.eval_extended(x);
        let mut checked = 0;
        for k in (d + 1)..r.trace.len() {
            // The offset in force during cycle k is minus the error the scale
            // measured d cycles earlier, at the motor position of then.
            let then = r.trace[k - d].motor_mm[0];
            assert!(
                (r.trace[k].offset_um[0] + e1(then)).abs() < 1e-6,
                "cycle {k}"
            );
            checked += 1;
        }
        assert!(checked > 100);
    }

    #[test]
    fn non_delay_on_an_exact_model_leaves_only_the_plan_bound() {
        let (machine, model, plan) = bundled();
        let truth = Truth {
            model: &model,
            effects: vec![],
        };
        let s = SimSettings::default();
        let mv = Move {
            from: [0.0; 3],
            to: [2000.0, 1000.0, 30.0],
            feed_mm_min: 3000.0,
        };
        let none = simulate_move(&machine, &truth, &plan, Strategy::None, &mv, &s).unwrap();
        let nd = simulate_move(&machine, &truth, &plan, Strategy::NonDelay, &mv, &s).unwrap();
        let delayed = simulate_move(&machine, &truth, &plan, Strategy::Delayed, &mv, &s).unwrap();
        // Without compensation: the model's own tool-centre error at the end point.
        let want = crate::model::exact_tool_error_um(
            &model.errors_at(mv.to),
            mv.to,
            &machine.gantry,
            [0.0; 3],
        );
        for (a, w) in want.iter().enumerate() {
            let (n, d) = (none.end_error_um[a], nd.end_error_um[a]);
            assert!((n - w).abs() < 0.05, "axis {a}: {n} vs {w}");
            // Non-delay: the plan's interpolation bound and second-order terms.
            assert!(d.abs() < 0.1, "axis {a}: {d}");
        }
        // Delayed: the scales see only the drives' own positioning errors;
        // squareness and straightness remain (TX keeps −y·EC0Y = −82.5 µm).
        let eta = machine.gantry.eta(mv.to[1]);
        let drives = model.value(Component::EXX1, mv.to) * (0.5 - eta)
            + model.value(Component::EXX2, mv.to) * (0.5 + eta);
        assert!(
            (delayed.end_error_um[0] - (want[0] - drives)).abs() < 0.5,
            "{} vs {}",
            delayed.end_error_um[0],
            want[0] - drives
        );
        assert!(
            delayed.end_error_um[3].abs() < 0.2,
            "skew {}",
            delayed.end_error_um[3]
        );
    }
}
