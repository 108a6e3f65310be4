//! `gantrycomp diagnose`: where the sim-to-real gap lies, which unmodelled
//! effect causes it, and how far it shrinks once that effect is added.

use super::pipeline;
use super::write::write_file;
use crate::core::components::{Component, Kind};
use crate::core::error::{Error, Result};
use crate::core::machine::Machine;
use crate::diagnose::{analyse, Report};
use crate::effects::file::{Compensation, EffectsFile, Entry, Provenance};
use crate::input::{self, ReadOptions, Source};
use crate::input::{Measurements, Point};
use crate::model::{first_order_tool_error_um, Errors};
use serde::Serialize;
use std::collections::BTreeSet;
use std::fmt;
use std::path::Path;

/// What to diagnose.
#[derive(Debug, Clone, Copy)]
pub struct DiagnoseRequest<'a> {
    /// Measurements the simulation is built from (files of any format).
    pub calibration: &'a [Source],
    /// Measurements of the real machine under other conditions.
    pub measured: &'a [Source],
    /// Machine configuration; `None`: the built-in machine.
    pub machine: Option<&'a Path>,
    /// Also write an SVG of the gap against the factor of the top cause.
    pub plot: Option<&'a Path>,
    /// How to read the files (what laser files do not record).
    pub read: ReadOptions<'a>,
    /// Also write the accepted effects as an effects file (what `generate
    /// --effects` reads).
    pub effects_out: Option<&'a Path>,
}

/// The diagnosis (JSON: `docs/contract.md` §5).
#[derive(Debug, Clone, Serialize)]
#[serde(transparent)]
pub struct Diagnosis(pub Report);

/// Diagnose, and write the plot if asked. `progress` hears what runs.
pub fn diagnose(req: &DiagnoseRequest<'_>, progress: &dyn Fn(&str)) -> Result<Diagnosis> {
    let machine = pipeline::load_machine(req.machine)?;
    // The diagnosis compares feeds and times: laser files need them.
    let read = ReadOptions {
        full_rows: true,
        ..req.read
    };
    let cal = input::read_many(req.calibration, &read)?;
    let real = input::read_many(req.measured, &read)?;
    check_comparable(&cal, &real)?;
    check_calibrated(&cal, &real, &machine)?;
    progress(&format!("diagnosing {} points ...", real.points.len()));
    let d = analyse(&cal, &real, &machine)?;
    if let Some(path) = req.plot {
        write_file(path, d.plot(&machine).as_bytes())?;
    }
    if let Some(path) = req.effects_out {
        let fitted_on = format!(
            "calibration {}, measured {}",
            cal.file.display(),
            real.file.display()
        );
        let file = effects_file(&d.report, &machine.name, &fitted_on);
        write_file(path, file.to_toml().as_bytes())?;
    }
    Ok(Diagnosis(d.report))
}

/// An entry of a drive smaller than this share of the largest entry of the
/// same effect is left out of the effects file (and named in its
/// comments): an effect of one drive shows small fitted values on the
/// others, which are the noise's, not a compensation.
const MIN_DRIVE_SHARE: f64 = 0.25;

