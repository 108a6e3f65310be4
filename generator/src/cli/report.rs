//! `gantrycomp report`: write the HTML report of a machine (plots inline and as SVG files).

use super::{parse_source, LaserArgs};
use gantrycomp::app::report::{report, ReportRequest};
use gantrycomp::input::Source;
use gantrycomp::Result;
use std::path::PathBuf;

// The command's help text is the doc comment of its variant in main.rs.
#[derive(clap::Args)]
pub struct Args {
    /// Machine configuration (TOML). Default: the built-in example machine.
    #[arg(long)]
    pub machine: Option<PathBuf>,
    /// Measurement files: project CSV, Renishaw .rtl or .rtx, Etalon
    /// exchange (picked by content), several at once; PATH=COMPONENT names a
    /// laser file's component (e.g. x1.rtl=EXX1). Required with --machine;
    /// default: the bundled data.
    #[arg(long, num_args = 1.., value_parser = parse_source)]
    pub measured: Vec<Source>,
    /// Output folder. Default: out/<machine name>/report.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Measurements of the real machine to diagnose against the model, any
    /// format, several at once (default for the built-in machine: the
    /// paper's velocity-dependence data).
    #[arg(long, num_args = 1.., value_parser = parse_source)]
    pub real: Vec<Source>,
    /// Drop a reading that the outlier screen finds faulty (far from the
    /// curve of the other positions), with a warning naming its file, line
    /// and value, instead of refusing the data.
    #[arg(long)]
    pub drop_outliers: bool,
    /// Overwrite files at the outputs' paths that no .gantrycomp-manifest
    /// lists (files gantrycomp did not write; refused without it).
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub laser: LaserArgs,
}

pub fn run(a: Args) -> Result<()> {
    let written = report(&ReportRequest {
        machine: a.machine.as_deref(),
        measured: &a.measured,
        read: a.laser.options(),
        out: a.out.as_deref(),
        real: &a.real,
        drop_outliers: a.drop_outliers,
        force: a.force,
    })?;
    eprintln!("{written}");
    Ok(())
}
