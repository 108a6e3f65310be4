//! The HTML report of a machine: one self-contained page (SVG plots inline,
//! also written as files) with the fitted components and their residual
//! bands, the cam tables, the compensation offsets, the ISO 230-2 figures
//! before and after compensation, and the simulated experiments.

use crate::analysis::iso230::{evaluate, Iso230};
use crate::core::components::Component;
use crate::core::error::Result;
use crate::core::machine::Machine;
use crate::effects::file::EffectsFile;
use crate::core::plot::{svg, Series, Style};
use crate::input::Measurements;
use crate::model::{ComponentModel, ErrorModel};
use crate::plan::{CompensationPlan, Table};
use crate::sim::{
    paper_experiments, paper_truth_effects, positioning_runs, Row, SimSettings, Strategy, Truth,
};
use std::fmt::Write;
use std::path::Path;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A figure of the report: file name, caption, SVG.
type Figure = (String, String, String);

/// The loop closed on the diagnosis: the accepted effects as an effects
/// file and the plan that holds their terms.
#[derive(Debug, Clone, Copy)]
pub struct Loop<'a> {
    /// The effects file of the diagnosis's accepted set.
    pub effects: &'a EffectsFile,
    /// The plan with their terms.
    pub plan: &'a CompensationPlan,
}

/// The report files (`index.html` and the SVGs), sorted; with `closing`,
/// the section of the loop closed on the diagnosis.
pub fn report(
    machine: &Machine,
    measurements: &Measurements,
    model: &ErrorModel,
    plan: &CompensationPlan,
    real: Option<&Measurements>,
    closing: Option<Loop<'_>>,
) -> Result<Vec<(String, String)>> {
    let mut figures: Vec<Figure> = Vec::new();
    let mut html = String::new();
    write_head(&mut html, machine, measurements, model, plan);

    // 1. Fitted components with their residual bands.
    write_fits(&mut html, &mut figures, measurements, model)?;
    let n_fit = figures.len();

    // 2. Cam tables.
    figures.extend(plan.tables.iter().map(table_figure));
    let n_tables = figures.len();

    // 3. Offsets of each slave along its own axis (other axes at mid-stroke).
    figures.push(offsets_figure(plan));

    // 4. ISO 230-2 before and after, and the simulated experiments.
    let truth = Truth {
        model,
        effects: paper_truth_effects(),
    };
    let settings = SimSettings::default();
    write_iso230(
        &mut html,
        &mut figures,
        machine,
        measurements,
        plan,
        &truth,
        &settings,
    )?;
    write_experiments(&mut html, machine, &truth, plan, &settings)?;

    if let Some(real) = real {
        write_diagnosis(&mut html, &mut figures, machine, measurements, real)?;
    }
    if let Some(l) = closing {
        write_loop(&mut html, machine, &truth, plan, l, &settings)?;
    }
    write_figures(&mut html, "Fitted components", &figures[..n_fit]);
    write_figures(&mut html, "Cam tables", &figures[n_fit..n_tables]);
    write_figures(
        &mut html,
        "Compensation and before/after",
        &figures[n_tables..],
    );
    html.push_str("</body>\n</html>\n");
    let mut files: Vec<(String, String)> = figures.into_iter().map(|(f, _, s)| (f, s)).collect();
    files.push(("index.html".into(), html));
    files.sort();
    Ok(files)
}

