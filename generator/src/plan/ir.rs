//! The compensation plan (`plan.json`): the one intermediate representation
//! that the backends, the runtime and the simulator consume. It holds
//! everything computed (tables, gains, lever arms, bounds) so that consumers
//! only evaluate.
//!
//! Semantics, per control cycle, for every slave drive (X1, X2, Y, Z):
//!
//! ```text
//! offset_um = Σ terms  gain · v(term) · lever(term)
//!   v(term)     = table value linearly interpolated at the master position
//!                 of the table's axis (held at the end points outside), or a constant
//!   lever(term) = 1                                   without a lever
//!               = (offset_mm + q[axis]) · 10⁻³         with one (v in µrad → µm)
//! command_mm  = q[master] + offset_um · 10⁻³
//! ```
//!
//! followed by the supervision of `limits` (clamp, slew). `q` are the virtual
//! master positions X, Y, Z in mm.
//!
//! Format 2 adds the terms of the effects a diagnosis found (`generate
//! --effects`), each an optional part, so that a format-1 plan reads
//! unchanged:
//!
//! ```text
//! term = gain · v(term) · lever(term) · input(term)
//!   v(term)     = a position table, a constant, a periodic table of one
//!                 screw lead at q[master] (modulo the lead), a 2-D table at
//!                 (q[a], q[b]) (bilinear), or a table over the time since
//!                 power-on t_on (s), each held at its ends
//!   input(term) = 1                                  without an input
//!               = v_cmd[axis] · 10⁻³                 velocity (mm/min → m/min)
//!               = T[sensor] − reference_c            temperature rise (K)
//! ```
//!
//! The commanded master velocity `v_cmd` (mm/min) is what the non-delay
//! scheme knows before the axis moves; a temperature that is not finite or
//! lies outside its input's range is replaced by the last valid one (the
//! runtime's hold, with a status bit).
//!
//! Own-axis positioning errors are compensated by *inverse* tables: the
//! command `c` with `c + e(c)·10⁻³ = q` is solved at each node, so the drive
//! ends where the master says, not where `q − e(q)` would put it. Each X drive
//! compensates its own error, which removes the racking of the beam; the
//! remaining tool-centre terms (straightness, angles times lever arms,
//! squareness, tool offset) are the first-order model of [`crate::model::htm`] with the
//! sign reversed, common to both X drives.

use crate::core::components::{Axis, Component};
use crate::core::machine::CamInterpolation;
use serde::{Deserialize, Serialize};

/// Version of the `plan.json` layout: 2 adds the optional format-2 parts
/// (a format-1 plan reads as one without them).
pub const PLAN_FORMAT_VERSION: u32 = 2;

/// Most temperature inputs a plan may have (one per drive).
pub const MAX_TEMPERATURES: usize = 4;
// A positions file row holds one reading per temperature input.
const _: () = assert!(crate::input::positions::MAX_TEMPERATURES == MAX_TEMPERATURES);

/// How a table's values relate to its component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TableKind {
    /// Values are the component itself at the master position (µm or µrad).
    Direct,
    /// Values are the offset (µm) that puts the drive at the master position:
    /// `−e(c)` with `c + e(c)·10⁻³ = q`.
    Inverse,
}

/// An position table over one master axis: equidistant (`start_mm +
/// i·spacing_mm`) or at explicit `positions_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Identifier, unique in the plan, safe for every target language
    /// (upper case letters, digits, `_`).
    pub name: String,
    /// The component tabulated.
    pub component: Component,
    /// Direct or inverse.
    pub kind: TableKind,
    /// The master axis the table is indexed by.
    pub master: Axis,
    /// Master position of the first value, mm.
    pub start_mm: f64,
    /// Distance between values, mm (> 0; the largest gap for explicit positions).
    pub spacing_mm: f64,
    /// Explicit, strictly ascending positions (a non-equidistant grid), mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions_mm: Option<Vec<f64>>,
    /// Interpolation between the points.
    pub interpolation: CamInterpolation,
    /// Values at the points (µm, or µrad for direct angle tables).
    pub values: Vec<f64>,
    /// First derivatives at the points, value units per mm (cubic, quintic).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slopes: Vec<f64>,
    /// Second derivatives at the points, value units per mm² (quintic).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curvatures: Vec<f64>,
    /// Proven bound on |interpolation − exact curve| over the table,
    /// in the unit of `values` (both directions).
    pub interp_bound: f64,
    /// The values for travel in the `−` direction, on the same grid, when
    /// the component's two directions differ (`values` are then the `+`
    /// direction's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reverse: Option<ReverseValues>,
    /// The range of the component's data, mm, when it does not cover the
    /// table (absent when it does): outside it the table holds the values
    /// at the ends of the measured range (direct and inverse tables alike),
    /// as TwinCAT and Siemens hold a table's end values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured_mm: Option<[f64; 2]>,
    /// What the effects file's reversal and servo lag add to the fitted
    /// curve before this inverse table was built, µm `[+, −]` (format 2;
    /// absent without such effects): a backend that rebuilds the table
    /// from the model's curves adds it too.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effect_shift_um: Option<[f64; 2]>,
}

