//! The per-cycle engine: table lookup, terms, supervision, direction
//! selection and the bumpless plan swap.

use crate::plan::{
    direction, evaluate, linear, segment, Grid, Interp, Limits, PlanView, Seg, TemperatureDef,
    AXES, EXT_SLOTS, INPUT_VALUES, MAX_SLAVES, MAX_TABLES, MAX_TEMPERATURES, SCRATCH_SLOTS,
};
use crate::Real;

/// What the engine receives each cycle: the master positions and
/// commanded velocities, and the format-2 inputs (temperatures, time since
/// power-on). [`Inputs::new`] leaves the format-2 inputs without a reading
/// (NaN), which a format-1 plan never reads and a format-2 plan holds at
/// their initial values (setting [`Status::INPUT_HELD`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs<T> {
    /// Master positions X, Y, Z, mm (finite, else the cycle faults).
    pub q_mm: [T; AXES],
    /// Commanded master velocities X, Y, Z, mm/min (finite, else the cycle
    /// faults): the direction of direction-dependent tables and the value of
    /// velocity inputs.
    pub v_mm_min: [T; AXES],
    /// Temperatures, °C, in the order of the plan's temperature inputs; a
    /// reading that is NaN or outside its input's range is not used (the
    /// last valid one holds, [`Status::INPUT_HELD`]).
    pub temp_c: [T; MAX_TEMPERATURES],
    /// Time since power-on, s; a NaN, infinite or negative value is not used
    /// (the last valid one holds, 0 before the first, [`Status::INPUT_HELD`]
    /// when the plan has time tables).
    pub t_on_s: T,
}

impl<T: Real> Inputs<T> {
    /// Positions and velocities, with no temperature or time reading.
    pub fn new(q_mm: [T; AXES], v_mm_min: [T; AXES]) -> Self {
        Inputs {
            q_mm,
            v_mm_min,
            temp_c: [T::NAN; MAX_TEMPERATURES],
            t_on_s: T::NAN,
        }
    }

    /// The same with the temperature readings `temp_c` (°C).
    pub fn with_temperatures(mut self, temp_c: [T; MAX_TEMPERATURES]) -> Self {
        self.temp_c = temp_c;
        self
    }

    /// The same with the time since power-on `t_on_s` (s).
    pub fn with_time_on(mut self, t_on_s: T) -> Self {
        self.t_on_s = t_on_s;
        self
    }
}

/// What the engine needs from a plan: its shape, its limits, and the raw
/// (unsupervised) offsets for master positions. Implemented by the generic,
/// data-driven [`PlanView`] and by the straight-line code that the generator
/// emits for one plan (`plan.rs`, `Compiled`), which performs the same
/// operations in the same order and so gives bit-identical results.
pub trait Offsets<T: Real> {
    /// Number of slaves (1 … [`MAX_SLAVES`]).
    fn slaves(&self) -> usize;
    /// Master axis of slave `s`.
    fn master_of(&self, s: usize) -> Option<usize>;
    /// Supervision limits.
    fn limits(&self) -> Limits<T>;
    /// Whether any table has a reverse-direction copy (else the direction
    /// logic is skipped).
    fn direction_dependent(&self) -> bool;
    /// Raw offsets (µm) at master positions `q` (finite) with the table
    /// directions `reverse`, and whether a master is outside its tables.
    /// `scratch` holds one value per source slot ([`SCRATCH_SLOTS`]): the
    /// cycle's working memory, whose content afterwards is no result (a
    /// position table is read into its slot only where an input term takes
    /// it from there).
    fn raw_offsets(
        &self,
        q: [T; AXES],
        reverse: [bool; AXES],
        scratch: &mut [T; SCRATCH_SLOTS],
    ) -> ([T; MAX_SLAVES], bool);
    /// The temperature inputs of the plan (format 2; none by default).
    fn temperatures(&self) -> &[TemperatureDef<T>] {
        &[]
    }
    /// Whether the plan reads the time since power-on (format 2; no by default).
    fn uses_time(&self) -> bool {
        false
    }
    /// Raw offsets (µm) at the machine state `x`: finite positions and
    /// velocities, the held valid temperatures and time. By default (a
    /// format-1 plan) the positions only.
    #[inline]
    fn raw_offsets_at(
        &self,
        x: &Inputs<T>,
        reverse: [bool; AXES],
        scratch: &mut [T; SCRATCH_SLOTS],
    ) -> ([T; MAX_SLAVES], bool) {
        self.raw_offsets(x.q_mm, reverse, scratch)
    }
}