/// The head of the page (title, style) and the summary paragraph of what
/// was fitted and planned.
fn write_head(
    html: &mut String,
    machine: &Machine,
    measurements: &Measurements,
    model: &ErrorModel,
    plan: &CompensationPlan,
) {
    let name = esc(&machine.name);
    let _ = write!(
        html,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>gantrycomp report: {name}</title>\n\
         <style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}\
         td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}th{{background:#f3f3f3}}figure{{margin:1em 0}}\
         figcaption{{font-size:90%;color:#555}}</style>\n</head>\n<body>\n<h1>Compensation report: {name}</h1>\n"
    );
    let _ = writeln!(
        html,
        "<p>{} components fitted from {} measured points; unmodelled (taken as zero): {}. {} tables, slaves {}.</p>",
        model.components.len(),
        measurements.points.len(),
        if model.unmodelled.is_empty() {
            "none".to_string()
        } else {
            model.unmodelled.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ")
        },
        plan.tables.len(),
        plan.slaves.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", ")
    );
}

/// The table of fitted components and their residual bands, and the
/// figure of each fitted one.
fn write_fits(
    html: &mut String,
    figures: &mut Vec<Figure>,
    measurements: &Measurements,
    model: &ErrorModel,
) -> Result<()> {
    html.push_str("<h2>Measured errors, fitted curves and residual bands</h2>\n<table>\n<tr><th>component</th><th>positions</th><th>order</th><th>residual band</th><th>unit</th></tr>\n");
    for (c, cm) in &model.components {
        // `+ 0.0` turns −0 into 0 for printing.
        let band = cm
            .fit
            .as_ref()
            .map_or([0.0, 0.0], |f| f.residual_band_um)
            .map(|b| b + 0.0);
        let _ = writeln!(
            html,
            "<tr><td>{c}</td><td>{}</td><td>{}</td><td>[{:.3}, {:.3}]</td><td>{}</td></tr>",
            cm.positions,
            cm.fit
                .as_ref()
                .map_or("const".to_string(), |f| f.order.to_string()),
            band[0] + 0.0,
            band[1] + 0.0,
            c.unit()
        );
        if cm.fit.is_none() {
            continue;
        }
        figures.push(fit_figure(measurements, *c, cm, band)?);
    }
    html.push_str("</table>\n");
    Ok(())
}

/// The figure of fitted component `c`: the measured means, the fitted
/// curve and its residual band `band` (in the component's unit).
fn fit_figure(
    measurements: &Measurements,
    c: Component,
    cm: &ComponentModel,
    band: [f64; 2],
) -> Result<Figure> {
    let profile = measurements.profile(c, None)?;
    let (lo, hi) = (cm.curve.lo_mm(), cm.curve.hi_mm());
    let curve: Vec<(f64, f64)> = (0..=200)
        .map(|i| lo + (hi - lo) * i as f64 / 200.0)
        .map(|x| (x, cm.curve.eval(x)))
        .collect();
    let shifted = |d: f64| curve.iter().map(|&(x, y)| (x, y + d)).collect();
    let series = vec![
        Series {
            label: "measured (mean per position)".into(),
            points: profile.iter().map(|p| (p.pos_mm, p.value)).collect(),
            style: Style::Points,
        },
        Series::line("fitted", curve.clone()),
        Series {
            label: format!("band +{:.2}", band[1]),
            points: shifted(band[1]),
            style: Style::Dashed,
        },
        Series {
            label: format!("band {:.2}", band[0]),
            points: shifted(band[0]),
            style: Style::Dashed,
        },
    ];
    let axis = c.moving_axis().map_or("", |a| a.name());
    let lof = cm.lack_of_fit.as_ref().map_or(String::new(), |l| {
        format!(
            "; lack of fit (p = {:.1e}): the polynomial misses a residual shape of RMS {:.3} {} that a compensation from it keeps",
            l.p,
            l.residual_rms,
            c.unit()
        )
    });
    Ok((
        format!("fit-{}.svg", c.name()),
        format!("{c}: measured, fitted orthogonal polynomial, residual band{lof}"),
        svg(
            &format!("{c}"),
            &format!("{axis} position, mm"),
            c.unit(),
            &series,
        ),
    ))
}

/// The figure of cam table `t` (and of its reverse table, if any).
fn table_figure(t: &Table) -> Figure {
    let pts: Vec<(f64, f64)> = (0..t.values.len())
        .map(|i| (t.position_mm(i), t.values[i]))
        .collect();
    (
        format!("table-{}.svg", t.name),
        format!(
            "cam table {} ({:?}, {} points, interpolation bound {:.2e})",
            t.name,
            t.interpolation,
            t.values.len(),
            t.interp_bound
        ),
        svg(
            &format!("table {}", t.name),
            &format!("master {}, mm", t.master.name()),
            &format!("table value, {}", t.component.unit()),
            &std::iter::once(Series::line(
                if t.reverse.is_some() {
                    format!("{} moving +", t.name)
                } else {
                    t.name.clone()
                },
                pts,
            ))
            .chain(t.reverse.as_ref().map(|r| {
                Series {
                    label: format!("{} moving −", t.name),
                    points: (0..r.values.len())
                        .map(|i| (t.position_mm(i), r.values[i]))
                        .collect(),
                    style: Style::Dashed,
                }
            }))
            .collect::<Vec<_>>(),
        ),
    )
}

/// The figure of the offset (µm) of each slave along its own axis, the
/// other axes at mid-stroke.
fn offsets_figure(plan: &CompensationPlan) -> Figure {
    let mid = [0, 1, 2].map(|k| 0.5 * plan.masters.get(k).map_or(0.0, |m| m.stroke_mm));
    let mut off_series = Vec::new();
    for s in &plan.slaves {
        let a = s.master.index();
        let stroke = plan.masters.get(a).map_or(0.0, |m| m.stroke_mm);
        let pts = (0..=200)
            .map(|i| {
                let mut q = mid;
                q[a] = stroke * i as f64 / 200.0;
                (q[a], plan.offset_um(s, q))
            })
            .collect();
        off_series.push(Series::line(
            format!("{} (along {})", s.name, s.master.name()),
            pts,
        ));
    }
    (
        "offsets.svg".into(),
        "compensation offset of each slave along its own axis, the other axes at mid-stroke".into(),
        svg(
            "compensation offsets",
            "own-axis position, mm",
            "offset, µm",
            &off_series,
        ),
    )
}

/// The simulated positioning runs of the ISO 230-2 section: the truth
/// machine they run on and the plans they compare.
struct IsoRuns<'a> {
    /// The machine.
    machine: &'a Machine,
    /// The truth machine the runs are simulated on.
    truth: &'a Truth<'a>,
    /// Simulation settings.
    settings: &'a SimSettings,
    /// The plan of the report.
    plan: &'a CompensationPlan,
    /// Direction tables from a simulated bidirectional calibration, when
    /// the plan has none.
    directional: Option<&'a CompensationPlan>,
}