/// The reverse-direction arrays of a [`Table`] (same lengths as the forward ones).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReverseValues {
    /// Values at the points.
    pub values: Vec<f64>,
    /// First derivatives (cubic, quintic).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slopes: Vec<f64>,
    /// Second derivatives (quintic).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curvatures: Vec<f64>,
}

impl Table {
    /// Master position of point `i`, mm.
    pub fn position_mm(&self, i: usize) -> f64 {
        match &self.positions_mm {
            Some(p) => p[i],
            None => self.start_mm + self.spacing_mm * i as f64,
        }
    }

    /// Master position of the last value, mm.
    pub fn end_mm(&self) -> f64 {
        self.position_mm(self.values.len().saturating_sub(1))
    }

    /// Interpolation at `q_mm`, held at the end values outside: the
    /// reference semantics for the runtime and the generated code (computed
    /// here independently, by scanning for the segment).
    pub fn interpolate(&self, q_mm: f64) -> f64 {
        self.interpolate_in(q_mm, false)
    }

    /// [`Table::interpolate`] for a direction: the reverse values when
    /// `reverse` and the table has them.
    pub fn interpolate_in(&self, q_mm: f64, reverse: bool) -> f64 {
        let (values, slopes, curvatures) = match (&self.reverse, reverse) {
            (Some(r), true) => (&r.values, &r.slopes, &r.curvatures),
            _ => (&self.values, &self.slopes, &self.curvatures),
        };
        let n = values.len();
        if n == 0 {
            return 0.0;
        }
        if q_mm.is_nan() || q_mm <= self.position_mm(0) {
            return values[0];
        }
        if q_mm >= self.end_mm() {
            return values[n - 1];
        }
        let mut i = 0;
        while i + 2 < n && self.position_mm(i + 1) <= q_mm {
            i += 1;
        }
        let (x0, x1) = (self.position_mm(i), self.position_mm(i + 1));
        let h = x1 - x0;
        let t = (q_mm - x0) / h;
        let (p0, p1) = (values[i], values[i + 1]);
        match self.interpolation {
            CamInterpolation::Linear => p0 + t * (p1 - p0),
            CamInterpolation::Cubic => {
                let (d0, d1) = (slopes[i] * h, slopes[i + 1] * h);
                // Hermite form in powers of t.
                let a2 = 3.0 * (p1 - p0) - 2.0 * d0 - d1;
                let a3 = 2.0 * (p0 - p1) + d0 + d1;
                p0 + t * (d0 + t * (a2 + t * a3))
            }
            CamInterpolation::Quintic => {
                let (d0, d1) = (slopes[i] * h, slopes[i + 1] * h);
                let (c0, c1) = (curvatures[i] * h * h, curvatures[i + 1] * h * h);
                // Coefficients of the quintic with the six end conditions.
                let a2 = 0.5 * c0;
                let dp = p1 - p0 - d0 - a2;
                let dd = d1 - d0 - c0;
                let dc = c1 - c0;
                let a3 = 10.0 * dp - 4.0 * dd + 0.5 * dc;
                let a4 = -15.0 * dp + 7.0 * dd - dc;
                let a5 = 6.0 * dp - 3.0 * dd + 0.5 * dc;
                p0 + t * (d0 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
            }
        }
    }
}

/// Where a term's value comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Source {
    /// A table of the plan, by index into [`CompensationPlan::tables`].
    Table {
        /// Index of the table.
        table: usize,
    },
    /// A constant (µm, or µrad when the term has a lever).
    Constant {
        /// The value.
        value: f64,
    },
    /// A periodic table, by index into [`CompensationPlan::periodic_tables`]
    /// (format 2).
    Periodic {
        /// Index of the table.
        table: usize,
    },
    /// A two-dimensional table, by index into
    /// [`CompensationPlan::tables_2d`] (format 2).
    Table2d {
        /// Index of the table.
        table: usize,
    },
    /// A table over the time since power-on, by index into
    /// [`CompensationPlan::time_tables`] (format 2).
    TimeTable {
        /// Index of the table.
        table: usize,
    },
}

