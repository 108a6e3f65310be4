//! An independent truth for the diagnosis and compensation tests.
//!
//! Simulates measurement campaigns of a dual-drive gantry the way a metrology
//! engineer takes them, and writes them in the project's contract formats
//! (measurement CSV, machine TOML) with the expected diagnosis and the true
//! parameters of every effect. It shares no code with `gantrycomp`: its own
//! PRNG, its own spline, error curves that are not polynomials, and
//! unmodelled effects written from their physics. Each case's machine can
//! also be driven by drive commands ([`machine::TruthMachine`]) at held-out
//! states, so that a compensation plan's commands (`gantrycomp eval` output)
//! can be scored by the tool-centre error they leave.
//!
//! Conventions (the data contract): error = actual − commanded position;
//! positions mm, linear errors µm, angular errors µrad, feeds mm/min, time s,
//! temperature °C. Tool-centre runs follow the contract's first-order
//! relations from the truth curves, plus the effects.
//!
//! The calibration and the real campaign are two campaigns, each with its own
//! clock from 0 s: the calibration is taken on a machine at its reference
//! state; the real campaign starts with the machine at that state and (in the
//! thermal cases) warms during it.

pub mod build;
pub mod effect;
pub mod expect;
pub mod held_out;
pub mod machine;
pub mod plan;
pub mod rng;
pub mod spline;
pub mod truth;

pub use expect::{expect_json, EffectTruth};
pub use machine::{State, TruthMachine};
pub use truth::Geometry;

use effect::Point;

/// One simulated case: inputs of `gantrycomp diagnose`, what it should say,
/// the machine itself and its held-out states.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// `<kind>-<NN>` (varied geometry) or `wide-<kind>-<NN>`, unique and
    /// stable for a kind, geometry, index and seed.
    pub name: String,
    /// The case kind (one of [`all_kinds`]).
    pub kind: &'static str,
    /// The machine family.
    pub geometry: Geometry,
    /// Index of the case within its kind.
    pub index: usize,
    /// Suite seed.
    pub seed: u64,
    /// Machine configuration in the project's TOML keys.
    pub machine_toml: String,
    /// The calibration campaign (what the simulation is built from).
    pub calibration_csv: String,
    /// The real campaign (what the machine did under other conditions).
    pub measured_csv: String,
    /// The expected top cause.
    pub expect: Expect,
    /// The truth of every effect, largest contribution first (empty for
    /// controls; a foreign change is listed as `unexplained`).
    pub effects: Vec<EffectTruth>,
    /// The truth in words: effect parameters with units, noise, size ratio.
    pub notes: String,
    /// Measurement noise of the linear components (standard deviation), µm.
    pub noise_um: f64,
    /// Measurement noise of the angular components, µrad.
    pub noise_urad: f64,
    /// Passes over every calibration condition (1 or 2).
    pub calibration_passes: usize,
    /// The [`Options::effect_scale`] the case was built with.
    pub effect_scale: f64,
    /// Whether the effects are in the files and the machine
    /// ([`Options::effect`]).
    pub effect_applied: bool,
    /// The machine as it really is (with the effects that [`Options`] let
    /// into the files).
    pub machine: TruthMachine,
    /// Machine states no campaign run had (`held_out.csv`).
    pub held_out: Vec<State>,
    /// `held_out.csv`: the states in the columns `gantrycomp eval
    /// --positions` reads.
    pub held_out_csv: String,
    /// `held_out_truth.csv`: the states with the uncompensated tool-centre
    /// error and the drive errors.
    pub held_out_truth_csv: String,
    /// The real campaign's points (noise-free conditions, in file order).
    pub real_points: Vec<Point>,
}

impl Campaign {
    /// Tool-centre errors (TX, TY, TZ, µm) of this case's machine at its
    /// held-out states when a plan commands the drives as `eval_csv` says
    /// (the output of `gantrycomp eval --plan P --positions held_out.csv`).
    pub fn compensated_um(&self, eval_csv: &str) -> Result<Vec<[f64; 3]>, String> {
        held_out::compensated_um(&self.machine, &self.held_out, eval_csv)
    }

    /// Tool-centre errors (µm) at the held-out states without compensation.
    pub fn uncompensated_um(&self) -> Vec<[f64; 3]> {
        self.held_out
            .iter()
            .map(|s| self.machine.uncompensated_um(s))
            .collect()
    }
}

/// The expected top cause.
#[derive(Debug, Clone, PartialEq)]
pub enum Expect {
    /// Control: nothing beyond the truth curves' lack of fit and noise.
    None,
    /// An effect outside the library (a step, a datum change).
    Unexplained,
    /// A library effect (of a pair: the larger).
    Effect {
        /// Contract effect name.
        effect: &'static str,
        /// Components where it shows (contract names, contract order).
        components: Vec<String>,
        /// Pitch only: the true screw lead, mm.
        period_mm: Option<f64>,
    },
}

impl Expect {
    /// The contract `effect` value the diagnosis should put first.
    pub fn effect_name(&self) -> &'static str {
        match self {
            Expect::None => "none",
            Expect::Unexplained => "unexplained",
            Expect::Effect { effect, .. } => effect,
        }
    }
}

/// The case kinds of the first suite, in suite order ([`suite`]).
pub const KINDS: [&str; 12] = [
    "control",
    "reversal",
    "servo_lag",
    "thermal_temp",
    "thermal_time",
    "pitch_fine",
    "pitch_sparse",
    "racking",
    "sag",
    "abbe",
    "foreign_step",
    "foreign_datum",
];

