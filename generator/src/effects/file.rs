//! The effects file (`effects.toml`): the unmodelled effects a diagnosis
//! accepted, in a form a human can review, edit or delete, and that
//! `generate --effects` adds to the error model and the plan.
//!
//! Every entry describes the error the machine shows *in addition to* the
//! calibrated model at a machine state, with the sign of the data contract
//! (actual − commanded: the compensation subtracts it). Its parameters are
//! physical (those of the effect's forward model), with units in the key
//! names as in the machine configuration. A parameter `key` may carry its
//! standard error as `key_se`; `share_pct`, `held_out_shrink_pct`,
//! `fitted_on` and `note` record where an entry came from. Unknown keys and
//! values out of range are errors naming the file, the line and the key.
//!
//! ```toml
//! format_version = 1
//! machine = "paper-machine"
//!
//! [[effect]]
//! kind = "servo_lag"
//! drive = "x1"
//! um_per_m_min = 5.146
//! reference_feed_mm_min = 2000.0
//! ```

use super::{Drive, SagShape};
use crate::core::error::{Error, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Version of the effects file layout.
pub const EFFECTS_FORMAT_VERSION: u32 = 1;

/// The valid range of the temperature inputs when the file does not say, °C.
pub const DEFAULT_TEMPERATURE_RANGE_C: [f64; 2] = [0.0, 60.0];

/// Points per lead of a periodic table when the file does not say.
pub const DEFAULT_POINTS_PER_LEAD: u32 = 16;

/// An effects file.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectsFile {
    /// The file it was read from (empty for one built in memory).
    pub path: PathBuf,
    /// The machine it belongs to, if it says (generate refuses another's).
    pub machine: Option<String>,
    /// Valid range of every temperature input, °C: a reading outside it is
    /// held (the runtime's status bit).
    pub temperature_range_c: [f64; 2],
    /// The effects, in file order (the diagnosis writes them in order of
    /// contribution).
    pub entries: Vec<Entry>,
    /// Comment lines written at the top (without `# `), e.g. what the
    /// diagnosis left out.
    pub comments: Vec<String>,
}

/// One effect of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The effect with its parameters.
    pub effect: Compensation,
    /// Where it came from.
    pub provenance: Provenance,
    /// Line of its `[[effect]]` header (`None` for an entry built in
    /// memory), for errors found later.
    pub line: Option<u64>,
}

/// What the diagnosis recorded about an entry (optional; kept but not
/// needed by `generate`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Provenance {
    /// Standard error of each parameter, by its key (same unit).
    pub se: BTreeMap<String, f64>,
    /// Share of the set's explained gap, %.
    pub share_pct: Option<f64>,
    /// Cross-validated held-out shrink of the gap, %.
    pub held_out_shrink_pct: Option<f64>,
    /// The data it was fitted on, in words.
    pub fitted_on: Option<String>,
    /// Free text.
    pub note: Option<String>,
}

/// Where a temperature-driven effect reads its temperature.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Sensor {
    /// The machine's one temperature (`"machine"`).
    Machine,
    /// A sensor of its own on a drive (`"x1"`, …).
    Drive(Drive),
}

impl Sensor {
    /// The name in the file and, upper case, in the plan.
    pub fn key(self) -> &'static str {
        match self {
            Sensor::Machine => "machine",
            Sensor::Drive(d) => drive_key(d),
        }
    }
}

