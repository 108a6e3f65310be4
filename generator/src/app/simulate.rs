//! `gantrycomp simulate`: the paper's experiments (no, delayed and
//! non-delay compensation) on a truth machine, the ISO 230-2 runs, the
//! direction tables and the drift campaign; the files of the results and
//! their text.
//!
//! phase B: the file layout of the results moves next to the simulator
//! (`sim/`) once `sim.rs` is split.

use super::pipeline;
use super::pipeline::outliers;
use super::write::{write_files, WriteOptions, Written};
use crate::backend::OutputFile;
use crate::core::error::Result;
use crate::core::machine::Machine;
use crate::core::plot::{svg, Series};
use crate::effects::file::{Compensation, EffectsFile};
use crate::effects::{Effect, Reversal, ServoLag};
use crate::input::{Measurements, ReadOptions, Source};
use crate::plan::CompensationPlan;
use crate::sim::{
    directional_plan, drift_campaign, paper_experiments, paper_truth_effects, positioning_runs,
    Campaign, CampaignRow, Experiments, Row, SimSettings, Strategy, Truth,
};
use serde::Serialize;
use serde_json::json;
use std::fmt;
use std::path::Path;

/// What to simulate.
#[derive(Debug, Clone, Copy)]
pub struct SimulateRequest<'a> {
    /// Machine configuration; `None`: the built-in machine.
    pub machine: Option<&'a Path>,
    /// Measurement files, any format; none: the bundled data of the
    /// built-in machine.
    pub measured: &'a [Source],
    /// How to read them (what laser files do not record).
    pub read: ReadOptions<'a>,
    /// Output folder; `None`: `out/<machine name>/sim`.
    pub out: Option<&'a Path>,
    /// Truth = fitted model only (no feed-dependent error).
    pub no_effects: bool,
    /// Transport delay of the traditional closed loop, PLC cycles.
    pub delay_cycles: usize,
    /// Drop a reading the outlier screen finds faulty (with a warning
    /// naming it) instead of refusing the data.
    pub drop_outliers: bool,
    /// Replace files at the outputs' paths that no manifest lists.
    pub force: bool,
    /// An effects file (what `diagnose --effects-out` wrote), replacing the
    /// machine's `[effects] file`: the paper's experiments also run with
    /// the plan that holds its effect terms.
    pub effects: Option<&'a Path>,
    /// An effects file whose entries are the truth machine's effects, in
    /// place of [`paper_truth_effects`] (servo lag and reversal: what the
    /// paper's experiments, at one temperature and on the calibrated
    /// positions, exercise). Ignored with `no_effects`.
    pub truth_effects: Option<&'a Path>,
}

/// One drift campaign: its scenario, settings and result per update strategy.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignRun {
    /// `linear` or `warm-up`.
    pub scenario: &'static str,
    /// The settings.
    pub settings: Campaign,
    /// One row per update strategy.
    pub rows: Vec<CampaignRow>,
}

/// The simulated experiments and campaigns, and where their files went.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The servo rate, Hz.
    pub servo_hz: f64,
    /// The delay of the traditional loop, PLC cycles.
    pub delay_cycles: usize,
    /// End-point errors per experiment, feed and drive.
    pub rows: Vec<Row>,
    /// The drift campaigns.
    pub campaigns: Vec<CampaignRun>,
    /// The files written.
    pub written: Written,
}