// The index masks of the cycle need powers of two.
const _: () = assert!(
    MAX_TABLES.is_power_of_two() && SCRATCH_SLOTS.is_power_of_two() && MAX_SLAVES.is_power_of_two()
);
/// The input values of a cycle, padded to a power of two.
const INPUT_SLOTS: usize = INPUT_VALUES.next_power_of_two();
// The cycle writes the input values as one array literal of this layout.
const _: () = assert!(INPUT_SLOTS == 16 && MAX_TEMPERATURES == 4 && AXES == 3);

impl<T: Real> Offsets<T> for PlanView<'_, T> {
    fn slaves(&self) -> usize {
        self.def.slaves.len()
    }
    fn master_of(&self, s: usize) -> Option<usize> {
        self.def.slaves.get(s).map(|d| d.master as usize)
    }
    fn limits(&self) -> Limits<T> {
        self.def.limits
    }
    fn direction_dependent(&self) -> bool {
        self.direction_dependent
    }
    /// Positions only: at rest, at the temperature inputs' initial values
    /// and at power-on (the reference's `PlanInputs::at`).
    #[inline]
    fn raw_offsets(
        &self,
        q_mm: [T; AXES],
        reverse: [bool; AXES],
        scratch: &mut [T; SCRATCH_SLOTS],
    ) -> ([T; MAX_SLAVES], bool) {
        if !self.has_input_terms() {
            return self.position_offsets(q_mm, reverse, scratch);
        }
        let mut x = Inputs::new(q_mm, [T::ZERO; AXES]).with_time_on(T::ZERO);
        for (t, d) in x.temp_c.iter_mut().zip(self.ext.temperatures) {
            *t = d.initial_c;
        }
        self.raw_offsets_at(&x, reverse, scratch)
    }
    fn temperatures(&self) -> &[TemperatureDef<T>] {
        self.ext.temperatures
    }
    fn uses_time(&self) -> bool {
        !self.ext.time_tables.is_empty()
    }
    #[inline]
    fn raw_offsets_at(
        &self,
        x: &Inputs<T>,
        reverse: [bool; AXES],
        scratch: &mut [T; SCRATCH_SLOTS],
    ) -> ([T; MAX_SLAVES], bool) {
        let (mut raw, mut out) = self.position_offsets(x.q_mm, reverse, scratch);
        if !self.has_input_terms() {
            return (raw, out);
        }
        if let Some(ext) = scratch
            .get_mut(MAX_TABLES..MAX_TABLES + EXT_SLOTS)
            .and_then(|e| <&mut [T; EXT_SLOTS]>::try_from(e).ok())
        {
            out |= self.write_ext_values(ext, x.q_mm, x.t_on_s);
        }
        let [vx, vy, vz] = x.v_mm_min;
        let [qx, qy, qz] = x.q_mm;
        let [t0, t1, t2, t3] = x.temp_c;
        let levers = [qx, qy, qz, T::ZERO];
        let h = self.def.limits.hysteresis_mm_min;
        let (dx, dy, dz) = (direction(vx, h), direction(vy, h), direction(vz, h));
        // The layout of `InputTerm::input`, padded to a power of two: a
        // masked input index needs no bounds check (validation keeps it
        // below INPUT_VALUES).
        let o = T::ONE;
        let xs: [T; INPUT_SLOTS] = [o, vx, vy, vz, t0, t1, t2, t3, dx, dy, dz, o, o, o, o, o];
        // Every slave's terms in one loop, in slave and term order: the same
        // sums, in the same order, as one loop per slave.
        let terms = self
            .input_terms
            .get(..self.n_terms.1 as usize)
            .unwrap_or(&[]);
        for t in terms {
            let v = scratch
                .get(t.slot as usize & (SCRATCH_SLOTS - 1))
                .copied()
                .unwrap_or(T::ZERO);
            let d = if t.plain {
                v * t.a
            } else {
                let lever = lever_of(levers, t.axis);
                let xi = xs
                    .get(t.input as usize & (INPUT_SLOTS - 1))
                    .copied()
                    .unwrap_or(T::ZERO)
                    - t.r;
                v * (t.a + t.b * lever) * xi
            };
            if let Some(r) = raw.get_mut(t.slave as usize & (MAX_SLAVES - 1)) {
                *r = *r + d;
            }
        }
        (raw, out)
    }
}

