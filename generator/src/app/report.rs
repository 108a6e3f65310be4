//! `gantrycomp report`: the HTML report of a machine with its figures.

use super::pipeline;
use super::pipeline::outliers;
use super::write::{write_files, WriteOptions, Written};
use crate::backend::OutputFile;
use crate::core::error::Result;
use crate::input::{self, ReadOptions, Source};
use std::path::Path;

/// What to report on.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReportRequest<'a> {
    /// Machine configuration; `None`: the built-in machine.
    pub machine: Option<&'a Path>,
    /// Measurement files, any format; none: the bundled data of the
    /// built-in machine.
    pub measured: &'a [Source],
    /// Output folder; `None`: `out/<machine name>/report`.
    pub out: Option<&'a Path>,
    /// Measurements of the real machine to diagnose against the model
    /// (none: for the built-in machine the paper's velocity dependence).
    pub real: &'a [Source],
    /// How to read the files (what laser files do not record).
    pub read: ReadOptions<'a>,
    /// Drop a reading the outlier screen finds faulty (with a warning
    /// naming it) instead of refusing the data.
    pub drop_outliers: bool,
    /// Replace files at the outputs' paths that no manifest lists.
    pub force: bool,
}

/// Fit, plan, simulate and diagnose, and write `index.html` with the SVGs.
pub fn report(req: &ReportRequest<'_>) -> Result<Written> {
    let inputs = pipeline::load_from(req.machine, req.measured, &req.read)?;
    let p = inputs
        .clone()
        .plan_with(req.read.warn, outliers(req.drop_outliers))?;
    // The diagnosis compares feeds and times: the real runs need them.
    let real_read = ReadOptions {
        full_rows: true,
        ..req.read
    };
    let real = match (req.real.is_empty(), p.builtin) {
        (false, _) => Some(input::read_many(req.real, &real_read)?),
        (true, true) => Some(input::builtin::velocity_dependence()?),
        (true, false) => None,
    };
    // The loop: the diagnosis's accepted set as an effects file, and the
    // plan that holds its terms (what `diagnose --effects-out` and
    // `generate --effects` make of the same data).
    let closing = match &real {
        Some(r) => {
            let diag = crate::diagnose::analyse(&p.measurements, r, &p.machine)
                .map_err(|e| pipeline::locate_setting(req.machine, e))?;
            let file = super::diagnose::effects_file(
                &diag.report,
                &p.machine.name,
                &format!("measured {}", r.file.display()),
            );
            if file.entries.is_empty() {
                None
            } else {
                let planned = inputs.plan_with_effects(
                    req.read.warn,
                    Some(file),
                    outliers(req.drop_outliers),
                )?;
                planned.effects.clone().map(|f| (f, planned.plan))
            }
        }
        None => None,
    };
    let files: Vec<OutputFile> = crate::report::report(
        &p.machine,
        &p.measurements,
        &p.model,
        &p.plan,
        real.as_ref(),
        closing
            .as_ref()
            .map(|(effects, plan)| crate::report::Loop { effects, plan }),
    )
    .map_err(|e| pipeline::locate_setting(req.machine, e))?
    .into_iter()
    .map(|(name, text)| OutputFile::new(name, text))
    .collect();
    let dir = req
        .out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("out").join(&p.machine.name).join("report"));
    write_files(&dir, "report", &files, WriteOptions { force: req.force })
}
