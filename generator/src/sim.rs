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

use crate::analysis::predict::Rng;
use crate::core::components::Component;
use crate::core::machine::{Machine, ServoGains};
use crate::effects::{Effect, ServoLag, State, ThermalDrift, ThermalWarmup};
use crate::lower::RuntimePlan;
use crate::model::{exact_tool_error_um, ErrorModel, Errors};
use crate::plan::CompensationPlan;
use crate::Result;
use gantrycomp_runtime as rt;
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

/// One drive: position loop, PI velocity loop, inertia.
#[derive(Debug, Clone, Copy)]
pub struct DriveSim {
    kv: f64,
    kp: f64,
    tn: f64,
    /// Motor position, mm.
    pub pos_mm: f64,
    /// Motor velocity, mm/s.
    pub vel_mm_s: f64,
    integral: f64,
    rad_per_mm: f64,
    j: f64,
    kt: f64,
    i_max: f64,
}

impl DriveSim {
    /// A drive at rest at `pos_mm`.
    pub fn new(g: &ServoGains, s: &SimSettings, pos_mm: f64) -> DriveSim {
        DriveSim {
            kv: g.kv_per_s(),
            kp: g.kp_a_s_per_rad,
            tn: g.tn_s,
            pos_mm,
            vel_mm_s: 0.0,
            integral: 0.0,
            rad_per_mm: std::f64::consts::TAU / s.lead_mm,
            j: s.inertia_kg_m2,
            kt: s.kt_nm_per_a,
            i_max: s.i_max_a,
        }
    }

    /// Velocity command of the position loop, mm/s (no feedforward).
    pub fn velocity_command(&self, ref_mm: f64) -> f64 {
        self.kv * (ref_mm - self.pos_mm)
    }

    /// One step of `dt` s with velocity command `v_ref` (mm/s) and load
    /// torque `load_nm` (N·m), semi-implicit Euler.
    pub fn step_velocity(&mut self, v_ref: f64, load_nm: f64, dt: f64) {
        let e = (v_ref - self.vel_mm_s) * self.rad_per_mm;
        self.integral += e * dt;
        let i = (self.kp * (e + self.integral / self.tn)).clamp(-self.i_max, self.i_max);
        let acc_rad = (self.kt * i - load_nm) / self.j;
        self.vel_mm_s += acc_rad / self.rad_per_mm * dt;
        self.pos_mm += self.vel_mm_s * dt;
    }
}

/// A straight move of the tool centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Move {
    /// Start, mm.
    pub from: [f64; 3],
    /// End, mm.
    pub to: [f64; 3],
    /// Path feed, mm/min.
    pub feed_mm_min: f64,
}

/// Trapezoidal path position at time `t` (s): distance along the path, mm.
fn trapezoid(len: f64, v: f64, a: f64, t: f64) -> f64 {
    if len <= 0.0 {
        return 0.0;
    }
    let t_acc = v / a;
    let d_acc = 0.5 * a * t_acc * t_acc;
    if 2.0 * d_acc >= len {
        // Triangle.
        let t_half = (len / a).sqrt();
        if t <= t_half {
            0.5 * a * t * t
        } else if t <= 2.0 * t_half {
            let r = 2.0 * t_half - t;
            len - 0.5 * a * r * r
        } else {
            len
        }
    } else {
        let t_flat = (len - 2.0 * d_acc) / v;
        if t <= t_acc {
            0.5 * a * t * t
        } else if t <= t_acc + t_flat {
            d_acc + v * (t - t_acc)
        } else if t <= 2.0 * t_acc + t_flat {
            let r = 2.0 * t_acc + t_flat - t;
            len - 0.5 * a * r * r
        } else {
            len
        }
    }
}

fn move_duration(len: f64, v: f64, a: f64) -> f64 {
    let t_acc = v / a;
    if a * t_acc * t_acc >= len {
        2.0 * (len / a).sqrt()
    } else {
        2.0 * t_acc + (len - a * t_acc * t_acc) / v
    }
}

/// The machine as it really is: the fitted model plus effects.
#[derive(Debug, Clone)]
pub struct Truth<'a> {
    /// The geometric model.
    pub model: &'a ErrorModel,
    /// Extra effects.
    pub effects: Vec<Effect>,
}