/// Simulate and write the files. `progress` hears what runs.
pub fn simulate(req: &SimulateRequest<'_>, progress: &dyn Fn(&str)) -> Result<Simulation> {
    let inputs = pipeline::load_from(req.machine, req.measured, &req.read)?;
    let effects = super::effects::load(req.machine, &inputs.machine, req.effects)?;
    let with_effects = match effects {
        Some(e) => Some(inputs.clone().plan_with_effects(
            req.read.warn,
            Some(e),
            outliers(req.drop_outliers),
        )?),
        None => None,
    };
    let planned = inputs.plan_with(req.read.warn, outliers(req.drop_outliers))?;
    let (machine, plan) = (&planned.machine, &planned.plan);
    let truth = Truth {
        model: &planned.model,
        effects: match (req.no_effects, req.truth_effects) {
            (true, _) => Vec::new(),
            (false, Some(p)) => truth_effects(req.machine, machine, p)?,
            (false, None) => paper_truth_effects(),
        },
    };
    let settings = SimSettings {
        delay_cycles: req.delay_cycles,
        trace_every: 400,
        ..SimSettings::default()
    };
    progress(&format!(
        "simulating the paper's experiments at {} Hz ...",
        settings.servo_hz
    ));
    let (mut rows, runs) = paper_experiments(machine, &truth, plan, &settings)
        .map_err(|e| pipeline::locate_setting(req.machine, e))?;
    if let Some(p) = &with_effects {
        progress("the same with the effect terms of the effects file ...");
        let (eff_rows, _) = paper_experiments(machine, &truth, &p.plan, &settings)
            .map_err(|e| pipeline::locate_setting(req.machine, e))?;
        for (r, e) in rows.iter_mut().zip(&eff_rows) {
            r.with_effects(e.non_delay_um, settings.scale_resolution_um);
        }
    }
    let mut files = vec![results_csv(&rows)];
    files.extend(experiment_files(&runs));
    files.extend(iso_files(machine, &truth, plan, &settings)?);
    // Direction tables: a bidirectional calibration of the drives at the
    // feed of the ISO runs, and the same runs with its plan.
    if !plan.direction_dependent() {
        files.extend(directional_files(
            &planned.measurements,
            machine,
            &truth,
            &settings,
        )?);
    }
    let (campaign_csv, campaigns) = campaigns(machine, &planned, &settings)
        .map_err(|e| pipeline::locate_setting(req.machine, e))?;
    files.push(campaign_csv);
    files.sort();
    let dir = req
        .out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("out").join(&machine.name).join("sim"));
    let written = write_files(&dir, "simulate", &files, WriteOptions { force: req.force })?;
    Ok(Simulation {
        servo_hz: settings.servo_hz,
        delay_cycles: req.delay_cycles,
        rows,
        campaigns,
        written,
    })
}

/// The truth machine's effects from the effects file at `path`, which must
/// belong to `machine` (see [`truth_of`]).
fn truth_effects(
    machine_path: Option<&Path>,
    machine: &Machine,
    path: &Path,
) -> Result<Vec<Effect>> {
    match super::effects::load(machine_path, machine, Some(path))? {
        Some(file) => truth_of(&file),
        None => Ok(Vec::new()),
    }
}

/// The truth machine's effects of an effects file: each entry is the error
/// the machine shows beyond its calibrated model, as for a plan, here put
/// into the machine instead of taken out of the commands. A `servo_lag` entry becomes the truth's
/// lag ([`ServoLag`]), which is the file's form on a moving axis; on an axis
/// the move leaves standing it keeps the lag of the last direction relative
/// to the reference feed, and the experiments report no such axis.
fn truth_of(file: &EffectsFile) -> Result<Vec<Effect>> {
    let at = |line: Option<u64>, key: &str, what: String| {
        crate::core::error::Error::input(&file.path, line, Some(key), what)
    };
    file.entries
        .iter()
        .map(|e| match e.effect {
            Compensation::ServoLag { offset_um, .. } | Compensation::Reversal { offset_um, .. }
                if offset_um != 0.0 =>
            {
                Err(at(
                    e.line,
                    "offset_um",
                    format!(
                        "a truth effect has no offset ({offset_um} µm here): an offset both \
                         directions share is part of the calibrated curve; remove the key"
                    ),
                ))
            }
            Compensation::ServoLag {
                drive,
                um_per_m_min,
                reference_feed_mm_min,
                ..
            } => Ok(Effect::from(ServoLag {
                drive,
                um_per_m_min,
                reference_feed_mm_min,
            })),
            Compensation::Reversal { drive, b_um, .. } => Ok(Effect::from(Reversal {
                drive,
                half_um: b_um / 2.0,
            })),
            ref other => Err(at(
                e.line,
                "kind",
                format!(
                    "simulate's truth takes servo_lag and reversal entries, not {}: the \
                     paper's experiments run at one temperature and time and on the \
                     calibrated positions; remove the entry (`--effects` gives a plan its terms)",
                    other.name()
                ),
            )),
        })
        .collect()
}

fn text_file(path: String, text: String) -> OutputFile {
    OutputFile::new(path, text)
}

