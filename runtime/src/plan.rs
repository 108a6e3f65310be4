//! The runtime's plain, allocation-free view of a compensation plan, and its
//! validation. A [`PlanDef`] is raw data (generated `static`s or a parsed
//! image); [`PlanView::new`] checks every index, length and number once, so
//! the per-cycle code never meets an invalid plan.

use crate::Real;

/// Most slave drives a plan may have (X1, X2, Y, Z).
pub const MAX_SLAVES: usize = 4;
/// Most tables a plan may have.
pub const MAX_TABLES: usize = 32;
/// Number of master axes (X, Y, Z).
pub const AXES: usize = 3;
/// `Term::axis` value for "no axis" (constant lever).
pub const NO_AXIS: u8 = 0xff;
/// `Grid::positions` value of an equidistant grid (no explicit positions).
pub const EQUIDISTANT: u32 = u32::MAX;
/// `TableDef::reverse` value of a table that is the same in both directions.
pub const NO_REVERSE: u32 = u32::MAX;

/// The grid of all tables of one master axis: equidistant, with points at
/// `start_mm + i·spacing_mm` (`i = 0 … len − 1`, O(1) segment lookup), or
/// non-equidistant, with `len` strictly ascending positions stored in
/// [`PlanDef::values`] (bounded binary search, at most 32 steps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid<T> {
    /// First position, mm (equidistant grids).
    pub start_mm: T,
    /// `1 / spacing`, 1/mm, precomputed so that the cycle multiplies (equidistant).
    pub inv_spacing: T,
    /// Spacing, mm (equidistant; scales the derivatives of Hermite tables).
    pub spacing_mm: T,
    /// Number of points of every table on this axis (≥ 2), or 0 if the
    /// axis has no table.
    pub len: u32,
    /// Index of the first of `len` positions in [`PlanDef::values`] for a
    /// non-equidistant grid, or [`EQUIDISTANT`].
    pub positions: u32,
}

impl<T> Grid<T> {
    /// Index of the first explicit position in [`PlanDef::values`], or
    /// `None` for an equidistant grid.
    pub fn explicit_positions(&self) -> Option<usize> {
        (self.positions != EQUIDISTANT).then_some(self.positions as usize)
    }
}

/// How a table interpolates between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Interp {
    /// Linear between values: `len` values.
    Linear = 0,
    /// Cubic Hermite from values and slopes (value units per mm), the
    /// `MOTIONFUNCTYPE_POLYNOM3` segment: `2·len` numbers, values then slopes.
    Cubic = 1,
    /// Quintic Hermite from values, slopes and second derivatives, the
    /// `MOTIONFUNCTYPE_POLYNOM5` segment of `MC_MotionFunctionPoint`s
    /// (position, velocity and acceleration continuous): `3·len` numbers.
    Quintic = 2,
}

impl Interp {
    /// Arrays of `len` numbers the table stores.
    pub const fn arrays(self) -> usize {
        self as usize + 1
    }
    /// From the image byte.
    pub const fn from_u8(b: u8) -> Option<Interp> {
        match b {
            0 => Some(Interp::Linear),
            1 => Some(Interp::Cubic),
            2 => Some(Interp::Quintic),
            _ => None,
        }
    }
}

/// One position table: `len(grid)` values in [`PlanDef::values`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableDef {
    /// Master axis index (0 = X, 1 = Y, 2 = Z).
    pub master: u8,
    /// Index of the first forward value in [`PlanDef::values`] (then the
    /// slopes and second derivatives, as `interp` needs).
    pub forward: u32,
    /// Index of the first reverse-direction value, or [`NO_REVERSE`] when
    /// the table is the same in both directions.
    pub reverse: u32,
    /// Interpolation.
    pub interp: Interp,
}

impl TableDef {
    /// Index of the first reverse-direction value, or `None` when the table
    /// is the same in both directions.
    pub fn reverse_values(&self) -> Option<usize> {
        (self.reverse != NO_REVERSE).then_some(self.reverse as usize)
    }
}

/// Where a term's value comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source<T> {
    /// Table by index into [`PlanDef::tables`].
    Table(u16),
    /// A constant (µm, or µrad for angle terms).
    Constant(T),
    /// A periodic table by index into [`PlanExt::periodic`] (format 2).
    Periodic(u16),
    /// A two-dimensional table by index into [`PlanExt::tables_2d`] (format 2).
    Table2d(u16),
    /// A table over the time since power-on by index into
    /// [`PlanExt::time_tables`] (format 2).
    TimeTable(u16),
}

/// Most periodic tables a plan may have.
pub const MAX_PERIODIC: usize = 8;
/// Most two-dimensional tables a plan may have.
pub const MAX_TABLES_2D: usize = 4;
/// Most tables over the time since power-on a plan may have.
pub const MAX_TIME_TABLES: usize = 4;
/// Most temperature inputs a plan may have (one per drive).
pub const MAX_TEMPERATURES: usize = 4;
/// Most terms that are not folded or a plain position-table term: terms
/// with an input, and terms of periodic, 2-D and time tables.
pub const MAX_INPUT_TERMS: usize = 32;
/// Largest `|q − origin| / h` (segments) of a periodic table at which the
/// phase is still resolved; beyond it the first value holds and the
/// out-of-range bit is set (2²², so that the f32 fraction keeps 2 bits:
/// 2.6 km of travel for a 5 mm lead of 8 points).
pub const PERIODIC_MAX_SEGMENTS: f64 = 4_194_304.0;

/// A machine input that multiplies a term (format 2): the term is
/// `v · (a + b·q[axis]) · x`, with `x` the input's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Input<T> {
    /// `x = v_cmd[axis]`, the commanded velocity of master axis `axis`
    /// (0, 1, 2) in mm/min. (A servo lag of `k` µm per m/min has
    /// `a = k·10⁻³` for it.)
    Velocity(u8),
    /// `x = T[sensor] − reference_c` (K), the temperature of input `sensor`
    /// (index into [`PlanExt::temperatures`]) above the reference, °C.
    Temperature {
        /// Index of the temperature input.
        sensor: u8,
        /// Temperature at which the term is 0, °C.
        reference_c: T,
    },
    /// `x = sign(v_cmd[axis])` outside the direction hysteresis band
    /// (`+1` above `+h`, `−1` below `−h`) and `0` inside it, `h` =
    /// [`Limits::hysteresis_mm_min`]: the direction-signed part of a servo
    /// lag, which a drive at rest does not have (unlike a reversal, whose
    /// direction tables keep the last direction).
    Direction(u8),
}