impl IsoRuns<'_> {
    /// ISO 230-2 figures of component `comp` from 5 simulated runs each way
    /// of `axis` (0 = X, 1 = Y, 2 = Z) at 3000 mm/min with plan `p` and
    /// strategy `st`.
    fn evaluate(
        &self,
        p: &CompensationPlan,
        st: Strategy,
        axis: usize,
        comp: Component,
    ) -> Result<Iso230> {
        let csv = positioning_runs(
            self.machine,
            self.truth,
            p,
            st,
            axis,
            3000.0,
            5,
            self.settings,
        )?;
        let m = Measurements::from_bytes(csv.as_bytes(), Path::new("<simulated runs>"))?;
        evaluate(&m, comp)
    }

    /// The figure and table rows of one axis (`name`, index `axis`, its
    /// positioning component `comp`): before and after compensation, and
    /// with direction tables if any.
    fn write_axis(
        &self,
        html: &mut String,
        figures: &mut Vec<Figure>,
        axis: usize,
        name: &str,
        comp: Component,
    ) -> Result<()> {
        let iso = |st: Strategy| self.evaluate(self.plan, st, axis, comp);
        let (before, after) = (iso(Strategy::None)?, iso(Strategy::NonDelay)?);
        let after_dir = self
            .directional
            .map(|p| self.evaluate(p, Strategy::NonDelay, axis, comp))
            .transpose()?;
        let mut ba = mean_series(&before, "before");
        ba.extend(mean_series(&after, "after"));
        if let Some(d) = &after_dir {
            ba.extend(mean_series(d, "direction tables"));
        }
        figures.push((
            format!("iso230-{}.svg", name.to_lowercase()),
            format!("{name}: mean positional deviations of the tool centre each way, before and after non-delay compensation (with the bundled plan, and with direction tables)"),
            svg(&format!("ISO 230-2, {name}"), "target, mm", "deviation, µm", &ba),
        ));
        let rows = [
            ("before", Some(&before)),
            ("after (non-delay)", Some(&after)),
            ("after (non-delay, direction tables)", after_dir.as_ref()),
        ];
        for (label, r) in rows.iter().filter_map(|(l, r)| r.map(|r| (*l, r))) {
            let _ = writeln!(
                html,
                "<tr><td>{name}</td><td>{label}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td></tr>",
                r.accuracy_um[2], r.repeatability_um[2], r.systematic_um[2], r.mean_range_um, r.reversal_um[0]
            );
        }
        Ok(())
    }
}

/// The mean positional deviation (µm) at each target of `r`, moving +
/// (line) and − (dashed), labelled `label`.
fn mean_series(r: &Iso230, label: &str) -> Vec<Series> {
    vec![
        Series::line(
            format!("{label} x̄↑"),
            r.targets
                .iter()
                .map(|t| (t.position_mm, t.mean_um[0]))
                .collect(),
        ),
        Series {
            label: format!("{label} x̄↓"),
            points: r
                .targets
                .iter()
                .map(|t| (t.position_mm, t.mean_um[1]))
                .collect(),
            style: Style::Dashed,
        },
    ]
}

