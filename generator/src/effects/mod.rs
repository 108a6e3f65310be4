//! The library of physical effects that a static geometric model leaves
//! out, one typed definition per effect.
//!
//! Each effect is one file of this folder and one line of the registry
//! below. A file holds
//!
//! * the effect's parameters and its **forward model** ([`Forward`]): the
//!   extra drive and tool-centre error it adds at a machine state — the
//!   simulator's truth machine adds these to the fitted model;
//! * its **definition** ([`Definition`]): name, what it is, where it shows,
//!   its fitted parameters with units, the remedy, the **features** by which
//!   the diagnosis fits it to a sim-to-real gap (a small linear model, with
//!   any non-linear parameter such as a screw lead chosen by the
//!   diagnosis's own score), and the factor its plot shows the gap against.
//!
//! The layer depends only on the vocabulary (components, machine) and the
//! error model; the diagnosis, the simulator and the report depend on it.
//! All quantities are in the project's units (µm, µrad, mm, mm/min, s, °C).

pub mod abbe;
pub mod file;
pub mod pitch;
pub(crate) mod quick;
pub mod racking;
pub mod reversal;
pub mod sag;
pub mod servo_lag;
pub mod thermal;

use crate::core::components::{Axis, Component, Kind};
use crate::core::machine::Machine;
use std::collections::BTreeMap;
use std::fmt::Write as _;

pub use abbe::Abbe;
pub use pitch::PitchPeriodic;
pub use racking::Racking;
pub use reversal::Reversal;
pub use sag::{Sag, SagShape};
pub use servo_lag::ServoLag;
pub use thermal::{ThermalDrift, ThermalExpansion, ThermalWarmup};

/// A drive of the gantry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Drive {
    /// X drive at y = y_c − L/2.
    X1,
    /// X drive at y = y_c + L/2.
    X2,
    /// Y (saddle).
    Y,
    /// Z (ram).
    Z,
}

impl Drive {
    /// The drive whose positioning `c` is (`EXX1` → X1, …), if any.
    pub fn of_component(c: Component) -> Option<Drive> {
        Drive::ALL.into_iter().find(|d| d.component() == c)
    }
    /// All drives, in slave order.
    pub const ALL: [Drive; 4] = [Drive::X1, Drive::X2, Drive::Y, Drive::Z];
    /// Slave index.
    pub fn index(self) -> usize {
        self as usize
    }
    /// Master axis index (X, Y, Z).
    pub fn axis(self) -> usize {
        match self {
            Drive::X1 | Drive::X2 => 0,
            Drive::Y => 1,
            Drive::Z => 2,
        }
    }
    /// The positioning component of the drive.
    pub fn component(self) -> Component {
        [
            Component::EXX1,
            Component::EXX2,
            Component::EYY,
            Component::EZZ,
        ][self.index()]
    }
}

/// The state the effects depend on at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Carriage positions X, Y, Z, mm.
    pub pos_mm: [f64; 3],
    /// Direction of the last motion of each axis: +1 or −1.
    pub dir: [f64; 3],
    /// Feed of the current or last move of each axis, mm/min.
    pub feed_mm_min: [f64; 3],
    /// Time since the start of the campaign, s.
    pub time_s: f64,
    /// Machine temperature, °C (`None`: not known; temperature-driven
    /// effects then add nothing).
    pub temp_c: Option<f64>,
}

/// The forward model of one effect with its parameters: what it adds to
/// the static model at a machine state.
pub trait Forward {
    /// Extra positioning error of each drive (µm, slave order; the carriage
    /// goes this much further than the motor says).
    fn drive_error_um(&self, _s: &State) -> [f64; 4] {
        [0.0; 4]
    }
    /// Extra tool-centre error that is not a drive's own positioning (µm).
    fn tool_error_um(&self, _s: &State) -> [f64; 3] {
        [0.0; 3]
    }
}

/// One measured point as the effects see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obs {
    /// What was measured.
    pub component: Component,
    /// The axis that moved in the run (`None`: a space-diagonal run).
    pub axis: Option<Axis>,
    /// Direction of travel, +1 or −1.
    pub dir: f64,
    /// Feed of the run, mm/min.
    pub feed_mm_min: f64,
    /// Time since the start of the campaign, s.
    pub time_s: f64,
    /// Machine temperature, °C, if measured.
    pub temp_c: Option<f64>,
    /// Commanded position, mm.
    pub pos_mm: [f64; 3],
    /// Index of the run in [`Context::runs`].
    pub run: usize,
}

