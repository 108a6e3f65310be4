//! The pipeline every command shares, once: load the machine (checked by
//! every backend) and its measurements, fit the error model, build the
//! plan; and render the plan with every backend.

use crate::analysis::screen::{self, OutlierPolicy};
use crate::backend::templates::Templates;
use crate::backend::{self, Backend, OutputFile, RenderContext};
use crate::core::components::Axis;
use crate::core::error::{Error, Result};
use crate::core::machine::{self, Machine};
use crate::effects::file::EffectsFile;
use crate::input::{self, Measurements, ReadOptions, Source, Warning};
use crate::model::ErrorModel;
use crate::plan::{build_plan_with, CompensationPlan, EffectSet};
use std::path::Path;

/// Read a machine file, or the built-in machine for `None`; valid for every
/// backend of [`backend::all`] (a setting a backend rejects is an error at
/// its key's line).
pub fn load_machine(path: Option<&Path>) -> Result<Machine> {
    match path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|source| Error::Io {
                path: p.to_path_buf(),
                source,
            })?;
            machine_from_toml_str(&text, p)
        }
        None => machine_from_toml_str(machine::BUILTIN_TOML, Path::new(machine::BUILTIN_NAME)),
    }
}

/// Parse and validate a machine file's text for every backend; `path`
/// names it in errors.
pub fn machine_from_toml_str(text: &str, path: &Path) -> Result<Machine> {
    let m = Machine::from_toml_str(text, path)?;
    backend::validate_all(backend::all(), &m).map_err(|e| match e {
        Error::Setting { key, message } => machine::setting_error(text, path, &key, message),
        e => e,
    })?;
    Ok(m)
}

/// An [`Error::Setting`] found after loading (a limit of the simulator) at
/// its key's line of the machine file (`None`: the built-in one); other
/// errors as they are.
pub fn locate_setting(machine: Option<&Path>, e: Error) -> Error {
    let Error::Setting { key, message } = e else {
        return e;
    };
    let (text, path) = match machine {
        Some(p) => (std::fs::read_to_string(p).unwrap_or_default(), p),
        None => (
            machine::BUILTIN_TOML.to_string(),
            Path::new(machine::BUILTIN_NAME),
        ),
    };
    machine::setting_error(&text, path, &key, message)
}

/// A machine and the measurements of it.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The machine configuration.
    pub machine: Machine,
    /// Its measurements.
    pub measurements: Measurements,
    /// Whether these are the built-in machine and its bundled data.
    pub builtin: bool,
}

/// The machine and its measurements: both given (`machine` without
/// `measured` is a usage error: the bundled data belong to the built-in
/// machine), only the measurements (for the built-in machine), or neither
/// (the built-in pair).
pub fn load(machine: Option<&Path>, measured: Option<&Path>) -> Result<Inputs> {
    let sources: Vec<Source> = measured.map(Source::from).into_iter().collect();
    load_from(machine, &sources, &ReadOptions::default())
}

/// [`load`] with the measurements in several files of any format (one per
/// component, as a campaign arrives), read with `read`; none: the bundled
/// data of the built-in machine.
pub fn load_from(
    machine: Option<&Path>,
    measured: &[Source],
    read: &ReadOptions<'_>,
) -> Result<Inputs> {
    let machine_cfg = load_machine(machine)?;
    // Every position within the machine's travel.
    let read = ReadOptions {
        travel_mm: Some(Axis::ALL.map(|a| machine_cfg.axes.get(a).stroke_mm)),
        ..*read
    };
    let measurements = match (machine, measured.is_empty()) {
        (_, false) => input::read_many(measured, &read)?,
        (None, true) => input::builtin::measurements()?,
        (Some(_), true) => {
            return Err(Error::Usage(
                "--machine needs --measured: the bundled data belong to the built-in machine"
                    .into(),
            ))
        }
    };
    Ok(Inputs {
        machine: machine_cfg,
        measurements,
        builtin: machine.is_none(),
    })
}

/// A machine with its fitted model and compensation plan.
#[derive(Debug, Clone)]
pub struct Planned {
    /// The machine configuration.
    pub machine: Machine,
    /// The measurements the model was fitted to.
    pub measurements: Measurements,
    /// Whether these are the built-in machine and its bundled data.
    pub builtin: bool,
    /// The fitted error model.
    pub model: ErrorModel,
    /// The compensation plan.
    pub plan: CompensationPlan,
    /// The effects file whose compensation the plan holds, if any.
    pub effects: Option<EffectsFile>,
}

impl Inputs {
    /// Fit the error model and build the plan (an outlier is an error).
    pub fn plan(self) -> Result<Planned> {
        self.plan_with(&|_| {}, OutlierPolicy::Refuse)
    }

