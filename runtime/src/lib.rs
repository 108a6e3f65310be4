//! `no_std` compensation runtime for a gantry axis card: every control cycle
//! it turns the virtual master positions X, Y, Z into the offsets of the
//! slave drives X1, X2, Y, Z with exactly the semantics of the generated
//! Structured Text (see the generator's `plan` module):
//!
//! ```text
//! offset_um[s] = Σ_terms v(term) · (a + b · q[axis]) · x(term)   then clamp and slew
//! v(term)      = interpolation of a table at q[table master], or a constant;
//!                (format 2) a periodic table at q modulo its lead, a 2-D table
//!                at (q[a], q[b]) (bilinear), a table over the time since power-on
//! x(term)      = 1, or (format 2) a commanded master velocity (mm/min) or a
//!                temperature minus its reference (K); an invalid temperature
//!                or time holds the last valid one (Status::INPUT_HELD)
//! command_mm   = q[master(s)] + offset_um[s] · 10⁻³
//! ```
//!
//! * No allocation, no panics: every index is checked (`get`), the clippy
//!   lints `unwrap_used`, `expect_used`, `panic` and `indexing_slicing` are
//!   denied, and CI checks that the release firmware contains no panic path.
//! * All state lives in caller-provided structs whose sizes are fixed at
//!   compile time (const generics) or checked when a plan is loaded.
//! * Two number paths: `f64` (the PLC's LREAL; bit-identical to the
//!   generated ST) and `f32` for single-precision FPUs. Their error bounds
//!   against the exact fitted curves are documented in [`bounds`].
//!
//! Plans arrive as generated `static` data ([`PlanDef`]) or as a binary image
//! ([`image`]) with magic, version and CRC-32, validated before use. The C
//! API (`capi`, header `include/gantrycomp.h`) is behind the cargo feature
//! `capi`.
#![no_std]

#[cfg(feature = "capi")]
pub mod capi;
pub mod engine;
pub mod image;
pub mod plan;

pub use engine::{Engine, Inputs, Offsets, Output, RuntimeError, Status};
pub use plan::{
    Grid, Input, Interp, Limits, PeriodicDef, PlanDef, PlanError, PlanExt, PlanView, Seg, SlaveDef,
    Source, Table2dDef, TableDef, TemperatureDef, Term, TimeTableDef,
};

/// The floating-point types the runtime computes in: `f32` and `f64`.
pub trait Real:
    Copy
    + Default
    + PartialOrd
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<Output = Self>
    + core::ops::Div<Output = Self>
    + core::ops::Neg<Output = Self>
    + core::fmt::Debug
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 10⁻³ (µm → mm).
    const MILLI: Self;
    /// Not a number: an input that has no reading.
    const NAN: Self;
    /// Unit roundoff (2⁻²⁴ for f32, 2⁻⁵³ for f64).
    const EPS: f64;
    /// Conversion (rounding to nearest for f32).
    fn from_f64(v: f64) -> Self;
    /// Exact widening.
    fn to_f64(self) -> f64;
    /// Neither NaN nor infinite.
    fn finite(self) -> bool;
    /// Truncation to an index (saturating: negative and NaN give 0, values
    /// past the index range its largest value).
    fn trunc_index(self) -> usize;
    /// The index as a value (exact for indices below 2²⁴).
    fn from_index(i: usize) -> Self;
    /// Absolute value (exact).
    fn abs(self) -> Self;
    /// Whether every value is finite.
    #[inline(always)]
    fn all_finite(xs: &[Self]) -> bool {
        xs.iter().all(|x| x.finite())
    }
    /// Whether every value of both slices is finite (one test for both).
    #[inline(always)]
    fn all_finite2(a: &[Self], b: &[Self]) -> bool {
        Self::all_finite(a) && Self::all_finite(b)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const MILLI: Self = 1e-3;
    const NAN: Self = f64::NAN;
    const EPS: f64 = f64::EPSILON / 2.0;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self::abs(self)
    }
    #[inline(always)]
    fn trunc_index(self) -> usize {
        self as usize
    }
    #[inline(always)]
    fn from_index(i: usize) -> Self {
        i as f64
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const MILLI: Self = 1e-3;
    const NAN: Self = f32::NAN;
    const EPS: f64 = (f32::EPSILON / 2.0) as f64;
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Self::abs(self)
    }
    #[inline(always)]
    fn trunc_index(self) -> usize {
        self as usize
    }
    #[inline(always)]
    fn from_index(i: usize) -> Self {
        i as f32
    }
    /// On an FPU that shares no registers with the core (Cortex-M4F),
    /// `Σ x·0` — 0 for finite values, NaN as soon as one is NaN or infinite —
    /// costs a few FPU operations instead of a register move and a branch per
    /// value. Elsewhere the bit test is faster.
    #[cfg(target_arch = "arm")]
    #[inline(always)]
    fn all_finite(xs: &[Self]) -> bool {
        sum_times_zero(xs.iter()) == 0.0
    }
    #[cfg(target_arch = "arm")]
    #[inline(always)]
    fn all_finite2(a: &[Self], b: &[Self]) -> bool {
        sum_times_zero(a.iter().chain(b)) == 0.0
    }
}

