//! Errors of the library. Every error about user input names the file, and
//! where it has one the line and the field, so a user can find it.
//!
//! The error vocabulary of every layer lives here, in the lowest layer, so
//! that one [`Error`] can carry any of them without an upward import: the
//! layers re-export their own part (`analysis::fit::FitError`,
//! `plan::PlanError`, …).

use crate::core::components::Component;
use std::fmt;
use std::path::PathBuf;

/// Where in an input file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file as the user named it.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// Column (CSV header name) or key (TOML key path), when known.
    pub field: Option<String>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(c) = &self.field {
            write!(f, ": `{c}`")?;
        }
        Ok(())
    }
}

/// All errors of gantrycomp.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad content in an input file.
    #[error("{at}: {message}")]
    Input {
        /// Where.
        at: Location,
        /// What is wrong, in words.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A machine setting that an output backend cannot use (checked by the
    /// backend's `validate`; the pipeline turns it into an [`Error::Input`]
    /// at the key's line of the machine file).
    #[error("`{key}`: {message}")]
    Setting {
        /// Dotted TOML key, e.g. `plc.prefix`.
        key: String,
        /// What is wrong, in words.
        message: String,
    },
    /// A component (or one run of it) the request needs is not in the data.
    #[error("{}: {}", file.display(), match run {
        Some(r) => format!("no run `{r}` of component {component}"),
        None => format!("component {component} is not measured"),
    })]
    NotMeasured {
        /// The measurement file.
        file: PathBuf,
        /// The component asked for.
        component: Component,
        /// The run asked for, if one.
        run: Option<String>,
    },
    /// The data hold no values of a component at a position.
    #[error("{}: no {component} values at {position_mm} mm", file.display())]
    NoValuesAt {
        /// The measurement file.
        file: PathBuf,
        /// The component asked for.
        component: Component,
        /// The position of the component's axis, mm.
        position_mm: f64,
    },
    /// A component has too few distinct positions for a curve.
    #[error(
        "{}: component {component} has only {positions} positions; a fit needs at least 3 \
         (or exactly one for a constant)",
        path.display()
    )]
    TooFewPositions {
        /// The measurement file.
        path: PathBuf,
        /// The component.
        component: Component,
        /// Distinct positions measured.
        positions: usize,
    },
    /// The fit of one component of a measurement file failed.
    #[error("{}: component {component}: {source}", path.display())]
    Fit {
        /// The measurement file.
        path: PathBuf,
        /// The component.
        component: Component,
        /// Why.
        source: FitError,
    },
    /// A prediction cannot be made from the series given.
    #[error("{0}")]
    Predict(#[from] PredictError),
    /// An ISO 230-2 evaluation cannot be made from the data given.
    #[error("{0}")]
    Iso230(#[from] Iso230Error),
    /// The fitted model cannot be turned into a plan.
    #[error("{0}")]
    Plan(#[from] PlanError),
    /// The plan cannot be laid out for the runtime.
    #[error("{0}")]
    Lowering(#[from] LoweringError),
    /// Two output backends write the same file.
    #[error("backends {} and {} both write {path}", backends[0], backends[1])]
    DuplicateOutput {
        /// The file, relative to the output folder.
        path: String,
        /// The two backends.
        backends: [&'static str; 2],
    },
    /// A name of generated PLC code is not a valid, safe identifier.
    #[error("generated PLC name: {0}")]
    PlcName(String),
    /// A template failed to parse or render.
    #[error("template error: {0}")]
    Template(String),
    /// A result could not be serialised (JSON).
    #[error("cannot serialise {what}: {message}")]
    Serialize {
        /// What was serialised.
        what: String,
        /// The serialiser's message.
        message: String,
    },
    /// The runtime refused to take a new plan while running (the simulator's
    /// bumpless swap between the plans of a drift campaign).
    #[error("the runtime refused the plan swap: {0}")]
    Swap(gantrycomp_runtime::RuntimeError),
    /// The request itself is wrong (missing or conflicting options).
    #[error("{0}")]
    Usage(String),
}

impl Error {
    /// An input error at a file, line and field.
    pub fn input(
        file: impl Into<PathBuf>,
        line: Option<u64>,
        field: Option<&str>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            at: Location {
                file: file.into(),
                line,
                field: field.map(str::to_string),
            },
            message: message.into(),
        }
    }
}

/// A number as a message shows it: plain for everyday sizes, with an
/// exponent beyond (`1e308`, not its 309 digits).
pub fn show(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Why a fit cannot be made (`analysis::fit`).
#[derive(Debug, Clone, PartialEq)]
pub enum FitError {
    /// Fewer points than `max_order + 2` (the full model needs one residual degree of freedom).
    TooFewPoints {
        /// Points given.
        points: usize,
        /// Order asked for.
        max_order: usize,
    },
    /// Two points at the same position.
    DuplicatePosition {
        /// The position, mm.
        position_mm: f64,
    },
    /// A NaN or infinite position or value.
    NonFinite {
        /// Index of the point.
        index: usize,
    },
    /// `xs` and `ys` differ in length.
    LengthMismatch,
    /// `max_order` is 0 or `alpha` is not in (0, 1).
    BadSettings(String),
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::TooFewPoints { points, max_order } => write!(
                f,
                "too few points for the order: {points} points cannot fit order {max_order} \
                 (an order-{max_order} fit with an F-test needs at least {} points)",
                max_order + 2
            ),
            FitError::DuplicatePosition { position_mm } => {
                write!(
                    f,
                    "duplicate position {position_mm} mm: every point needs its own position"
                )
            }
            FitError::NonFinite { index } => {
                write!(
                    f,
                    "point {} has a NaN or infinite position or value",
                    index + 1
                )
            }
            FitError::LengthMismatch => write!(f, "positions and values differ in length"),
            FitError::BadSettings(s) => write!(f, "{s}"),
        }
    }
}

impl std::error::Error for FitError {}

/// Why a prediction cannot be made (`analysis::predict`).
#[derive(Debug, Clone, PartialEq)]
pub enum PredictError {
    /// The series is shorter than the method needs.
    TooShort {
        /// Method asked for.
        method: &'static str,
        /// Values needed.
        needed: usize,
        /// Values given.
        got: usize,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// 0-based index.
        index: usize,
    },
    /// Fewer than one forecast step, or more than 1000.
    BadSteps(usize),
    /// A value beyond ±10⁹ (µm): no error series of a machine.
    TooLarge {
        /// 0-based index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The method's arithmetic overflowed on this series: the fitted
    /// values or the forecast are not finite numbers.
    Overflow {
        /// Method used.
        method: &'static str,
    },
}

impl fmt::Display for PredictError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PredictError::TooShort {
                method,
                needed,
                got,
            } => write!(
                f,
                "{method} needs at least {needed} values, the series has {got}"
            ),
            PredictError::NonFinite { index } => {
                write!(f, "value {} of the series is NaN or infinite", index + 1)
            }
            PredictError::BadSteps(s) => write!(f, "steps must be 1 … 1000 (got {s})"),
            PredictError::TooLarge { index, value } => write!(
                f,
                "value {} of the series, {}, is beyond ±1e9 µm: no error series of a machine",
                index + 1,
                show(*value)
            ),
            PredictError::Overflow { method } => write!(
                f,
                "{method} overflows on this series (its fitted values or forecast are not finite \
                 numbers): try --method linear or last, or fewer --steps"
            ),
        }
    }
}