impl Obs {
    /// Position of the axis that moved (the component's own axis for a
    /// component of one axis), mm.
    pub fn own_pos_mm(&self) -> f64 {
        match (self.component.moving_axis(), self.axis) {
            (Some(a), _) | (None, Some(a)) => self.pos_mm[a.index()],
            (None, None) => self.pos_mm[0],
        }
    }
}

/// One run (pass) of the measured data.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// Its id in the file.
    pub id: String,
    /// Component measured.
    pub component: Component,
    /// Axis that moved (`None`: space diagonal).
    pub axis: Option<Axis>,
    /// Largest spacing of consecutive targets along the moving axis, mm
    /// (`None` with fewer than 3 targets): the run resolves a period of
    /// more than twice this.
    pub step_mm: Option<f64>,
    /// Points in the run.
    pub points: usize,
}

/// What the calibration says about one model component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourceCal {
    /// Mean feed of its calibration values, mm/min.
    pub feed_mm_min: f64,
    /// Mean direction of travel of its calibration values (+1: forward
    /// only, 0: as many each way).
    pub mean_dir: f64,
    /// Mean of direction × feed over its calibration values, mm/min.
    pub mean_dir_feed_mm_min: f64,
    /// Mean position of its calibration values, mm.
    pub pos_mm: [f64; 3],
    /// The model holds separate curves per direction of travel.
    pub directional: bool,
}

impl SourceCal {
    /// What a direction-signed effect ±b was in the calibration's own
    /// value, per unit of b: the model absorbed that. A model with curves
    /// per direction absorbed it per direction (nothing remains in the
    /// difference); a pooled curve absorbed the mean.
    pub fn dir_reference(&self) -> f64 {
        if self.directional {
            0.0
        } else {
            self.mean_dir
        }
    }
    /// Likewise for direction × feed, mm/min, at a point moving `dir`.
    pub fn dir_feed_reference(&self, dir: f64) -> f64 {
        if self.directional {
            dir * self.feed_mm_min
        } else {
            self.mean_dir_feed_mm_min
        }
    }
}

/// What the diagnosis knows about the measured points, for the effects to
/// build their features from.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The machine.
    pub machine: &'a Machine,
    /// The measured points.
    pub obs: &'a [Obs],
    /// The runs the points belong to.
    pub runs: &'a [RunInfo],
    /// Per point: how its simulated value changes per unit of each
    /// geometric component (µm per µm, or µm per µrad), from the
    /// first-order relations of the data contract; nonzero entries only.
    pub jacobian: &'a [Vec<(Component, f64)>],
    /// Per point: the tool's angular error about X, Y and Z from the
    /// simulated model's carriage angles, µrad.
    pub theta_urad: &'a [[f64; 3]],
    /// Per point: the beam's racking yaw `(EXX1 − EXX2)/L` from the
    /// simulated model, µrad.
    pub racking_urad: &'a [f64],
    /// Mean machine temperature of the calibration runs, °C, if measured.
    pub calibration_temp_c: Option<f64>,
    /// Calibration facts of each modelled component.
    pub sources: &'a BTreeMap<Component, SourceCal>,
    /// The calibrated positions of each component whose simulation is a
    /// table through them (sorted, mm): an effect present in the
    /// calibration is absorbed there.
    pub tables: &'a BTreeMap<Component, Vec<f64>>,
}

impl Context<'_> {
    /// The components of `kinds` that the simulated value of point `i`
    /// depends on, with their weight; with `moving`, only those of the axis
    /// that moved in the run.
    pub fn sources<'s>(
        &'s self,
        i: usize,
        kinds: &'s [Kind],
        moving: bool,
    ) -> impl Iterator<Item = (Component, f64)> + 's {
        let axis = self.obs[i].axis;
        self.jacobian[i].iter().copied().filter(move |(c, _)| {
            kinds.contains(&c.kind()) && (!moving || (axis.is_some() && c.moving_axis() == axis))
        })
    }

    /// What the simulation of component `c` absorbed at `x_mm` of an
    /// effect `f(position)` present in the calibration: the table through
    /// its values at the calibrated positions (0 where `c` has no table).
    pub fn absorbed(&self, c: Component, x_mm: f64, f: impl Fn(f64) -> f64) -> f64 {
        let Some(xs) = self.tables.get(&c) else {
            return 0.0;
        };
        crate::analysis::fit::node_weights(xs, x_mm)
            .as_slice()
            .iter()
            .map(|(k, v)| v * f(xs[*k]))
            .sum()
    }

    /// Whether the measured temperature varies over the points: every
    /// point has one and they span more than 0.05 K.
    pub fn temperature_varies(&self) -> bool {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for o in self.obs {
            match o.temp_c {
                Some(t) => {
                    lo = lo.min(t);
                    hi = hi.max(t);
                }
                None => return false,
            }
        }
        hi - lo > 0.05
    }
}

