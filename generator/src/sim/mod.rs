//! Time-domain simulator of the dual-drive gantry: four drives with a
//! position loop (Kv) and a PI velocity loop (Kp, Tn) on a motor/screw
//! inertia, the two X drives coupled through the crossbeam's stiffness, a
//! trapezoidal feed profile, a "truth" machine (the fitted model plus
//! effects of [`crate::effects`]), optical scales with quantisation and
//! noise, and three compensation strategies:
//!
//! * none;
//! * delayed (traditional closed loop): the error the scale measures at PLC
//!   cycle k (scale − encoder) is applied as a correction at cycle k + d;
//! * non-delay: the plan's offsets at the commanded position, through the
//!   runtime, in the same cycle.
//!
//! The servo loops run on the motor encoder (semi-closed loop); the
//! carriage stands at the motor position plus its geometric error.
//!
//! One part per concept, each with its tests:
//!
//! | part | what |
//! | --- | --- |
//! | `servo` | one drive's position and PI velocity loop ([`DriveSim`]), the four drives and the crossbeam between the X drives |
//! | `profile` | a straight move ([`Move`]), its trapezoidal feed profile, duration and per-axis feeds |
//! | `truth` | the machine as it really is ([`Truth`]): the fitted model plus effects; the paper's servo lag ([`paper_truth_effects`]) |
//! | `strategy` | the compensation strategies ([`Strategy`]) and what the PLC does each cycle |
//! | `run` | one simulated move, servo step by servo step ([`simulate_move`]) |
//! | `experiments` | the paper's experiments ([`paper_experiments`]): x-move, y-move, space move |
//! | `drift` | the drift campaign with predicted tables ([`drift_campaign`]) |
//! | `iso` | ISO 230-2 style bidirectional runs ([`positioning_runs`]) and a bidirectional drive calibration ([`directional_plan`]) |

mod drift;
mod experiments;
mod iso;
mod profile;
mod run;
mod servo;
mod strategy;
mod truth;

pub use drift::{drift_campaign, Campaign, CampaignRow, Update};
pub use experiments::{paper_experiments, Experiments, Row, Runs};
pub use iso::{
    bidirectional_calibration, directional_plan, drive_calibration_runs, positioning_runs,
};
pub use profile::Move;
pub use run::{simulate_move, simulate_move_at, simulate_move_with, MoveResult, Sample};
pub use servo::DriveSim;
pub use strategy::Strategy;
pub use truth::{paper_truth_effects, Truth};

use serde::Serialize;

/// Mechanics and simulation settings (defaults documented per field).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimSettings {
    /// Servo rate, Hz (4000).
    pub servo_hz: f64,
    /// Screw lead, mm/rev (10).
    pub lead_mm: f64,
    /// Inertia at the motor (motor, screw, carriage), kg·m² (0.003).
    pub inertia_kg_m2: f64,
    /// Torque constant, N·m/A (1.2).
    pub kt_nm_per_a: f64,
    /// Current limit, A (40).
    pub i_max_a: f64,
    /// Crossbeam stiffness between the two X drives, N/mm (20 000).
    pub beam_n_per_mm: f64,
    /// Path acceleration, mm/s² (500).
    pub accel_mm_s2: f64,
    /// Scale resolution, µm (0.1).
    pub scale_resolution_um: f64,
    /// Scale noise (standard deviation), µm (0.05).
    pub scale_noise_um: f64,
    /// Transport delay of the traditional closed loop, PLC cycles (2).
    pub delay_cycles: usize,
    /// Dwell before and after each move, s (1.0: 16 time constants of the
    /// position loop, so the end point is static to 10⁻⁷ of the following error).
    pub dwell_s: f64,
    /// Seed of the scale noise.
    pub seed: u64,
    /// Keep one trace sample every this many servo steps (0: no trace).
    pub trace_every: usize,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            servo_hz: 4000.0,
            lead_mm: 10.0,
            inertia_kg_m2: 0.003,
            kt_nm_per_a: 1.2,
            i_max_a: 40.0,
            beam_n_per_mm: 20_000.0,
            accel_mm_s2: 500.0,
            scale_resolution_um: 0.1,
            scale_noise_um: 0.05,
            delay_cycles: 2,
            dwell_s: 1.0,
            seed: 1,
            trace_every: 0,
        }
    }
}

/// The built-in machine, the model fitted to its bundled measurements and
/// its plan: the common ground of the parts' tests.
#[cfg(test)]
fn bundled() -> (
    crate::core::machine::Machine,
    crate::model::ErrorModel,
    crate::plan::CompensationPlan,
) {
    let machine = crate::core::machine::Machine::builtin();
    let csv = include_str!("../../data/paper-machine/measurements.csv");
    let m = crate::input::Measurements::from_bytes(csv.as_bytes(), std::path::Path::new("m.csv"))
        .unwrap();
    let model = crate::model::ErrorModel::fit(&m, &machine).unwrap();
    let plan = crate::plan::build_plan(&model, &machine).unwrap();
    (machine, model, plan)
}