/// The value of [`Input::Direction`]: `+1` for `v_mm_min > h_mm_min`, `−1`
/// for `v_mm_min < −h_mm_min`, else `0` (at rest, inside the hysteresis band).
#[inline(always)]
pub fn direction<T: Real>(v_mm_min: T, h_mm_min: T) -> T {
    if v_mm_min > h_mm_min {
        T::ONE
    } else if v_mm_min < -h_mm_min {
        -T::ONE
    } else {
        T::ZERO
    }
}

/// A periodic table along one master axis (format 2): the value at `q` is
/// the table's at the phase `w = (q − origin_mm)·inv_h` taken modulo `len`,
/// in segments of `h_mm`. [`PlanDef::values`] holds from `values` on the
/// `len + 1` values (the last equal to the first: one period closed), then
/// for a cubic table the `len + 1` slopes (µm/mm, the last equal to the first).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicDef<T> {
    /// Master axis index (0, 1, 2).
    pub master: u8,
    /// Linear or cubic (Hermite).
    pub interp: Interp,
    /// Position of the first value, mm.
    pub origin_mm: T,
    /// Points per mm: `len / lead` (1/mm, > 0).
    pub inv_h: T,
    /// Distance between the points, `lead / len`, mm (> 0).
    pub h_mm: T,
    /// Points per period (≥ 2).
    pub len: u32,
    /// Index of the first value in [`PlanDef::values`].
    pub values: u32,
}

/// A table over two master axes on an equidistant grid, bilinear and held
/// at its edges (format 2). Node `(i, j)` is at `grids[0]` point `i` along
/// `masters[0]` and `grids[1]` point `j` along `masters[1]`; its value is
/// [`PlanDef::values`]`[values + i + j·grids[0].len]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table2dDef<T> {
    /// The two master axes (different, each 0, 1 or 2).
    pub masters: [u8; 2],
    /// The grids along them (equidistant, ≥ 2 points each).
    pub grids: [Grid<T>; 2],
    /// Index of the first value in [`PlanDef::values`].
    pub values: u32,
}

/// A table over the time since power-on (s) on an equidistant grid,
/// linear, held at its first value before and its last after (format 2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeTableDef<T> {
    /// The grid over time: `start_mm` is the first time, s; `spacing_mm`
    /// the time step, s; `inv_spacing` its inverse, 1/s (equidistant).
    pub grid: Grid<T>,
    /// Index of the first of `grid.len` values in [`PlanDef::values`].
    pub values: u32,
}

/// A temperature input (format 2): a reading outside `[min_c, max_c]` or
/// NaN is not used; the last valid one holds (status bit
/// [`crate::Status::INPUT_HELD`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TemperatureDef<T> {
    /// Lowest valid reading, °C.
    pub min_c: T,
    /// Highest valid reading, °C (> `min_c`).
    pub max_c: T,
    /// The value used until the first valid reading, °C (in the range).
    pub initial_c: T,
}

/// The format-2 parts of a plan: periodic, 2-D and time tables, the
/// temperature inputs and the terms' inputs. All empty for a format-1 plan
/// ([`PlanExt::none`]); the table values are in [`PlanDef::values`].
#[derive(Debug, Clone, Copy)]
pub struct PlanExt<'a, T> {
    /// Periodic tables.
    pub periodic: &'a [PeriodicDef<T>],
    /// Two-dimensional tables.
    pub tables_2d: &'a [Table2dDef<T>],
    /// Tables over the time since power-on.
    pub time_tables: &'a [TimeTableDef<T>],
    /// Temperature inputs.
    pub temperatures: &'a [TemperatureDef<T>],
    /// The input of each term of [`PlanDef::terms`] (same length), or empty
    /// when no term has one.
    pub inputs: &'a [Option<Input<T>>],
}

impl<T> PlanExt<'_, T> {
    /// No format-2 parts.
    pub const fn none() -> Self {
        PlanExt {
            periodic: &[],
            tables_2d: &[],
            time_tables: &[],
            temperatures: &[],
            inputs: &[],
        }
    }
}

/// One additive part of an offset: `v · (a + b · q[axis])` µm.
///
/// For a linear error `a = gain, b = 0`; for an angle (µrad) times a lever
/// `offset_mm + q[axis]` (mm), `a = gain·offset_mm·10⁻³, b = gain·10⁻³`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Term<T> {
    /// The value.
    pub source: Source<T>,
    /// Constant factor.
    pub a: T,
    /// Factor of the lever axis position, 1/mm.
    pub b: T,
    /// Lever axis (0, 1, 2) or [`NO_AXIS`] (then `b` must be 0).
    pub axis: u8,
}

impl<T> Term<T> {
    /// The lever axis index, or `None` for a constant lever ([`NO_AXIS`]).
    pub fn lever_axis(&self) -> Option<usize> {
        (self.axis != NO_AXIS).then_some(self.axis as usize)
    }
}

/// A slave drive: a master axis and a run of terms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlaveDef {
    /// Master axis index.
    pub master: u8,
    /// First term in [`PlanDef::terms`].
    pub first_term: u16,
    /// Number of terms.
    pub terms: u16,
}

/// Supervision limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits<T> {
    /// Largest |offset|, µm (> 0).
    pub max_offset_um: T,
    /// Largest offset change per cycle, µm (> 0).
    pub max_step_um: T,
    /// Master speed below which the direction is kept, mm/min (≥ 0).
    pub hysteresis_mm_min: T,
}

/// A plan as raw data.
#[derive(Debug, Clone, Copy)]
pub struct PlanDef<'a, T> {
    /// Grids of the X, Y, Z masters.
    pub grids: [Grid<T>; AXES],
    /// All table values, µm or µrad.
    pub values: &'a [T],
    /// Tables.
    pub tables: &'a [TableDef],
    /// Terms of all slaves.
    pub terms: &'a [Term<T>],
    /// Slaves, in output order.
    pub slaves: &'a [SlaveDef],
    /// Supervision.
    pub limits: Limits<T>,
}

/// Why a plan is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlanError {
    /// More than [`MAX_SLAVES`] slaves, or none.
    SlaveCount,
    /// More than [`MAX_TABLES`] tables.
    TooManyTables,
    /// More than [`MAX_TABLE_TERMS`] terms with a table source.
    TooManyTerms,
    /// A master or lever axis index is not 0, 1, 2 (or [`NO_AXIS`] for a lever).
    AxisIndex,
    /// A grid has fewer than 2 values, a non-positive or non-finite spacing
    /// or start, or its table would run past the value array.
    Grid,
    /// A slave's terms run past the term array.
    TermRange,
    /// A term names a table that does not exist.
    TableIndex,
    /// A value, constant or factor is NaN or infinite.
    NonFinite,
    /// A limit is not positive and finite.
    Limits,
    /// A constant lever (`NO_AXIS`) with a non-zero `b`.
    Lever,
    /// More periodic, 2-D or time tables, temperature inputs or terms with
    /// an input than the `MAX_*` constants allow.
    TooManyExt,
    /// A periodic table with fewer than 2 points, a bad spacing or origin,
    /// an interpolation other than linear or cubic, values past the value
    /// array, or a last value (or slope) that is not the first.
    Periodic,
    /// A 2-D table with equal or invalid axes, a grid of fewer than 2
    /// points or a bad spacing, or values past the value array.
    Table2d,
    /// A time table with a bad grid or values past the value array.
    TimeTable,
    /// A temperature input whose range is not finite and ascending or whose
    /// initial value lies outside it.
    Temperature,
    /// The term inputs are not one per term, or an input names an axis or
    /// a temperature that does not exist, or has a non-finite reference.
    Input,
}