/// Sparse feature rows, one per measured point: `(column, value)` pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    start: Vec<usize>,
    entries: Vec<(u32, f64)>,
}

impl Default for Rows {
    fn default() -> Self {
        Rows {
            start: vec![0],
            entries: Vec::new(),
        }
    }
}

impl Rows {
    /// Add `value` to column `col` of the current row (zeros are dropped).
    pub fn push(&mut self, col: usize, value: f64) {
        if value != 0.0 && value.is_finite() {
            self.entries.push((col as u32, value));
        }
    }
    /// Close the current row.
    pub fn end_row(&mut self) {
        self.start.push(self.entries.len());
    }
    /// The entries of row `i`.
    pub fn row(&self, i: usize) -> &[(u32, f64)] {
        &self.entries[self.start[i]..self.start[i + 1]]
    }
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }
    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Column labels of a design, created on first use.
#[derive(Debug, Clone, Default)]
pub struct Columns {
    labels: Vec<String>,
    index: BTreeMap<String, usize>,
}

impl Columns {
    /// The index of column `label`, created if new.
    pub fn col(&mut self, label: &str) -> usize {
        if let Some(&i) = self.index.get(label) {
            return i;
        }
        self.labels.push(label.to_string());
        self.index.insert(label.to_string(), self.labels.len() - 1);
        self.labels.len() - 1
    }
    /// The labels in column order.
    pub fn into_labels(self) -> Vec<String> {
        self.labels
    }
}

/// A parameter: a fitted value or a chosen non-linear parameter of a form.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Param {
    /// Its symbol (`B`, `k`, `alpha`, `lead`, …).
    pub name: &'static str,
    /// What it belongs to (a component, a drive, a lever axis), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub of: Option<String>,
    /// Value.
    pub value: f64,
    /// Unit.
    pub unit: &'static str,
    /// Its standard error (same unit), where the diagnosis estimated one:
    /// from the fit's covariance, scaled up by the remaining misfit, or
    /// from the spread over the folds for a chosen non-linear parameter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub se: Option<f64>,
}

impl std::fmt::Display for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let digits = if self.value.abs() >= 100.0 {
            1
        } else if self.value.abs() >= 1.0 {
            2
        } else {
            3
        };
        write!(f, "{} = {:.*}", self.name, digits, self.value)?;
        if let Some(se) = self.se.filter(|v| v.is_finite()) {
            write!(f, " ± {se:.*}", digits)?;
        }
        write!(f, " {}", self.unit)?;
        if let Some(of) = &self.of {
            write!(f, " ({of})")?;
        }
        Ok(())
    }
}

/// One effect as a linear model of the gap: one coefficient per column,
/// features per point, and the non-linear choices made to build them.
#[derive(Debug, Clone)]
pub struct Design {
    /// The effect.
    pub kind: EffectKind,
    /// What each coefficient is (a component, a lever axis, …).
    pub labels: Vec<String>,
    /// Features per point (in µm per unit of the coefficient).
    pub rows: Rows,
    /// Non-linear parameters chosen (a lead, a time constant, …).
    pub chosen: Vec<Param>,
    /// Which form of the effect, in words (empty: the only one).
    pub form: String,
    /// Non-linear parameters fitted by search (a lead, a time constant),
    /// counted as parameters by the diagnosis.
    pub nonlinear: usize,
    /// For a trial design during a search: the points its rows belong to
    /// (row `k` is point `subset[k]`); `None`: one row per point.
    pub subset: Option<Vec<usize>>,
    /// The effect is no static shape along the travel (it changes with
    /// direction, feed, measured temperature or the other axes' positions
    /// only through a fixed form): a static shape beyond it is another
    /// cause.
    pub not_a_shape: bool,
    /// Score it against a gap and features with a quadratic along each
    /// run taken out: for effects of short period, which the smooth
    /// uncertainty of the simulation must not bias.
    pub detrend: bool,
}

