//! `gantrycomp simulate`: simulate the paper's experiments: no, delayed and non-delay compensation.

use super::{parse_source, print, progress, Format, LaserArgs};
use gantrycomp::app::simulate::{simulate, SimulateRequest};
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
    /// Output folder. Default: out/<machine name>/sim.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Truth = fitted model only (no feed-dependent error).
    #[arg(long, conflicts_with = "truth_effects")]
    pub no_effects: bool,
    /// Transport delay of the traditional closed loop, PLC cycles.
    #[arg(long, default_value_t = 2)]
    pub delay_cycles: usize,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Drop a reading that the outlier screen finds faulty (far from the
    /// curve of the other positions), with a warning naming its file, line
    /// and value, instead of refusing the data.
    #[arg(long)]
    pub drop_outliers: bool,
    /// Overwrite files at the outputs' paths that no .gantrycomp-manifest
    /// lists (files gantrycomp did not write; refused without it).
    #[arg(long)]
    pub force: bool,
    /// Effects file (what `diagnose --effects-out` wrote; replaces the
    /// machine's `[effects] file`): the paper's experiments also run with
    /// the plan that holds its effect terms (`non_delay_effects_um`).
    #[arg(long)]
    pub effects: Option<PathBuf>,
    /// Effects file of the truth machine: its servo_lag and reversal
    /// entries replace the default truth effects (the X drives' feed
    /// dependence of the paper's Table 9), e.g. to see what an effect that
    /// no measurement shows does to each strategy.
    #[arg(long)]
    pub truth_effects: Option<PathBuf>,
    #[command(flatten)]
    pub laser: LaserArgs,
}

pub fn run(a: Args) -> Result<()> {
    let s = simulate(
        &SimulateRequest {
            machine: a.machine.as_deref(),
            measured: &a.measured,
            read: a.laser.options(),
            out: a.out.as_deref(),
            no_effects: a.no_effects,
            delay_cycles: a.delay_cycles,
            drop_outliers: a.drop_outliers,
            force: a.force,
            effects: a.effects.as_deref(),
            truth_effects: a.truth_effects.as_deref(),
        },
        &progress,
    )?;
    print(a.format, &s);
    if a.format == Format::Text {
        eprintln!("{}", s.written);
    }
    Ok(())
}