/// A machine input, besides the master positions, that multiplies a term
/// (format 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum Input {
    /// The commanded velocity of a master axis in m/min: `v_cmd[axis] ·
    /// 10⁻³` with `v_cmd` in mm/min (a servo lag `k` in µm per m/min
    /// times it gives µm).
    Velocity {
        /// The master axis.
        axis: Axis,
    },
    /// The temperature rise `T[sensor] − reference_c`, K (an expansion
    /// coefficient in µm/m/K times a lever in m times it gives µm).
    Temperature {
        /// Index into [`CompensationPlan::temperatures`].
        sensor: usize,
        /// Temperature at which the term is 0, °C.
        reference_c: f64,
    },
    /// The direction of a master axis's commanded velocity: `+1` above the
    /// direction hysteresis band (`v > h`, [`PlanLimits::direction_hysteresis_mm_min`]),
    /// `−1` below it (`v < −h`), `0` inside it: the direction-signed part of
    /// a servo lag, which a drive at rest does not have (a reversal's
    /// direction tables keep the last direction instead).
    Direction {
        /// The master axis.
        axis: Axis,
    },
}

/// The value of [`Input::Direction`] at the commanded velocity `v_mm_min`
/// with the hysteresis band `h_mm_min` (the reference semantics).
pub fn direction_input(v_mm_min: f64, h_mm_min: f64) -> f64 {
    if v_mm_min > h_mm_min {
        1.0
    } else if v_mm_min < -h_mm_min {
        -1.0
    } else {
        0.0
    }
}

/// A temperature input of the machine (format 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TemperatureInput {
    /// Identifier, unique in the plan, safe for every target language
    /// (`MACHINE`, `X1`, …).
    pub name: String,
    /// Lowest valid reading, °C; a reading below it is held (status bit).
    pub min_c: f64,
    /// Highest valid reading, °C; a reading above it is held (status bit).
    pub max_c: f64,
    /// The value used until the first valid reading, °C (the reference of
    /// its terms, so that they start at 0).
    pub initial_c: f64,
}

/// A table of one period of a position error along one master axis: the
/// value at `q` is the table's at `(q − origin_mm) mod lead_mm`. A screw's
/// periodic error takes a few points per lead instead of a fine table
/// over the whole travel (format 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodicTable {
    /// Identifier, unique among all tables of the plan, safe for every
    /// target language.
    pub name: String,
    /// The component whose error it holds (the drive's positioning).
    pub component: Component,
    /// The master axis.
    pub master: Axis,
    /// The period, mm (> 0).
    pub lead_mm: f64,
    /// Position of the first value, mm; at most the lowest master position
    /// (so that `(q − origin_mm) / lead_mm ≥ 0` over the stroke).
    pub origin_mm: f64,
    /// Interpolation: linear or cubic (Hermite, periodic slopes).
    pub interpolation: CamInterpolation,
    /// Values at `origin_mm + i · lead_mm / n`, `i = 0 … n − 1`, µm; the
    /// value after the last is the first.
    pub values: Vec<f64>,
    /// First derivatives at the points, µm per mm (cubic).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub slopes: Vec<f64>,
    /// Proven bound on |interpolation − exact periodic curve|, µm.
    pub interp_bound: f64,
}

/// A table over two master axes on a rectangular equidistant grid,
/// interpolated bilinearly and held at its edges (format 2): e.g. the Z
/// offset of a crossbeam sag that depends on where the saddle (y) and the
/// gantry (x) stand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table2d {
    /// Identifier, unique among all tables of the plan, safe for every
    /// target language.
    pub name: String,
    /// The tool-centre component it compensates (`TZ` for a sag).
    pub component: Component,
    /// The two master axes (different). Node `(i, j)` is at `start_mm[0] +
    /// i · spacing_mm[0]` along `masters[0]` and `start_mm[1] + j ·
    /// spacing_mm[1]` along `masters[1]`; its value is `values[i + j ·
    /// len[0]]` (the first axis's index runs fastest).
    pub masters: [Axis; 2],
    /// Position of the first node along each axis, mm.
    pub start_mm: [f64; 2],
    /// Node spacing along each axis, mm (> 0).
    pub spacing_mm: [f64; 2],
    /// Nodes along each axis (≥ 2 each).
    pub len: [usize; 2],
    /// Values at the nodes, µm (`len[0] · len[1]` of them).
    pub values: Vec<f64>,
    /// Proven bound on |bilinear interpolation − exact surface|, µm.
    pub interp_bound: f64,
}