    /// [`Inputs::plan`], with what a user may mean but should know (a
    /// component measured over part of its axis' travel, a reading dropped
    /// as an outlier) said to `warn`. Data without a geometric component
    /// are an error, and so is a reading that the outlier screen
    /// (`analysis::screen`: each position against the fit of the others)
    /// finds faulty, unless `outliers` drops it: either would give a
    /// different plan without a word.
    pub fn plan_with(self, warn: &dyn Fn(&Warning), outliers: OutlierPolicy) -> Result<Planned> {
        self.plan_with_effects(warn, None, outliers)
    }

    /// [`Inputs::plan_with`], adding the compensation of an effects file's
    /// effects to the plan (their parameters are the error beyond the model
    /// fitted on these same measurements, so the rows are fitted as they
    /// are and the terms go on top).
    pub fn plan_with_effects(
        mut self,
        warn: &dyn Fn(&Warning),
        effects: Option<EffectsFile>,
        outliers: OutlierPolicy,
    ) -> Result<Planned> {
        super::effects::correct_rows(&mut self.measurements, effects.as_ref());
        // Before the fit: the model is fitted to the screened data.
        let dropped = screen::screen(&mut self.measurements, self.machine.fit.max_order, outliers)?;
        for d in &dropped {
            warn(&Warning::new(
                &self.measurements.file,
                Some(d.line),
                Some("value"),
                d.to_string(),
            ));
        }
        let model = ErrorModel::fit(&self.measurements, &self.machine)?;
        let m = &self.measurements;
        if model.components.is_empty() {
            let found: Vec<&str> = m.components().iter().map(|c| c.name()).collect();
            return Err(Error::input(
                &m.file,
                None,
                Some("component"),
                format!(
                    "no geometric component to fit (the data hold {}): tool-centre runs (TX, TY, \
                     TZ) check a model but are not one; a plan needs at least one of EXX1, EXX2, \
                     EYY, EZZ, the straightness, angular or squareness components",
                    if found.is_empty() {
                        "no rows".to_string()
                    } else {
                        found.join(", ")
                    }
                ),
            ));
        }
        let (list, temperature_range_c) = super::effects::set(effects.as_ref());
        let set = EffectSet {
            effects: &list,
            temperature_range_c,
        };
        let plan = build_plan_with(&model, &self.machine, &set)
            .map_err(|e| super::effects::locate(e, effects.as_ref()))?;
        for t in &plan.tables {
            if let Some([lo, hi]) = t.measured_mm {
                let axis = t.master.name();
                warn(&Warning::new(
                    &m.file,
                    None,
                    Some(&format!("{axis}_mm")),
                    format!(
                        "{} is measured over {lo} … {hi} mm of the 0 … {} mm travel of axis \
                         {axis}: table {} holds the values at the ends of the measured range \
                         beyond it (plan.json `measured_mm`)",
                        t.component,
                        self.machine.axes.get(t.master).stroke_mm,
                        t.name
                    ),
                ));
            }
        }
        Ok(Planned {
            machine: self.machine,
            measurements: self.measurements,
            builtin: self.builtin,
            model,
            plan,
            effects,
        })
    }
}

/// The outlier policy of a command's `--drop-outliers` flag.
pub fn outliers(drop: bool) -> OutlierPolicy {
    if drop {
        OutlierPolicy::Drop
    } else {
        OutlierPolicy::Refuse
    }
}

/// [`load`], then [`Inputs::plan`].
pub fn load_and_plan(machine: Option<&Path>, measured: Option<&Path>) -> Result<Planned> {
    load(machine, measured)?.plan()
}

/// [`load_from`], then [`Inputs::plan_with`] (warnings to `read.warn`).
pub fn load_and_plan_from(
    machine: Option<&Path>,
    measured: &[Source],
    read: &ReadOptions<'_>,
    outliers: OutlierPolicy,
) -> Result<Planned> {
    load_from(machine, measured, read)?.plan_with(read.warn, outliers)
}

impl Planned {
    /// Every output file of every backend of [`backend::all`], sorted by
    /// path. Pure: nothing is written.
    pub fn generate(&self, templates: &Templates) -> Result<Vec<OutputFile>> {
        self.generate_with(templates, backend::all())
    }

    /// Every output file of `backends`, sorted by path.
    pub fn generate_with(
        &self,
        templates: &Templates,
        backends: &[&dyn Backend],
    ) -> Result<Vec<OutputFile>> {
        let ctx = RenderContext::new(&self.model, &self.plan, &self.machine, templates)?;
        backend::render_all(&ctx, backends)
    }

    /// What the controller exports the machine selects hold: per table the
    /// points, spacing and bound, per drive what is left uncompensated.
    pub fn export_reports(&self, templates: &Templates) -> Result<Vec<backend::export::Report>> {
        let ctx = RenderContext::new(&self.model, &self.plan, &self.machine, templates)?;
        backend::export::reports(&ctx)
    }
}