impl<T: Real> PlanView<'_, T> {
    /// Whether any term has an input or a format-2 source.
    #[inline(always)]
    fn has_input_terms(&self) -> bool {
        self.n_terms.1 != 0
    }

    /// The segment of each master on its grid, once per cycle (all tables
    /// of an axis share its grid), as arrays with one more entry that a
    /// master index masked by 3 may read (validation keeps it below 3).
    #[inline(always)]
    fn segments(&self, q_mm: [T; AXES]) -> Segments<T> {
        let mut segs = Segments {
            i: [0; AXES + 1],
            f: [T::ZERO; AXES + 1],
            h: [T::ZERO; AXES + 1],
            out: false,
        };
        for (k, ((g, &q), pos)) in self
            .def
            .grids
            .iter()
            .zip(q_mm.iter())
            .zip(self.grid_positions.iter())
            .enumerate()
        {
            if g.len < 2 {
                continue;
            }
            // The equidistant case inline (the common one, a few
            // instructions); a grid of positions searches out of line.
            let s = if pos.is_empty() {
                segment(g, &[], q)
            } else {
                segment_searched(g, pos, q)
            };
            if let (Some(i), Some(f), Some(h)) =
                (segs.i.get_mut(k), segs.f.get_mut(k), segs.h.get_mut(k))
            {
                (*i, *f, *h) = (s.i, s.f, s.h);
            }
            segs.out |= s.out;
        }
        segs
    }

    /// The folded constants and the position-table terms without an input
    /// (the whole of a format-1 plan).
    #[inline]
    fn position_offsets(
        &self,
        q_mm: [T; AXES],
        reverse: [bool; AXES],
        scratch: &mut [T; SCRATCH_SLOTS],
    ) -> ([T; MAX_SLAVES], bool) {
        let def = &self.def;
        let segs = self.segments(q_mm);
        let out_of_range = segs.out;
        let dd = self.direction_dependent;
        // Only the tables that input terms read go into slots; the table
        // terms read theirs where they use them.
        if self.slot_tables != 0 {
            let tables = self.tables.get(..def.tables.len()).unwrap_or(&[]);
            for (k, (slot, t)) in scratch.iter_mut().zip(tables).enumerate() {
                let m = t.master as usize & 3;
                if let (true, Some(&rev)) = (self.slot_tables >> k & 1 != 0, reverse.get(m)) {
                    let vals = if dd && rev { t.reverse } else { t.forward };
                    *slot = read_table(vals, &segs.at(m), t.interp, def.grids.get(m));
                }
            }
        }
        let [qx, qy, qz] = q_mm;
        let levers = [qx, qy, qz, T::ZERO];
        // Every slot, without a count: the folded forms of the slots past
        // the slaves are zero, and so are their sums at finite positions.
        let mut raw = self
            .folded
            .map(|[c0, cx, cy, cz]| c0 + cx * qx + cy * qy + cz * qz);
        // A plan with reverse tables looks up the direction of every read;
        // one without does not look (a loop of its own).
        if dd {
            self.add_table_terms::<true>(&mut raw, &segs, reverse, levers);
        } else {
            self.add_table_terms::<false>(&mut raw, &segs, reverse, levers);
        }
        (raw, out_of_range)
    }

    /// Every slave's table terms added to `raw` in one loop, in slave and
    /// term order: the same sums, in the same order, as one loop per slave.
    /// With `DD` each read takes its master's direction from `reverse`.
    /// Validation keeps `master < 3`, `table < MAX_TABLES`, `axis < 3` and
    /// `slave < MAX_SLAVES`: the masks change no index and spare the bounds
    /// checks.
    #[inline(always)]
    fn add_table_terms<const DD: bool>(
        &self,
        raw: &mut [T; MAX_SLAVES],
        segs: &Segments<T>,
        reverse: [bool; AXES],
        levers: [T; AXES + 1],
    ) {
        let terms = self
            .table_terms
            .get(..self.n_terms.0 as usize)
            .unwrap_or(&[]);
        for t in terms {
            let m = t.master as usize & 3;
            let (Some(&i), Some(&f)) = (segs.i.get(m), segs.f.get(m)) else {
                continue;
            };
            let rev = DD && reverse.get(m).copied().unwrap_or(false);
            // A linear table of the master's direction, else out of line.
            let vals = match (rev, self.tables.get(t.table as usize & (MAX_TABLES - 1))) {
                (true, Some(rt)) if rt.interp == Interp::Linear => rt.reverse,
                (true, _) => &[],
                (false, _) => t.values,
            };
            let v = match vals.get(i..).and_then(|v| v.get(..2)) {
                Some(&[v0, v1]) => linear(v0, v1, f),
                _ => self.read_other(t.table as usize, rev, m, segs),
            };
            let k = if t.plain {
                t.a
            } else {
                t.a + t.b * lever_of(levers, t.axis)
            };
            if let Some(r) = raw.get_mut(t.slave as usize & (MAX_SLAVES - 1)) {
                *r = *r + v * k;
            }
        }
    }

    /// Table `k` of master `m` in direction `rev` (its forward values for a
    /// plan without reverse tables), out of line: the read of a table that
    /// is not linear.
    #[inline(never)]
    fn read_other(&self, k: usize, rev: bool, m: usize, segs: &Segments<T>) -> T {
        match self.tables.get(k) {
            Some(t) => read_table(
                if rev { t.reverse } else { t.forward },
                &segs.at(m),
                t.interp,
                self.def.grids.get(m),
            ),
            None => T::ZERO,
        }
    }
}