/// `results.csv`: the end-point errors of every experiment.
fn results_csv(rows: &[Row]) -> OutputFile {
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let effects = rows.iter().any(|r| r.non_delay_effects_um.is_some());
    let mut csv = String::from(
        "experiment,feed_mm_min,drive,none_um,delayed_um,non_delay_um,improvement_pct",
    );
    if effects {
        csv.push_str(",non_delay_effects_um,improvement_effects_pct");
    }
    csv.push('\n');
    for r in rows {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{}",
            r.experiment,
            r.feed_mm_min,
            r.drive,
            r.none_um,
            r.delayed_um,
            r.non_delay_um,
            opt(r.improvement_pct)
        ));
        if effects {
            csv.push_str(&format!(
                ",{},{}",
                opt(r.non_delay_effects_um),
                opt(r.improvement_effects_pct)
            ));
        }
        csv.push('\n');
    }
    text_file("results.csv".into(), csv)
}

/// Per experiment and strategy an SVG of the geometric error along the
/// move, and for the space move the traces as CSV.
fn experiment_files(runs: &Experiments) -> Vec<OutputFile> {
    let mut files = Vec::new();
    for (exp, exp_runs) in runs {
        for st in Strategy::ALL {
            let si = Strategy::ALL.iter().position(|s| *s == st).unwrap_or(0);
            let mut series = Vec::new();
            for (mv, results) in exp_runs {
                let r = &results[si];
                let (axis, comp) = match *exp {
                    "y-move" => (1, 1),
                    _ => (0, 0),
                };
                let pts: Vec<(f64, f64)> = r
                    .trace
                    .iter()
                    .map(|s| (s.q_mm[axis], s.geometric_error_um[comp]))
                    .collect();
                series.push(Series::line(format!("{} mm/min", mv.feed_mm_min), pts));
                if *exp == "space" {
                    files.push(text_file(
                        format!("trace-space-{}-{}.csv", mv.feed_mm_min, st.name()),
                        trace_csv(r),
                    ));
                }
            }
            let (xl, yl) = match *exp {
                "y-move" => ("Y position, mm", "geometric tool-centre error TY, µm"),
                "x-move" => ("X position, mm", "geometric tool-centre error TX, µm"),
                _ => (
                    "X position along the space move, mm",
                    "geometric tool-centre error TX, µm",
                ),
            };
            files.push(text_file(
                format!("{exp}-{}.svg", st.name()),
                svg(
                    &format!("{exp}: {} compensation", st.name()),
                    xl,
                    yl,
                    &series,
                ),
            ));
        }
    }
    files
}

/// The trace of one move as CSV.
fn trace_csv(r: &crate::sim::MoveResult) -> String {
    let mut t = String::from(
        "t_s,x_mm,y_mm,z_mm,tx_um,ty_um,tz_um,gx_um,gy_um,gz_um,\
         offset_x1_um,offset_x2_um,offset_y_um,offset_z_um\n",
    );
    for s in &r.trace {
        let mut cells: Vec<String> = vec![s.t_s.to_string()];
        cells.extend(s.q_mm.iter().map(|v| v.to_string()));
        cells.extend(s.tool_error_um.iter().map(|v| v.to_string()));
        cells.extend(s.geometric_error_um.iter().map(|v| v.to_string()));
        cells.extend(s.offset_um.iter().map(|v| v.to_string()));
        t.push_str(&cells.join(","));
        t.push('\n');
    }
    t
}

const AXES: [(usize, &str); 3] = [(0, "x"), (1, "y"), (2, "z")];

/// ISO 230-2 positioning runs of each axis without and with non-delay
/// compensation, at 3000 mm/min, 5 passes each way.
fn iso_files(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    settings: &SimSettings,
) -> Result<Vec<OutputFile>> {
    let mut files = Vec::new();
    for st in [Strategy::None, Strategy::NonDelay] {
        for (axis, name) in AXES {
            let csv = positioning_runs(machine, truth, plan, st, axis, 3000.0, 5, settings)?;
            files.push(text_file(format!("iso230-{name}-{}.csv", st.name()), csv));
        }
    }
    Ok(files)
}

/// The bidirectional calibration and the ISO runs with its direction tables.
fn directional_files(
    m: &Measurements,
    machine: &Machine,
    truth: &Truth<'_>,
    settings: &SimSettings,
) -> Result<Vec<OutputFile>> {
    let (dplan, cal) = directional_plan(m, machine, truth, 3000.0, settings)?;
    let mut files = vec![text_file("calibration-bidirectional.csv".into(), cal)];
    for (axis, name) in AXES {
        let csv = positioning_runs(
            machine,
            truth,
            &dplan,
            Strategy::NonDelay,
            axis,
            3000.0,
            5,
            settings,
        )?;
        files.push(text_file(
            format!("iso230-{name}-non-delay-directional.csv"),
            csv,
        ));
    }
    Ok(files)
}