impl core::fmt::Display for PlanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            PlanError::SlaveCount => "a plan needs 1 to 4 slaves",
            PlanError::TooManyTables => "more than 32 tables",
            PlanError::TooManyTerms => "more than 64 terms with a table source",
            PlanError::AxisIndex => "a master or lever axis index is not 0, 1 or 2",
            PlanError::Grid => {
                "a grid has fewer than 2 points, a bad spacing or start, \
                 unordered positions, or a table runs past the values"
            }
            PlanError::TermRange => "a slave's terms run past the term array",
            PlanError::TableIndex => "a term names a table that does not exist",
            PlanError::NonFinite => "a value, constant or factor is NaN or infinite",
            PlanError::Limits => "a supervision limit is not positive and finite",
            PlanError::Lever => "a constant lever has a non-zero position factor",
            PlanError::TooManyExt => {
                "more periodic, 2-D or time tables, temperature inputs or terms with an input \
                 than the runtime holds"
            }
            PlanError::Periodic => {
                "a periodic table has fewer than 2 points, a bad spacing or origin, an \
                 interpolation other than linear or cubic, values past the array, or does not close"
            }
            PlanError::Table2d => {
                "a 2-D table has equal or invalid axes, a bad grid, or values past the array"
            }
            PlanError::TimeTable => "a time table has a bad grid or values past the array",
            PlanError::Temperature => {
                "a temperature input has a range that is not finite and ascending, or an \
                 initial value outside it"
            }
            PlanError::Input => {
                "the term inputs are not one per term, or an input names a missing axis or \
                 temperature, or has a non-finite reference"
            }
        })
    }
}

impl core::error::Error for PlanError {}

/// Most table terms (terms with a table source) a plan may have.
pub const MAX_TABLE_TERMS: usize = 64;

/// A table resolved at load: its value slices, whose lengths equal the
/// grid length of its master.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TableRt<'a, T> {
    pub(crate) forward: &'a [T],
    pub(crate) reverse: &'a [T],
    pub(crate) master: u8,
    pub(crate) interp: Interp,
}

/// A table term resolved at load: `values[table] · (a + b·q[axis])`, with
/// `axis` a valid index (a constant lever has `b = 0` and axis 0), added to
/// slave `slave`. `plain` (`b = 0`, `a ≠ 0`) is read as `values[table] · a`:
/// the same number, since `a + 0·q = a` for a finite `q` and `a ≠ 0`. The
/// term carries the forward values of its table when that is linear (empty
/// otherwise) and its master, so that the cycle reads the table where the
/// term uses it: the same value as a read into a slot first (a read is a
/// pure function of the segment), without the slot's store and load.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TableTerm<'a, T> {
    pub(crate) values: &'a [T],
    pub(crate) a: T,
    pub(crate) b: T,
    pub(crate) table: u8,
    pub(crate) master: u8,
    pub(crate) axis: u8,
    pub(crate) slave: u8,
    pub(crate) plain: bool,
}

/// Slot of the first periodic table's value in a cycle's sources: the
/// position tables take slots `0 … MAX_TABLES − 1`, then come the periodic,
/// the 2-D and the time tables, and a constant 1.
pub const SLOT_PERIODIC: usize = MAX_TABLES;
/// Slot of the first 2-D table's value.
pub const SLOT_2D: usize = SLOT_PERIODIC + MAX_PERIODIC;
/// Slot of the first time table's value.
pub const SLOT_TIME: usize = SLOT_2D + MAX_TABLES_2D;
/// Slot of the constant 1 (the source of a constant term with an input,
/// whose constant is folded into `a` and `b`).
pub const SLOT_ONE: usize = SLOT_TIME + MAX_TIME_TABLES;
/// Number of slots past the position tables (periodic, 2-D, time, 1).
pub const EXT_SLOTS: usize = SLOT_ONE + 1 - MAX_TABLES;
/// Values of one cycle's sources, by slot: the position tables'
/// (`0 … MAX_TABLES − 1`), then the format-2 ones ([`EXT_SLOTS`], from
/// [`SLOT_PERIODIC`] on), so that a term's slot indexes it directly.
/// A power of two, so that a masked slot needs no bounds check.
pub const SCRATCH_SLOTS: usize = (MAX_TABLES + EXT_SLOTS).next_power_of_two();
/// `InputTerm::input` of a term without an input (`x = 1`).
pub const INPUT_ONE: u8 = 0;
/// `InputTerm::input` of the velocity of axis 0 (axis `k` is `1 + k`).
pub const INPUT_VELOCITY: u8 = 1;
/// `InputTerm::input` of temperature input 0 (input `k` is `4 + k`).
pub const INPUT_TEMPERATURE: u8 = 4;
/// `InputTerm::input` of the direction of axis 0 (axis `k` is `8 + k`).
pub const INPUT_DIRECTION: u8 = 4 + MAX_TEMPERATURES as u8;
/// Number of input values of a cycle: 1, three velocities, the
/// temperatures, three directions.
pub const INPUT_VALUES: usize = 4 + MAX_TEMPERATURES + AXES;

/// A term resolved at load that is not folded and not a plain position-table
/// term: `src[slot] · (a + b·q[axis]) · (x[input] − r)` µm, with `src` the
/// cycle's table values (see [`SLOT_PERIODIC`]) and `x = [1, v_x, v_y, v_z,
/// T_0 … T_3, d_x, d_y, d_z]` (mm/min, °C, directions −1/0/+1). Without an input `x[input] − r = 1 − 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputTerm<T> {
    /// The slave the term adds to (an index below [`MAX_SLAVES`]).
    pub slave: u8,
    /// Slot of the value (a position table, periodic, 2-D, time table, or
    /// [`SLOT_ONE`]).
    pub slot: u8,
    /// Lever axis (a valid index; `b = 0` for a constant lever).
    pub axis: u8,
    /// Constant factor (a constant source's value folded in).
    pub a: T,
    /// Factor of the lever axis position, 1/mm (likewise).
    pub b: T,
    /// Index into the input values ([`INPUT_ONE`], [`INPUT_VELOCITY`] + axis,
    /// [`INPUT_TEMPERATURE`] + sensor, [`INPUT_DIRECTION`] + axis).
    pub input: u8,
    /// Subtracted from the input: the temperature reference, °C (0 otherwise).
    pub r: T,
    /// No input, no lever (`input` is [`INPUT_ONE`], `b = 0`, `a ≠ 0`): the
    /// term is `src[slot] · a`, the same number as the general form (`a +
    /// 0·q = a` for a finite `q`, and `· (1 − 0)` is exact).
    pub plain: bool,
}

