//! `gantrycomp fit`: fit one component with orthogonal polynomials and print the ANOVA.

use super::{parse_component, parse_source, print, Format, LaserArgs};
use gantrycomp::app::fit::{fit, FitRequest};
use gantrycomp::input::Source;
use gantrycomp::Result;

// The command's help text is the doc comment of its variant in main.rs.
#[derive(clap::Args)]
pub struct Args {
    /// Measurement files: project CSV, Renishaw .rtl or .rtx, Etalon
    /// exchange (picked by content), several at once; PATH=COMPONENT names a
    /// laser file's component (e.g. x1.rtl=EXX1).
    #[arg(long, required = true, num_args = 1.., value_parser = parse_source)]
    pub measured: Vec<Source>,
    /// Component name, e.g. EXX1.
    #[arg(long)]
    pub component: String,
    /// Use only this run id.
    #[arg(long)]
    pub run: Option<String>,
    /// Highest order tested (at least 1). Default: 5, or points − 2 when
    /// fewer points.
    #[arg(long, value_parser = parse_max_order)]
    pub max_order: Option<usize>,
    /// Significance level of the F-test for keeping a term, strictly
    /// between 0 and 1.
    #[arg(long, default_value_t = 0.05, value_parser = parse_alpha)]
    pub alpha: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Drop a reading that the outlier screen finds faulty (far from the
    /// curve of the other positions), with a warning naming its file, line
    /// and value, instead of refusing the data.
    #[arg(long)]
    pub drop_outliers: bool,
    #[command(flatten)]
    pub laser: LaserArgs,
}

pub fn run(a: Args) -> Result<()> {
    let component = parse_component(&a.component)?;
    let report = fit(&FitRequest {
        measured: &a.measured,
        read: a.laser.options(),
        component,
        run: a.run.as_deref(),
        max_order: a.max_order,
        alpha: a.alpha,
        drop_outliers: a.drop_outliers,
    })?;
    print(a.format, &report);
    Ok(())
}

/// `--alpha`: a probability strictly between 0 and 1 (a usage error
/// otherwise, exit 2, not an error of the measurement file).
fn parse_alpha(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(a) if a > 0.0 && a < 1.0 => Ok(a),
        Ok(a) => Err(format!(
            "{a} is not a significance level: it must lie strictly between 0 and 1, e.g. 0.05"
        )),
        Err(_) => Err(format!("`{s}` is not a number")),
    }
}

/// `--max-order`: an order of at least 1.
fn parse_max_order(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err("the highest order tested must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("`{s}` is not a whole number of at least 1")),
    }
}