/// A table over the time since power-on `t_on` (s) on an equidistant grid
/// from 0, interpolated linearly and held at its last value (format 2):
/// e.g. the warm-up `1 − e^(−t_on/τ)` of a thermal growth without a
/// temperature sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeTable {
    /// Identifier, unique among all tables of the plan, safe for every
    /// target language.
    pub name: String,
    /// Spacing of the values, s (> 0); value `i` is at `i · spacing_s`.
    pub spacing_s: f64,
    /// Values (dimensionless factors or µm, as the term says).
    pub values: Vec<f64>,
    /// Proven bound on |interpolation − exact curve|, in the unit of the values.
    pub interp_bound: f64,
}

/// A lever arm `offset_mm + q[axis]` (mm) multiplying an angle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Lever {
    /// The master axis whose position is the lever, or none for a constant lever.
    pub axis: Option<Axis>,
    /// Constant part of the lever, mm (the tool offset).
    pub offset_mm: f64,
}

/// One additive part of a slave's offset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Term {
    /// The component the term compensates.
    pub component: Component,
    /// Its value.
    pub source: Source,
    /// Dimensionless factor (±1 for the geometric terms).
    pub gain: f64,
    /// Lever arm for angles; `None` for linear terms.
    pub lever: Option<Lever>,
    /// A machine input multiplying the term (format 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<Input>,
    /// The effect of the effects file the term compensates (its contract
    /// name, e.g. `servo_lag`); absent for the geometric terms (format 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effect: Option<String>,
}

/// A slave drive coupled to a virtual master axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slave {
    /// Drive name: `X1`, `X2`, `Y`, `Z`.
    pub name: String,
    /// The master axis it follows.
    pub master: Axis,
    /// Offset terms.
    pub terms: Vec<Term>,
    /// Bound on |offset − first-order model offset| from table interpolation,
    /// µm, over the strokes.
    pub interp_bound_um: f64,
}

/// Per-cycle supervision limits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanLimits {
    /// Largest |offset| applied, µm.
    pub max_offset_um: f64,
    /// Largest change of the offset per cycle, µm.
    pub max_step_um: f64,
    /// Master speed below which direction-dependent tables keep their direction, mm/min.
    pub direction_hysteresis_mm_min: f64,
}

/// A virtual master axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Master {
    /// Which axis.
    pub axis: Axis,
    /// Stroke, mm; positions run over `[0, stroke_mm]`.
    pub stroke_mm: f64,
}

/// Everything a controller needs to compensate one machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompensationPlan {
    /// Layout version, [`PLAN_FORMAT_VERSION`].
    pub format_version: u32,
    /// Machine name (an identifier, validated by the machine configuration).
    pub machine: String,
    /// Control cycle, s.
    pub cycle_time_s: f64,
    /// Supervision limits.
    pub limits: PlanLimits,
    /// Spacing of the two X drives along Y, mm.
    pub drive_spacing_mm: f64,
    /// Centre of the two X drives along Y, mm.
    pub drive_centre_y_mm: f64,
    /// Tool offset from the ram's reference point, mm.
    pub tool_offset_mm: [f64; 3],
    /// The virtual masters X, Y, Z.
    pub masters: Vec<Master>,
    /// Position tables, sorted by name.
    pub tables: Vec<Table>,
    /// Slave drives X1, X2, Y, Z.
    pub slaves: Vec<Slave>,
    /// Geometric components without data (compensated as zero).
    pub unmodelled: Vec<Component>,
    /// Temperature inputs (format 2; empty: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub temperatures: Vec<TemperatureInput>,
    /// Periodic tables (format 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub periodic_tables: Vec<PeriodicTable>,
    /// Two-dimensional tables (format 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tables_2d: Vec<Table2d>,
    /// Tables over the time since power-on (format 2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub time_tables: Vec<TimeTable>,
}

