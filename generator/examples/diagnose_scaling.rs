//! Time of the diagnosis against the size of the campaign: the bench's
//! campaign ([`gantrycomp::bench::diagnosis_campaign`]) of 10³ … N points
//! on the built-in machine, each diagnosed once.
//!
//! Usage: `cargo run --release --example diagnose_scaling [MAX_POINTS]
//! [MIN_POINTS]` (default 10⁶ and 10³).

use gantrycomp::core::machine::Machine;
use gantrycomp::input::{builtin, Measurements};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let max: usize = std::env::args()
        .nth(1)
        .map(|v| v.parse())
        .transpose()?
        .unwrap_or(1_000_000);
    let min: usize = std::env::args()
        .nth(2)
        .map(|v| v.parse())
        .transpose()?
        .unwrap_or(1_000);
    let machine = Machine::builtin();
    let mut n = min;
    let mut last: Option<(usize, f64)> = None;
    while n <= max {
        let (cal, real) = gantrycomp::bench::diagnosis_campaign(
            builtin::MEASUREMENTS_CSV.as_bytes(),
            &machine,
            n,
            7,
        )?;
        let cal = Measurements::from_bytes(cal.as_bytes(), Path::new("<calibration>"))?;
        let real = Measurements::from_bytes(real.as_bytes(), Path::new("<campaign>"))?;
        let t = Instant::now();
        let r = gantrycomp::diagnose::diagnose(&cal, &real, &machine)?;
        let s = t.elapsed().as_secs_f64();
        let ratio = last.map_or(String::new(), |(m, ls)| {
            format!(
                ", ×{:.1} time for ×{:.0} points",
                s / ls,
                real.points.len() as f64 / m as f64
            )
        });
        println!(
            "{} points: {s:.3} s (first cause {}{ratio})",
            real.points.len(),
            r.cause.first().map_or("-", |c| c.effect.as_str())
        );
        last = Some((real.points.len(), s));
        n *= 10;
    }
    Ok(())
}