impl Design {
    /// A design of a fixed linear form (no non-linear parameter, one row
    /// per point, not detrended) of an effect that is no static shape
    /// along the travel.
    pub fn fixed(kind: EffectKind, labels: Vec<String>, rows: Rows) -> Design {
        Design {
            kind,
            labels,
            rows,
            chosen: Vec::new(),
            form: String::new(),
            nonlinear: 0,
            subset: None,
            detrend: false,
            not_a_shape: true,
        }
    }

    /// The fitted coefficient of column `label` (`coef` in column order),
    /// if the design has that column.
    pub fn coef_of(&self, coef: &[f64], label: &str) -> Option<f64> {
        self.labels
            .iter()
            .position(|l| l == label)
            .and_then(|j| coef.get(j).copied())
    }

    /// The design without the columns that no point has.
    pub fn compact(mut self) -> Design {
        let mut used = vec![false; self.labels.len()];
        for i in 0..self.rows.len() {
            for &(j, _) in self.rows.row(i) {
                used[j as usize] = true;
            }
        }
        let mut map = vec![0u32; used.len()];
        let mut labels = Vec::new();
        for (j, u) in used.iter().enumerate() {
            if *u {
                map[j] = labels.len() as u32;
                labels.push(self.labels[j].clone());
            }
        }
        for e in self.rows.entries.iter_mut() {
            e.0 = map[e.0 as usize];
        }
        self.labels = labels;
        self.detrend = false;
        self
    }
}

/// Scores designs against one gap: how far a design lowers it, in units
/// of the noise variance (larger is better). Used to choose a non-linear
/// parameter.
pub trait Scorer {
    /// The drop of the objective (σ²) that `design` alone gives.
    fn score(&mut self, design: &Design) -> f64;
    /// The gap it scores against, per point scaled by 1/σ, and each
    /// point's σ (µm or µrad): for a search that sums points into
    /// sufficient statistics before scoring many trial designs. Scoring a
    /// design from these must give what [`Scorer::score`] gives.
    fn gap(&self) -> (&[f64], &[f64]);
}

/// A scorer, as the definitions receive it.
pub type Score<'a> = dyn Scorer + 'a;

/// The words of an effect: one constant per effect file.
#[derive(Debug)]
pub struct Texts {
    /// The name in the diagnosis report (the data contract's spelling).
    pub name: &'static str,
    /// What it is, in a line.
    pub what: &'static str,
    /// Where it shows in the data.
    pub shows: &'static str,
    /// The parameters the diagnosis fits, with units.
    pub parameters: &'static str,
    /// What a compensation engineer can do about it.
    pub remedy: &'static str,
}

/// The definition of one effect: everything the diagnosis, the report and
/// the command line need to know about it.
pub trait Definition: Sync {
    /// The effect.
    fn kind(&self) -> EffectKind;
    /// Its texts.
    fn texts(&self) -> &'static Texts;
    /// The name in the diagnosis report (the data contract's spelling).
    fn name(&self) -> &'static str {
        self.texts().name
    }
    /// What it is, in a line.
    fn what(&self) -> &'static str {
        self.texts().what
    }
    /// Where it shows in the data.
    fn shows(&self) -> &'static str {
        self.texts().shows
    }
    /// The parameters the diagnosis fits, with units.
    fn parameters(&self) -> &'static str {
        self.texts().parameters
    }
    /// What a compensation engineer can do about it.
    fn remedy(&self) -> &'static str {
        self.texts().remedy
    }
    /// The effect's features on the measured points (`None` when no point
    /// can show it). `score` rates a trial design, for choosing the
    /// non-linear parameters of the form.
    fn design(&self, ctx: &Context<'_>, score: &mut Score<'_>) -> Option<Design>;
    /// The physical parameters from the fitted coefficients (one per
    /// column of `design`).
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param>;
    /// The compensation of the fitted effect, as the effects file holds it
    /// (one entry per drive for the effects of a drive, every drive the
    /// design has a column of): what `diagnose --effects-out` writes. The
    /// entries describe the error beyond the model fitted on the same
    /// calibration, so they hold what the calibration absorbed in its own
    /// direction and feed (`offset_um`) or at its own saddle position.
    fn compensation(
        &self,
        ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<file::Compensation>;
    /// The quantity its plot shows the gap against, with unit.
    fn factor_label(&self, design: &Design) -> String;
    /// That quantity at point `i`.
    fn factor(&self, ctx: &Context<'_>, design: &Design, i: usize) -> f64;
}

macro_rules! library {
    ($( $kind:ident => $module:ident { $($variant:ident),+ } ),+ $(,)?) => {
        /// Which effect of the library.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum EffectKind { $(
            #[doc = concat!("See [`", stringify!($module), "`].")]
            $kind,
        )+ }

        impl EffectKind {
            /// Every effect of the library.
            pub const ALL: &'static [EffectKind] = &[$(EffectKind::$kind),+];
            /// Its definition.
            pub fn definition(self) -> &'static dyn Definition {
                match self { $(EffectKind::$kind => &$module::Def,)+ }
            }
        }

        /// One effect with its parameters: the simulator's forward model.
        #[derive(Debug, Clone, PartialEq)]
        pub enum Effect { $($(
            #[doc = concat!("[`", stringify!($module), "::", stringify!($variant), "`]")]
            $variant($module::$variant),
        )+)+ }

        impl Effect {
            /// Which effect it is.
            pub fn kind(&self) -> EffectKind {
                match self { $($(Effect::$variant(_) => EffectKind::$kind,)+)+ }
            }
            fn forward(&self) -> &dyn Forward {
                match self { $($(Effect::$variant(p) => p,)+)+ }
            }
        }

        $($(
            impl From<$module::$variant> for Effect {
                fn from(p: $module::$variant) -> Effect {
                    Effect::$variant(p)
                }
            }
        )+)+
    };
}