/// An effect with the parameters its compensation needs. Formulas give the
/// extra error (µm) at a machine state; `q` is the drive's master position
/// (mm), `v` its signed commanded feed (mm/min).
#[derive(Debug, Clone, PartialEq)]
pub enum Compensation {
    /// `offset + B/2` moving `+`, `offset − B/2` moving `−` (B = + run
    /// minus − run).
    Reversal {
        /// The drive.
        drive: Drive,
        /// The reversal value B, µm.
        b_um: f64,
        /// What both directions share beyond the calibrated curve, µm (a
        /// calibration in mostly one direction took part of the reversal
        /// into its curve); key `offset_um`, default 0.
        offset_um: f64,
    },
    /// `offset − k · (v − sign(v) · f_ref) / 1000`.
    ServoLag {
        /// The drive.
        drive: Drive,
        /// k, µm per m/min (positive: the carriage lags).
        um_per_m_min: f64,
        /// The feed at which the direction-signed part is 0, mm/min.
        reference_feed_mm_min: f64,
        /// What both directions share beyond the calibrated curve, µm (the
        /// lag the calibration's own feeds put into its curve); key
        /// `offset_um`, default 0.
        offset_um: f64,
    },
    /// `α · (q − q_ref) / 1000 · (T − T_ref)`.
    ThermalTemperature {
        /// The drive.
        drive: Drive,
        /// α, µm per metre per kelvin.
        um_per_m_per_k: f64,
        /// T_ref, °C.
        reference_c: f64,
        /// q_ref, mm (where the growth is 0).
        position_ref_mm: f64,
        /// The temperature it reads.
        sensor: Sensor,
    },
    /// `G · (q − q_ref) / 1000 · (1 − e^(−t_on/τ))`, `t_on` the time since
    /// power-on.
    ThermalWarmup {
        /// The drive.
        drive: Drive,
        /// G, the final growth, µm per metre.
        um_per_m: f64,
        /// τ, s.
        tau_s: f64,
        /// q_ref, mm.
        position_ref_mm: f64,
    },
    /// `r · q / 1000 · t / 3600`: a growth without saturation. Read so that
    /// a file the diagnosis wrote reads, but it cannot be compensated.
    ThermalRate {
        /// The drive.
        drive: Drive,
        /// r, µm per metre per hour.
        um_per_m_per_h: f64,
        /// The last time since power-on the fit saw, s: the plan follows
        /// the rate up to it and holds the value it reached there, so that it
        /// never extrapolates a drift it did not see. `None`: the plan
        /// refuses the entry (a drift that grows without end).
        until_s: Option<f64>,
    },
    /// `A · sin(2π · q / lead + φ)` on the drive.
    Pitch {
        /// The drive.
        drive: Drive,
        /// A, µm.
        amplitude_um: f64,
        /// The screw lead, mm.
        lead_mm: f64,
        /// φ, rad.
        phase_rad: f64,
        /// Points per lead of the periodic table.
        points_per_lead: u32,
    },
    /// TX `−γ · x / 1000 · (y − y_c) · 10⁻³`.
    RackingLinear {
        /// γ, µrad per metre of X travel.
        urad_per_m: f64,
        /// y_c, mm (`None`: the machine's drive centre).
        y_c_mm: Option<f64>,
    },
    /// TX `c · η · (EXX2(x) − EXX1(x))`, `η = (y − y_c)/L`, the calibrated
    /// drive curves: a beam that does not follow the rigid interpolation.
    RackingDriveDifference {
        /// c, dimensionless.
        factor: f64,
    },
    /// TZ `−s(x) · (shape(u(y)) − shape(u(y_ref)))`, `u = (y − y0)/span`,
    /// `s(x)` from `sag_um` at x = 0 linearly to `sag_at_x_end_um` at the
    /// end of the X stroke.
    Sag {
        /// Deflection at mid-span, µm (positive: down).
        sag_um: f64,
        /// Start of the span, mm.
        y0_mm: f64,
        /// Length of the span, mm.
        span_mm: f64,
        /// Shape of the deflection.
        shape: SagShape,
        /// The saddle position at which the calibration saw it (`None`: 0
        /// error means no deflection).
        reference_y_mm: Option<f64>,
        /// The deflection at the end of the X stroke, µm (`None`: `sag_um`).
        sag_at_x_end_um: Option<f64>,
        /// How far the beam's supports at the X1 and X2 drives sink under
        /// their shares of the saddle's weight, µm at full share: TZ
        /// changes by `−S1·((1 − u)² − (1 − u_ref)²) − S2·(u² − u_ref²)`
        /// besides the shape (`[0, 0]`: rigid supports).
        supports_um: [f64; 2],
    },
    /// The calibrated angular curves times a lever the model lacks.
    Abbe {
        /// The missing lever (tool or arm offset) along X, Y, Z, mm.
        lever_mm: [f64; 3],
    },
}