/// A warming machine: non-delay tables static or re-planned with the
/// predicted drift before every move (linear growth and a warm-up).
fn campaigns(
    machine: &Machine,
    planned: &pipeline::Planned,
    settings: &SimSettings,
) -> Result<(OutputFile, Vec<CampaignRun>)> {
    let mut runs = Vec::new();
    let mut csv = String::from("scenario,update,move,end_tx_um\n");
    for (scenario, tau) in [("linear", None), ("warm-up", Some(5400.0))] {
        let c = Campaign {
            warmup_tau_s: tau,
            ..Default::default()
        };
        let rows = drift_campaign(machine, &planned.model, &c, settings)?;
        for r in &rows {
            for (k, v) in r.end_tx_um.iter().enumerate() {
                csv.push_str(&format!("{scenario},{},{k},{v}\n", r.update));
            }
        }
        runs.push(CampaignRun {
            scenario,
            settings: c,
            rows,
        });
    }
    Ok((text_file("drift-campaign.csv".into(), csv), runs))
}

/// `{"drift_campaign": […], "experiments": […]}`, keys in alphabetical order.
impl Serialize for Simulation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let drift: Vec<serde_json::Value> = self
            .campaigns
            .iter()
            .map(|c| json!({"scenario": c.scenario, "settings": c.settings, "rows": c.rows}))
            .collect();
        json!({"experiments": self.rows, "drift_campaign": drift}).serialize(s)
    }
}

/// The end-point error table and each campaign's errors.
impl fmt::Display for Simulation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "end-point tool-centre errors, µm (servo {} Hz, delay {} PLC cycles)",
            self.servo_hz, self.delay_cycles
        )?;
        let effects = self.rows.iter().any(|r| r.non_delay_effects_um.is_some());
        let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.1} %"));
        writeln!(
            f,
            "experiment feed    drive   none      delayed   non-delay  improvement{}",
            if effects {
                "  +effects  improvement"
            } else {
                ""
            }
        )?;
        for r in &self.rows {
            write!(
                f,
                "{:<10} {:>6}  {:<5} {:>9.2} {:>9.2} {:>9.2} {:>11}",
                r.experiment,
                r.feed_mm_min,
                r.drive,
                r.none_um,
                r.delayed_um,
                r.non_delay_um,
                pct(r.improvement_pct)
            )?;
            if let Some(e) = r.non_delay_effects_um {
                write!(f, " {e:>9.2} {:>12}", pct(r.improvement_effects_pct))?;
            }
            writeln!(f)?;
        }
        for run in &self.campaigns {
            let c = &run.settings;
            writeln!(
                f,
                "\ndrift campaign ({}, {} µm/m/h{}): {} X moves every {} s, tables re-planned before each from the last {} drift measurements; end-point TX after the first four, µm",
                run.scenario,
                c.um_per_m_per_h,
                c.warmup_tau_s.map_or(String::new(), |t| format!(", τ {t} s")),
                c.moves,
                c.interval_s,
                c.window
            )?;
            writeln!(f, "update        rms      max")?;
            for r in &run.rows {
                writeln!(f, "{:<11} {:>6.2} {:>8.2}", r.update, r.rms_um, r.max_um)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::effects::Drive;

    #[test]
    fn truth_effects_take_a_reversal_as_half_its_value_and_a_lag_as_it_is() {
        // B is the + run minus the − run: +B/2 moving forward, −B/2 back.
        let file = EffectsFile::from_toml_str(
            "format_version = 1\n\n[[effect]]\nkind = \"reversal\"\ndrive = \"y\"\nb_um = 6.0\n\n\
             [[effect]]\nkind = \"servo_lag\"\ndrive = \"x2\"\num_per_m_min = 2.5\n\
             reference_feed_mm_min = 1500.0\n",
            Path::new("t.toml"),
        )
        .unwrap();
        let got = truth_of(&file).unwrap();
        assert_eq!(
            got,
            vec![
                Effect::from(Reversal {
                    drive: Drive::Y,
                    half_um: 3.0
                }),
                Effect::from(ServoLag {
                    drive: Drive::X2,
                    um_per_m_min: 2.5,
                    reference_feed_mm_min: 1500.0
                }),
            ]
        );
    }
}