/// The ISO 230-2 section: figures and table of X, Y and Z before and
/// after compensation, from simulated runs on the truth machine.
fn write_iso230(
    html: &mut String,
    figures: &mut Vec<Figure>,
    machine: &Machine,
    measurements: &Measurements,
    plan: &CompensationPlan,
    truth: &Truth<'_>,
    settings: &SimSettings,
) -> Result<()> {
    // Direction tables from a bidirectional calibration of the drives at
    // the feed of the runs (unless the plan has them already).
    let directional = if plan.direction_dependent() {
        None
    } else {
        Some(crate::sim::directional_plan(measurements, machine, truth, 3000.0, settings)?.0)
    };
    html.push_str("<h2>ISO 230-2 before and after compensation (simulated runs, 5 each way at 3000 mm/min)</h2>\n<table>\n<tr><th>axis</th><th></th><th>A</th><th>R</th><th>E</th><th>M</th><th>B</th></tr>\n");
    let runs = IsoRuns {
        machine,
        truth,
        settings,
        plan,
        directional: directional.as_ref(),
    };
    for (axis, (name, comp)) in [
        ("X", Component::EXX1),
        ("Y", Component::EYY),
        ("Z", Component::EZZ),
    ]
    .into_iter()
    .enumerate()
    {
        runs.write_axis(html, figures, axis, name, comp)?;
    }
    html.push_str(if directional.is_some() {
        "</table>\n<p>µm, bidirectional. With the plan of one-direction data, the reversal that remains is the feed-dependent, direction-signed error the static model does not hold (see the simulation section of the project README). Direction tables: the plan of a bidirectional calibration of the drives (3 passes each way at 3000 mm/min, simulated on the same truth machine), whose reverse tables the runtime selects by the master velocity; they remove the reversal at the calibrated feed, not the part that grows with feed.</p>\n"
    } else {
        "</table>\n<p>µm, bidirectional. The plan has direction tables from the measured data (both directions), which the runtime selects by the master velocity; what remains is the part of the direction-signed error that grows with feed, away from the calibrated feed.</p>\n"
    });
    Ok(())
}

/// The table of the simulated experiments in space (static end-point
/// errors, µm, of each strategy).
fn write_experiments(
    html: &mut String,
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    settings: &SimSettings,
) -> Result<()> {
    let (rows, _) = paper_experiments(machine, truth, plan, settings)?;
    html.push_str("<h2>Simulated experiments (static end-point errors, µm)</h2>\n<table>\n<tr><th>experiment</th><th>feed</th><th>axis</th><th>none</th><th>delayed</th><th>non-delay</th><th>improvement</th></tr>\n");
    for r in rows.iter().filter(|r: &&Row| r.experiment == "space") {
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td><td>{}</td></tr>",
            r.experiment,
            r.feed_mm_min,
            r.drive,
            r.none_um,
            r.delayed_um,
            r.non_delay_um,
            r.improvement_pct.map_or("-".to_string(), |v| format!("{v:.1} %"))
        );
    }
    html.push_str("</table>\n");
    Ok(())
}

/// The loop section: each accepted effect with its parameters, share and
/// held-out shrink and the terms it put into the plan, then the simulated
/// experiments with the plan without and with those terms.
fn write_loop(
    html: &mut String,
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    l: Loop<'_>,
    settings: &SimSettings,
) -> Result<()> {
    html.push_str("<h2>Closing the loop</h2>\n<p>The diagnosis's accepted effects as an effects file (what <code>diagnose --effects-out</code> writes) and the plan with their terms (<code>generate --effects</code>).</p>\n<table>\n<tr><th>effect</th><th>share</th><th>held-out shrink</th><th>terms added to the plan</th></tr>\n");
    let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1} %"));
    for e in &l.effects.entries {
        let name = e.effect.name();
        let drive = e.effect.drive();
        let mut added = Vec::new();
        for s in &l.plan.slaves {
            let kinds: Vec<&str> = s
                .terms
                .iter()
                .filter(|t| t.effect.as_deref() == Some(name))
                .filter(|t| drive.is_none_or(|d| t.component == d.component()))
                .map(term_kind)
                .collect();
            if !kinds.is_empty() {
                added.push(format!("{}: {}", s.name, kinds.join(", ")));
            }
        }
        let added = if added.is_empty() {
            "in the drive's own tables or the tool-offset levers".to_string()
        } else {
            added.join(", ")
        };
        let _ = writeln!(
            html,
            "<tr><td style=\"text-align:left\">{}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
            esc(&e.effect.summary()),
            pct(e.provenance.share_pct),
            pct(e.provenance.held_out_shrink_pct),
            esc(&added)
        );
    }
    html.push_str("</table>\n");
    let (rows, _) = paper_experiments(machine, truth, plan, settings)?;
    let (with, _) = paper_experiments(machine, truth, l.plan, settings)?;
    html.push_str("<p>The simulated experiments (end-point errors, µm; improvement over the delayed loop) with the plan without and with the effect terms:</p>\n<table>\n<tr><th>experiment</th><th>feed</th><th>axis</th><th>delayed</th><th>non-delay</th><th>improvement</th><th>non-delay with effects</th><th>improvement</th></tr>\n");
    for (r, w) in rows.iter().zip(&with).filter(|(r, _)| r.drive != "skew") {
        let mut r = r.clone();
        r.with_effects(w.non_delay_um, settings.scale_resolution_um);
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{:.2}</td><td>{}</td></tr>",
            r.experiment,
            r.feed_mm_min,
            r.drive,
            r.delayed_um,
            r.non_delay_um,
            pct(r.improvement_pct),
            w.non_delay_um,
            pct(r.improvement_effects_pct)
        );
    }
    html.push_str("</table>\n");
    Ok(())
}