/// A validated plan, compiled for the cycle: constant terms folded into
/// per-slave linear forms `c0 + Σ c[k]·q[k]`, tables resolved to slices,
/// table terms gathered per slave.
// `repr(C)` in the order of use: the cycle's float loads reach the first
// kilobyte of the view from its base without an address computation.
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct PlanView<'a, T> {
    /// Folded constant terms per slave: `[c0, cx, cy, cz]`.
    pub(crate) folded: [[T; 4]; MAX_SLAVES],
    pub(crate) def: PlanDef<'a, T>,
    /// Number of `table_terms` and of `input_terms` in use: the cycle runs
    /// over all slaves' terms in one loop (each term names its slave).
    pub(crate) n_terms: (u8, u8),
    /// Whether any table has a reverse-direction copy (fixed by the plan, so
    /// decided once here and not every cycle).
    pub(crate) direction_dependent: bool,
    /// End of each slave's run of `input_terms`.
    pub(crate) input_ends: [u8; MAX_SLAVES],
    /// Bit `k`: an input term reads position table `k` from its slot (the
    /// only tables the cycle reads into slots).
    pub(crate) slot_tables: u32,
    /// Positions of the non-equidistant grids (empty for equidistant ones).
    pub(crate) grid_positions: [&'a [T]; AXES],
    /// The values (then slopes) of each periodic table, `len + 1` each.
    pub(crate) periodic_vals: [&'a [T]; MAX_PERIODIC],
    /// The values of each 2-D table.
    pub(crate) t2d_vals: [&'a [T]; MAX_TABLES_2D],
    /// The values of each time table.
    pub(crate) time_vals: [&'a [T]; MAX_TIME_TABLES],
    pub(crate) ext: PlanExt<'a, T>,
    pub(crate) tables: [TableRt<'a, T>; MAX_TABLES],
    pub(crate) table_terms: [TableTerm<'a, T>; MAX_TABLE_TERMS],
    /// The terms with an input or a format-2 source, per slave in order.
    pub(crate) input_terms: [InputTerm<T>; MAX_INPUT_TERMS],
}

// `PlanView::slot_tables` has a bit per table.
const _: () = assert!(MAX_TABLES <= 32);

/// The terms of all slaves resolved at load.
struct ResolvedTerms<'a, T> {
    folded: [[T; 4]; MAX_SLAVES],
    table_terms: [TableTerm<'a, T>; MAX_TABLE_TERMS],
    input_terms: [InputTerm<T>; MAX_INPUT_TERMS],
    input_ends: [u8; MAX_SLAVES],
    /// Table terms and input terms in use.
    n_terms: (u8, u8),
    /// See [`PlanView::slot_tables`].
    slot_tables: u32,
}

impl<'a, T: Real> PlanView<'a, T> {
    /// Validate a format-1 plan `def` (no format-2 parts). After this, no
    /// index in the plan can be out of range.
    pub fn new(def: PlanDef<'a, T>) -> Result<Self, PlanError> {
        Self::with_ext(def, PlanExt::none())
    }

    /// Validate `def` with its format-2 parts `ext`.
    pub fn with_ext(def: PlanDef<'a, T>, ext: PlanExt<'a, T>) -> Result<Self, PlanError> {
        check_counts_and_limits(&def)?;
        let grid_positions = resolve_grids(&def)?;
        let tables = resolve_tables(&def)?;
        let (periodic_vals, t2d_vals, time_vals) = resolve_ext(&def, &ext)?;
        let terms = resolve_terms(&def, &ext, &tables)?;
        Ok(PlanView {
            def,
            ext,
            grid_positions,
            folded: terms.folded,
            tables,
            table_terms: terms.table_terms,
            direction_dependent: def.tables.iter().any(|t| t.reverse_values().is_some()),
            periodic_vals,
            t2d_vals,
            time_vals,
            input_terms: terms.input_terms,
            input_ends: terms.input_ends,
            slot_tables: terms.slot_tables,
            n_terms: terms.n_terms,
        })
    }

    /// The format-2 parts of the plan.
    pub fn ext(&self) -> &PlanExt<'a, T> {
        &self.ext
    }

    /// The resolved terms of slave `s` with an input or a format-2 source,
    /// in term order (empty if `s` does not exist).
    pub fn input_terms(&self, s: usize) -> &[InputTerm<T>] {
        if s >= self.def.slaves.len() {
            return &[];
        }
        let lo = match s.checked_sub(1) {
            Some(p) => self.input_ends.get(p).copied().unwrap_or(0),
            None => 0,
        };
        let hi = self.input_ends.get(s).copied().unwrap_or(0);
        self.input_terms
            .get(lo as usize..hi as usize)
            .unwrap_or(&[])
    }

    /// The values (then slopes) of periodic table `k`, `len + 1` each.
    pub fn periodic_values(&self, k: usize) -> &'a [T] {
        self.periodic_vals.get(k).copied().unwrap_or(&[])
    }

    /// The values of 2-D table `k`.
    pub fn table_2d_values(&self, k: usize) -> &'a [T] {
        self.t2d_vals.get(k).copied().unwrap_or(&[])
    }

    /// The values of time table `k`.
    pub fn time_table_values(&self, k: usize) -> &'a [T] {
        self.time_vals.get(k).copied().unwrap_or(&[])
    }

    /// The values of every slot past the position tables (periodic, 2-D,
    /// time tables, then 1; see [`SLOT_PERIODIC`]) at master positions `q`
    /// and time since power-on `t_on_s`, and whether a master is outside a
    /// 2-D table or a periodic table's resolved range.
    #[inline]
    pub fn ext_values(&self, q: [T; AXES], t_on_s: T) -> ([T; EXT_SLOTS], bool) {
        let mut src = [T::ZERO; EXT_SLOTS];
        let out = self.write_ext_values(&mut src, q, t_on_s);
        (src, out)
    }

    /// [`Self::ext_values`] written into `src` (slots of tables the plan
    /// does not have are left as they are): the cycle's form, without an
    /// array to clear and copy.
    #[inline]
    pub fn write_ext_values(&self, src: &mut [T; EXT_SLOTS], q: [T; AXES], t_on_s: T) -> bool {
        let mut out = false;
        let at = |k: u8| q.get(k as usize).copied().unwrap_or(T::ZERO);
        let (p_slots, rest) = src.split_at_mut(MAX_PERIODIC);
        for ((slot, p), vals) in p_slots
            .iter_mut()
            .zip(self.ext.periodic)
            .zip(self.periodic_vals.iter())
        {
            let (v, o) = periodic_value(p, vals, at(p.master));
            *slot = v;
            out |= o;
        }
        let (t2_slots, rest) = rest.split_at_mut(MAX_TABLES_2D);
        for ((slot, t), vals) in t2_slots
            .iter_mut()
            .zip(self.ext.tables_2d)
            .zip(self.t2d_vals.iter())
        {
            let [a, b] = t.masters;
            let (v, o) = bilinear(t, vals, at(a), at(b));
            *slot = v;
            out |= o;
        }
        let (time_slots, one) = rest.split_at_mut(MAX_TIME_TABLES);
        for ((slot, t), vals) in time_slots
            .iter_mut()
            .zip(self.ext.time_tables)
            .zip(self.time_vals.iter())
        {
            *slot = time_value(t, vals, t_on_s);
        }
        if let Some(o) = one.first_mut() {
            *o = T::ONE;
        }
        out
    }

    /// The folded constant terms of slave `s`: `[c0, cx, cy, cz]` with the
    /// offset's constant part `c0 + cx·x + cy·y + cz·z` (µm), summed in `T`
    /// in term order. Generated straight-line code uses these exact values.
    pub fn folded(&self, s: usize) -> Option<[T; 4]> {
        (s < self.def.slaves.len())
            .then(|| self.folded.get(s).copied())
            .flatten()
    }

    /// The raw plan.
    pub fn def(&self) -> &PlanDef<'a, T> {
        &self.def
    }

    /// Number of slaves.
    pub fn slaves(&self) -> usize {
        self.def.slaves.len()
    }

    /// Master axis of slave `s`, if it exists.
    pub fn master_of(&self, s: usize) -> Option<usize> {
        self.def.slaves.get(s).map(|d| d.master as usize)
    }

    /// The values of table `t` for a direction (empty if `t` does not exist).
    #[inline(always)]
    pub fn table_values(&self, t: usize, reverse: bool) -> &'a [T] {
        match self.tables.get(t) {
            Some(rt) if t < self.def.tables.len() => {
                if reverse {
                    rt.reverse
                } else {
                    rt.forward
                }
            }
            _ => &[],
        }
    }

    /// Value of table `t` at master position `q`, with an out-of-range flag.
    /// Outside the table the end value holds (TwinCAT non-periodic semantics).
    pub fn table_value(&self, t: usize, q: T, reverse: bool) -> (T, bool) {
        let (Some(td), Some(rt)) = (self.def.tables.get(t), self.tables.get(t)) else {
            return (T::ZERO, true);
        };
        let m = td.master as usize;
        let (Some(g), Some(pos)) = (self.def.grids.get(m), self.grid_positions.get(m)) else {
            return (T::ZERO, true);
        };
        let s = segment(g, pos, q);
        let vals = if reverse { rt.reverse } else { rt.forward };
        (evaluate(vals, g.len as usize, rt.interp, &s), s.out)
    }

    /// Positions of the grid of axis `k` (empty if equidistant).
    pub fn grid_positions(&self, k: usize) -> &'a [T] {
        self.grid_positions.get(k).copied().unwrap_or(&[])
    }
}