impl std::error::Error for PredictError {}

/// Why an ISO 230-2 evaluation cannot be made (`analysis::iso230`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Iso230Error {
    /// The component is not a drive's positioning error.
    #[error("ISO 230-2 evaluates positioning components (EXX1, EXX2, EYY, EZZ), not {0}")]
    NotPositioning(Component),
    /// The file holds no positioning component at all.
    #[error("{}: no positioning component (EXX1, EXX2, EYY, EZZ)", file.display())]
    NoPositioningComponent {
        /// The measurement file.
        file: PathBuf,
    },
    /// The file holds no points of the component.
    #[error("{}: no {component} points", file.display())]
    NoPoints {
        /// The measurement file.
        file: PathBuf,
        /// The component asked for.
        component: Component,
    },
    /// A target has fewer than two runs in one direction.
    #[error(
        "{}: {component} at {position_mm} mm has {runs} {direction} run(s); ISO 230-2 needs at \
         least 2 per direction",
        file.display()
    )]
    TooFewRuns {
        /// The measurement file.
        file: PathBuf,
        /// The component.
        component: Component,
        /// The target, mm.
        position_mm: f64,
        /// Runs found in that direction.
        runs: usize,
        /// `forward` or `reverse`.
        direction: &'static str,
    },
}

/// Why a fitted model cannot become a compensation plan (`plan`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The drive equation `c + e(c)·10⁻³ = q` has no solution found by iteration.
    #[error("component {component}: the inverse at {q_mm} mm did not converge")]
    NoInverse {
        /// The positioning component.
        component: Component,
        /// The master position, mm.
        q_mm: f64,
    },
    /// The positioning error changes too fast for the drive equation to
    /// have one solution (`|e'|·10⁻³ ≥ ½`).
    #[error("component {component}: slope {slope_um_per_mm} µm/mm is too steep to invert")]
    TooSteep {
        /// The positioning component.
        component: Component,
        /// Bound of the slope, µm/mm.
        slope_um_per_mm: f64,
    },
    /// A curve cannot be resampled onto a controller's grid (too few points
    /// for the range, a degenerate range).
    #[error("cannot resample {what}: {message}")]
    Resample {
        /// The table being resampled.
        what: String,
        /// Why, in words.
        message: String,
    },
    /// An effect of the effects file that the plan cannot hold.
    #[error("{0}")]
    Effect(String),
}