/// The machine state a plan is evaluated at: what the runtime receives each
/// cycle, besides the clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanInputs {
    /// Master positions X, Y, Z, mm.
    pub q_mm: [f64; 3],
    /// Commanded master velocities, mm/min (their signs choose the
    /// direction tables, outside the hysteresis band).
    pub v_mm_min: [f64; 3],
    /// The directions the direction-dependent tables are read in (true:
    /// `−`), as the runtime's hysteresis chose them.
    pub reverse: [bool; 3],
    /// Temperatures, °C, per [`CompensationPlan::temperatures`] (valid
    /// readings; the runtime holds invalid ones before they get here).
    pub temp_c: [f64; MAX_TEMPERATURES],
    /// Time since power-on, s (≥ 0).
    pub t_on_s: f64,
}

impl PlanInputs {
    /// Positions only, at rest, moving `+`, at every temperature input's
    /// initial value (so that temperature terms are 0) and at power-on: the
    /// state of a format-1 plan.
    pub fn at(plan: &CompensationPlan, q_mm: [f64; 3]) -> PlanInputs {
        let mut temp_c = [0.0; MAX_TEMPERATURES];
        for (t, input) in temp_c.iter_mut().zip(&plan.temperatures) {
            *t = input.initial_c;
        }
        PlanInputs {
            q_mm,
            v_mm_min: [0.0; 3],
            reverse: [false; 3],
            temp_c,
            t_on_s: 0.0,
        }
    }
}

impl PeriodicTable {
    /// The value at `q_mm` (the reference semantics: the phase
    /// `(q − origin) / lead` reduced to `[0, 1)`, then the segment of `n`).
    pub fn interpolate(&self, q_mm: f64) -> f64 {
        let n = self.values.len();
        if n == 0 || !q_mm.is_finite() {
            return self.values.first().copied().unwrap_or(0.0);
        }
        let u = ((q_mm - self.origin_mm) / self.lead_mm).rem_euclid(1.0) * n as f64;
        let k = (u.floor() as usize).min(n - 1);
        let t = u - k as f64;
        let k1 = (k + 1) % n;
        let (p0, p1) = (self.values[k], self.values[k1]);
        match self.interpolation {
            CamInterpolation::Cubic => {
                let h = self.lead_mm / n as f64;
                let (d0, d1) = (self.slopes[k] * h, self.slopes[k1] * h);
                let a2 = 3.0 * (p1 - p0) - 2.0 * d0 - d1;
                let a3 = 2.0 * (p0 - p1) + d0 + d1;
                p0 + t * (d0 + t * (a2 + t * a3))
            }
            _ => p0 + t * (p1 - p0),
        }
    }
}

impl Table2d {
    /// The bilinear value at `(a_mm, b_mm)` along `masters`, held at the
    /// edges (the reference semantics).
    pub fn interpolate(&self, a_mm: f64, b_mm: f64) -> f64 {
        let cell = |x: f64, k: usize| -> (usize, f64) {
            let n = self.len[k];
            let u = (x - self.start_mm[k]) / self.spacing_mm[k];
            if u.is_nan() || u <= 0.0 {
                return (0, 0.0);
            }
            if u >= (n - 1) as f64 {
                return (n - 2, 1.0);
            }
            let i = (u.floor() as usize).min(n - 2);
            (i, u - i as f64)
        };
        let (i, s) = cell(a_mm, 0);
        let (j, t) = cell(b_mm, 1);
        let n0 = self.len[0];
        let v = |i: usize, j: usize| self.values[i + j * n0];
        let lo = v(i, j) + s * (v(i + 1, j) - v(i, j));
        let hi = v(i, j + 1) + s * (v(i + 1, j + 1) - v(i, j + 1));
        lo + t * (hi - lo)
    }
}

impl TimeTable {
    /// The value at `t_s`, linear, held at 0 before and at the last value
    /// after the table (the reference semantics).
    pub fn interpolate(&self, t_s: f64) -> f64 {
        let n = self.values.len();
        if n == 0 {
            return 0.0;
        }
        let u = t_s / self.spacing_s;
        if u.is_nan() || u <= 0.0 {
            return self.values[0];
        }
        if u >= (n - 1) as f64 {
            return self.values[n - 1];
        }
        let i = (u.floor() as usize).min(n - 2);
        let f = u - i as f64;
        self.values[i] + f * (self.values[i + 1] - self.values[i])
    }
}