impl Compensation {
    /// The contract's effect name.
    pub fn name(&self) -> &'static str {
        match self {
            Compensation::Reversal { .. } => "reversal",
            Compensation::ServoLag { .. } => "servo_lag",
            Compensation::ThermalTemperature { .. }
            | Compensation::ThermalWarmup { .. }
            | Compensation::ThermalRate { .. } => "thermal_drift",
            Compensation::Pitch { .. } => "pitch_periodic",
            Compensation::RackingLinear { .. } | Compensation::RackingDriveDifference { .. } => {
                "racking"
            }
            Compensation::Sag { .. } => "sag",
            Compensation::Abbe { .. } => "abbe",
        }
    }

    /// The form, for effects of several (`None`: the only one).
    pub fn form(&self) -> Option<&'static str> {
        match self {
            Compensation::ThermalTemperature { .. } => Some("temperature"),
            Compensation::ThermalWarmup { .. } => Some("warmup"),
            Compensation::ThermalRate { .. } => Some("rate"),
            Compensation::RackingLinear { .. } => Some("linear"),
            Compensation::RackingDriveDifference { .. } => Some("drive_difference"),
            _ => None,
        }
    }

    /// The drive it acts on, for the effects of one drive.
    pub fn drive(&self) -> Option<Drive> {
        match self {
            Compensation::Reversal { drive, .. }
            | Compensation::ServoLag { drive, .. }
            | Compensation::ThermalTemperature { drive, .. }
            | Compensation::ThermalWarmup { drive, .. }
            | Compensation::ThermalRate { drive, .. }
            | Compensation::Pitch { drive, .. } => Some(*drive),
            _ => None,
        }
    }

    /// One line for a summary: name, form, drive and parameters with their
    /// units, e.g. `servo_lag x1 um_per_m_min=5.146 reference_feed_mm_min=2000`.
    pub fn summary(&self) -> String {
        let mut s = self.name().to_string();
        if let Some(f) = self.form() {
            s.push_str(&format!(" ({f})"));
        }
        if let Some(d) = self.drive() {
            s.push(' ');
            s.push_str(drive_key(d));
        }
        if let Compensation::Abbe { lever_mm } = self {
            s.push_str(&format!(
                " lever_mm=[{}, {}, {}]",
                lever_mm[0], lever_mm[1], lever_mm[2]
            ));
        }
        for (k, v) in self.numbers() {
            s.push_str(&format!(" {k}={v}"));
        }
        s
    }

    /// Its parameters as `(key, value)` in file order (numbers only; the
    /// drive, sensor and shape are written apart).
    fn numbers(&self) -> Vec<(&'static str, f64)> {
        match *self {
            Compensation::Reversal {
                b_um, offset_um, ..
            } => {
                let mut v = vec![("b_um", b_um)];
                if offset_um != 0.0 {
                    v.push(("offset_um", offset_um));
                }
                v
            }
            Compensation::ServoLag {
                um_per_m_min,
                reference_feed_mm_min,
                offset_um,
                ..
            } => {
                let mut v = vec![
                    ("um_per_m_min", um_per_m_min),
                    ("reference_feed_mm_min", reference_feed_mm_min),
                ];
                if offset_um != 0.0 {
                    v.push(("offset_um", offset_um));
                }
                v
            }
            Compensation::ThermalTemperature {
                um_per_m_per_k,
                reference_c,
                position_ref_mm,
                ..
            } => vec![
                ("um_per_m_per_k", um_per_m_per_k),
                ("reference_c", reference_c),
                ("position_ref_mm", position_ref_mm),
            ],
            Compensation::ThermalWarmup {
                um_per_m,
                tau_s,
                position_ref_mm,
                ..
            } => vec![
                ("um_per_m", um_per_m),
                ("tau_s", tau_s),
                ("position_ref_mm", position_ref_mm),
            ],
            Compensation::ThermalRate {
                um_per_m_per_h,
                until_s,
                ..
            } => {
                let mut v = vec![("um_per_m_per_h", um_per_m_per_h)];
                if let Some(u) = until_s {
                    v.push(("until_s", u));
                }
                v
            }
            Compensation::Pitch {
                amplitude_um,
                lead_mm,
                phase_rad,
                ..
            } => vec![
                ("amplitude_um", amplitude_um),
                ("lead_mm", lead_mm),
                ("phase_rad", phase_rad),
            ],
            Compensation::RackingLinear { urad_per_m, y_c_mm } => {
                let mut v = vec![("urad_per_m", urad_per_m)];
                if let Some(y) = y_c_mm {
                    v.push(("y_c_mm", y));
                }
                v
            }
            Compensation::RackingDriveDifference { factor } => vec![("factor", factor)],
            Compensation::Sag {
                sag_um,
                y0_mm,
                span_mm,
                reference_y_mm,
                sag_at_x_end_um,
                supports_um,
                ..
            } => {
                let mut v = vec![("sag_um", sag_um), ("y0_mm", y0_mm), ("span_mm", span_mm)];
                if let Some(y) = reference_y_mm {
                    v.push(("reference_y_mm", y));
                }
                if let Some(s) = sag_at_x_end_um {
                    v.push(("sag_at_x_end_um", s));
                }
                if supports_um != [0.0, 0.0] {
                    v.push(("support_x1_um", supports_um[0]));
                    v.push(("support_x2_um", supports_um[1]));
                }
                v
            }
            Compensation::Abbe { .. } => Vec::new(),
        }
    }
}

/// The file name of a drive.
pub fn drive_key(d: Drive) -> &'static str {
    match d {
        Drive::X1 => "x1",
        Drive::X2 => "x2",
        Drive::Y => "y",
        Drive::Z => "z",
    }
}

fn drive_of_key(s: &str) -> Option<Drive> {
    Drive::ALL.into_iter().find(|d| drive_key(*d) == s)
}

/// Bounds of the numbers of the file: wide enough for any machine, narrow
/// enough that a typo (a value in nm, a lead of 0) is caught.
fn number_range(key: &str) -> (f64, f64) {
    match key {
        "b_um" | "offset_um" | "sag_um" | "sag_at_x_end_um" | "support_x1_um" | "support_x2_um"
        | "amplitude_um" => (-1e4, 1e4),
        "um_per_m_min" => (-1e3, 1e3),
        "reference_feed_mm_min" => (-1e6, 1e6),
        "um_per_m_per_k" => (-1e3, 1e3),
        "reference_c" => (-50.0, 150.0),
        "position_ref_mm" | "y_c_mm" | "y0_mm" | "reference_y_mm" => (-1e6, 1e6),
        "um_per_m" | "um_per_m_per_h" => (-1e5, 1e5),
        "tau_s" | "until_s" => (1.0, 1e7),
        "lead_mm" => (0.1, 1e4),
        "phase_rad" => (-1e3, 1e3),
        "urad_per_m" => (-1e5, 1e5),
        "factor" => (-100.0, 100.0),
        "span_mm" => (1e-3, 1e6),
        "lever_mm" => (-1e5, 1e5),
        "share_pct" | "held_out_shrink_pct" => (-1e6, 100.0),
        "min_c" | "max_c" => (-100.0, 300.0),
        _ => (f64::MIN, f64::MAX),
    }
}

