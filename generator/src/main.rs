//! `gantrycomp`: the command line. A thin layer over the library: each
//! command (one file in `cli/`) parses its arguments, calls one library
//! function and prints the result.
//!
//! Exit codes: 0 success, 1 error (bad input, failed fit), 2 usage (clap,
//! and options that are missing or contradict each other).

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "gantrycomp",
    version,
    about = "Geometric error compensation for dual-drive gantry machine tools",
    long_about = "Fits measured geometric errors of a dual-drive gantry, predicts their drift and \
                  turns them into compensation plans.\n\nUnits everywhere: positions mm, linear \
                  errors µm, angles µrad, feeds mm/min, time s."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Fit the measurements and write the error model and compensation plan.
    ///
    /// Without options: the built-in example machine (the seed paper's) with
    /// its bundled measurements, written to out/paper-machine/. Components
    /// measured in both directions of travel get reverse tables when the
    /// directions differ significantly (F-test; `compensation.direction_tables`).
    Generate(cli::generate::Args),
    /// Evaluate a plan with the runtime at master positions from a CSV.
    ///
    /// Input columns x_mm, y_mm, z_mm and optional vx, vy, vz (mm/min, for
    /// direction-dependent tables). Output: one row per input with each
    /// slave's offset (µm) and command (mm) and the status word. Each row is
    /// a settled cycle (clamp applied, no slew) unless --sequence is given,
    /// which runs the rows as consecutive control cycles with full supervision.
    Eval(cli::eval::Args),
    /// Fit one component with orthogonal polynomials and print the ANOVA.
    ///
    /// Repeated passes are averaged per position before fitting.
    Fit(cli::fit::Args),
    /// Predict the next values of an error series (µm).
    ///
    /// The series comes from --series, or from a measurement file: the
    /// values of --component at --position-mm in time order.
    Predict(cli::predict::Args),
    /// Simulate the paper's experiments: no, delayed and non-delay compensation.
    ///
    /// Single-axis X and Y moves at the configured feeds and the space move
    /// X0 Y0 Z0 -> stroke end at 1000, 2000, 3000 mm/min, each with the three
    /// strategies, on a truth machine = fitted model + a feed-dependent
    /// positioning error of the X drives (the paper's Table 9 trend). Prints the end-point
    /// errors (µm) and writes results.csv, traces and SVG plots to
    /// out/<machine>/sim (or --out).
    Simulate(cli::simulate::Args),
    /// Diagnose the sim-to-real gap: where it lies, which unmodelled effect
    /// causes it, how far it shrinks once that effect is added.
    ///
    /// The simulation is the static model fitted to --calibration (with the
    /// calibration's residual table where a polynomial lacks fit); the gap
    /// is measured - simulated on --measured. The answer is an effect of the
    /// library, none (gap at the noise floor) or unexplained; the shrink is
    /// cross-validated over runs.
    #[command(after_long_help = cli::diagnose::help())]
    Diagnose(cli::diagnose::Args),
    /// Write the HTML report of a machine (plots inline and as SVG files).
    ///
    /// Fitted components with residual bands, cam tables, offsets, ISO 230-2
    /// before/after and the simulated experiments, to out/<machine>/report.
    Report(cli::report::Args),
    /// ISO 230-2 evaluation of bidirectional positioning runs.
    ///
    /// Per target: mean deviations and repeatability each way, reversal; per
    /// axis A, R, E, M, B (µm). With --after, the same for a second file
    /// (e.g. after compensation) side by side.
    Iso230(cli::iso230::Args),
    /// Write measurement files of any format as the project's measurement CSV.
    ///
    /// Reads Renishaw .rtl (linear positioning) and .rtx (dynamic capture),
    /// the Etalon exchange format and the project CSV, picked by content,
    /// maps them onto the CSV's rows (component, direction per run, targets,
    /// deviation in µm with the sign actual − commanded, temperatures, time)
    /// and writes one CSV; nothing is written if any input is bad. Laser
    /// files do not record the feed: give --feed-mm-min.
    Convert(cli::convert::Args),
    /// Print speed figures (runtime cycle on both paths, exact model, generation).
    Bench(cli::bench::Args),
    /// Compare the predictors on simulated drift series (absolute errors, µm).
    PredictStudy(cli::predict_study::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate(a) => cli::generate::run(a),
        Command::Eval(a) => cli::eval::run(a),
        Command::Fit(a) => cli::fit::run(a),
        Command::Predict(a) => cli::predict::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Diagnose(a) => cli::diagnose::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Iso230(a) => cli::iso230::run(a),
        Command::Convert(a) => cli::convert::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::PredictStudy(a) => cli::predict_study::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                gantrycomp::Error::Usage(_) => 2,
                _ => 1,
            })
        }
    }
}