/// The effects file of a diagnosis: the compensation of every effect of
/// the accepted set, with its share and held-out gain; an empty file that
/// says why when the verdict accepts none.
pub fn effects_file(report: &Report, machine: &str, fitted_on: &str) -> EffectsFile {
    let mut file = EffectsFile::new(Some(machine.to_string()));
    file.comments
        .push(format!("written by gantrycomp diagnose from {fitted_on}"));
    let top = report.cause.first();
    // The accepted set, each effect with its compensation from the joint
    // fit: an effect the set does not keep (no held-out gain beyond its
    // uncertainty) is no compensation, whatever `cause` ranks first.
    let mut accepted: Vec<(&[Compensation], Provenance)> = Vec::new();
    if let Some(set) = report.set.as_ref().filter(|s| !s.effects.is_empty()) {
        file.comments.push(format!(
            "the set's joint held-out shrink {:.1} %; left {:.3} µm RMS",
            set.held_out_shrink_pct, set.left_rms_um
        ));
        for i in &set.indistinct {
            file.comments.push(format!(
                "{} kept, {} explains the same gap: {}",
                i.kept, i.alternative, i.separate_by
            ));
        }
        for e in &set.effects {
            let se = standard_errors(&e.parameters);
            if !se.is_empty() {
                file.comments
                    .push(format!("{} standard errors: {se}", e.effect));
            }
            accepted.push((
                e.compensation.as_slice(),
                Provenance {
                    share_pct: Some(e.share_pct()),
                    held_out_shrink_pct: Some(e.held_out_gain_pct),
                    fitted_on: Some(fitted_on.to_string()),
                    ..Provenance::default()
                },
            ));
        }
    }
    if accepted.is_empty() {
        file.comments.push(format!(
            "no effect accepted: the verdict is `{}`",
            top.map_or("none", |c| c.effect.as_str())
        ));
        return file;
    }
    for (entries, provenance) in accepted {
        let largest = entries.iter().map(size).fold(0.0, f64::max);
        for e in entries {
            // A drift that grows without end has no compensation a plan can
            // hold (`generate` refuses it): named, so that the rest of the
            // file still goes into the plan.
            if matches!(e, Compensation::ThermalRate { until_s: None, .. }) {
                file.comments.push(format!(
                    "not written (a drift that grows without end cannot be compensated: log the \
                     machine temperature for the temperature form, or measure until the warm-up \
                     settles): {}",
                    e.summary()
                ));
                continue;
            }
            if size(e) < MIN_DRIVE_SHARE * largest {
                file.comments.push(format!(
                    "left out (below {:.0} % of the largest entry of {}): {}",
                    100.0 * MIN_DRIVE_SHARE,
                    e.name(),
                    e.summary()
                ));
                continue;
            }
            file.entries.push(Entry {
                effect: e.clone(),
                provenance: provenance.clone(),
                line: None,
            });
        }
    }
    file
}