/// The keys each kind and form takes: `(key, required)`, numbers unless
/// named in [`Reader::entry`].
fn keys_of(kind: &str, form: Option<&str>) -> Option<&'static [(&'static str, bool)]> {
    Some(match (kind, form) {
        ("reversal", None) => &[("drive", true), ("b_um", true), ("offset_um", false)],
        ("servo_lag", None) => &[
            ("drive", true),
            ("um_per_m_min", true),
            ("reference_feed_mm_min", true),
            ("offset_um", false),
        ],
        ("thermal_drift", Some("temperature")) => &[
            ("drive", true),
            ("um_per_m_per_k", true),
            ("reference_c", true),
            ("position_ref_mm", false),
            ("sensor", false),
        ],
        ("thermal_drift", Some("warmup")) => &[
            ("drive", true),
            ("um_per_m", true),
            ("tau_s", true),
            ("position_ref_mm", false),
        ],
        ("thermal_drift", Some("rate")) => &[
            ("drive", true),
            ("um_per_m_per_h", true),
            ("until_s", false),
        ],
        ("pitch_periodic", None) => &[
            ("drive", true),
            ("amplitude_um", true),
            ("lead_mm", true),
            ("phase_rad", true),
            ("points_per_lead", false),
        ],
        ("racking", Some("linear")) => &[("urad_per_m", true), ("y_c_mm", false)],
        ("racking", Some("drive_difference")) => &[("factor", true)],
        ("sag", None) => &[
            ("sag_um", true),
            ("y0_mm", true),
            ("span_mm", true),
            ("shape", true),
            ("reference_y_mm", false),
            ("sag_at_x_end_um", false),
            ("support_x1_um", false),
            ("support_x2_um", false),
        ],
        ("abbe", None) => &[("lever_mm", true)],
        _ => return None,
    })
}

/// The forms of the kinds that have several, the first the default.
fn forms_of(kind: &str) -> &'static [&'static str] {
    match kind {
        "thermal_drift" => &["temperature", "warmup", "rate"],
        "racking" => &["linear", "drive_difference"],
        _ => &[],
    }
}

const KINDS: [&str; 7] = [
    "reversal",
    "servo_lag",
    "thermal_drift",
    "pitch_periodic",
    "racking",
    "sag",
    "abbe",
];

const PROVENANCE_KEYS: [&str; 4] = ["share_pct", "held_out_shrink_pct", "fitted_on", "note"];

impl EffectsFile {
    /// An empty file for `machine`.
    pub fn new(machine: Option<String>) -> EffectsFile {
        EffectsFile {
            path: PathBuf::new(),
            machine,
            temperature_range_c: DEFAULT_TEMPERATURE_RANGE_C,
            entries: Vec::new(),
            comments: Vec::new(),
        }
    }

    /// Read and check the file at `path`.
    pub fn from_file(path: &Path) -> Result<EffectsFile> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        EffectsFile::from_toml_str(&text, path)
    }

    /// Parse and check TOML text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<EffectsFile> {
        let r = Reader { text, path };
        let doc = DeTable::parse(text).map_err(|e| {
            let line = e.span().map(|s| r.line_at(s.start));
            Error::input(path, line, None, e.message().to_string())
        })?;
        r.document(doc.get_ref())
    }

    /// The file as TOML: deterministic, every number round-trips.
    pub fn to_toml(&self) -> String {
        let mut s = String::new();
        s.push_str(
            "# gantrycomp effects file: unmodelled effects that `gantrycomp generate --effects`\n\
             # adds to the error model and the compensation plan. Each entry is the error the\n\
             # machine shows beyond the calibrated model (actual - commanded); units are in the\n\
             # key names. Review, edit or delete entries; `<key>_se` is a standard error.\n",
        );
        for c in &self.comments {
            let _ = writeln!(s, "# {c}");
        }
        let _ = writeln!(s, "format_version = {EFFECTS_FORMAT_VERSION}");
        if let Some(m) = &self.machine {
            let _ = writeln!(s, "machine = {}", quote(m));
        }
        if self.temperature_range_c != DEFAULT_TEMPERATURE_RANGE_C {
            let [lo, hi] = self.temperature_range_c;
            let _ = writeln!(
                s,
                "\n[temperature]\nmin_c = {}\nmax_c = {}",
                number(lo),
                number(hi)
            );
        }
        for e in &self.entries {
            s.push('\n');
            write_entry(&mut s, e);
        }
        s
    }
}

fn write_entry(s: &mut String, e: &Entry) {
    let c = &e.effect;
    let _ = writeln!(s, "[[effect]]\nkind = {}", quote(c.name()));
    if let Some(f) = c.form() {
        let _ = writeln!(s, "form = {}", quote(f));
    }
    if let Some(d) = c.drive() {
        let _ = writeln!(s, "drive = {}", quote(drive_key(d)));
    }
    for (k, v) in c.numbers() {
        let _ = writeln!(s, "{k} = {}", number(v));
    }
    match c {
        Compensation::ThermalTemperature { sensor, .. } => {
            let _ = writeln!(s, "sensor = {}", quote(sensor.key()));
        }
        Compensation::Pitch {
            points_per_lead, ..
        } => {
            let _ = writeln!(s, "points_per_lead = {points_per_lead}");
        }
        Compensation::Sag { shape, .. } => {
            let _ = writeln!(s, "shape = {}", quote(shape.key()));
        }
        Compensation::Abbe { lever_mm } => {
            let [x, y, z] = lever_mm.map(number);
            let _ = writeln!(s, "lever_mm = [{x}, {y}, {z}]");
        }
        _ => {}
    }
    let p = &e.provenance;
    for (k, v) in &p.se {
        let _ = writeln!(s, "{k}_se = {}", number(*v));
    }
    if let Some(v) = p.share_pct {
        let _ = writeln!(s, "share_pct = {}", number(v));
    }
    if let Some(v) = p.held_out_shrink_pct {
        let _ = writeln!(s, "held_out_shrink_pct = {}", number(v));
    }
    if let Some(t) = &p.fitted_on {
        let _ = writeln!(s, "fitted_on = {}", quote(t));
    }
    if let Some(t) = &p.note {
        let _ = writeln!(s, "note = {}", quote(t));
    }
}

