//! `gantrycomp diagnose`: diagnose the sim-to-real gap: where it lies, which unmodelled effect.

use super::{parse_source, print, progress, Format, LaserArgs};
use gantrycomp::app::diagnose::{diagnose, DiagnoseRequest};
use gantrycomp::input::Source;
use gantrycomp::Result;
use std::path::PathBuf;

// The command's help text is the doc comment of its variant in main.rs.
#[derive(clap::Args)]
pub struct Args {
    /// Measurements the simulation is built from: project CSV, Renishaw
    /// .rtl or .rtx, Etalon exchange (picked by content), several at once;
    /// PATH=COMPONENT names a laser file's component.
    #[arg(long, required = true, num_args = 1.., value_parser = parse_source)]
    pub calibration: Vec<Source>,
    /// Measurements of the real machine under other conditions (as
    /// --calibration).
    #[arg(long, required = true, num_args = 1.., value_parser = parse_source)]
    pub measured: Vec<Source>,
    /// Machine configuration (TOML). Default: the built-in example machine.
    #[arg(long)]
    pub machine: Option<PathBuf>,
    /// Also write an SVG of the gap against the factor of the top cause.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the accepted effects with their compensation parameters
    /// as an effects file (TOML), for review and `generate --effects`.
    #[arg(long)]
    pub effects_out: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    #[command(flatten)]
    pub laser: LaserArgs,
}

/// The effect library for `diagnose --help`, from the effects' own
/// definitions.
pub fn help() -> String {
    format!(
        "Effects (name, what it is, where it shows, fitted parameters):\n{}",
        gantrycomp::effects::help()
    )
}

pub fn run(a: Args) -> Result<()> {
    let d = diagnose(
        &DiagnoseRequest {
            calibration: &a.calibration,
            measured: &a.measured,
            machine: a.machine.as_deref(),
            plot: a.plot.as_deref(),
            read: a.laser.options(),
            effects_out: a.effects_out.as_deref(),
        },
        &progress,
    )?;
    print(a.format, &d);
    Ok(())
}