/// The segments of the masters in a cycle, as arrays (see
/// [`PlanView::segments`]): segment index, fraction and length (mm) per
/// master, and whether any master is outside its grid.
struct Segments<T> {
    i: [usize; AXES + 1],
    f: [T; AXES + 1],
    h: [T; AXES + 1],
    out: bool,
}

impl<T: Real> Segments<T> {
    /// The segment of master `m` (a zero one past the masters).
    #[inline(always)]
    fn at(&self, m: usize) -> Seg<T> {
        Seg {
            i: self.i.get(m).copied().unwrap_or(0),
            f: self.f.get(m).copied().unwrap_or(T::ZERO),
            h: self.h.get(m).copied().unwrap_or(T::ZERO),
            out: false,
        }
    }
}

/// The lever of axis `k` among `levers` (0 past the axes), by selection:
/// the array need not be stored for a lookup that most cycles never make.
#[inline(always)]
fn lever_of<T: Real>(levers: [T; AXES + 1], k: u8) -> T {
    let [qx, qy, qz, _] = levers;
    match k {
        0 => qx,
        1 => qy,
        2 => qz,
        _ => T::ZERO,
    }
}

/// [`segment`] on a grid of positions, out of line: its search would
/// crowd the cycle's registers at every call site.
#[inline(never)]
fn segment_searched<T: Real>(g: &Grid<T>, positions: &[T], q: T) -> Seg<T> {
    segment(g, positions, q)
}

/// The value of a table with values `vals` on grid `g` at segment `s`.
#[inline(always)]
fn read_table<T: Real>(vals: &[T], s: &Seg<T>, interp: Interp, g: Option<&Grid<T>>) -> T {
    match (interp, vals.get(s.i..).and_then(|v| v.get(..2))) {
        // `evaluate`'s linear case with two comparisons (both points exist
        // exactly when the range does; no sum that could overflow).
        (Interp::Linear, Some(&[v0, v1])) => linear(v0, v1, s.f),
        _ => evaluate(vals, g.map_or(0, |g| g.len as usize), interp, s),
    }
}

/// Status word, one bit per condition of the last cycle (plus latches).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status(pub u16);

impl Status {
    /// A non-finite input or result this cycle: the outputs were held.
    pub const FAULT: u16 = 1 << 0;
    /// At least one offset was clamped to `max_offset_um`.
    pub const CLAMPED: u16 = 1 << 1;
    /// At least one offset change was limited to `max_step_um`.
    pub const SLEW_LIMITED: u16 = 1 << 2;
    /// A master with tables is outside its tables (end values held).
    pub const OUT_OF_RANGE: u16 = 1 << 3;
    /// The standby plan became active this cycle.
    pub const SWAPPED: u16 = 1 << 4;
    /// A standby plan is loaded and waits for a swap.
    pub const STANDBY: u16 = 1 << 5;
    /// A fault happened since the last [`Engine::acknowledge`].
    pub const FAULT_LATCHED: u16 = 1 << 6;
    /// A temperature reading of the plan was NaN or outside its range, or
    /// the time since power-on of a plan with time tables was NaN,
    /// infinite or negative: the last valid value was used this cycle.
    pub const INPUT_HELD: u16 = 1 << 7;
    /// Bit of the reverse-direction flag of master axis `k` (X = 8, Y = 9, Z = 10).
    pub const fn reverse(k: usize) -> u16 {
        1 << (8 + k)
    }
    /// Whether all bits of `mask` are set.
    pub fn has(self, mask: u16) -> bool {
        self.0 & mask == mask
    }
}