/// What a term of an effect is, in a word or two.
fn term_kind(t: &crate::plan::Term) -> &'static str {
    use crate::plan::{Input, Source};
    match (&t.input, &t.source) {
        (Some(Input::Velocity { .. }), _) => "velocity term",
        (Some(Input::Direction { .. }), _) => "direction term",
        (Some(Input::Temperature { .. }), _) => "temperature term",
        (None, Source::Periodic { .. }) => "periodic table",
        (None, Source::Table2d { .. }) => "2-D table",
        (None, Source::TimeTable { .. }) => "time table",
        (None, Source::Table { .. }) => "table term",
        (None, Source::Constant { .. }) => "constant",
    }
}

/// The sim-to-real gap section: the diagnosis of `real` against the
/// calibration `measurements`, its causes, and its figure.
fn write_diagnosis(
    html: &mut String,
    figures: &mut Vec<Figure>,
    machine: &Machine,
    measurements: &Measurements,
    real: &Measurements,
) -> Result<()> {
    let diag = crate::diagnose::analyse(measurements, real, machine)?;
    let d = &diag.report;
    let _ = writeln!(
        html,
        "<h2>Sim-to-real gap ({})</h2>\n<p>gap RMS {:.3} µm, max {:.3} µm over {} points; noise floor {:.3} µm{}.</p>\n<table>\n<tr><th>cause</th><th>score</th><th>what it is</th><th>evidence</th><th>what to do</th></tr>",
        esc(&real.file.display().to_string()),
        d.gap.rms_um,
        d.gap.max_um,
        d.gap.points,
        d.noise_floor_um,
        d.noise_floor_urad
            .map_or(String::new(), |v| format!(", {v:.3} µrad"))
    );
    for c in &d.cause {
        let what = c.kind.map_or(
            match c.effect.as_str() {
                "none" => "the gap is at the noise floor",
                _ => "a real gap no effect of the library explains",
            },
            |k| k.definition().what(),
        );
        let _ = writeln!(
            html,
            "<tr><td>{}</td><td>{:.2}</td><td style=\"text-align:left\">{}</td><td style=\"text-align:left\">{}</td><td style=\"text-align:left\">{}</td></tr>",
            esc(&c.effect),
            c.score,
            esc(what),
            esc(&c.evidence),
            esc(&c.remedy)
        );
    }
    html.push_str("</table>\n");
    if let Some(a) = &d.after {
        let _ = writeln!(
            html,
            "<p>With {} added: held-out RMS {:.3} µm (before {:.3} µm), shrink {:.1} % ({}, {} folds, on the {}).</p>",
            esc(&a.effect),
            a.rms_um,
            a.before_rms_um,
            a.shrink_pct,
            esc(&a.scheme),
            a.folds,
            a.carrying()
        );
    }
    for l in &d.lack_of_fit {
        let _ = writeln!(
            html,
            "<p>Lack of fit: the calibration polynomial of {} does not follow its data (F = {:.2}, p = {:.1e}, residual RMS {:.3} {}); the simulation carries the calibration's residual table.</p>",
            l.component,
            l.f,
            l.p,
            l.residual_rms,
            l.component.unit()
        );
    }
    figures.push((
        "diagnosis.svg".into(),
        "sim-to-real gap against the factor of its top cause".into(),
        diag.plot(machine),
    ));
    Ok(())
}

/// A section of figures under heading `title`, each with its caption and a
/// link to its file.
fn write_figures(html: &mut String, title: &str, figs: &[Figure]) {
    let _ = writeln!(html, "<h2>{}</h2>", esc(title));
    for (file, caption, body) in figs {
        let _ = writeln!(
            html,
            "<figure id=\"{file}\">{body}<figcaption>{} (<a href=\"{file}\">{file}</a>)</figcaption></figure>",
            esc(caption)
        );
    }
}