library! {
    Reversal => reversal { Reversal },
    ServoLag => servo_lag { ServoLag },
    ThermalDrift => thermal { ThermalDrift, ThermalWarmup, ThermalExpansion },
    PitchPeriodic => pitch { PitchPeriodic },
    Racking => racking { Racking },
    Sag => sag { Sag },
    Abbe => abbe { Abbe },
}

impl EffectKind {
    /// The name in the diagnosis report.
    pub fn name(self) -> &'static str {
        self.definition().name()
    }
    /// The effect of a report name.
    pub fn from_name(name: &str) -> Option<EffectKind> {
        EffectKind::ALL.iter().copied().find(|k| k.name() == name)
    }
}

impl Effect {
    /// The name used in the diagnosis report.
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
    /// Extra positioning error of each drive, µm.
    pub fn drive_error_um(&self, s: &State) -> [f64; 4] {
        self.forward().drive_error_um(s)
    }
    /// Extra tool-centre error, µm.
    pub fn tool_error_um(&self, s: &State) -> [f64; 3] {
        self.forward().tool_error_um(s)
    }
}

/// The effect library as text: one paragraph per effect (name, what it is,
/// where it shows, fitted parameters), for the command line's help.
pub fn help() -> String {
    let mut s = String::new();
    for k in EffectKind::ALL {
        let d = k.definition();
        let _ = writeln!(
            s,
            "  {:<15} {}; shows in {}; fitted: {}",
            d.name(),
            d.what(),
            d.shows(),
            d.parameters()
        );
    }
    s
}

/// Features shared by several effects: one column per source component,
/// the point's weight for that source times `value(source)`.
pub(crate) fn per_source(
    ctx: &Context<'_>,
    kinds: &[Kind],
    moving: bool,
    mut value: impl FnMut(usize, Component) -> Option<f64>,
) -> (Vec<String>, Rows) {
    let mut cols = Columns::default();
    let mut rows = Rows::default();
    for i in 0..ctx.obs.len() {
        for (c, w) in ctx.sources(i, kinds, moving) {
            if let Some(v) = value(i, c) {
                let j = cols.col(c.name());
                rows.push(j, w * v);
            }
        }
        rows.end_row();
    }
    (cols.into_labels(), rows)
}