/// The standard errors of the diagnosis's parameters in words, for the
/// reviewer (`name of ± se unit`, comma separated).
fn standard_errors(params: &[crate::effects::Param]) -> String {
    params
        .iter()
        .filter_map(|p| {
            let se = p.se?;
            Some(match &p.of {
                Some(of) => format!("{} {of} ± {se:.3} {}", p.name, p.unit),
                None => format!("{} ± {se:.3} {}", p.name, p.unit),
            })
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The size of an entry, to compare the entries of one effect: its
/// parameter in the effect's own unit (the same for every drive).
fn size(e: &Compensation) -> f64 {
    match *e {
        Compensation::Reversal { b_um, .. } => b_um.abs(),
        Compensation::ServoLag { um_per_m_min, .. } => um_per_m_min.abs(),
        Compensation::ThermalTemperature { um_per_m_per_k, .. } => um_per_m_per_k.abs(),
        Compensation::ThermalWarmup { um_per_m, .. } => um_per_m.abs(),
        Compensation::ThermalRate { um_per_m_per_h, .. } => um_per_m_per_h.abs(),
        Compensation::Pitch { amplitude_um, .. } => amplitude_um.abs(),
        // One entry per effect: nothing to compare.
        _ => f64::INFINITY,
    }
}

/// A diagnosis compares the calibration with other runs of the same
/// components: the same points twice, or no component in common, have no
/// gap to explain, and any answer would be noise read as a cause.
fn check_comparable(cal: &Measurements, real: &Measurements) -> Result<()> {
    // The same rows, wherever they are in the file.
    let key = |p: &Point| {
        format!(
            "{} {} {:?} {:?} {:e} {:e} {:?} {:?} {:e}",
            p.run,
            p.component,
            p.axis,
            p.direction,
            p.feed_mm_min,
            p.time_s,
            p.temp_c,
            p.pos_mm,
            p.value
        )
    };
    let rows = |m: &Measurements| {
        let mut v: Vec<String> = m.points.iter().map(key).collect();
        v.sort();
        v
    };
    if rows(cal) == rows(real) {
        return Err(Error::input(
            &real.file,
            None,
            None,
            format!(
                "holds the same measurements as the calibration {}: the diagnosis compares the \
                 calibration with runs under other conditions (other feeds, times, temperatures, \
                 positions)",
                cal.file.display()
            ),
        ));
    }
    // A tool-centre component is simulated from any geometric one.
    let calibrated = cal.components();
    let simulated = |c: Component| {
        calibrated.contains(&c)
            || (!c.is_geometric() && calibrated.iter().any(|k| k.is_geometric()))
    };
    let measured = real.components();
    if !measured.iter().any(|&c| simulated(c)) {
        let names = |v: &[Component]| v.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ");
        return Err(Error::input(
            &real.file,
            None,
            Some("component"),
            format!(
                "no component in common with the calibration {} (it holds {}, the calibration {}): \
                 the simulation of an uncalibrated component is zero, so its whole error would \
                 read as a gap",
                cal.file.display(),
                names(&measured),
                names(&calibrated)
            ),
        ));
    }
    Ok(())
}

/// Below this weight (µm per µm or µrad: a lever under 1 mm) a component
/// does not count among those a tool-centre value depends on: 1 µrad times
/// it is under 1 nm.
const LEAST_WEIGHT: f64 = 1e-3;

/// What the simulation of `p` depends on that `calibrated` lacks: the
/// components of its tool-centre relation (§1 of the contract, at its
/// position, with the machine's tool offset) or the geometric component
/// itself. A component at the start of its own axis (position 0, where a
/// laser profile is zeroed: the datum) reads 0 there measured or not.
fn lacking(machine: &Machine, p: &Point, calibrated: &BTreeSet<Component>) -> Vec<Component> {
    let tool = match p.component {
        Component::TX => Some(0),
        Component::TY => Some(1),
        Component::TZ => Some(2),
        _ => None,
    };
    let needs: Vec<Component> = match tool {
        None if p.component.kind() == Kind::Squareness => Vec::new(),
        None => vec![p.component],
        Some(k) => Component::ALL
            .iter()
            .copied()
            .filter(|c| c.is_geometric())
            .filter(|&c| {
                let mut e = Errors::default();
                e.set(c, 1.0);
                let w = first_order_tool_error_um(
                    &e,
                    p.pos_mm,
                    &machine.gantry,
                    machine.tool.offset_mm,
                )[k];
                w.abs() >= LEAST_WEIGHT
            })
            .filter(|c| c.moving_axis().is_none_or(|a| p.pos_mm[a.index()] != 0.0))
            .collect(),
    };
    needs
        .into_iter()
        .filter(|c| !calibrated.contains(c))
        .collect()
}

/// Every component the simulation of the measured runs depends on is in
/// the calibration. An uncalibrated one is simulated as zero, so its whole
/// contribution (a straightness, a squareness times its lever) would read
/// as a gap, and the diagnosis would explain it by an effect (an Abbe lever
/// of metres): an error naming the components, the first row that needs
/// them and its position.
fn check_calibrated(cal: &Measurements, real: &Measurements, machine: &Machine) -> Result<()> {
    let calibrated: BTreeSet<Component> = cal.components().into_iter().collect();
    let mut missing: BTreeSet<Component> = BTreeSet::new();
    let mut first: Option<(&Point, Vec<Component>)> = None;
    // Runs hold few distinct positions of the other axes: one check per
    // component and position.
    let mut seen: BTreeSet<(Component, [u64; 3])> = BTreeSet::new();
    for p in &real.points {
        if !seen.insert((p.component, p.pos_mm.map(f64::to_bits))) {
            continue;
        }
        let lack = lacking(machine, p, &calibrated);
        if lack.is_empty() {
            continue;
        }
        missing.extend(lack.iter().copied());
        if first.is_none() {
            first = Some((p, lack));
        }
    }
    let Some((p, lack)) = first else {
        return Ok(());
    };
    let names = |v: &mut dyn Iterator<Item = &Component>| {
        v.map(|c| c.name()).collect::<Vec<_>>().join(", ")
    };
    let [x, y, z] = p.pos_mm;
    Err(Error::input(
        &real.file,
        Some(p.line),
        Some("component"),
        format!(
            "{} at x = {x}, y = {y}, z = {z} mm depends on {}, which the calibration {} does \
             not hold (not calibrated: {} in all): the simulation would read them as zero and \
             their whole contribution as a gap to explain. Add their measurements to the \
             calibration, or diagnose runs that need only calibrated components",
            p.component,
            names(&mut lack.iter()),
            cal.file.display(),
            names(&mut missing.iter())
        ),
    ))
}

/// The report's text.
impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}