/// The counts, the limits and the finiteness of every value.
fn check_counts_and_limits<T: Real>(def: &PlanDef<'_, T>) -> Result<(), PlanError> {
    let n_slaves = def.slaves.len();
    if n_slaves == 0 || n_slaves > MAX_SLAVES {
        return Err(PlanError::SlaveCount);
    }
    if def.tables.len() > MAX_TABLES {
        return Err(PlanError::TooManyTables);
    }
    let l = def.limits;
    let limits_ok = positive(l.max_offset_um)
        && positive(l.max_step_um)
        && l.hysteresis_mm_min.finite()
        && l.hysteresis_mm_min >= T::ZERO;
    if !limits_ok {
        return Err(PlanError::Limits);
    }
    if def.values.iter().any(|v| !v.finite()) {
        return Err(PlanError::NonFinite);
    }
    Ok(())
}

fn positive<T: Real>(v: T) -> bool {
    v.finite() && v > T::ZERO
}

/// Each grid checked; the positions of the non-equidistant ones.
fn resolve_grids<'a, T: Real>(def: &PlanDef<'a, T>) -> Result<[&'a [T]; AXES], PlanError> {
    let mut grid_positions: [&'a [T]; AXES] = [&[]; AXES];
    for (g, gp) in def.grids.iter().zip(grid_positions.iter_mut()) {
        if g.len == 0 {
            continue;
        }
        if g.len < 2 {
            return Err(PlanError::Grid);
        }
        match g.explicit_positions() {
            None => {
                if !g.start_mm.finite() || !positive(g.inv_spacing) || !positive(g.spacing_mm) {
                    return Err(PlanError::Grid);
                }
            }
            Some(start) => {
                let pos = def
                    .values
                    .get(start..start + g.len as usize)
                    .ok_or(PlanError::Grid)?;
                if pos.windows(2).any(|w| !matches!(w, [a, b] if a < b)) {
                    return Err(PlanError::Grid);
                }
                *gp = pos;
            }
        }
    }
    Ok(grid_positions)
}

/// Each table's value slices, of the length its grid and interpolation need.
fn resolve_tables<'a, T: Real>(
    def: &PlanDef<'a, T>,
) -> Result<[TableRt<'a, T>; MAX_TABLES], PlanError> {
    let mut tables = [TableRt {
        forward: &[][..],
        reverse: &[][..],
        master: 0,
        interp: Interp::Linear,
    }; MAX_TABLES];
    for (rt, t) in tables.iter_mut().zip(def.tables.iter()) {
        let g = def
            .grids
            .get(t.master as usize)
            .ok_or(PlanError::AxisIndex)?;
        if g.len < 2 {
            return Err(PlanError::Grid);
        }
        let len = g.len as usize * t.interp.arrays();
        let slice = |start: usize| def.values.get(start..start.checked_add(len)?);
        let forward = slice(t.forward as usize).ok_or(PlanError::Grid)?;
        let reverse = match t.reverse_values() {
            None => forward,
            Some(start) => slice(start).ok_or(PlanError::Grid)?,
        };
        *rt = TableRt {
            forward,
            reverse,
            master: t.master,
            interp: t.interp,
        };
    }
    Ok(tables)
}