/// Whether any row of `rows` has an entry.
pub(crate) fn any_entry(rows: &Rows) -> bool {
    (0..rows.len()).any(|i| !rows.row(i).is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_effect_has_a_unique_name_and_all_texts() {
        let mut names: Vec<&str> = EffectKind::ALL.iter().map(|k| k.name()).collect();
        for k in EffectKind::ALL {
            let d = k.definition();
            assert_eq!(d.kind(), *k);
            assert_eq!(EffectKind::from_name(d.name()), Some(*k));
            for text in [d.what(), d.shows(), d.parameters(), d.remedy()] {
                assert!(!text.is_empty(), "{}", d.name());
            }
            assert!(help().contains(d.name()));
        }
        names.sort();
        names.dedup();
        assert_eq!(names.len(), EffectKind::ALL.len());
        assert_eq!(EffectKind::from_name("none"), None);
    }
}

#[cfg(test)]
mod forward_tests {
    use super::*;
    use crate::core::components::Axis;

    fn state(pos: [f64; 3], dir: f64, feed: f64, t: f64, temp: Option<f64>) -> State {
        State {
            pos_mm: pos,
            dir: [dir; 3],
            feed_mm_min: [feed; 3],
            time_s: t,
            temp_c: temp,
        }
    }

    #[test]
    fn forward_models_follow_their_formulas() {
        let s = state([1500.0, 200.0, 50.0], -1.0, 4000.0, 7200.0, Some(23.0));
        let e = |x: Effect| (x.drive_error_um(&s), x.tool_error_um(&s));
        // Reversal: −half moving back.
        let (d, _) = e(Reversal {
            drive: Drive::Y,
            half_um: 1.5,
        }
        .into());
        assert_eq!(d, [0.0, 0.0, -1.5, 0.0]);
        // Servo lag: −k·(f − f_ref)/1000·dir = −2·(4000 − 1000)/1000·(−1) = 6.
        let (d, _) = e(ServoLag {
            drive: Drive::X2,
            um_per_m_min: 2.0,
            reference_feed_mm_min: 1000.0,
        }
        .into());
        assert!((d[1] - 6.0).abs() < 1e-12);
        // Thermal: 3 µm/m/h · 1.5 m · 2 h = 9; warm-up 4 µm/m · 1.5 m ·
        // (1 − e^(−2)) = 5.188; expansion 11.5 µm/m/K · 1.5 m · 3 K = 51.75.
        let (d, _) = e(ThermalDrift {
            drive: Drive::X1,
            um_per_m_per_h: 3.0,
        }
        .into());
        assert!((d[0] - 9.0).abs() < 1e-12);
        let (d, _) = e(ThermalWarmup {
            drive: Drive::X1,
            um_per_m: 4.0,
            tau_s: 3600.0,
        }
        .into());
        assert!((d[0] - 6.0 * (1.0 - (-2.0f64).exp())).abs() < 1e-12);
        let (d, _) = e(ThermalExpansion {
            drive: Drive::X1,
            um_per_m_per_k: 11.5,
            reference_c: 20.0,
        }
        .into());
        assert!((d[0] - 51.75).abs() < 1e-9);
        // Pitch: 1500/16 = 93.75 turns, so 2·sin(2π·0.75 + 0.5) = −2·cos(0.5).
        let (d, _) = e(PitchPeriodic {
            drive: Drive::X1,
            amplitude_um: 2.0,
            lead_mm: 16.0,
            phase: 0.5,
        }
        .into());
        assert!((d[0] + 2.0 * 0.5f64.cos()).abs() < 1e-9);
        // Racking: −γ·x/1000·(y − y_c)·10⁻³ = −10·1.5·(−300)·10⁻³ = 4.5.
        let (_, t) = e(Racking {
            urad_per_m: 10.0,
            y_c_mm: 500.0,
        }
        .into());
        assert!((t[0] - 4.5).abs() < 1e-12);
        // Sag: a point load at u = 0.25 of a 800 mm span from 0:
        // 16·0.25²·0.75² = 0.5625 of 4 µm, down.
        let (_, t) = e(Sag {
            sag_um: 4.0,
            y0_mm: 0.0,
            span_mm: 800.0,
            shape: SagShape::PointLoad,
        }
        .into());
        assert!((t[2] + 4.0 * 0.5625).abs() < 1e-12);
        assert!((SagShape::Parabola.at(0.5) - 1.0).abs() < 1e-12);
        // Abbe: a 200 mm tool (−z) turned 10 µrad about Y: TX = θy·ℓz =
        // 10·(−200)·10⁻³ = −2 µm, TY = −θx·ℓz = 0; with θ = 10 + 0.002·x.
        let (_, t) = e(Abbe {
            lever_mm: [0.0, 0.0, -200.0],
            about: Axis::Y,
            urad: 7.0,
            urad_per_mm: 0.002,
            along: Axis::X,
        }
        .into());
        assert!((t[0] + 2.0).abs() < 1e-12 && t[1].abs() < 1e-12 && t[2].abs() < 1e-12);
        assert_eq!(
            Effect::from(Sag {
                sag_um: 1.0,
                y0_mm: 0.0,
                span_mm: 1.0,
                shape: SagShape::Parabola
            })
            .name(),
            "sag"
        );
    }
}