/// A TOML float that reads back as the same f64: Rust's shortest
/// round-trip digits, with `.0` or an exponent so that TOML does not read
/// an integer.
fn number(v: f64) -> String {
    let a = v.abs();
    let t = if a != 0.0 && !(1e-5..1e16).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    };
    if t.contains(['.', 'e']) {
        t
    } else {
        format!("{t}.0")
    }
}

/// A TOML basic string.
fn quote(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for ch in s.chars() {
        match ch {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            c if (c as u32) < 0x20 || c == '\u{7f}' => {
                let _ = write!(q, "\\u{:04X}", c as u32);
            }
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// Reads the parsed document, with the text for line numbers.
struct Reader<'a> {
    text: &'a str,
    path: &'a Path,
}

type Table<'i> = DeTable<'i>;
type Value<'i> = Spanned<DeValue<'i>>;

impl Reader<'_> {
    fn line_at(&self, offset: usize) -> u64 {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count() as u64
            + 1
    }

    fn err(&self, offset: usize, key: &str, message: impl Into<String>) -> Error {
        Error::input(self.path, Some(self.line_at(offset)), Some(key), message)
    }

    fn document(&self, doc: &Table<'_>) -> Result<EffectsFile> {
        let mut file = EffectsFile::new(None);
        file.path = self.path.to_path_buf();
        let mut version = None;
        for (k, v) in doc.iter() {
            let key = k.get_ref().as_ref();
            match key {
                "format_version" => version = Some((self.integer(v, key)?, v.span().start)),
                "machine" => file.machine = Some(self.string(v, key)?.to_string()),
                "temperature" => file.temperature_range_c = self.temperature(v)?,
                "effect" => {
                    let DeValue::Array(items) = v.get_ref() else {
                        return Err(self.err(
                            v.span().start,
                            "effect",
                            "must be an array of tables: write each effect under `[[effect]]`",
                        ));
                    };
                    for item in items.iter() {
                        file.entries.push(self.entry(item)?);
                    }
                }
                other => {
                    return Err(self.err(
                        k.span().start,
                        other,
                        format!(
                            "unknown key `{other}` (the file takes format_version, machine, \
                             [temperature] and [[effect]] entries)"
                        ),
                    ))
                }
            }
        }
        match version {
            Some((v, _)) if v == i64::from(EFFECTS_FORMAT_VERSION) => {}
            Some((v, at)) => {
                return Err(self.err(
                    at,
                    "format_version",
                    format!(
                        "this gantrycomp reads effects files of format_version \
                         {EFFECTS_FORMAT_VERSION}, not {v}"
                    ),
                ))
            }
            None => {
                return Err(Error::input(
                    self.path,
                    Some(1),
                    Some("format_version"),
                    format!(
                        "missing `format_version = {EFFECTS_FORMAT_VERSION}` (is this an \
                         effects file?)"
                    ),
                ))
            }
        }
        Ok(file)
    }

    fn temperature(&self, v: &Value<'_>) -> Result<[f64; 2]> {
        let DeValue::Table(t) = v.get_ref() else {
            return Err(self.err(v.span().start, "temperature", "must be a table"));
        };
        let mut range = DEFAULT_TEMPERATURE_RANGE_C;
        for (k, v) in t.iter() {
            let key = k.get_ref().as_ref();
            let slot = match key {
                "min_c" => 0,
                "max_c" => 1,
                other => {
                    return Err(self.err(
                        k.span().start,
                        &format!("temperature.{other}"),
                        format!("unknown key `{other}` (min_c, max_c)"),
                    ))
                }
            };
            range[slot] = self.number(v, key)?;
        }
        if range[0] >= range[1] {
            return Err(self.err(
                v.span().start,
                "temperature",
                format!("min_c ({}) must be below max_c ({})", range[0], range[1]),
            ));
        }
        Ok(range)
    }

    fn entry(&self, item: &Value<'_>) -> Result<Entry> {
        let at = item.span().start;
        let DeValue::Table(t) = item.get_ref() else {
            return Err(self.err(at, "effect", "each effect must be a table"));
        };
        let get = |key: &str| t.get(key);
        let kind = match get("kind") {
            Some(v) => self.string(v, "kind")?,
            None => return Err(self.err(at, "kind", "an effect needs `kind`")),
        };
        if !KINDS.contains(&kind) {
            let v = get("kind").map_or(at, |v| v.span().start);
            return Err(self.err(
                v,
                "kind",
                format!("unknown effect `{kind}` (one of {})", KINDS.join(", ")),
            ));
        }
        let forms = forms_of(kind);
        let form = match get("form") {
            Some(v) => {
                let f = self.string(v, "form")?;
                if !forms.contains(&f) {
                    return Err(self.err(
                        v.span().start,
                        "form",
                        if forms.is_empty() {
                            format!("{kind} has one form: remove `form`")
                        } else {
                            format!("unknown form `{f}` of {kind} (one of {})", forms.join(", "))
                        },
                    ));
                }
                Some(f)
            }
            None if kind == "thermal_drift" => {
                return Err(self.err(
                    at,
                    "form",
                    "thermal_drift needs `form` (temperature, warmup or rate)",
                ))
            }
            None => forms.first().copied(),
        };
        let Some(spec) = keys_of(kind, form) else {
            return Err(self.err(at, "form", format!("{kind} has no form {form:?}")));
        };
        let mut provenance = Provenance::default();
        for (k, v) in t.iter() {
            let key = k.get_ref().as_ref();
            let known = key == "kind"
                || key == "form"
                || spec.iter().any(|(s, _)| *s == key)
                || PROVENANCE_KEYS.contains(&key);
            if let Some(base) = key.strip_suffix("_se") {
                if spec.iter().any(|(s, _)| *s == base) {
                    let se = self.number(v, key)?;
                    if se < 0.0 {
                        return Err(self.err(v.span().start, key, "a standard error is ≥ 0"));
                    }
                    provenance.se.insert(base.to_string(), se);
                    continue;
                }
            }
            if !known {
                let takes: Vec<&str> = spec.iter().map(|(s, _)| *s).collect();
                return Err(self.err(
                    k.span().start,
                    key,
                    format!(
                        "unknown key `{key}` for {kind}{} (it takes {}, a `<key>_se` of each, \
                         and {})",
                        form.map(|f| format!(" ({f})")).unwrap_or_default(),
                        takes.join(", "),
                        PROVENANCE_KEYS.join(", ")
                    ),
                ));
            }
            match key {
                "share_pct" => provenance.share_pct = Some(self.number(v, key)?),
                "held_out_shrink_pct" => {
                    provenance.held_out_shrink_pct = Some(self.number(v, key)?)
                }
                "fitted_on" => provenance.fitted_on = Some(self.string(v, key)?.to_string()),
                "note" => provenance.note = Some(self.string(v, key)?.to_string()),
                _ => {}
            }
        }
        for (key, required) in spec {
            if *required && get(key).is_none() {
                return Err(self.err(
                    at,
                    key,
                    format!(
                        "{kind}{} needs `{key}`",
                        form.map(|f| format!(" ({f})")).unwrap_or_default()
                    ),
                ));
            }
        }
        let effect = self.compensation(kind, form, t, at)?;
        Ok(Entry {
            effect,
            provenance,
            line: Some(self.line_at(at)),
        })
    }

    /// The effect of a table whose keys are known to be those of its kind.
    fn compensation(
        &self,
        kind: &str,
        form: Option<&str>,
        t: &Table<'_>,
        at: usize,
    ) -> Result<Compensation> {
        let num = |key: &str| -> Result<f64> {
            match t.get(key) {
                Some(v) => self.number(v, key),
                None => Err(self.err(at, key, format!("needs `{key}`"))),
            }
        };
        let opt = |key: &str| -> Result<Option<f64>> {
            t.get(key).map(|v| self.number(v, key)).transpose()
        };
        let drive = || -> Result<Drive> {
            let v = t
                .get("drive")
                .ok_or_else(|| self.err(at, "drive", "needs `drive`"))?;
            let s = self.string(v, "drive")?;
            drive_of_key(s).ok_or_else(|| {
                self.err(
                    v.span().start,
                    "drive",
                    format!("unknown drive `{s}` (x1, x2, y or z)"),
                )
            })
        };
        Ok(match (kind, form) {
            ("reversal", _) => Compensation::Reversal {
                drive: drive()?,
                b_um: num("b_um")?,
                offset_um: opt("offset_um")?.unwrap_or(0.0),
            },
            ("servo_lag", _) => Compensation::ServoLag {
                drive: drive()?,
                um_per_m_min: num("um_per_m_min")?,
                reference_feed_mm_min: num("reference_feed_mm_min")?,
                offset_um: opt("offset_um")?.unwrap_or(0.0),
            },
            ("thermal_drift", Some("temperature")) => Compensation::ThermalTemperature {
                drive: drive()?,
                um_per_m_per_k: num("um_per_m_per_k")?,
                reference_c: num("reference_c")?,
                position_ref_mm: opt("position_ref_mm")?.unwrap_or(0.0),
                sensor: self.sensor(t.get("sensor"))?,
            },
            ("thermal_drift", Some("warmup")) => Compensation::ThermalWarmup {
                drive: drive()?,
                um_per_m: num("um_per_m")?,
                tau_s: num("tau_s")?,
                position_ref_mm: opt("position_ref_mm")?.unwrap_or(0.0),
            },
            ("thermal_drift", _) => Compensation::ThermalRate {
                drive: drive()?,
                um_per_m_per_h: num("um_per_m_per_h")?,
                until_s: opt("until_s")?,
            },
            ("pitch_periodic", _) => Compensation::Pitch {
                drive: drive()?,
                amplitude_um: num("amplitude_um")?,
                lead_mm: num("lead_mm")?,
                phase_rad: num("phase_rad")?,
                points_per_lead: match t.get("points_per_lead") {
                    Some(v) => {
                        let n = self.integer(v, "points_per_lead")?;
                        if !(4..=256).contains(&n) {
                            return Err(self.err(
                                v.span().start,
                                "points_per_lead",
                                format!("must be 4 … 256 (got {n})"),
                            ));
                        }
                        n as u32
                    }
                    None => DEFAULT_POINTS_PER_LEAD,
                },
            },
            ("racking", Some("drive_difference")) => Compensation::RackingDriveDifference {
                factor: num("factor")?,
            },
            ("racking", _) => Compensation::RackingLinear {
                urad_per_m: num("urad_per_m")?,
                y_c_mm: opt("y_c_mm")?,
            },
            ("sag", _) => {
                let v = t
                    .get("shape")
                    .ok_or_else(|| self.err(at, "shape", "needs `shape`"))?;
                let name = self.string(v, "shape")?;
                let shape = SagShape::from_key(name).ok_or_else(|| {
                    self.err(
                        v.span().start,
                        "shape",
                        format!(
                            "unknown sag shape `{name}` (one of {})",
                            SagShape::ALL
                                .iter()
                                .map(|s| s.key())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
                Compensation::Sag {
                    sag_um: num("sag_um")?,
                    y0_mm: num("y0_mm")?,
                    span_mm: num("span_mm")?,
                    shape,
                    reference_y_mm: opt("reference_y_mm")?,
                    sag_at_x_end_um: opt("sag_at_x_end_um")?,
                    supports_um: [
                        opt("support_x1_um")?.unwrap_or(0.0),
                        opt("support_x2_um")?.unwrap_or(0.0),
                    ],
                }
            }
            _ => {
                let v = t
                    .get("lever_mm")
                    .ok_or_else(|| self.err(at, "lever_mm", "needs `lever_mm`"))?;
                Compensation::Abbe {
                    lever_mm: self.vec3(v, "lever_mm")?,
                }
            }
        })
    }

    fn sensor(&self, v: Option<&Value<'_>>) -> Result<Sensor> {
        let Some(v) = v else {
            return Ok(Sensor::Machine);
        };
        let s = self.string(v, "sensor")?;
        if s == "machine" {
            return Ok(Sensor::Machine);
        }
        drive_of_key(s).map(Sensor::Drive).ok_or_else(|| {
            self.err(
                v.span().start,
                "sensor",
                format!("unknown sensor `{s}` (machine, x1, x2, y or z)"),
            )
        })
    }

    fn string<'v>(&self, v: &'v Value<'_>, key: &str) -> Result<&'v str> {
        v.get_ref()
            .as_str()
            .ok_or_else(|| self.err(v.span().start, key, "must be a text in quotes"))
    }

    fn integer(&self, v: &Value<'_>, key: &str) -> Result<i64> {
        let bad = || self.err(v.span().start, key, "must be a whole number");
        let DeValue::Integer(i) = v.get_ref() else {
            return Err(bad());
        };
        i64::from_str_radix(&i.as_str().replace('_', ""), i.radix()).map_err(|_| bad())
    }

    /// A finite number (integer or float) within the key's range.
    fn number(&self, v: &Value<'_>, key: &str) -> Result<f64> {
        let at = v.span().start;
        let x = match v.get_ref() {
            DeValue::Float(f) => f.as_str().replace('_', "").parse::<f64>().ok(),
            DeValue::Integer(i) => i64::from_str_radix(&i.as_str().replace('_', ""), i.radix())
                .ok()
                .map(|i| i as f64),
            _ => None,
        };
        let Some(x) = x.filter(|x| x.is_finite()) else {
            return Err(self.err(at, key, "must be a finite number"));
        };
        let (lo, hi) = number_range(key);
        if !(lo..=hi).contains(&x) {
            return Err(self.err(at, key, format!("must be between {lo} and {hi} (got {x})")));
        }
        Ok(x)
    }

    fn vec3(&self, v: &Value<'_>, key: &str) -> Result<[f64; 3]> {
        let bad = || self.err(v.span().start, key, "must be three numbers [x, y, z] in mm");
        let DeValue::Array(a) = v.get_ref() else {
            return Err(bad());
        };
        let items: Vec<&Value<'_>> = a.iter().collect();
        if items.len() != 3 {
            return Err(bad());
        }
        let mut out = [0.0; 3];
        for (o, item) in out.iter_mut().zip(items) {
            *o = self.number(item, key)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<EffectsFile> {
        EffectsFile::from_toml_str(text, Path::new("e.toml"))
    }

    fn every_kind() -> EffectsFile {
        let mut f = EffectsFile::new(Some("paper-machine".into()));
        f.temperature_range_c = [5.0, 45.5];
        f.comments.push("thermal_drift (rate form) left out".into());
        let effects = [
            Compensation::Reversal {
                drive: Drive::Y,
                b_um: -3.25,
                offset_um: 0.4,
            },
            Compensation::ServoLag {
                drive: Drive::X1,
                um_per_m_min: 5.1457142857146625,
                reference_feed_mm_min: 2000.0,
                offset_um: 0.0,
            },
            Compensation::ThermalTemperature {
                drive: Drive::X2,
                um_per_m_per_k: 11.5,
                reference_c: 20.25,
                position_ref_mm: 0.0,
                sensor: Sensor::Drive(Drive::X2),
            },
            Compensation::ThermalWarmup {
                drive: Drive::X1,
                um_per_m: 6.0,
                tau_s: 5400.0,
                position_ref_mm: 100.0,
            },
            Compensation::ThermalRate {
                drive: Drive::Z,
                um_per_m_per_h: 1e-7,
                until_s: Some(7200.0),
            },
            Compensation::Pitch {
                drive: Drive::X1,
                amplitude_um: 1.5,
                lead_mm: 16.0,
                phase_rad: -0.1,
                points_per_lead: 12,
            },
            Compensation::RackingLinear {
                urad_per_m: 3.0,
                y_c_mm: None,
            },
            Compensation::RackingDriveDifference { factor: 0.3 },
            Compensation::Sag {
                sag_um: 12.4,
                y0_mm: -100.0,
                span_mm: 1200.0,
                shape: SagShape::PointLoad,
                reference_y_mm: Some(500.0),
                sag_at_x_end_um: Some(14.0),
                supports_um: [1.5, -0.75],
            },
            Compensation::Abbe {
                lever_mm: [0.0, 359.0, -200.0],
            },
        ];
        for (i, effect) in effects.into_iter().enumerate() {
            let mut provenance = Provenance::default();
            if i == 1 {
                provenance.se.insert("um_per_m_min".into(), 0.05);
                provenance.share_pct = Some(80.2);
                provenance.held_out_shrink_pct = Some(72.2);
                provenance.fitted_on = Some("v.csv: 8 runs \"quoted\"".into());
                provenance.note = Some("a\\b".into());
            }
            f.entries.push(Entry {
                effect,
                provenance,
                line: None,
            });
        }
        f
    }

    #[test]
    fn every_kind_round_trips_exactly() {
        let f = every_kind();
        let text = f.to_toml();
        let back = parse(&text).unwrap();
        assert_eq!(back.machine, f.machine);
        assert_eq!(back.temperature_range_c, f.temperature_range_c);
        assert_eq!(back.entries.len(), f.entries.len());
        for (a, b) in back.entries.iter().zip(&f.entries) {
            assert_eq!(a.effect, b.effect);
            assert_eq!(a.provenance, b.provenance);
            assert!(a.line.is_some());
        }
        // Written again, the same bytes (comments are not read back).
        let mut again = back.clone();
        again.comments = f.comments.clone();
        assert_eq!(again.to_toml(), text);
    }

    #[test]
    fn numbers_round_trip_and_read_as_floats() {
        for v in [
            0.0,
            -0.0,
            1.0,
            2000.0,
            5.1457142857146625,
            1e-7,
            3e20,
            -1.5e-12,
        ] {
            let s = number(v);
            let t: toml::Table = toml::from_str(&format!("v = {s}")).unwrap();
            assert_eq!(t["v"].as_float(), Some(v), "{s}");
        }
    }

    #[test]
    fn errors_name_line_and_key() {
        let cases = [
            // (text, line, what the message says)
            ("format_version = 2\n", 1, "format_version 1, not 2"),
            ("machine = \"m\"\n", 1, "missing `format_version"),
            ("format_version = 1\ncolour = 3\n", 2, "unknown key `colour`"),
            (
                "format_version = 1\n[[effect]]\nkind = \"warp\"\n",
                3,
                "unknown effect `warp`",
            ),
            (
                "format_version = 1\n\n[[effect]]\nkind = \"reversal\"\ndrive = \"x3\"\nb_um = 2.0\n",
                5,
                "unknown drive `x3`",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"reversal\"\ndrive = \"x1\"\n",
                2,
                "reversal needs `b_um`",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"reversal\"\ndrive = \"x1\"\nb_um = 2.0\nbeta = 1.0\n",
                6,
                "unknown key `beta` for reversal",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"pitch_periodic\"\ndrive = \"x1\"\n\
                 amplitude_um = 1.0\nlead_mm = 0.0\nphase_rad = 0.0\n",
                6,
                "lead_mm",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"thermal_drift\"\ndrive = \"x1\"\n",
                2,
                "needs `form`",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"servo_lag\"\ndrive = \"x1\"\n\
                 um_per_m_min = nan\nreference_feed_mm_min = 2000.0\n",
                5,
                "finite number",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"sag\"\nsag_um = 1.0\ny0_mm = 0.0\n\
                 span_mm = 100.0\nshape = \"banana\"\n",
                7,
                "unknown sag shape `banana`",
            ),
            (
                "format_version = 1\n[[effect]]\nkind = \"abbe\"\nlever_mm = [1.0, 2.0]\n",
                4,
                "three numbers",
            ),
            (
                "format_version = 1\n[temperature]\nmin_c = 50.0\nmax_c = 10.0\n",
                2,
                "must be below max_c",
            ),
            ("format_version = 1\n[[effect]\n", 2, ""),
        ];
        for (text, line, what) in cases {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(&format!("e.toml:{line}")), "{text:?}: {e}");
            assert!(e.contains(what), "{text:?}: {e}");
        }
    }

    #[test]
    fn defaults_fill_the_optional_keys() {
        let f = parse(
            "format_version = 1\n[[effect]]\nkind = \"thermal_drift\"\nform = \"temperature\"\n\
             drive = \"x1\"\num_per_m_per_k = 11.0\nreference_c = 20\n[[effect]]\n\
             kind = \"pitch_periodic\"\ndrive = \"y\"\namplitude_um = 1\nlead_mm = 10\n\
             phase_rad = 0\n[[effect]]\nkind = \"racking\"\nurad_per_m = 2.0\n",
        )
        .unwrap();
        assert_eq!(f.temperature_range_c, DEFAULT_TEMPERATURE_RANGE_C);
        assert_eq!(
            f.entries[0].effect,
            Compensation::ThermalTemperature {
                drive: Drive::X1,
                um_per_m_per_k: 11.0,
                reference_c: 20.0,
                position_ref_mm: 0.0,
                sensor: Sensor::Machine,
            }
        );
        assert_eq!(f.entries[0].line, Some(2));
        assert!(matches!(
            f.entries[1].effect,
            Compensation::Pitch {
                points_per_lead: DEFAULT_POINTS_PER_LEAD,
                ..
            }
        ));
        assert_eq!(
            f.entries[2].effect,
            Compensation::RackingLinear {
                urad_per_m: 2.0,
                y_c_mm: None
            }
        );
        assert_eq!(f.entries[2].line, Some(14));
    }
}