/// `Σ x·0` of `xs` (0 for none), starting from the first product rather
/// than from 0 (one addition less).
#[cfg(target_arch = "arm")]
#[inline(always)]
fn sum_times_zero<'a>(mut xs: impl Iterator<Item = &'a f32>) -> f32 {
    match xs.next() {
        Some(first) => xs.fold(first * 0.0, |a, x| a + x * 0.0),
        None => 0.0,
    }
}

/// Error bounds of the two number paths (documentation and the functions
/// the tests use).
///
/// Against the exact fitted curve, a slave's offset differs by at most
/// `interp + round`:
///
/// | part | f64 path | f32 path |
/// | --- | --- | --- |
/// | table interpolation (`interp`, from the plan) | linear `h²/8·max\|f''\|`, cubic Hermite `h⁴/384·max\|f⁗\|`, quintic Hermite `h⁶/46080·max\|f⁽⁶⁾\|`, per table × lever | same |
/// | rounding (`round`) | `≈ 10⁻¹¹ µm` (negligible) | [`bounds::f32_rounding_um`] |
///
/// The f32 rounding comes from four places, each bounded by the unit
/// roundoff `ε = 2⁻²⁴`: the stored values (`ε·|v|`), the table argument
/// `u = (q − start)·(1/h)` (an error `≤ 3ε·|u|` segments, i.e. `3ε·|u|·h·|slope|`),
/// the interpolation (up to six products and sums, `≤ 8ε`), and the
/// products and sums of the terms (`≤ (n+4)ε` relative to the sum of
/// the terms' magnitudes, n the number of terms). With the paper's machine
/// (|offset terms| ≤ 250 µm, 25 terms) this is below 0.01 µm — ten times
/// smaller than the interpolation bound and 100 times smaller than the
/// 0.1 µm of the optical scale.
///
/// The format-2 parts add (both paths, `ε` the path's unit roundoff):
///
/// | part | bound |
/// | --- | --- |
/// | periodic table | the plan's `interp_bound` + argument `3ε·\|q − origin\|·\|slope\|` (the phase `w = (q − origin)·len/lead` in segments; the segment index is exact below [`plan::PERIODIC_MAX_SEGMENTS`]) |
/// | 2-D table | the plan's `interp_bound` + argument `3ε·\|u\|·h·\|slope\|` per axis, as a 1-D table |
/// | time table | the plan's `interp_bound` + argument `3ε·t_on·\|slope\|` |
/// | input `x − r` | `2ε·(\|x\| + \|r\|)` times the term's value × lever ([`bounds::input_rounding_um`]): the reading and the reference rounded, and the difference |
///
/// all within [`bounds::rounding_um`] for the products and sums.
pub mod bounds {
    /// Bound (µm) on |offset in a path of unit roundoff `eps` − exact
    /// arithmetic| for one slave, given the sum of its terms' magnitudes
    /// `sum_abs_terms_um`, its number of terms, and the largest
    /// `|u|·h·|slope|` of its tables (µm, the argument part).
    pub fn rounding_um(eps: f64, sum_abs_terms_um: f64, terms: usize, argument_um: f64) -> f64 {
        (terms as f64 + 12.0) * eps * sum_abs_terms_um + 3.0 * eps * argument_um
    }

    /// [`rounding_um`] of the f32 path (`ε = 2⁻²⁴`).
    pub fn f32_rounding_um(sum_abs_terms_um: f64, terms: usize, argument_um: f64) -> f64 {
        rounding_um(
            f32::EPSILON as f64 / 2.0,
            sum_abs_terms_um,
            terms,
            argument_um,
        )
    }

    /// Bound (µm) of the rounding of a term's input `x − r` in a path of
    /// unit roundoff `eps`: `2ε·(|x| + |r|)` (the reading and the reference
    /// rounded to the path, and their difference) times `value_um_per_unit`,
    /// the magnitude of the term's value × lever per unit of input.
    pub fn input_rounding_um(eps: f64, value_um_per_unit: f64, x_abs: f64, r_abs: f64) -> f64 {
        2.0 * eps * value_um_per_unit * (x_abs + r_abs)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
mod tests;
