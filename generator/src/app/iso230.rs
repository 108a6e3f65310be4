//! `gantrycomp iso230`: the ISO 230-2 evaluation of positioning runs, and
//! optionally of the same targets after compensation.

use crate::analysis::iso230::{evaluate, Iso230Comparison, Iso230Error};
use crate::core::components::{Component, Kind};
use crate::core::error::{Error, Result};
use crate::input::{self, ReadOptions, Source};

/// Evaluate `component` (`None`: the one positioning component of the
/// files; several are a usage error naming them) of `measured`, and of `after` if any. Laser files that do not
/// name their component are read as `component`.
pub fn iso230(
    measured: &[Source],
    after: &[Source],
    component: Option<Component>,
    read: &ReadOptions<'_>,
) -> Result<Iso230Comparison> {
    let read = ReadOptions {
        component: read.component.or(component),
        ..*read
    };
    let m = input::read_many(measured, &read)?;
    let c = match component {
        Some(c) => c,
        None => only_positioning_component(&m)?,
    };
    let before = evaluate(&m, c)?;
    let after = if after.is_empty() {
        None
    } else {
        let a = input::read_many(after, &read)?;
        let e = evaluate(&a, c)?;
        // Side by side only on the same targets: another set would compare
        // other places of the axis.
        let targets = |r: &crate::analysis::iso230::Iso230| -> Vec<f64> {
            r.targets.iter().map(|t| t.position_mm).collect()
        };
        let (tb, ta) = (targets(&before), targets(&e));
        let same = tb.len() == ta.len() && tb.iter().zip(&ta).all(|(x, y)| (x - y).abs() <= 1e-6);
        if !same {
            let list = |v: &[f64]| {
                let head: Vec<String> = v.iter().take(6).map(|x| x.to_string()).collect();
                format!(
                    "{}{}",
                    head.join(", "),
                    if v.len() > 6 { ", …" } else { "" }
                )
            };
            return Err(Error::input(
                &a.file,
                None,
                Some("x_mm"),
                format!(
                    "--after: {c} is measured at {} targets ({} mm), {} at {} targets ({} mm): ISO \
                     230-2 compares the same targets before and after",
                    ta.len(),
                    list(&ta),
                    m.file.display(),
                    tb.len(),
                    list(&tb)
                ),
            ));
        }
        Some(e)
    };
    Ok(Iso230Comparison { before, after })
}

/// The positioning component of files read without `--component`: the
/// only one there. ISO 230-2 evaluates one axis at a time, so files of
/// several (the two drives' `.rtl`) are a usage error that names them,
/// never an evaluation of the first alone.
fn only_positioning_component(m: &input::Measurements) -> Result<Component> {
    let found: Vec<Component> = m
        .components()
        .into_iter()
        .filter(|c| c.kind() == Kind::Positioning)
        .collect();
    match found[..] {
        [] => Err(Iso230Error::NoPositioningComponent {
            file: m.file.clone(),
        }
        .into()),
        [c] => Ok(c),
        _ => {
            let names: Vec<&str> = found.iter().map(|c| c.name()).collect();
            Err(Error::Usage(format!(
                "{} hold the positioning components {}: ISO 230-2 evaluates one at a time, name \
                 it with --component ({})",
                m.file.display(),
                names.join(", "),
                names.join(" or ")
            )))
        }
    }
}