/// Why a cycle faulted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RuntimeError {
    /// A master position or velocity was NaN or infinite.
    NonFiniteInput = 1,
    /// An offset came out non-finite (positions far outside any stroke).
    NonFiniteOffset = 2,
    /// A standby plan does not have the same slaves as the active one.
    PlanMismatch = 3,
}

impl core::fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            RuntimeError::NonFiniteInput => "a master position or velocity is NaN or infinite",
            RuntimeError::NonFiniteOffset => "an offset came out NaN or infinite",
            RuntimeError::PlanMismatch => {
                "the standby plan drives other slaves than the active one"
            }
        })
    }
}

impl core::error::Error for RuntimeError {}

/// What one cycle produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<T> {
    /// Offsets of the slaves, µm, in plan order (unused slots 0).
    pub offsets_um: [T; MAX_SLAVES],
    /// Status word.
    pub status: Status,
    /// The fault of this cycle, if any.
    pub error: Option<RuntimeError>,
}

/// The compensation engine for one plan (plus one standby plan).
#[derive(Debug, Clone)]
pub struct Engine<T, P> {
    active: P,
    standby: Option<P>,
    swap_requested: bool,
    last: [T; MAX_SLAVES],
    reverse: [bool; AXES],
    latched: Option<RuntimeError>,
    values: [T; SCRATCH_SLOTS],
    /// The last valid temperature of each input, °C.
    temp_c: [T; MAX_TEMPERATURES],
    /// The last valid time since power-on, s.
    t_on_s: T,
}

impl<T: Real, P: Offsets<T>> Engine<T, P> {
    /// An engine running `plan`. Offsets start at 0 and ramp in at the slew
    /// limit, so switching compensation on is bumpless too.
    pub fn new(plan: P) -> Self {
        let mut e = Engine {
            active: plan,
            standby: None,
            swap_requested: false,
            last: [T::ZERO; MAX_SLAVES],
            reverse: [false; AXES],
            latched: None,
            values: [T::ZERO; SCRATCH_SLOTS],
            temp_c: [T::NAN; MAX_TEMPERATURES],
            t_on_s: T::ZERO,
        };
        e.settle_temperatures();
        e
    }

    /// Every held temperature that the active plan's range does not admit
    /// (at the start: all) set to its input's initial value.
    fn settle_temperatures(&mut self) {
        for (held, d) in self.temp_c.iter_mut().zip(self.active.temperatures()) {
            if !(*held >= d.min_c && *held <= d.max_c) {
                *held = d.initial_c;
            }
        }
    }

    /// The temperatures (°C) and the time since power-on (s) the last cycle used.
    pub fn held_inputs(&self) -> ([T; MAX_TEMPERATURES], T) {
        (self.temp_c, self.t_on_s)
    }

    /// The active plan.
    pub fn plan(&self) -> &P {
        &self.active
    }

    /// Load a plan into the standby slot. It must drive the same slaves
    /// (same count, same masters) as the active plan.
    pub fn load_standby(&mut self, plan: P) -> Result<(), RuntimeError> {
        let same = plan.slaves() == self.active.slaves()
            && (0..plan.slaves()).all(|s| plan.master_of(s) == self.active.master_of(s));
        if !same {
            return Err(RuntimeError::PlanMismatch);
        }
        self.standby = Some(plan);
        Ok(())
    }

    /// Drop the standby plan (and a pending swap).
    pub fn clear_standby(&mut self) {
        self.standby = None;
        self.swap_requested = false;
    }

    /// Whether a standby plan is loaded.
    pub fn has_standby(&self) -> bool {
        self.standby.is_some()
    }

    /// Make the standby plan active at the start of the next cycle. The
    /// slew limit carries the offsets across the change.
    pub fn request_swap(&mut self) {
        self.swap_requested = self.standby.is_some();
    }