/// Why a plan cannot be laid out for the runtime (`lower`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoweringError {
    /// More values, terms or tables than the runtime's index types hold.
    #[error("plan cannot run on the runtime: too many {0}")]
    TooMany(&'static str),
    /// A table with more values than the runtime's index type holds.
    #[error("plan cannot run on the runtime: table {0} too long")]
    TableTooLong(String),
    /// A table with fewer than 2 values or without a positive spacing.
    #[error("plan cannot run on the runtime: table {0} needs ≥ 2 values and a positive spacing")]
    TableShape(String),
    /// A table's arrays (values, slopes, curvatures, positions) differ in length.
    #[error("plan cannot run on the runtime: table {0}: arrays of different lengths")]
    ArrayLengths(String),
    /// A table's reverse arrays differ in length from its forward ones.
    #[error("plan cannot run on the runtime: table {0}: reverse arrays of a different length")]
    ReverseLengths(String),
    /// A table has another grid than the other tables of its axis.
    #[error(
        "plan cannot run on the runtime: table {table} does not share the grid of the other \
         {axis} tables"
    )]
    SharedGrid {
        /// The table.
        table: String,
        /// Its master axis.
        axis: &'static str,
    },
    /// A term names a table that is not in the plan.
    #[error("plan cannot run on the runtime: a term names table {0}, which does not exist")]
    TableIndex(usize),
    /// A term of a kind this target cannot evaluate.
    #[error("plan cannot run on the {target}: {what}")]
    Unsupported {
        /// The target (the runtime, a controller export).
        target: &'static str,
        /// What it cannot hold.
        what: &'static str,
    },
    /// The runtime's own validation rejects the laid-out plan.
    #[error("plan cannot run on the runtime: {0}")]
    Runtime(gantrycomp_runtime::PlanError),
    /// The binary image cannot be written.
    #[error("cannot encode the plan image: {0}")]
    Image(gantrycomp_runtime::image::ImageError),
    /// The plan does not fit the fixed-size buffers of an evaluator.
    #[error("plan too large for the {what}: {source}")]
    Capacity {
        /// Which evaluator.
        what: &'static str,
        /// The image loader's reason.
        source: gantrycomp_runtime::image::ImageError,
    },
    /// The plan has more tables, terms or values than an axis card loads
    /// (`gantrycomp_runtime::image::CARD_MAX_*`, the C API's `GC_MAX_*`).
    #[error(
        "the plan needs {tables} tables, {terms} terms and {values} table values; the axis \
         card's plan image (runtime/plan.bin, C API) holds at most {max_tables} tables, \
         {max_terms} terms and {max_values} values (GC_MAX_TABLES, GC_MAX_TERMS, GC_MAX_VALUES \
         in runtime/include/gantrycomp.h): {hint}"
    )]
    CardCapacity {
        /// Tables of the plan.
        tables: usize,
        /// Terms of the plan.
        terms: usize,
        /// Table values of the plan.
        values: usize,
        /// The card's limit of tables.
        max_tables: usize,
        /// The card's limit of terms.
        max_terms: usize,
        /// The card's limit of values.
        max_values: usize,
        /// What to change, in the machine file's terms.
        hint: String,
    },
    /// The plan rounded to f32 (the axis card's numbers) is not a valid plan.
    #[error(
        "the plan cannot run in single precision (f32, the axis card's numbers): {0} after \
         rounding to f32 (|value| above 3.4e38, or a spacing that rounds to 0)"
    )]
    F32(gantrycomp_runtime::image::ImageError),
}