impl CompensationPlan {
    /// Offset of slave `s` in µm at master positions `q_mm`, before supervision.
    pub fn offset_um(&self, s: &Slave, q_mm: [f64; 3]) -> f64 {
        self.offset_um_in(s, q_mm, [false; 3])
    }

    /// [`CompensationPlan::offset_um`] with the masters moving in the
    /// directions `reverse` (true: `−`).
    pub fn offset_um_in(&self, s: &Slave, q_mm: [f64; 3], reverse: [bool; 3]) -> f64 {
        s.terms
            .iter()
            .map(|t| self.term_um_in(t, q_mm, reverse))
            .sum()
    }

    /// One term's contribution, µm (forward direction).
    pub fn term_um(&self, t: &Term, q_mm: [f64; 3]) -> f64 {
        self.term_um_in(t, q_mm, [false; 3])
    }

    /// One term's contribution, µm, in the directions `reverse`, at rest,
    /// at power-on and at the temperature inputs' initial values.
    pub fn term_um_in(&self, t: &Term, q_mm: [f64; 3], reverse: [bool; 3]) -> f64 {
        let mut inputs = PlanInputs::at(self, q_mm);
        inputs.reverse = reverse;
        self.term_um_at(t, &inputs)
    }

    /// One term's contribution at a machine state, µm (the reference
    /// semantics of every backend).
    pub fn term_um_at(&self, t: &Term, inputs: &PlanInputs) -> f64 {
        let q_mm = inputs.q_mm;
        let v = match &t.source {
            Source::Table { table } => {
                let tab = &self.tables[*table];
                let m = tab.master.index();
                tab.interpolate_in(q_mm[m], inputs.reverse[m])
            }
            Source::Constant { value } => *value,
            Source::Periodic { table } => {
                let tab = &self.periodic_tables[*table];
                tab.interpolate(q_mm[tab.master.index()])
            }
            Source::Table2d { table } => {
                let tab = &self.tables_2d[*table];
                let [a, b] = tab.masters;
                tab.interpolate(q_mm[a.index()], q_mm[b.index()])
            }
            Source::TimeTable { table } => self.time_tables[*table].interpolate(inputs.t_on_s),
        };
        self.term_product(t, v, inputs)
    }

    /// `((gain · v) · lever) · input` of term `t` at `inputs` for its
    /// source's value `v`: the product of [`CompensationPlan::term_um_at`],
    /// in its order (what a backend that evaluates the source itself
    /// multiplies it by).
    pub fn term_product(&self, t: &Term, v: f64, inputs: &PlanInputs) -> f64 {
        let q_mm = inputs.q_mm;
        let lever = t.lever.as_ref().map_or(1.0, |l| {
            1e-3 * (l.offset_mm + l.axis.map_or(0.0, |a| q_mm[a.index()]))
        });
        let input = match &t.input {
            None => 1.0,
            Some(Input::Velocity { axis }) => 1e-3 * inputs.v_mm_min[axis.index()],
            Some(Input::Temperature {
                sensor,
                reference_c,
            }) => inputs.temp_c[*sensor] - reference_c,
            Some(Input::Direction { axis }) => direction_input(
                inputs.v_mm_min[axis.index()],
                self.limits.direction_hysteresis_mm_min,
            ),
        };
        t.gain * v * lever * input
    }

    /// Offset of slave `s` at a machine state, µm, before supervision.
    pub fn offset_um_at(&self, s: &Slave, inputs: &PlanInputs) -> f64 {
        s.terms.iter().map(|t| self.term_um_at(t, inputs)).sum()
    }

    /// Commands (mm) of all slaves at master positions `q_mm`, without supervision.
    pub fn commands_mm(&self, q_mm: [f64; 3]) -> Vec<f64> {
        self.slaves
            .iter()
            .map(|s| q_mm[s.master.index()] + 1e-3 * self.offset_um(s, q_mm))
            .collect()
    }

    /// Whether any table differs by direction.
    pub fn direction_dependent(&self) -> bool {
        self.tables.iter().any(|t| t.reverse.is_some())
    }

    /// The slave of a name.
    pub fn slave(&self, name: &str) -> Option<&Slave> {
        self.slaves.iter().find(|s| s.name == name)
    }
}
