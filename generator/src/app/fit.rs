//! `gantrycomp fit`: one component's orthogonal-polynomial fit with its
//! ANOVA, and the direction test when the file holds both directions.

use super::pipeline::outliers;
use crate::analysis::fit::{fit as fit_curve, lack_of_fit, Fit, LackOfFit};
use crate::analysis::screen;
use crate::core::components::Component;
use crate::core::error::{Error, Result};
use crate::input::{self, ReadOptions, Source, Warning};
use crate::model::{directions, lack_of_fit_of, Directions};
use serde::Serialize;
use serde_json::{json, Value};
use std::fmt;

/// What to fit.
#[derive(Debug, Clone, Copy)]
pub struct FitRequest<'a> {
    /// Measurement files, any format; laser files that do not name their
    /// component are read as `component`.
    pub measured: &'a [Source],
    /// How to read them (what laser files do not record).
    pub read: ReadOptions<'a>,
    /// The component.
    pub component: Component,
    /// Only this run.
    pub run: Option<&'a str>,
    /// Highest order tested; `None`: 5, or points − 2 when fewer points.
    pub max_order: Option<usize>,
    /// Significance level of the F-test for keeping a term.
    pub alpha: f64,
    /// Drop a reading the outlier screen finds faulty (a warning names it)
    /// instead of refusing the data.
    pub drop_outliers: bool,
}

/// The fit of one component (JSON: `docs/contract.md` §3).
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// The component.
    pub component: Component,
    /// The ANOVA and the kept curve.
    pub fit: Fit,
    /// The direction test (all runs, both directions in the file).
    pub directions: Option<Directions>,
    /// Whether the kept curve follows the data (pure error from repeated
    /// passes when there are any, else the residuals' serial correlation).
    pub lack_of_fit: Option<LackOfFit>,
}

/// Fit one component; repeated passes are averaged per position first.
pub fn fit(req: &FitRequest<'_>) -> Result<FitReport> {
    let c = req.component;
    let read = ReadOptions {
        component: req.read.component.or(Some(c)),
        ..req.read
    };
    let mut m = input::read_many(req.measured, &read)?;
    let requested = req.max_order.unwrap_or(5);
    // The fit is made of the screened data (a faulty reading would sway
    // the F-test and the lack-of-fit verdict alike).
    if screen::screened(c) {
        let policy = outliers(req.drop_outliers);
        for d in screen::screen_component(&mut m, c, req.run, requested, policy)? {
            (read.warn)(&Warning::new(
                &m.file,
                Some(d.line),
                Some("value"),
                d.to_string(),
            ));
        }
    }
    let profile = m.profile(c, req.run)?;
    let xs: Vec<f64> = profile.iter().map(|p| p.pos_mm).collect();
    let ys: Vec<f64> = profile.iter().map(|p| p.value).collect();
    let order = req
        .max_order
        .unwrap_or_else(|| 5.min(xs.len().saturating_sub(2)).max(1));
    let f = fit_curve(&xs, &ys, order, req.alpha).map_err(|source| Error::Fit {
        path: m.file.clone(),
        component: c,
        source,
    })?;
    // The readers bound every value, so this does not happen; if it did, a
    // table of inf and NaN would be no answer.
    let finite = [
        f.beta0,
        f.total_ss,
        f.residual.ss,
        f.residual_band_um[0],
        f.residual_band_um[1],
    ]
    .into_iter()
    .chain(f.terms.iter().flat_map(|t| [t.beta, t.ss, t.p]))
    .all(|v| v.is_finite());
    if !finite {
        return Err(Error::input(
            &m.file,
            None,
            Some("value"),
            format!(
                "the fit of {c} overflows (its statistics are not finite numbers): the values or \
                 positions are too large"
            ),
        ));
    }
    // Both directions in the file (all runs): test whether they differ.
    let directions = if req.run.is_none() {
        directions(&m, c, req.alpha, &f.curve)?
    } else {
        None
    };
    // Repeats of one run are not repeats of the measurement.
    let lack_of_fit = if req.run.is_none() {
        lack_of_fit_of(&m, c, &profile, &f, req.alpha)
    } else {
        let counts: Vec<usize> = profile.iter().map(|p| p.count).collect();
        let terms = 1 + f.terms.iter().filter(|t| t.kept).count();
        lack_of_fit(&xs, &ys, &counts, (0.0, 0), &f.curve, terms, req.alpha)
    };
    Ok(FitReport {
        component: c,
        fit: f,
        directions,
        lack_of_fit,
    })
}

/// The fit's JSON object with `component` and, if tested, `directions`
/// and `lack_of_fit`.
impl Serialize for FitReport {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut v = serde_json::to_value(&self.fit).map_err(serde::ser::Error::custom)?;
        if let Value::Object(map) = &mut v {
            map.insert("component".into(), json!(self.component.name()));
            if let Some(d) = &self.directions {
                map.insert(
                    "directions".into(),
                    serde_json::to_value(d).map_err(serde::ser::Error::custom)?,
                );
            }
            if let Some(l) = &self.lack_of_fit {
                map.insert(
                    "lack_of_fit".into(),
                    serde_json::to_value(l).map_err(serde::ser::Error::custom)?,
                );
            }
        }
        v.serialize(s)
    }
}

/// The ANOVA table, the kept order and band, and the direction test.
impl fmt::Display for FitReport {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (c, f) = (self.component, &self.fit);
        let unit = c.unit();
        writeln!(
            out,
            "{c}: {} positions, orthogonal polynomials up to order {}, alpha {}",
            f.points, f.max_order, f.alpha
        )?;
        writeln!(out, "beta0 = {:.6} {unit}", f.beta0)?;
        writeln!(
            out,
            "order        beta            SS           F          p  kept"
        )?;
        for t in &f.terms {
            writeln!(
                out,
                "{:>5} {:>11.6} {:>13.4} {:>11} {:>10.3e}  {}",
                t.order,
                t.beta,
                t.ss,
                t.f.map_or("-".to_string(), |v| format!("{v:.3}")),
                t.p,
                if t.kept { "yes" } else { "no" }
            )?;
        }
        writeln!(
            out,
            "residual: SS {:.4}, df {}, MS {:.4}; total SS {:.4}",
            f.residual.ss, f.residual.df, f.residual.ms, f.total_ss
        )?;
        writeln!(
            out,
            "kept order {}; residual band [{:.3}, {:.3}] {unit}",
            f.order, f.residual_band_um[0], f.residual_band_um[1]
        )?;
        if let Some(d) = &self.directions {
            writeln!(
                out,
                "directions: F {:.3} on ({}, {}) df, p {:.3e}: {}; difference of degree {}, max |reverse − forward| {:.3} {unit}",
                d.f,
                d.df[0],
                d.df[1],
                d.p,
                if d.significant { "they differ" } else { "they agree" },
                d.difference_degree,
                d.max_difference
            )?;
        }
        if let Some(l) = &self.lack_of_fit {
            writeln!(out, "{}", l.describe(f.order, unit))?;
        }
        Ok(())
    }
}
