//! One simulated move, servo step by servo step: the feed profile drives
//! the commands, the PLC updates the offsets every PLC cycle, the drives
//! follow; the end point is read after the dwell.

use super::profile::{check_move_duration, move_duration, trapezoid, MovePath};
use super::servo::{drives_at_start, motor_positions, step_drives};
use super::strategy::Compensation;
use super::{DriveSim, Move, SimSettings, Strategy, Truth};
use crate::core::machine::Machine;
use crate::effects::State;
use crate::lower::RuntimePlan;
use crate::plan::CompensationPlan;
use crate::Result;
use gantrycomp_runtime as rt;
use serde::Serialize;

/// One trace sample.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// Commanded tool position, mm.
    pub q_mm: [f64; 3],
    /// Following error of each drive (reference − motor), mm.
    pub following_mm: [f64; 4],
    /// Tool-centre error relative to the command, µm (includes the servo
    /// following error, millimetres at speed without feedforward).
    pub tool_error_um: [f64; 3],
    /// Tool-centre error relative to the point the drives stand for
    /// (motor positions less the compensation offsets), µm: the geometric
    /// error along the path, as a stop there would measure it.
    pub geometric_error_um: [f64; 3],
    /// Motor positions, mm.
    pub motor_mm: [f64; 4],
    /// Compensation offsets applied, µm.
    pub offset_um: [f64; 4],
}

/// Result of one simulated move.
#[derive(Debug, Clone, Serialize)]
pub struct MoveResult {
    /// The strategy.
    pub strategy: Strategy,
    /// End-point errors after the dwell (µm): tool-centre TX, TY, TZ, and
    /// the beam skew (drive x1 − drive x2).
    pub end_error_um: [f64; 4],
    /// Trace samples.
    pub trace: Vec<Sample>,
}

/// Simulate `mv` with `strategy`. The plan is needed for the non-delay strategy.
pub fn simulate_move(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    strategy: Strategy,
    mv: &Move,
    s: &SimSettings,
) -> Result<MoveResult> {
    simulate_move_at(machine, truth, plan, strategy, mv, s, 0.0)
}

/// [`simulate_move`] starting at campaign time `t0_s` (s), for the
/// time-dependent effects of the truth machine.
pub fn simulate_move_at(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    strategy: Strategy,
    mv: &Move,
    s: &SimSettings,
    t0_s: f64,
) -> Result<MoveResult> {
    let rp = RuntimePlan::from_plan(plan)?;
    let mut engine = rt::Engine::new(rp.view()?);
    simulate_move_with(machine, truth, &mut engine, strategy, mv, s, t0_s)
}

/// [`simulate_move_at`] with the caller's runtime engine (its plan, its
/// state, a standby plan it swaps in), for campaigns of several moves.
pub fn simulate_move_with(
    machine: &Machine,
    truth: &Truth<'_>,
    engine: &mut rt::Engine<f64, rt::PlanView<'_, f64>>,
    strategy: Strategy,
    mv: &Move,
    s: &SimSettings,
    t0_s: f64,
) -> Result<MoveResult> {
    let dt = 1.0 / s.servo_hz;
    let plc_every = ((machine.plc.cycle_time_s / dt).round() as usize).max(1);
    let mut drives = drives_at_start(machine, mv, s);
    let path = MovePath::new(mv);
    let t_move = move_duration(path.len, path.v, s.accel_mm_s2);
    check_move_duration(mv, &path.d, t_move)?;
    let total = t_move + 2.0 * s.dwell_s;
    let steps = (total / dt).ceil() as usize;
    let mut comp = Compensation::new(strategy, s);
    let lever = s.lead_mm / std::f64::consts::TAU * 1e-3; // m per rad
    let mut trace = Vec::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        let along = trapezoid(path.len, path.v, s.accel_mm_s2, (t - s.dwell_s).max(0.0));
        let q = path.point(along);
        let state = path.state(q, t0_s + t);
        if k % plc_every == 0 {
            comp.plc_cycle(engine, truth, &drives, &state);
        }
        // Sampled before the drives step: the state the PLC saw this cycle.
        if s.trace_every > 0 && k % s.trace_every == 0 {
            trace.push(trace_sample(
                machine,
                truth,
                &drives,
                t,
                &state,
                comp.offsets,
            ));
        }
        step_drives(&mut drives, q, comp.offsets, s, lever, dt);
    }
    let state = path.state(mv.to, t0_s + total);
    Ok(end_result(machine, truth, &drives, &state, strategy, trace))
}

/// The trace sample at time `t` (s from the start of the move) with the
/// drives as they stand, `state` holding the commanded position and
/// `offsets` (µm) the compensation applied.
fn trace_sample(
    machine: &Machine,
    truth: &Truth<'_>,
    drives: &[DriveSim],
    t: f64,
    state: &State,
    offsets: [f64; 4],
) -> Sample {
    let q = state.pos_mm;
    let motor = motor_positions(drives);
    Sample {
        t_s: t,
        q_mm: q,
        following_mm: [0, 1, 2, 3]
            .map(|i| [q[0], q[0], q[1], q[2]][i] + offsets[i] * 1e-3 - drives[i].pos_mm),
        tool_error_um: truth.tool_error_um(machine, q, motor, state),
        geometric_error_um: {
            let nominal = [
                0.5 * (motor[0] - offsets[0] * 1e-3 + motor[1] - offsets[1] * 1e-3),
                motor[2] - offsets[2] * 1e-3,
                motor[3] - offsets[3] * 1e-3,
            ];
            truth.tool_error_um(machine, nominal, motor, state)
        },
        motor_mm: motor,
        offset_um: offsets,
    }
}

/// The end-point errors after the dwell, the drives as they stand and
/// `state` at the end of the move.
fn end_result(
    machine: &Machine,
    truth: &Truth<'_>,
    drives: &[DriveSim],
    state: &State,
    strategy: Strategy,
    trace: Vec<Sample>,
) -> MoveResult {
    let motor = motor_positions(drives);
    let tool = truth.tool_error_um(machine, state.pos_mm, motor, state);
    let de = truth.drive_errors_um(motor, state);
    // Skew of the beam: where drive x1 stands minus where x2 stands, µm.
    let skew = (motor[0] - motor[1]) * 1e3 + de[0] - de[1];
    MoveResult {
        strategy,
        end_error_um: [tool[0], tool[1], tool[2], skew],
        trace,
    }
}
