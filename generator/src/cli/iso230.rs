//! `gantrycomp iso230`: ISO 230-2 evaluation of bidirectional positioning runs.

use super::{parse_component, parse_source, print, Format, LaserArgs};
use gantrycomp::app::iso230::iso230;
use gantrycomp::input::Source;
use gantrycomp::Result;

// The command's help text is the doc comment of its variant in main.rs.
#[derive(clap::Args)]
pub struct Args {
    /// Measurement files with + and - runs of a positioning component:
    /// project CSV, Renishaw .rtl or .rtx, Etalon exchange (picked by
    /// content); PATH=COMPONENT names a laser file's component.
    #[arg(long, required = true, num_args = 1.., value_parser = parse_source)]
    pub measured: Vec<Source>,
    /// A second measurement of the same targets (after compensation).
    #[arg(long, num_args = 1.., value_parser = parse_source)]
    pub after: Vec<Source>,
    /// Component (EXX1, EXX2, EYY, EZZ). Default: the one positioning
    /// component of the files (files of several must name one). Also the
    /// component of laser files that do not name theirs.
    #[arg(long)]
    pub component: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    #[command(flatten)]
    pub laser: LaserArgs,
}

pub fn run(a: Args) -> Result<()> {
    let component = a.component.as_deref().map(parse_component).transpose()?;
    print(
        a.format,
        &iso230(&a.measured, &a.after, component, &a.laser.options())?,
    );
    Ok(())
}