/// Every single-effect kind: the first suite's and the racking of a
/// non-rigid beam, the skewed sag.
pub const SINGLE_KINDS: [&str; 14] = [
    "control",
    "reversal",
    "servo_lag",
    "thermal_temp",
    "thermal_time",
    "pitch_fine",
    "pitch_sparse",
    "racking",
    "racking_beam",
    "sag",
    "sag_skew",
    "abbe",
    "foreign_step",
    "foreign_datum",
];

/// The effects pairs are made of (`pitch`: fine-stepped; `racking` and
/// `sag`: either form, drawn per case).
pub const PAIR_MEMBERS: [&str; 8] = [
    "reversal",
    "servo_lag",
    "thermal_temp",
    "thermal_time",
    "pitch",
    "racking",
    "sag",
    "abbe",
];

/// Every pair of [`PAIR_MEMBERS`] (the two thermal forms are one effect and
/// never paired), `a+b` in member order.
pub const PAIR_KINDS: [&str; 27] = [
    "reversal+servo_lag",
    "reversal+thermal_temp",
    "reversal+thermal_time",
    "reversal+pitch",
    "reversal+racking",
    "reversal+sag",
    "reversal+abbe",
    "servo_lag+thermal_temp",
    "servo_lag+thermal_time",
    "servo_lag+pitch",
    "servo_lag+racking",
    "servo_lag+sag",
    "servo_lag+abbe",
    "thermal_temp+pitch",
    "thermal_temp+racking",
    "thermal_temp+sag",
    "thermal_temp+abbe",
    "thermal_time+pitch",
    "thermal_time+racking",
    "thermal_time+sag",
    "thermal_time+abbe",
    "pitch+racking",
    "pitch+sag",
    "pitch+abbe",
    "racking+sag",
    "racking+abbe",
    "sag+abbe",
];

/// The case kinds of the first suite, for per-kind rates.
pub fn kinds() -> &'static [&'static str] {
    &KINDS
}

/// Every kind: single kinds, then pairs.
pub fn all_kinds() -> Vec<&'static str> {
    SINGLE_KINDS.iter().chain(&PAIR_KINDS).copied().collect()
}

/// The static name of a kind, if it is one.
pub fn kind_name(kind: &str) -> Option<&'static str> {
    SINGLE_KINDS
        .iter()
        .chain(&PAIR_KINDS)
        .copied()
        .find(|k| *k == kind)
}

/// Switches for checks; turning one off changes nothing else in the case
/// (every random draw is still made).
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Add measurement noise.
    pub noise: bool,
    /// Add the case's effects (to the files and to the machine).
    pub effect: bool,
    /// With `effect`: add only this one of [`Campaign::effects`] (by index,
    /// largest first).
    pub only_effect: Option<usize>,
    /// Every effect multiplied by this after its sizing (1: the sizes of
    /// the case kinds, 3–10 × noise for a single effect; the loop's
    /// realistic sizes take more). Positive and finite.
    pub effect_scale: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            noise: true,
            effect: true,
            only_effect: None,
            effect_scale: 1.0,
        }
    }
}

/// Which case to build.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaseSpec {
    /// A kind from [`all_kinds`].
    pub kind: String,
    /// Index within the kind.
    pub index: usize,
    /// Suite seed.
    pub seed: u64,
    /// Machine family.
    pub geometry: Geometry,
}

/// One case. Panics on a kind not in [`all_kinds`] (see [`kind_name`]).
pub fn case(spec: &CaseSpec, opts: Options) -> Campaign {
    build::build(spec, opts)
}

/// One case of `kind` on the varied geometry.
pub fn campaign(kind: &str, index: usize, seed: u64, opts: Options) -> Campaign {
    case(
        &CaseSpec {
            kind: kind.to_string(),
            index,
            seed,
            geometry: Geometry::Varied,
        },
        opts,
    )
}

/// `cases_per_kind` cases of every kind of the first suite ([`KINDS`], varied
/// geometry); deterministic in `seed`, the same cases as before the suite
/// grew.
pub fn suite(cases_per_kind: usize, seed: u64) -> Vec<Campaign> {
    KINDS
        .iter()
        .flat_map(|k| (0..cases_per_kind).map(move |i| campaign(k, i, seed, Options::default())))
        .collect()
}

/// The cases of the whole suite, per geometry: `singles` cases of every
/// single kind, `pairs` of every pair kind.
pub fn suite_specs(
    singles: usize,
    pairs: usize,
    seed: u64,
    geometries: &[Geometry],
) -> Vec<CaseSpec> {
    let mut out = Vec::new();
    for g in geometries {
        for (kinds, n) in [(&SINGLE_KINDS[..], singles), (&PAIR_KINDS[..], pairs)] {
            for k in kinds {
                for index in 0..n {
                    out.push(CaseSpec {
                        kind: k.to_string(),
                        index,
                        seed,
                        geometry: *g,
                    });
                }
            }
        }
    }
    out
}

/// The files of a written case.
pub const CASE_FILES: [&str; 6] = [
    "machine.toml",
    "calibration.csv",
    "measured.csv",
    "expect.json",
    "held_out.csv",
    "held_out_truth.csv",
];

/// Write a case as `<dir>/<name>/` with the files of [`CASE_FILES`].
pub fn write_case(dir: &std::path::Path, c: &Campaign) -> std::io::Result<()> {
    let d = dir.join(&c.name);
    std::fs::create_dir_all(&d)?;
    std::fs::write(d.join("machine.toml"), &c.machine_toml)?;
    std::fs::write(d.join("calibration.csv"), &c.calibration_csv)?;
    std::fs::write(d.join("measured.csv"), &c.measured_csv)?;
    std::fs::write(d.join("expect.json"), expect_json(c))?;
    std::fs::write(d.join("held_out.csv"), &c.held_out_csv)?;
    std::fs::write(d.join("held_out_truth.csv"), &c.held_out_truth_csv)?;
    Ok(())
}
