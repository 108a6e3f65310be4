//! The truth machine driven by drive commands: where the tool centre goes
//! when X1, X2, Y and Z are commanded to given positions in a given state.
//!
//! Written from the kinematics, not from the measured components: each drive
//! commanded to `c` goes to `c + e(c)·10⁻³` mm (error = actual − commanded),
//! `e` its calibrated curve plus what every effect adds in the state; the
//! beam carries the saddle at the interpolation of the two X drives along
//! Y (`x = a₁(½ − η) + a₂(½ + η)`, `η = (y − y_c)/L`); straightness, angles ×
//! lever arms and squareness of the contract's first-order chain act at the
//! commanded axis positions; beam yaw, sag and an unknown lever add at the
//! tool. The tool-centre error is the actual tool position minus the master
//! position the plan was asked for, µm.
//!
//! With commands equal to the master positions this reproduces the
//! contract's relations (`TX = EXX1·(½ − η) + EXX2·(½ + η) + …`) and hence
//! the tool-centre runs of the campaigns; the tests check that.

use crate::effect::{Drive, DriveState, Effect, Point};
use crate::truth::Truth;

/// One machine state: where the masters are and how they move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Master positions X, Y, Z, mm.
    pub pos_mm: [f64; 3],
    /// Commanded master velocities, mm/min, signed (0: the axis is at rest,
    /// in its calibrated state: no reversal, no lag).
    pub vel_mm_min: [f64; 3],
    /// Machine temperature, °C.
    pub temp_c: f64,
    /// Time since power-on, s (the warm-up clock; 0 is the calibration's
    /// thermal state).
    pub t_on_s: f64,
}

impl State {
    /// The state of a measured point: its position, the moving axis at the
    /// run's feed in its direction (the others at rest), its temperature
    /// (the calibration temperature when not logged) and time. Calibration
    /// points are at the calibration's thermal state.
    pub fn of_point(p: &Point, truth: &Truth) -> State {
        let mut vel_mm_min = [0.0; 3];
        vel_mm_min[p.axis.index()] = p.direction * p.feed_mm_min;
        State {
            pos_mm: p.pos,
            vel_mm_min,
            temp_c: if p.real {
                p.temp_c.unwrap_or(truth.cal_temp_c)
            } else {
                truth.cal_temp_c
            },
            t_on_s: if p.real { p.time_s } else { 0.0 },
        }
    }

    /// The drive commands of an uncompensated machine: every drive at its
    /// master position (X1 = X2 = x), mm.
    pub fn master_commands(&self) -> [f64; 4] {
        let [x, y, z] = self.pos_mm;
        [x, x, y, z]
    }
}

/// A case's machine: its error curves and the effects it really has.
#[derive(Debug, Clone)]
pub struct TruthMachine {
    /// Geometry and calibrated error curves.
    pub truth: Truth,
    /// The effects (foreign datum changes excluded: they are the
    /// measurement's, not the machine's).
    pub effects: Vec<Effect>,
}

impl TruthMachine {
    /// The machine of `truth` with `effects` (datum changes are dropped).
    pub fn new(truth: Truth, effects: Vec<Effect>) -> TruthMachine {
        let effects = effects
            .into_iter()
            .filter(|e| !matches!(e, Effect::None | Effect::Datum { .. }))
            .collect();
        TruthMachine { truth, effects }
    }

    /// Positioning error of drive `d` commanded to `command_mm` in `state`:
    /// its calibrated curve plus every effect's change, µm.
    pub fn drive_error_um(&self, d: Drive, command_mm: f64, state: &State) -> f64 {
        let st = DriveState {
            vel_mm_min: state.vel_mm_min[d.axis().index()],
            temp_c: state.temp_c,
            t_on_s: state.t_on_s,
        };
        let mut p = [0.0; 3];
        p[d.axis().index()] = command_mm;
        let curve = self.truth.value(d.component(), p);
        let delta: f64 = self
            .effects
            .iter()
            .map(|e| e.drive_delta_um(&self.truth, d, command_mm, &st))
            .sum();
        curve + delta
    }

    /// Tool-centre error TX, TY, TZ (µm) when the drives X1, X2, Y, Z are
    /// commanded to `commands_mm` in `state`: actual tool position minus
    /// the master position `state.pos_mm`.
    pub fn tool_centre_error_um(&self, state: &State, commands_mm: [f64; 4]) -> [f64; 3] {
        let t = &self.truth;
        let [c1, c2, cy, cz] = commands_mm;
        let [qx, qy, qz] = state.pos_mm;
        let e = |d: Drive, c: f64| self.drive_error_um(d, c, state);
        let eta = t.eta(cy);
        let (w1, w2) = (0.5 - eta, 0.5 + eta);
        // The saddle's commanded X on the beam: where the X-axis curves act.
        let xc = c1 + (c2 - c1) * w2;
        let at = [xc, cy, cz];
        let v = |n: &str| t.value(n, at);
        let [sq_c, sq_b, sq_a] = t.squareness_urad;
        let tx = 1e3 * ((c1 - qx) * w1 + (c2 - qx) * w2)
            + e(Drive::X1, c1) * w1
            + e(Drive::X2, c2) * w2
            + v("EXY")
            + v("EXZ")
            + 1e-3 * (-cy * v("ECX") + cz * (v("EBX") + v("EBY")) - cy * sq_c - cz * sq_b);
        let ty = 1e3 * (cy - qy) + e(Drive::Y, cy) + v("EYX") + v("EYZ")
            - 1e-3 * cz * (v("EAX") + v("EAY") + sq_a);
        let tz = 1e3 * (cz - qz) + e(Drive::Z, cz) + v("EZX") + v("EZY") + 1e-3 * cy * v("EAX");
        let mut out = [tx, ty, tz];
        for eff in &self.effects {
            let d = eff.tool_delta_um(t, at);
            for (o, d) in out.iter_mut().zip(d) {
                *o += d;
            }
        }
        out
    }

    /// Tool-centre error of the uncompensated machine (every drive commanded
    /// to its master position), µm.
    pub fn uncompensated_um(&self, state: &State) -> [f64; 3] {
        self.tool_centre_error_um(state, state.master_commands())
    }
}