    /// Clear the fault latch.
    pub fn acknowledge(&mut self) {
        self.latched = None;
    }

    /// The last offsets, µm.
    pub fn offsets_um(&self) -> [T; MAX_SLAVES] {
        self.last
    }

    /// Command of slave `s` (mm) for master position `q_mm` of its axis,
    /// formed in f64 so that the f32 path loses nothing on long strokes.
    pub fn command_mm(&self, s: usize, q_mm: f64) -> f64 {
        q_mm + self.last.get(s).map_or(0.0, |o| o.to_f64()) * 1e-3
    }

    /// One control cycle: master positions `q_mm` (mm) and velocities
    /// `v_mm_min` (mm/min, for the direction of direction-dependent tables
    /// and velocity inputs), without temperature or time readings
    /// ([`Inputs::new`]; see [`Engine::cycle_with`]).
    pub fn cycle(&mut self, q_mm: [T; AXES], v_mm_min: [T; AXES]) -> Output<T> {
        self.cycle_with(&Inputs::new(q_mm, v_mm_min))
    }

    /// One control cycle at the machine state `x`.
    pub fn cycle_with(&mut self, x: &Inputs<T>) -> Output<T> {
        let (q_mm, v_mm_min) = (x.q_mm, x.v_mm_min);
        let mut status = 0u16;
        if self.swap_requested {
            if let Some(p) = self.standby.take() {
                self.active = p;
                status |= Status::SWAPPED;
                self.settle_temperatures();
            }
            self.swap_requested = false;
        }
        if self.standby.is_some() {
            status |= Status::STANDBY;
        }
        if !T::all_finite2(&q_mm, &v_mm_min) {
            return self.fault(status, RuntimeError::NonFiniteInput);
        }
        let lim = self.active.limits();
        let h = lim.hysteresis_mm_min;
        let directions = if self.active.direction_dependent() {
            AXES
        } else {
            0
        };
        for (k, (rev, &v)) in self
            .reverse
            .iter_mut()
            .zip(v_mm_min.iter())
            .enumerate()
            .take(directions)
        {
            if v > h {
                *rev = false;
            } else if v < -h {
                *rev = true;
            }
            if *rev {
                status |= Status::reverse(k);
            }
        }
        for ((held, &t), d) in self
            .temp_c
            .iter_mut()
            .zip(x.temp_c.iter())
            .zip(self.active.temperatures())
        {
            // NaN fails both comparisons.
            if t >= d.min_c && t <= d.max_c {
                *held = t;
            } else {
                status |= Status::INPUT_HELD;
            }
        }
        if self.active.uses_time() {
            if x.t_on_s.finite() && x.t_on_s >= T::ZERO {
                self.t_on_s = x.t_on_s;
            } else {
                status |= Status::INPUT_HELD;
            }
        }
        let state = Inputs {
            q_mm,
            v_mm_min,
            temp_c: self.temp_c,
            t_on_s: self.t_on_s,
        };
        let (raw, out) = self
            .active
            .raw_offsets_at(&state, self.reverse, &mut self.values);
        if out {
            status |= Status::OUT_OF_RANGE;
        }
        if !T::all_finite(&raw) {
            return self.fault(status, RuntimeError::NonFiniteOffset);
        }
        for (last, &r) in self
            .last
            .iter_mut()
            .zip(raw.iter())
            .take(self.active.slaves())
        {
            let mut target = r;
            if target > lim.max_offset_um {
                target = lim.max_offset_um;
                status |= Status::CLAMPED;
            } else if target < -lim.max_offset_um {
                target = -lim.max_offset_um;
                status |= Status::CLAMPED;
            }
            let step = target - *last;
            if step > lim.max_step_um {
                target = *last + lim.max_step_um;
                status |= Status::SLEW_LIMITED;
            } else if step < -lim.max_step_um {
                target = *last - lim.max_step_um;
                status |= Status::SLEW_LIMITED;
            }
            *last = target;
        }
        if self.latched.is_some() {
            status |= Status::FAULT_LATCHED;
        }
        Output {
            offsets_um: self.last,
            status: Status(status),
            error: None,
        }
    }

    fn fault(&mut self, status: u16, e: RuntimeError) -> Output<T> {
        self.latched = Some(e);
        Output {
            offsets_um: self.last,
            status: Status(status | Status::FAULT | Status::FAULT_LATCHED),
            error: Some(e),
        }
    }
}