impl Truth<'_> {
    /// Positioning error of each drive (µm) with its carriage at `pos` and
    /// its motor at `motor[d]`.
    pub fn drive_errors_um(&self, motor: [f64; 4], s: &State) -> [f64; 4] {
        use Component::*;
        let own = |c: Component, x: f64| {
            self.model
                .components
                .get(&c)
                .map_or(0.0, |m| m.curve.eval_extended(x))
        };
        let mut e = [
            own(EXX1, motor[0]),
            own(EXX2, motor[1]),
            own(EYY, motor[2]),
            own(EZZ, motor[3]),
        ];
        for eff in &self.effects {
            for (a, b) in e.iter_mut().zip(eff.drive_error_um(s)) {
                *a += b;
            }
        }
        e
    }

    /// Tool-centre error (µm) relative to `q` with the motors at `motor`.
    pub fn tool_error_um(
        &self,
        machine: &Machine,
        q: [f64; 3],
        motor: [f64; 4],
        s: &State,
    ) -> [f64; 3] {
        use Component::*;
        let de = self.drive_errors_um(motor, s);
        let act = [
            motor[0] + de[0] * 1e-3,
            motor[1] + de[1] * 1e-3,
            motor[2] + de[2] * 1e-3,
            motor[3] + de[3] * 1e-3,
        ];
        let xm = 0.5 * (act[0] + act[1]);
        let pos = [xm, act[2], act[3]];
        let mut e = Errors::default();
        for &c in self.model.components.keys() {
            if !matches!(c, EXX1 | EXX2 | EYY | EZZ) {
                e.set(c, self.model.value(c, pos));
            }
        }
        e.set(EXX1, (act[0] - xm) * 1e3);
        e.set(EXX2, (act[1] - xm) * 1e3);
        let mut t = exact_tool_error_um(&e, pos, &machine.gantry, machine.tool.offset_mm);
        for eff in &self.effects {
            for (a, b) in t.iter_mut().zip(eff.tool_error_um(s)) {
                *a += b;
            }
        }
        [
            t[0] + (xm - q[0]) * 1e3,
            t[1] + (pos[1] - q[1]) * 1e3,
            t[2] + (pos[2] - q[2]) * 1e3,
        ]
    }
}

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
    let mut comp = Compensation::new(strategy, s, dt);
    let lever = s.lead_mm / std::f64::consts::TAU * 1e-3; // m per rad
    let mut trace = Vec::new();
    let mut q = mv.from;
    for k in 0..steps {
        let t = k as f64 * dt;
        let along = trapezoid(path.len, path.v, s.accel_mm_s2, (t - s.dwell_s).max(0.0));
        let prev_q = q;
        q = path.point(along);
        let state = path.state(q, t0_s + t);
        if k % plc_every == 0 {
            comp.plc_cycle(engine, truth, &drives, &state, prev_q);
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

/// The four drives (x1, x2, y, z) at rest where `mv` starts, with their
/// servo gains from `machine`.
fn drives_at_start(machine: &Machine, mv: &Move, s: &SimSettings) -> Vec<DriveSim> {
    let gains = [
        &machine.servo.x1,
        &machine.servo.x2,
        &machine.servo.y,
        &machine.servo.z,
    ];
    let start = [mv.from[0], mv.from[0], mv.from[1], mv.from[2]];
    gains
        .iter()
        .zip(start)
        .map(|(g, p)| DriveSim::new(g, s, p))
        .collect()
}

/// Motor positions of the drives x1, x2, y, z, mm.
fn motor_positions(drives: &[DriveSim]) -> [f64; 4] {
    [0, 1, 2, 3].map(|i| drives[i].pos_mm)
}

/// The geometry of a straight move that every servo step of
/// [`simulate_move_with`] reads.
struct MovePath {
    /// Start, mm.
    from: [f64; 3],
    /// Displacement of each axis, mm.
    d: [f64; 3],
    /// Path length, mm.
    len: f64,
    /// Path feed, mm/s.
    v: f64,
    /// Direction of motion of each axis, ±1 (+1 for an axis that stays).
    dir: [f64; 3],
    /// Feed of each axis, mm/min.
    feeds: [f64; 3],
}

impl MovePath {
    /// The path of `mv`.
    fn new(mv: &Move) -> MovePath {
        let d = [
            mv.to[0] - mv.from[0],
            mv.to[1] - mv.from[1],
            mv.to[2] - mv.from[2],
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let v = mv.feed_mm_min / 60.0;
        let dir =
            [d[0].signum(), d[1].signum(), d[2].signum()].map(|x| if x == 0.0 { 1.0 } else { x });
        let feeds = [0, 1, 2].map(|k| {
            if len > 0.0 {
                mv.feed_mm_min * (d[k] / len).abs()
            } else {
                0.0
            }
        });
        MovePath {
            from: mv.from,
            d,
            len,
            v,
            dir,
            feeds,
        }
    }

    /// Commanded tool position `along` mm down the path.
    fn point(&self, along: f64) -> [f64; 3] {
        if self.len > 0.0 {
            [0, 1, 2].map(|i| self.from[i] + self.d[i] * along / self.len)
        } else {
            self.from
        }
    }

    /// The machine state at `pos_mm` at campaign time `time_s` (s), moving
    /// along this path.
    fn state(&self, pos_mm: [f64; 3], time_s: f64) -> State {
        State {
            pos_mm,
            dir: self.dir,
            feed_mm_min: self.feeds,
            time_s,
            temp_c: None,
        }
    }
}

/// Rejects a move that would last longer than the simulator runs (or whose
/// duration `t_move` (s) is not a number), naming the stroke of the axis
/// that moves farthest (`d`: displacement of each axis, mm), so that no
/// configuration runs for minutes.
fn check_move_duration(mv: &Move, d: &[f64; 3], t_move: f64) -> Result<()> {
    if t_move.is_nan() || t_move > crate::core::machine::MAX_SIMULATED_MOVE_S {
        let a = (0..3).fold(0, |b, i| if d[i].abs() > d[b].abs() { i } else { b });
        return Err(crate::Error::Setting {
            key: format!("axes.{}.stroke_mm", ["x", "y", "z"][a]),
            message: format!(
                "the simulated move from {:?} to {:?} mm at {} mm/min would last {t_move:.0} s; \
                 the simulator runs moves of at most {} s",
                mv.from,
                mv.to,
                mv.feed_mm_min,
                crate::core::machine::MAX_SIMULATED_MOVE_S
            ),
        });
    }
    Ok(())
}

/// The PLC side of one simulated move: the offsets it applies to the
/// drives (µm, x1, x2, y, z) and, for the delayed strategy, the scale
/// readings still in transit and the noise of the scales.
struct Compensation<'s> {
    /// How the drives are compensated.
    strategy: Strategy,
    /// Scale and delay settings.
    s: &'s SimSettings,
    /// Servo step, s.
    dt: f64,
    /// Offsets applied, µm.
    offsets: [f64; 4],
    /// Delayed strategy: measured errors of past PLC cycles, µm.
    history: std::collections::VecDeque<[f64; 4]>,
    /// Noise of the scales.
    rng: Rng,
}

impl<'s> Compensation<'s> {
    /// No offsets yet, nothing in transit, the noise seeded from `s`.
    fn new(strategy: Strategy, s: &'s SimSettings, dt: f64) -> Compensation<'s> {
        Compensation {
            strategy,
            s,
            dt,
            offsets: [0.0f64; 4],
            history: std::collections::VecDeque::new(),
            rng: Rng::new(s.seed),
        }
    }

    /// One PLC cycle at `state` (the commanded position in it; `prev_q`:
    /// the command of the previous servo step, mm): updates the offsets.
    fn plc_cycle(
        &mut self,
        engine: &mut rt::Engine<f64, rt::PlanView<'_, f64>>,
        truth: &Truth<'_>,
        drives: &[DriveSim],
        state: &State,
        prev_q: [f64; 3],
    ) {
        let q = state.pos_mm;
        let s = self.s;
        match self.strategy {
            Strategy::None => {}
            Strategy::NonDelay => {
                let vq = [0, 1, 2].map(|i| (q[i] - prev_q[i]) / self.dt * 60.0);
                let o = engine.cycle(q, vq);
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

/// One servo step of `dt` s: each drive follows the command `q` (mm) plus
/// its offset (µm), the two X drives loaded through the crossbeam
/// (`lever`: m of travel per rad of motor).
fn step_drives(
    drives: &mut [DriveSim],
    q: [f64; 3],
    offsets: [f64; 4],
    s: &SimSettings,
    lever: f64,
    dt: f64,
) {
    let refs = [q[0], q[0], q[1], q[2]];
    let force_n = s.beam_n_per_mm * (drives[0].pos_mm - drives[1].pos_mm);
    let loads = [force_n * lever, -force_n * lever, 0.0, 0.0];
    for i in 0..4 {
        let r = refs[i] + offsets[i] * 1e-3;
        let vc = drives[i].velocity_command(r);
        drives[i].step_velocity(vc, loads[i], dt);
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

/// One row of the results table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// `space` (X0 Y0 Z0 → X2000 Y1000 Z30) or `x-move` / `y-move`.
    pub experiment: &'static str,
    /// Feed, mm/min.
    pub feed_mm_min: f64,
    /// `tx`, `ty`, `tz` (tool-centre errors) or `skew` (x1 − x2 of the beam).
    pub drive: &'static str,
    /// End-point errors, µm: none, delayed, non-delay.
    pub none_um: f64,
    /// Delayed (traditional) compensation.
    pub delayed_um: f64,
    /// Non-delay compensation.
    pub non_delay_um: f64,
    /// `(|e_delayed| − |e_non-delay|) / |e_delayed|`, %; none when the
    /// delayed error is below the scale resolution (the ratio is noise).
    pub improvement_pct: Option<f64>,
}

/// The default truth effects of the built-in machine: a feed-dependent
/// positioning error of each drive (relative to the 2000 mm/min of the
/// calibration data), sized to the feed dependence of the paper's Table 9
/// "no compensation" column (−4.9, −6.0, +1.75, −0.95 µm per 1000 mm/min).
pub fn paper_truth_effects() -> Vec<Effect> {
    use crate::effects::Drive;
    [
        (Drive::X1, 4.9),
        (Drive::X2, 6.0),
        (Drive::Y, -1.75),
        (Drive::Z, 0.95),
    ]
    .into_iter()
    .map(|(drive, k)| {
        Effect::from(ServoLag {
            drive,
            um_per_m_min: k,
            reference_feed_mm_min: 2000.0,
        })
    })
    .collect()
}

/// All runs of one experiment: results per strategy.
pub type Runs = Vec<(Move, Vec<MoveResult>)>;

/// Runs of every experiment, by experiment name.
pub type Experiments = Vec<(&'static str, Runs)>;

/// An experiment: name, moves, and the (end-error index, row name) it reports.
type Plan = (&'static str, Vec<Move>, Vec<(usize, &'static str)>);

/// The paper's two experiments: single-axis moves of X (at y = y_c) and Y
/// at 1000 … 6000 mm/min, and the space move X0 Y0 Z0 → X2000 Y1000 Z30 at
/// 1000, 2000, 3000 mm/min; every strategy. Returns the table and the runs.
pub fn paper_experiments(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    s: &SimSettings,
) -> Result<(Vec<Row>, Experiments)> {
    let (sx, sy, sz) = (
        machine.axes.x.stroke_mm,
        machine.axes.y.stroke_mm,
        machine.axes.z.stroke_mm,
    );
    let yc = machine.gantry.drive_centre_y_mm.clamp(0.0, sy);
    let feeds_xy: Vec<f64> = machine.axes.x.feeds_mm_min.clone();
    let experiments: Vec<Plan> = vec![
        (
            "x-move",
            feeds_xy
                .iter()
                .map(|&f| Move {
                    from: [0.0, yc, 0.0],
                    to: [sx, yc, 0.0],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(0, "tx"), (3, "skew")],
        ),
        (
            "y-move",
            machine
                .axes
                .y
                .feeds_mm_min
                .iter()
                .map(|&f| Move {
                    from: [0.0, 0.0, 0.0],
                    to: [0.0, sy, 0.0],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(1, "ty")],
        ),
        (
            "space",
            [1000.0, 2000.0, 3000.0]
                .into_iter()
                .map(|f| Move {
                    from: [0.0; 3],
                    to: [sx, sy, sz],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(0, "tx"), (1, "ty"), (2, "tz"), (3, "skew")],
        ),
    ];
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (name, moves, drives) in experiments {
        let mut runs = Vec::new();
        for mv in moves {
            let results: Vec<MoveResult> = Strategy::ALL
                .iter()
                .map(|&st| simulate_move(machine, truth, plan, st, &mv, s))
                .collect::<Result<_>>()?;
            for &(i, dname) in &drives {
                let (n, d, nd) = (
                    results[0].end_error_um[i],
                    results[1].end_error_um[i],
                    results[2].end_error_um[i],
                );
                rows.push(Row {
                    experiment: name,
                    feed_mm_min: mv.feed_mm_min,
                    drive: dname,
                    none_um: n,
                    delayed_um: d,
                    non_delay_um: nd,
                    improvement_pct: (d.abs() >= s.scale_resolution_um)
                        .then(|| 100.0 * (d.abs() - nd.abs()) / d.abs()),
                });
            }
            runs.push((mv, results));
        }
        all.push((name, runs));
    }
    Ok((rows, all))
}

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

/// One stop of a bidirectional measurement pass.
struct Stop {
    /// Pass number.
    pass: usize,
    /// `+` or `-`.
    sign: &'static str,
    /// Where the machine stands, mm.
    q: [f64; 3],
    /// Its state (approach direction and feed, time).
    state: State,
}

/// The stops of `runs` bidirectional passes of `axis` (0 = X, 1 = Y, 2 = Z)
/// at its measurement targets, the other axes at X 0 / Y = y_c / Z 0,
/// forward then back, 10 s apart from `*t_s` on (which is advanced).
fn bidirectional_stops(
    machine: &Machine,
    axis: usize,
    runs: usize,
    feed_mm_min: f64,
    t_s: &mut f64,
) -> Vec<Stop> {
    let axis = axis.min(2);
    let cfg = [&machine.axes.x, &machine.axes.y, &machine.axes.z][axis];
    let n = (cfg.stroke_mm / cfg.measurement_interval_mm)
        .round()
        .max(1.0) as usize;
    let targets: Vec<f64> = (0..=n)
        .map(|i| cfg.stroke_mm * i as f64 / n as f64)
        .collect();
    let home = [
        0.0,
        machine
            .gantry
            .drive_centre_y_mm
            .clamp(0.0, machine.axes.y.stroke_mm),
        0.0,
    ];
    let mut out = Vec::new();
    for pass in 0..runs {
        for (dir, sign) in [(1.0, "+"), (-1.0, "-")] {
            let order: Vec<f64> = if dir > 0.0 {
                targets.clone()
            } else {
                targets.iter().rev().copied().collect()
            };
            for p in order {
                let mut q = home;
                q[axis] = p;
                let mut dirs = [1.0; 3];
                dirs[axis] = dir;
                let mut feeds = [0.0; 3];
                feeds[axis] = feed_mm_min;
                out.push(Stop {
                    pass,
                    sign,
                    q,
                    state: State {
                        pos_mm: q,
                        dir: dirs,
                        feed_mm_min: feeds,
                        time_s: *t_s,
                        temp_c: None,
                    },
                });
                *t_s += 10.0;
            }
        }
    }
    out
}

/// ISO 230-2 style bidirectional runs of one axis (0 = X, 1 = Y, 2 = Z) at
/// its measurement targets (static: the machine stops at each target, the
/// other axes at X 0 / Y = y_c / Z 0), `runs` passes each way at
/// `feed_mm_min`, as measurement CSV of the positioning component of that
/// axis (EXX1, EYY, EZZ): the tool-centre deviation along the axis that a
/// laser interferometer records with `strategy`. Noise of 0.2 µm.
#[allow(clippy::too_many_arguments)]
pub fn positioning_runs(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    strategy: Strategy,
    axis: usize,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> Result<String> {
    let rp = RuntimePlan::from_plan(plan)?;
    let view = rp.view()?;
    let mut d = *view.def();
    d.limits.max_step_um = 1e9;
    let settled = rt::PlanView::with_ext(d, *view.ext())
        .map_err(|e| crate::Error::Lowering(crate::core::error::LoweringError::Runtime(e)))?;
    let mut rng = Rng::new(s.seed ^ 0x1507 ^ axis as u64);
    let (component, axis_name) = [("EXX1", "x"), ("EYY", "y"), ("EZZ", "z")][axis.min(2)];
    let mut out = String::from(
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n",
    );
    let mut t = 0.0;
    for stop in bidirectional_stops(machine, axis, runs, feed_mm_min, &mut t) {
        let (q, state) = (stop.q, &stop.state);
        let offsets = match strategy {
            // The approach velocity selects the direction tables.
            Strategy::NonDelay => {
                let mut v = [0.0; 3];
                v[axis.min(2)] = state.dir[axis.min(2)] * feed_mm_min;
                rt::Engine::new(settled).cycle(q, v).offsets_um
            }
            // At a stop the delayed loop has converged on the scales.
            Strategy::Delayed => truth
                .drive_errors_um([q[0], q[0], q[1], q[2]], state)
                .map(|e| -e),
            Strategy::None => [0.0; 4],
        };
        let motor = [
            q[0] + offsets[0] * 1e-3,
            q[0] + offsets[1] * 1e-3,
            q[1] + offsets[2] * 1e-3,
            q[2] + offsets[3] * 1e-3,
        ];
        let dev = truth.tool_error_um(machine, q, motor, state)[axis.min(2)]
            + s.scale_noise_um.max(0.2) * rng.normal();
        let (sign, j, ts) = (stop.sign, stop.pass, state.time_s);
        out.push_str(&format!(
            "{sign}{j},{component},{axis_name},{sign},{feed_mm_min},{ts},,{},{},{},{dev}\n",
            q[0], q[1], q[2]
        ));
    }
    Ok(out)
}

/// A bidirectional calibration data set: the points of `m` except the
/// drives' positioning components, plus [`drive_calibration_runs`] at
/// `feed_mm_min` (measurement CSV with header).
pub fn bidirectional_calibration(
    m: &crate::input::Measurements,
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> String {
    use Component::*;
    let mut out = m.to_csv(|p| !matches!(p.component, EXX1 | EXX2 | EYY | EZZ));
    out.push_str(&drive_calibration_runs(
        machine,
        truth,
        feed_mm_min,
        runs,
        s,
    ));
    out
}

/// The plan a bidirectional calibration at `feed_mm_min` gives (3 passes
/// each way of every drive, [`bidirectional_calibration`]), with its CSV.
pub fn directional_plan(
    m: &crate::input::Measurements,
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    s: &SimSettings,
) -> Result<(CompensationPlan, String)> {
    let csv = bidirectional_calibration(m, machine, truth, feed_mm_min, 3, s);
    let cal = crate::input::Measurements::from_bytes(
        csv.as_bytes(),
        std::path::Path::new("<bidirectional calibration>"),
    )?;
    let model = ErrorModel::fit(&cal, machine)?;
    Ok((crate::plan::build_plan(&model, machine)?, csv))
}

/// Calibration runs of the four drives' own positioning errors (EXX1,
/// EXX2, EYY, EZZ) in both directions at `feed_mm_min`, as measurement CSV
/// rows without a header: what a laser interferometer on each drive records
/// on the uncompensated truth machine at the axis' measurement targets,
/// `runs` passes each way, with the scale noise (≥ 0.1 µm). The X drives
/// are measured with the saddle at `y_c`.
pub fn drive_calibration_runs(
    machine: &Machine,
    truth: &Truth<'_>,
    feed_mm_min: f64,
    runs: usize,
    s: &SimSettings,
) -> String {
    let mut rng = Rng::new(s.seed ^ 0xca1b);
    let mut out = String::new();
    let mut t = 0.0;
    for (d, (component, axis_name, axis)) in [
        ("EXX1", "x", 0usize),
        ("EXX2", "x", 0),
        ("EYY", "y", 1),
        ("EZZ", "z", 2),
    ]
    .into_iter()
    .enumerate()
    {
        for stop in bidirectional_stops(machine, axis, runs, feed_mm_min, &mut t) {
            let q = stop.q;
            let e = truth.drive_errors_um([q[0], q[0], q[1], q[2]], &stop.state)[d]
                + s.scale_noise_um.max(0.1) * rng.normal();
            let (sign, j, ts) = (stop.sign, stop.pass, stop.state.time_s);
            out.push_str(&format!(
                "cal-{component}{sign}{j},{component},{axis_name},{sign},{feed_mm_min},{ts},,{},{},{},{e}\n",
                q[0], q[1], q[2]
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kv: f64) -> ServoGains {
        let mut g = Machine::builtin().servo.x1;
        g.kv_m_min_per_mm = kv;
        g
    }

    #[test]
    fn following_error_at_constant_velocity_is_v_over_kv() {
        let s = SimSettings::default();
        let g = gains(1.0);
        let mut d = DriveSim::new(&g, &s, 0.0);
        let dt = 1.0 / s.servo_hz;
        let v = 2000.0 / 60.0; // mm/s
        let mut r = 0.0;
        for _ in 0..(4.0 * s.servo_hz) as usize {
            r += v * dt;
            let vc = d.velocity_command(r);
            d.step_velocity(vc, 0.0, dt);
        }
        // Kv = 1 (m/min)/mm = 1000/60 1/s: e = v/Kv = 2 mm at 2000 mm/min,
        // less the travel of one servo sample (the reference leads by one step).
        let want = v / g.kv_per_s() - v * dt;
        assert!(
            ((r - d.pos_mm) - want).abs() < 1e-6,
            "{} vs {want}",
            r - d.pos_mm
        );
        // Kv of x2 is 10 % higher: 10 % less following error, the racking source.
        let g2 = gains(1.1);
        let mut d2 = DriveSim::new(&g2, &s, 0.0);
        let mut r2 = 0.0;
        for _ in 0..(4.0 * s.servo_hz) as usize {
            r2 += v * dt;
            let vc = d2.velocity_command(r2);
            d2.step_velocity(vc, 0.0, dt);
        }
        assert!(((r2 - d2.pos_mm) - (v / g2.kv_per_s() - v * dt)).abs() < 1e-6);
    }

    #[test]
    fn pi_velocity_step_matches_the_closed_form() {
        // J dω/dt = Kt·Kp(e + ∫e/Tn): ω/ω_ref = a(s + 1/Tn)/(s² + a s + a/Tn), a = Kt·Kp/J.
        let s = SimSettings {
            servo_hz: 1e6,
            ..SimSettings::default()
        };
        let g = gains(1.0);
        let mut d = DriveSim::new(&g, &s, 0.0);
        let a = s.kt_nm_per_a * g.kp_a_s_per_rad / s.inertia_kg_m2;
        let w = 1.0 / g.tn_s;
        let disc = (a * a - 4.0 * a * w).sqrt();
        let (s1, s2) = ((-a + disc) / 2.0, (-a - disc) / 2.0);
        // Step response: 1 + A e^{s1 t} + B e^{s2 t} with residues of
        // a(s + w)/(s (s − s1)(s − s2)).
        let ra = a * (s1 + w) / (s1 * (s1 - s2));
        let rb = a * (s2 + w) / (s2 * (s2 - s1));
        let step = 10.0; // mm/s
        let dt = 1.0 / s.servo_hz;
        let mut t = 0.0;
        for k in 1..=20_000 {
            d.step_velocity(step, 0.0, dt);
            t += dt;
            if k % 2000 == 0 {
                let want = step * (1.0 + ra * (s1 * t).exp() + rb * (s2 * t).exp());
                assert!(
                    (d.vel_mm_s - want).abs() < 2e-3 * step,
                    "t {t}: {} vs {want}",
                    d.vel_mm_s
                );
            }
        }
    }

    fn bundled() -> (Machine, ErrorModel, CompensationPlan) {
        let machine = Machine::builtin();
        let csv = include_str!("../data/paper-machine/measurements.csv");
        let m =
            crate::input::Measurements::from_bytes(csv.as_bytes(), std::path::Path::new("m.csv"))
                .unwrap();
        let model = ErrorModel::fit(&m, &machine).unwrap();
        let plan = crate::plan::build_plan(&model, &machine).unwrap();
        (machine, model, plan)
    }

    #[test]
    fn direction_tables_from_bidirectional_data_remove_the_reversal() {
        use crate::analysis::iso230::evaluate;
        use crate::input::Measurements;
        let (machine, model, plan) = bundled();
        // Servo lag signed by direction (paper_truth_effects) plus a backlash
        // of 6 µm on X1: the truth has a reversal the bundled data lacks.
        let mut effects = paper_truth_effects();
        effects.push(Effect::from(crate::effects::Reversal {
            drive: crate::effects::Drive::X1,
            half_um: 3.0,
        }));
        let truth = Truth {
            model: &model,
            effects,
        };
        let s = SimSettings::default();
        let bundled = Measurements::from_bytes(
            include_str!("../data/paper-machine/measurements.csv").as_bytes(),
            std::path::Path::new("m.csv"),
        )
        .unwrap();
        let cal = bidirectional_calibration(&bundled, &machine, &truth, 3000.0, 3, &s);
        let cm = Measurements::from_bytes(cal.as_bytes(), std::path::Path::new("cal.csv")).unwrap();
        let cal_model = ErrorModel::fit(&cm, &machine).unwrap();
        for c in [
            Component::EXX1,
            Component::EXX2,
            Component::EYY,
            Component::EZZ,
        ] {
            let d = cal_model.components[&c].directions.as_ref().unwrap();
            assert!(d.significant, "{c}: {d:?}");
        }
        // X1: servo lag 4.9 µm/(m/min) × (3000 − 2000)/1000 plus the backlash 3 µm,
        // each signed by direction: forward −4.9 + 3, reverse +4.9 − 3 about the
        // static curve, so reverse − forward = 2·(4.9 − 3) = 3.8 µm.
        let dx1 = cal_model.components[&Component::EXX1]
            .directions
            .as_ref()
            .unwrap();
        let diff = dx1.reverse.eval(1000.0) - dx1.forward.eval(1000.0);
        assert!((diff - 3.8).abs() < 0.3, "{diff}");
        let cal_plan = crate::plan::build_plan(&cal_model, &machine).unwrap();
        assert!(cal_plan.direction_dependent() && !plan.direction_dependent());
        // Turning the feature off gives a plan without reverse tables.
        let mut off = machine.clone();
        off.compensation.direction_tables = false;
        assert!(!crate::plan::build_plan(&cal_model, &off)
            .unwrap()
            .direction_dependent());
        let b = |p: &CompensationPlan, axis: usize, c: Component| {
            let csv =
                positioning_runs(&machine, &truth, p, Strategy::NonDelay, axis, 3000.0, 3, &s)
                    .unwrap();
            let m =
                Measurements::from_bytes(csv.as_bytes(), std::path::Path::new("r.csv")).unwrap();
            let r = evaluate(&m, c).unwrap();
            (r.reversal_um[0], r.accuracy_um[2])
        };
        for (axis, c) in [(0, Component::EXX1), (1, Component::EYY)] {
            let (b_static, a_static) = b(&plan, axis, c);
            let (b_dir, a_dir) = b(&cal_plan, axis, c);
            eprintln!(
                "axis {axis}: B {b_static:.2} -> {b_dir:.2} µm, A {a_static:.2} -> {a_dir:.2} µm"
            );
            assert!(
                b_dir < 0.3 * b_static,
                "axis {axis}: B {b_static} -> {b_dir}"
            );
            assert!(a_dir < a_static, "axis {axis}: A {a_static} -> {a_dir}");
        }
    }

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

    #[test]
    fn trapezoid_reaches_the_end_with_the_right_duration() {
        let (len, v, a) = (2000.0, 50.0, 500.0);
        let t = move_duration(len, v, a);
        assert!((t - (2.0 * 0.1 + (2000.0 - 5.0) / 50.0)).abs() < 1e-12);
        assert_eq!(trapezoid(len, v, a, t + 1.0), len);
        assert!((trapezoid(len, v, a, 0.1) - 2.5).abs() < 1e-12);
        // Triangle profile for a short move.
        let t2 = move_duration(1.0, v, a);
        assert!((t2 - 2.0 * (1.0f64 / 500.0).sqrt()).abs() < 1e-12);
        assert!((trapezoid(1.0, v, a, t2) - 1.0).abs() < 1e-12);
    }
}