/// Each periodic, 2-D and time table checked and resolved to its value
/// slice; the temperature inputs checked.
#[allow(clippy::type_complexity)]
fn resolve_ext<'a, T: Real>(
    def: &PlanDef<'a, T>,
    ext: &PlanExt<'a, T>,
) -> Result<
    (
        [&'a [T]; MAX_PERIODIC],
        [&'a [T]; MAX_TABLES_2D],
        [&'a [T]; MAX_TIME_TABLES],
    ),
    PlanError,
> {
    if ext.periodic.len() > MAX_PERIODIC
        || ext.tables_2d.len() > MAX_TABLES_2D
        || ext.time_tables.len() > MAX_TIME_TABLES
        || ext.temperatures.len() > MAX_TEMPERATURES
    {
        return Err(PlanError::TooManyExt);
    }
    let slice = |start: u32, len: usize| {
        let start = start as usize;
        def.values.get(start..start.checked_add(len)?)
    };
    let mut periodic: [&'a [T]; MAX_PERIODIC] = [&[]; MAX_PERIODIC];
    for (slot, p) in periodic.iter_mut().zip(ext.periodic) {
        let n = p.len as usize;
        let arrays = match p.interp {
            Interp::Linear => 1,
            Interp::Cubic => 2,
            Interp::Quintic => return Err(PlanError::Periodic),
        };
        if (p.master as usize) >= AXES
            || n < 2
            || !p.origin_mm.finite()
            || !positive(p.inv_h)
            || !positive(p.h_mm)
        {
            return Err(PlanError::Periodic);
        }
        let vals = slice(p.values, (n + 1) * arrays).ok_or(PlanError::Periodic)?;
        // One period closed: the point after the last is the first.
        for k in 0..arrays {
            let first = vals.get(k * (n + 1));
            let last = vals.get(k * (n + 1) + n);
            if first.is_none() || first != last {
                return Err(PlanError::Periodic);
            }
        }
        *slot = vals;
    }
    let grid_ok = |g: &Grid<T>| {
        g.len >= 2
            && g.explicit_positions().is_none()
            && g.start_mm.finite()
            && positive(g.inv_spacing)
            && positive(g.spacing_mm)
    };
    let mut t2d: [&'a [T]; MAX_TABLES_2D] = [&[]; MAX_TABLES_2D];
    for (slot, t) in t2d.iter_mut().zip(ext.tables_2d) {
        let [a, b] = t.masters;
        if a == b || a as usize >= AXES || b as usize >= AXES || !t.grids.iter().all(grid_ok) {
            return Err(PlanError::Table2d);
        }
        let [g0, g1] = t.grids;
        let n = (g0.len as usize)
            .checked_mul(g1.len as usize)
            .ok_or(PlanError::Table2d)?;
        *slot = slice(t.values, n).ok_or(PlanError::Table2d)?;
    }
    let mut time: [&'a [T]; MAX_TIME_TABLES] = [&[]; MAX_TIME_TABLES];
    for (slot, t) in time.iter_mut().zip(ext.time_tables) {
        if !grid_ok(&t.grid) {
            return Err(PlanError::TimeTable);
        }
        *slot = slice(t.values, t.grid.len as usize).ok_or(PlanError::TimeTable)?;
    }
    for t in ext.temperatures {
        let ok = t.min_c.finite()
            && t.max_c.finite()
            && t.min_c < t.max_c
            && t.initial_c >= t.min_c
            && t.initial_c <= t.max_c;
        if !ok {
            return Err(PlanError::Temperature);
        }
    }
    if !ext.inputs.is_empty() && ext.inputs.len() != def.terms.len() {
        return Err(PlanError::Input);
    }
    for i in ext.inputs.iter().flatten() {
        let ok = match *i {
            Input::Velocity(k) | Input::Direction(k) => (k as usize) < AXES,
            Input::Temperature {
                sensor,
                reference_c,
            } => (sensor as usize) < ext.temperatures.len() && reference_c.finite(),
        };
        if !ok {
            return Err(PlanError::Input);
        }
    }
    Ok((periodic, t2d, time))
}

/// Every slave's terms: constants without an input folded into `c0 + Σ
/// c[k]·q[k]`, position-table terms without an input gathered with a valid
/// lever axis, and the rest (an input, or a format-2 source) as
/// [`InputTerm`]s.
fn resolve_terms<'a, T: Real>(
    def: &PlanDef<'a, T>,
    ext: &PlanExt<'a, T>,
    tables: &[TableRt<'a, T>; MAX_TABLES],
) -> Result<ResolvedTerms<'a, T>, PlanError> {
    let mut r = ResolvedTerms {
        folded: [[T::ZERO; 4]; MAX_SLAVES],
        table_terms: [TableTerm {
            values: &[],
            a: T::ZERO,
            b: T::ZERO,
            table: 0,
            master: 0,
            axis: 0,
            slave: 0,
            plain: false,
        }; MAX_TABLE_TERMS],
        input_terms: [InputTerm {
            slave: 0,
            slot: SLOT_ONE as u8,
            axis: 0,
            a: T::ZERO,
            b: T::ZERO,
            input: INPUT_ONE,
            r: T::ZERO,
            plain: false,
        }; MAX_INPUT_TERMS],
        input_ends: [0u8; MAX_SLAVES],
        n_terms: (0, 0),
        slot_tables: 0,
    };
    let mut n_table_terms = 0usize;
    let mut n_input_terms = 0usize;
    for (slave, ((s, fold), input_end)) in def
        .slaves
        .iter()
        .zip(r.folded.iter_mut())
        .zip(r.input_ends.iter_mut())
        .enumerate()
    {
        let slave = slave as u8;
        if s.master as usize >= AXES {
            return Err(PlanError::AxisIndex);
        }
        let first = s.first_term as usize;
        let terms = def
            .terms
            .get(first..first + s.terms as usize)
            .ok_or(PlanError::TermRange)?;
        for (k, term) in terms.iter().enumerate() {
            check_term(term, def.tables.len(), ext)?;
            let input = ext.inputs.get(first + k).copied().flatten();
            let axis = term.lever_axis().unwrap_or(0) as u8;
            let (slot, a, b) = match (term.source, input) {
                (Source::Table(i), None) => {
                    let rt = tables.get(i as usize).ok_or(PlanError::TableIndex)?;
                    let slot = r
                        .table_terms
                        .get_mut(n_table_terms)
                        .ok_or(PlanError::TooManyTerms)?;
                    *slot = TableTerm {
                        values: if rt.interp == Interp::Linear {
                            rt.forward
                        } else {
                            &[]
                        },
                        a: term.a,
                        b: term.b,
                        table: i as u8,
                        master: rt.master,
                        axis,
                        slave,
                        plain: term.b == T::ZERO && term.a != T::ZERO,
                    };
                    n_table_terms += 1;
                    continue;
                }
                (Source::Constant(v), None) => {
                    if let Some(c0) = fold.get_mut(0) {
                        *c0 = *c0 + v * term.a;
                    }
                    if let Some(ck) = fold.get_mut(term.axis as usize + 1) {
                        *ck = *ck + v * term.b;
                    }
                    continue;
                }
                (Source::Table(i), Some(_)) => {
                    r.slot_tables |= 1 << (i as u32 & 31);
                    (i as usize, term.a, term.b)
                }
                (Source::Constant(v), Some(_)) => (SLOT_ONE, v * term.a, v * term.b),
                (Source::Periodic(i), _) => (SLOT_PERIODIC + i as usize, term.a, term.b),
                (Source::Table2d(i), _) => (SLOT_2D + i as usize, term.a, term.b),
                (Source::TimeTable(i), _) => (SLOT_TIME + i as usize, term.a, term.b),
            };
            let (input, r0) = match input {
                None => (INPUT_ONE, T::ZERO),
                Some(Input::Velocity(k)) => (INPUT_VELOCITY + k, T::ZERO),
                Some(Input::Direction(k)) => (INPUT_DIRECTION + k, T::ZERO),
                Some(Input::Temperature {
                    sensor,
                    reference_c,
                }) => (INPUT_TEMPERATURE + sensor, reference_c),
            };
            let slot_ref = r
                .input_terms
                .get_mut(n_input_terms)
                .ok_or(PlanError::TooManyExt)?;
            *slot_ref = InputTerm {
                slave,
                slot: slot as u8,
                axis,
                a,
                b,
                input,
                r: r0,
                plain: input == INPUT_ONE && b == T::ZERO && a != T::ZERO,
            };
            n_input_terms += 1;
        }
        *input_end = n_input_terms as u8;
    }
    r.n_terms = (n_table_terms as u8, n_input_terms as u8);
    Ok(r)
}

/// One term: finite factors, a valid lever, an existing table or a finite constant.
fn check_term<T: Real>(
    term: &Term<T>,
    n_tables: usize,
    ext: &PlanExt<'_, T>,
) -> Result<(), PlanError> {
    if !term.a.finite() || !term.b.finite() {
        return Err(PlanError::NonFinite);
    }
    match term.lever_axis() {
        None if term.b != T::ZERO => return Err(PlanError::Lever),
        Some(k) if k >= AXES => return Err(PlanError::AxisIndex),
        _ => {}
    }
    match term.source {
        Source::Table(i) if i as usize >= n_tables => Err(PlanError::TableIndex),
        Source::Constant(v) if !v.finite() => Err(PlanError::NonFinite),
        Source::Periodic(i) if i as usize >= ext.periodic.len() => Err(PlanError::TableIndex),
        Source::Table2d(i) if i as usize >= ext.tables_2d.len() => Err(PlanError::TableIndex),
        Source::TimeTable(i) if i as usize >= ext.time_tables.len() => Err(PlanError::TableIndex),
        _ => Ok(()),
    }
}

/// Where a master position falls on a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seg<T> {
    /// Segment index, `0 ≤ i ≤ len − 2`: points `i` and `i + 1` exist.
    pub i: usize,
    /// Fraction in the segment, `0 ≤ f ≤ 1`.
    pub f: T,
    /// Length of the segment, mm.
    pub h: T,
    /// The position is outside the grid (the end value holds).
    pub out: bool,
}

/// The segment of `q` on grid `g` (`positions` empty for an equidistant
/// grid, else its `len` ascending positions). Outside the grid `f` is 0 or 1
/// so that the end value holds; a NaN maps to the first point.
#[inline(always)]
pub fn segment<T: Real>(g: &Grid<T>, positions: &[T], q: T) -> Seg<T> {
    let last = (g.len as usize).saturating_sub(1);
    if positions.is_empty() {
        let u = (q - g.start_mm) * g.inv_spacing;
        let last_t = T::from_index(last);
        let h = g.spacing_mm;
        // Inside is 0 < u < last; for u > 0, trunc(u) < last says u < last
        // exactly (last is an integer), with an integer comparison, and it
        // proves i + 1 ≤ last for the table reads.
        if u > T::ZERO {
            let i = u.trunc_index();
            if i < last {
                return Seg {
                    i,
                    f: u - T::from_index(i),
                    h,
                    out: false,
                };
            }
        }
        if u >= last_t {
            Seg {
                i: last.saturating_sub(1),
                f: T::ONE,
                h,
                out: u > last_t,
            }
        } else {
            // u ≤ 0 or NaN: the first value; exactly 0 is inside.
            Seg {
                i: 0,
                f: T::ZERO,
                h,
                out: u != T::ZERO,
            }
        }
    } else {
        let x = |i: usize| positions.get(i).copied().unwrap_or(T::ZERO);
        let (first, end) = (x(0), x(last));
        if q > first && q < end {
            // Invariant x[lo] ≤ q < x[hi]; 32 halvings cover any u32 length.
            let (mut lo, mut hi) = (0usize, last);
            for _ in 0..32 {
                if hi - lo <= 1 {
                    break;
                }
                let mid = lo + (hi - lo) / 2;
                if x(mid) <= q {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let h = x(lo + 1) - x(lo);
            Seg {
                i: lo,
                f: (q - x(lo)) / h,
                h,
                out: false,
            }
        } else if q >= end {
            let i = last.saturating_sub(1);
            Seg {
                i,
                f: T::ONE,
                h: end - x(i),
                out: q > end,
            }
        } else {
            Seg {
                i: 0,
                f: T::ZERO,
                h: x(1) - first,
                out: q != first,
            }
        }
    }
}

/// The table value at segment `s`. `vals` holds `len` values, then for
/// Hermite tables `len` slopes and for quintic ones `len` second
/// derivatives. Every form gives exactly `v[i]` at `f = 0` and `v[i+1]` at
/// `f = 1`. A table shorter than it should be gives its first value (never
/// after validation).
#[inline(always)]
pub fn evaluate<T: Real>(vals: &[T], len: usize, interp: Interp, s: &Seg<T>) -> T {
    let v = |k: usize| vals.get(k).copied();
    let (i, t, h) = (s.i, s.f, s.h);
    let c = T::from_f64;
    match (interp, v(i), v(i + 1)) {
        (Interp::Linear, Some(v0), Some(v1)) => linear(v0, v1, t),
        (Interp::Cubic, Some(v0), Some(v1)) => {
            let (d0, d1) = (
                v(len + i).unwrap_or(T::ZERO),
                v(len + i + 1).unwrap_or(T::ZERO),
            );
            let t2 = t * t;
            let t3 = t2 * t;
            let h00 = c(2.0) * t3 - c(3.0) * t2 + T::ONE;
            let h10 = t3 - c(2.0) * t2 + t;
            let h01 = c(3.0) * t2 - c(2.0) * t3;
            let h11 = t3 - t2;
            h00 * v0 + h10 * (h * d0) + h01 * v1 + h11 * (h * d1)
        }
        (Interp::Quintic, Some(p0), Some(p1)) => {
            let (d0, d1) = (
                v(len + i).unwrap_or(T::ZERO),
                v(len + i + 1).unwrap_or(T::ZERO),
            );
            let (a0, a1) = (
                v(2 * len + i).unwrap_or(T::ZERO),
                v(2 * len + i + 1).unwrap_or(T::ZERO),
            );
            let t2 = t * t;
            let t3 = t2 * t;
            let t4 = t3 * t;
            let t5 = t4 * t;
            let hh = h * h;
            let b0 = T::ONE - c(10.0) * t3 + c(15.0) * t4 - c(6.0) * t5;
            let b1 = t - c(6.0) * t3 + c(8.0) * t4 - c(3.0) * t5;
            let b2 = c(0.5) * t2 - c(1.5) * t3 + c(1.5) * t4 - c(0.5) * t5;
            let b3 = c(0.5) * t3 - t4 + c(0.5) * t5;
            let b4 = c(7.0) * t4 - c(4.0) * t3 - c(3.0) * t5;
            let b5 = c(10.0) * t3 - c(15.0) * t4 + c(6.0) * t5;
            b0 * p0 + b1 * (h * d0) + b2 * (hh * a0) + b3 * (hh * a1) + b4 * (h * d1) + b5 * p1
        }
        _ => vals.first().copied().unwrap_or(T::ZERO),
    }
}

/// Linear interpolation between `v0` and `v1` at the fraction `t`
/// (`v0` at `t = 0`, `v1` at `t = 1` exactly): the operations of every
/// linear table read, so that all paths round alike.
#[inline(always)]
pub fn linear<T: Real>(v0: T, v1: T, t: T) -> T {
    v0 * (T::ONE - t) + v1 * t
}

/// Column `col` of a row-major set of linear tables on one grid (row `i`
/// holds every table's value at grid point `i`), at segment `s`: the same
/// number as [`evaluate`] with [`Interp::Linear`] on that column. The
/// straight-line code keeps the linear tables of one master this way, so
/// that one row address serves every table of the master. Rows that do not
/// exist give the first row's value (never for a segment of the set's own
/// grid, whose `i + 1` is a row).
#[inline(always)]
pub fn linear_column<T: Real, const N: usize>(rows: &[[T; N]], col: usize, s: &Seg<T>) -> T {
    let at = |i: usize| rows.get(i).and_then(|r| r.get(col)).copied();
    match (at(s.i), at(s.i + 1)) {
        (Some(v0), Some(v1)) => linear(v0, v1, s.f),
        _ => at(0).unwrap_or(T::ZERO),
    }
}

/// The value of periodic table `p` (values and slopes `vals`, `len + 1`
/// each) at master position `q`, and whether `q` is beyond
/// [`PERIODIC_MAX_SEGMENTS`] segments from the origin (then the first value
/// holds). The phase `w = (q − origin)·inv_h` is split into a whole number
/// of segments `m` and a fraction `f ∈ [0, 1)`; the segment is `m mod len`.
/// For `w < 0` the segment counts back from the end of the period.
#[inline(always)]
pub fn periodic_value<T: Real>(p: &PeriodicDef<T>, vals: &[T], q: T) -> (T, bool) {
    let n = p.len as usize;
    let w = (q - p.origin_mm) * p.inv_h;
    let max = T::from_f64(PERIODIC_MAX_SEGMENTS);
    // |w| < max as two one-sided tests (no absolute value on the common
    // path); a NaN fails every comparison and takes the last branch.
    let (i, f) = if w >= T::ZERO && w < max {
        let m = w.trunc_index();
        (m.checked_rem(n).unwrap_or(0), w - T::from_index(m))
    } else if w < T::ZERO && w > -max {
        let m = (-w).trunc_index();
        let back = -w - T::from_index(m);
        let r = m.checked_rem(n).unwrap_or(0);
        if back == T::ZERO {
            // Exactly on a point: w = −m, the point (len − m mod len) mod len.
            (n.saturating_sub(r).checked_rem(n).unwrap_or(0), T::ZERO)
        } else {
            (n.saturating_sub(r + 1), T::ONE - back)
        }
    } else {
        return (vals.first().copied().unwrap_or(T::ZERO), true);
    };
    let s = Seg {
        i,
        f,
        h: p.h_mm,
        out: false,
    };
    (evaluate(vals, n + 1, p.interp, &s), false)
}

/// The bilinear value of 2-D table `t` (values `vals`) at `(a, b)` along its
/// masters, held at its edges, and whether a position is outside the grid.
/// The same operations as the plan's reference `Table2d::interpolate`:
/// `lo = v(i,j) + s·(v(i+1,j) − v(i,j))`, `hi` the same on row `j + 1`,
/// `lo + t·(hi − lo)`.
#[inline(always)]
pub fn bilinear<T: Real>(t: &Table2dDef<T>, vals: &[T], a: T, b: T) -> (T, bool) {
    let [g0, g1] = &t.grids;
    let sa = segment(g0, &[], a);
    let sb = segment(g1, &[], b);
    let n0 = g0.len as usize;
    let v = |i: usize, j: usize| vals.get(i + j * n0).copied().unwrap_or(T::ZERO);
    let (i, j) = (sa.i, sb.i);
    let (v00, v10, v01, v11) = (v(i, j), v(i + 1, j), v(i, j + 1), v(i + 1, j + 1));
    let lo = v00 + sa.f * (v10 - v00);
    let hi = v01 + sa.f * (v11 - v01);
    (lo + sb.f * (hi - lo), sa.out | sb.out)
}

/// The value of time table `t` (values `vals`) at `t_on_s`, linear, held
/// at its ends (past the end is the normal warmed-up state, not flagged).
#[inline(always)]
pub fn time_value<T: Real>(t: &TimeTableDef<T>, vals: &[T], t_on_s: T) -> T {
    let s = segment(&t.grid, &[], t_on_s);
    evaluate(vals, t.grid.len as usize, Interp::Linear, &s)
}
