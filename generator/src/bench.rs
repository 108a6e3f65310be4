//! `gantrycomp bench`: speed figures of the generator, printed by a command,
//! not asserted by timed tests. Each figure is the median of several timed
//! batches. (Runtime cycle figures: `cargo bench -p gantrycomp-tests`.)
//!
//! The diagnosis is timed on campaigns of 2 000, 10 000 and 100 000 points
//! ([`diagnose_scaling`] of a [`diagnosis_campaign`]: the built-in machine
//! with the feed-dependent error of its simulator, 36 runs of 10³ … 10⁶
//! points in all; the largest a dynamic laser capture at a 0.07 mm step), and on 200 000 rows in 18 181 runs of 11 points
//! ([`diagnose_many_runs`], with the peak memory).

use crate::backend::templates::Templates;
use crate::backend::{self, RenderContext};
use crate::core::error::Result;
use crate::core::machine::Machine;
use crate::input::{self, Measurements};
use crate::model::ErrorModel;
use crate::plan::{build_plan, CompensationPlan};
use serde::Serialize;
use std::fmt;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// One benchmark figure.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    /// What was timed.
    pub name: String,
    /// Median time per operation, ns.
    pub ns_per_op: f64,
}

fn median_ns<F: FnMut(usize)>(ops_per_batch: usize, batches: usize, mut f: F) -> f64 {
    let mut times = Vec::with_capacity(batches);
    f(ops_per_batch); // warm-up
    for _ in 0..batches {
        let t = Instant::now();
        f(ops_per_batch);
        times.push(t.elapsed().as_nanos() as f64 / ops_per_batch as f64);
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The figures, in the order they were measured.
#[derive(Debug, Clone, Serialize)]
#[serde(transparent)]
pub struct Figures(pub Vec<Figure>);

/// One line per figure, in ms from 1 ms up, else in ns.
impl fmt::Display for Figures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for fig in &self.0 {
            if fig.ns_per_op >= 1e6 {
                writeln!(f, "{:<64} {:>12.3} ms", fig.name, fig.ns_per_op / 1e6)?;
            } else {
                writeln!(f, "{:<64} {:>12.1} ns", fig.name, fig.ns_per_op)?;
            }
        }
        Ok(())
    }
}

/// [`run`] for the built-in machine and its bundled data, then
/// [`read_rtx`] of a 10⁶-sample capture and [`read_csv`] of a 10⁶-row
/// measurement CSV.
pub fn run_builtin() -> Result<Figures> {
    let mut figures = run(
        input::builtin::MEASUREMENTS_CSV.as_bytes(),
        &Machine::builtin(),
    )?;
    figures.push(read_rtx(1_000_000)?);
    figures.push(read_csv(1_000_000)?);
    figures.push(diagnose_many_runs(
        input::builtin::MEASUREMENTS_CSV.as_bytes(),
        &Machine::builtin(),
        200_000,
    )?);
    Ok(Figures(figures))
}

/// A campaign of about `rows` rows in runs of 11 points (a long campaign
/// or a dynamic capture cut into many short runs): EXX1 over its 11
/// targets 200 mm apart, runs alternating in direction with a reversal of
/// 1.5 µm, feeds 1000 … 6000 mm/min in turn, 0.3 µm of noise, a run every
/// 10 s. `rows / 11` runs.
pub fn many_runs_campaign(rows: usize, seed: u64) -> String {
    let mut rng = crate::analysis::predict::Rng::new(seed);
    let mut s = String::with_capacity(rows * 48 + 100);
    s.push_str("run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n");
    for run in 0..rows / 11 {
        let reverse = run % 2 == 1;
        let feed = [1000, 2000, 4000, 6000][run % 4];
        for i in 0..11 {
            let x = 200 * i;
            let v = -0.0475 * x as f64 + if reverse { 1.5 } else { 0.0 } + 0.3 * rng.normal();
            s.push_str(&format!(
                "b{run},EXX1,x,{},{feed},{},,{x},0,0,{v:.3}\n",
                if reverse { "-" } else { "+" },
                run * 10
            ));
        }
    }
    s
}

/// The peak resident memory of this process since the last reset, MB
/// (Linux: `VmHWM`, reset by writing 5 to `/proc/self/clear_refs`);
/// `None` elsewhere.
fn peak_rss_mb(reset: bool) -> Option<f64> {
    if reset {
        std::fs::write("/proc/self/clear_refs", "5").ok()?;
    }
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Time the diagnosis of a [`many_runs_campaign`] of `rows` rows against
/// the calibration `measured`, with its peak resident memory (the
/// campaign's rows already read, the diagnosis alone): the diagnosis is
/// linear in the rows whatever their split into runs.
pub fn diagnose_many_runs(measured: &[u8], machine: &Machine, rows: usize) -> Result<Figure> {
    let cal = Measurements::from_bytes(measured, Path::new("<bench calibration>"))?;
    let real = Measurements::from_bytes(
        many_runs_campaign(rows, 11).as_bytes(),
        Path::new("<bench campaign>"),
    )?;
    let before = peak_rss_mb(true);
    let t = Instant::now();
    let d = crate::diagnose::diagnose(&cal, &real, machine);
    let ns_per_op = t.elapsed().as_nanos() as f64;
    let peak = peak_rss_mb(false);
    d?;
    let memory = match (before, peak) {
        (Some(b), Some(p)) => format!(", peak memory {p:.0} MB ({b:.0} MB before)"),
        _ => String::new(),
    };
    Ok(Figure {
        name: format!(
            "diagnose {} rows in {} runs of 11{memory}",
            real.points.len(),
            rows / 11
        ),
        ns_per_op,
    })
}

/// A measurement CSV of `rows` rows: passes of EXX1 over 11 targets
/// 200 mm apart, a comment line every 1000 rows (so that the line numbers
/// of the records are not those the csv reader counts).
pub fn measurement_csv(rows: usize) -> Vec<u8> {
    let mut s = String::with_capacity(rows * 48 + 100);
    s.push_str("run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n");
    for i in 0..rows {
        if i % 1000 == 0 {
            s.push_str("# pass group\n");
        }
        let (pass, target) = (i / 11, i % 11);
        let x = 200 * target;
        // A slope of −0.0475 µm/mm and a deterministic ripple of ±0.3 µm.
        let v = -0.0475 * x as f64 + 0.3 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0);
        s.push_str(&format!(
            "r{pass},EXX1,x,+,2000,{},,{x},0,0,{v:.4}\n",
            pass * 10
        ));
    }
    s.into_bytes()
}

/// Time reading a `rows`-row measurement CSV from a file into measurement
/// rows (`input::read_many`: every field checked, every row's line found).
/// The file is written to the temporary folder and removed afterwards.
pub fn read_csv(rows: usize) -> Result<Figure> {
    let path = std::env::temp_dir().join(format!("gantrycomp-bench-{}.csv", std::process::id()));
    let io = |source| crate::core::error::Error::Io {
        path: path.clone(),
        source,
    };
    let bytes = measurement_csv(rows);
    std::fs::write(&path, &bytes).map_err(io)?;
    let sources = [input::Source::from(path.as_path())];
    let options = input::ReadOptions::default();
    let check = input::read_many(&sources, &options);
    let ns_per_op = median_ns(1, 3, |n| {
        for _ in 0..n {
            black_box(
                input::read_many(&sources, &options)
                    .map(|m| m.points.len())
                    .ok(),
            );
        }
    });
    std::fs::remove_file(&path).map_err(io)?;
    let read = check?.points.len();
    Ok(Figure {
        name: format!(
            "read a {read}-row measurement CSV ({} MB) into rows",
            bytes.len() / 1_000_000
        ),
        ns_per_op,
    })
}

/// A Renishaw `.rtx` dynamic capture of `samples` samples at 50 kHz (a
/// 2 Hz sine of 3 µm), laid out as `input/rtx.rs` reads it: CR LF header,
/// `Data:`, little-endian float64 samples, `EOF::`.
pub fn rtx_capture(samples: usize) -> Vec<u8> {
    let rate_hz = 50_000.0;
    let header = format!(
        "HEADER::\r\nOwner: CARTO-Dynamic\r\nFile Type: rtx\r\nVelocity: 0.0\r\n\
         Sample rate: 50000\r\nSample no: {samples}\r\nActual sample rate: 50000\r\n\r\n\
         USER-TEXT::\r\nAxis: X1\r\n\r\nData:\r\n"
    );
    let mut bytes = Vec::with_capacity(header.len() + 8 * samples + 7);
    bytes.extend_from_slice(header.as_bytes());
    for i in 0..samples {
        let v = 3.0 * (2.0 * std::f64::consts::PI * 2.0 * i as f64 / rate_hz).sin();
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(b"EOF::\r\n");
    bytes
}

/// Time reading a `samples`-sample `.rtx` capture from a file into
/// measurement rows (`input::read_many`: the file read, the format picked
/// by content, every sample checked and mapped). The file is written to
/// the temporary folder and removed afterwards.
pub fn read_rtx(samples: usize) -> Result<Figure> {
    let path = std::env::temp_dir().join(format!("gantrycomp-bench-{}.rtx", std::process::id()));
    let io = |source| crate::core::error::Error::Io {
        path: path.clone(),
        source,
    };
    std::fs::write(&path, rtx_capture(samples)).map_err(io)?;
    let sources = [input::Source::from(path.as_path())];
    let options = input::ReadOptions {
        rtx_unit: Some(input::RtxUnit::Um),
        ..input::ReadOptions::default()
    };
    let check = input::read_many(&sources, &options);
    let ns_per_op = median_ns(1, 5, |n| {
        for _ in 0..n {
            black_box(
                input::read_many(&sources, &options)
                    .map(|m| m.points.len())
                    .ok(),
            );
        }
    });
    std::fs::remove_file(&path).map_err(io)?;
    let read = check?.points.len();
    Ok(Figure {
        name: format!(
            "read a {read}-sample .rtx capture ({} MB) into rows",
            8 * samples / 1_000_000
        ),
        ns_per_op,
    })
}

/// Every output file of a model and plan (what `generate` computes), or
/// with `card: false` every one but the axis card's image (which refuses
/// plans over its buffer size).
fn outputs(
    model: &ErrorModel,
    plan: &CompensationPlan,
    machine: &Machine,
    t: &Templates,
    card: bool,
) -> bool {
    let backends: Vec<&dyn backend::Backend> = backend::all()
        .iter()
        .copied()
        .filter(|b| card || b.name() != "image")
        .collect();
    let files = RenderContext::new(model, plan, machine, t)
        .and_then(|ctx| backend::render_all(&ctx, &backends));
    black_box(files).is_ok()
}

/// Time fitting, plan building and output generation for the built-in machine.
pub fn run(measured_csv: &[u8], machine: &Machine) -> Result<Vec<Figure>> {
    let m = input::parse(measured_csv, Path::new("<bench>"))?;
    let model = ErrorModel::fit(&m, machine)?;
    let _: CompensationPlan = build_plan(&model, machine)?;
    let mut out = Vec::new();
    let templates = Templates::builtin()?;
    // The controller exports on their own: they resample every curve.
    let mut plain = machine.clone();
    plain.export.controllers.clear();
    out.push(Figure {
        name: "built-in machine: fit + plan + every output file but the controller exports".into(),
        ns_per_op: median_ns(3, 7, |n| {
            for _ in 0..n {
                let model = ErrorModel::fit(&m, &plain).ok();
                let files = model.and_then(|md| {
                    let plan = build_plan(&md, &plain).ok()?;
                    Some(outputs(&md, &plan, &plain, &templates, true))
                });
                black_box(files);
            }
        }),
    });
    let plan = build_plan(&model, machine)?;
    let mut every = machine.clone();
    every.export.controllers = vec!["all".into()];
    // What generate spends on the controller exports: every export's files
    // and then their reports (built once per plan, so the reports come
    // from the memo), timed cold (the memo forgotten before each run).
    let exports: Vec<&dyn backend::Backend> = backend::all()
        .iter()
        .copied()
        .filter(|b| backend::export::CONTROLLERS.contains(&b.name()))
        .collect();
    out.push(Figure {
        name: "built-in machine: every controller export (files and reports, cold)".into(),
        ns_per_op: median_ns(1, 5, |n| {
            for _ in 0..n {
                backend::export::forget_memo();
                let done = RenderContext::new(&model, &plan, &every, &templates).and_then(|ctx| {
                    backend::render_all(&ctx, &exports)?;
                    backend::export::reports(&ctx)
                });
                black_box(done.is_ok());
            }
        }),
    });
    {
        use crate::sim::{simulate_move, Move, SimSettings, Strategy, Truth};
        let truth = Truth {
            model: &model,
            effects: crate::sim::paper_truth_effects(),
        };
        let plan = build_plan(&model, machine)?;
        let mv = Move {
            from: [0.0; 3],
            to: [machine.axes.x.stroke_mm, 500.0, 0.0],
            feed_mm_min: 1000.0,
        };
        let s = SimSettings {
            dwell_s: 0.0,
            ..SimSettings::default()
        };
        for st in [Strategy::None, Strategy::NonDelay] {
            out.push(Figure {
                name: format!(
                    "simulate X 0→2000 mm at 1000 mm/min (120 s) at 4 kHz, {}",
                    st.name()
                ),
                ns_per_op: median_ns(1, 5, |n| {
                    for _ in 0..n {
                        black_box(simulate_move(machine, &truth, &plan, st, &mv, &s).ok());
                    }
                }),
            });
        }
    }
    let mut big = plain.clone();
    big.axes.x.cam_spacing_mm = big.axes.x.stroke_mm / 10_000.0;
    big.axes.y.cam_spacing_mm = big.axes.y.stroke_mm / 10_000.0;
    big.axes.z.cam_spacing_mm = big.axes.z.stroke_mm / 10_000.0;
    let big_model = ErrorModel::fit(&m, &big)?;
    let big_plan = build_plan(&big_model, &big)?;
    let points = big_plan
        .tables
        .iter()
        .map(|t| t.values.len())
        .max()
        .unwrap_or(0);
    out.extend(diagnose_scaling(measured_csv, machine, 1_000_000)?);
    out.push(Figure {
        name: format!("{points}-point tables: plan + every output file but the card image"),
        ns_per_op: median_ns(1, 5, |n| {
            for _ in 0..n {
                let files = build_plan(&big_model, &big)
                    .ok()
                    .map(|p| outputs(&big_model, &p, &big, &templates, false));
                black_box(files);
            }
        }),
    });
    Ok(out)
}

/// The diagnosis of [`diagnosis_campaign`]s of 10³, 10⁴, … up to `max`
/// points (a long dynamic capture: 36 runs of many points each), each
/// timed once, with its peak resident memory (the campaign already read)
/// and the growth of the time per ×10 points.
pub fn diagnose_scaling(measured: &[u8], machine: &Machine, max: usize) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    let mut last: Option<f64> = None;
    let mut n = 1_000;
    while n <= max {
        let (cal, real) = diagnosis_campaign(measured, machine, n, 7)?;
        let cal = Measurements::from_bytes(cal.as_bytes(), Path::new("<bench calibration>"))?;
        let real = Measurements::from_bytes(real.as_bytes(), Path::new("<bench campaign>"))?;
        let before = peak_rss_mb(true);
        let t = Instant::now();
        let d = crate::diagnose::diagnose(&cal, &real, machine);
        let ns_per_op = t.elapsed().as_nanos() as f64;
        let peak = peak_rss_mb(false);
        d?;
        let memory = match (before, peak) {
            (Some(b), Some(p)) => format!(", peak {p:.0} MB ({b:.0} MB before)"),
            _ => String::new(),
        };
        let growth = last.map_or(String::new(), |l| {
            format!(", ×{:.1} per ×10 points", ns_per_op / l)
        });
        out.push(Figure {
            name: format!(
                "diagnose a {}-point capture in 36 runs{growth}{memory}",
                real.points.len()
            ),
            ns_per_op,
        });
        last = Some(ns_per_op);
        n *= 10;
    }
    Ok(out)
}

/// A campaign for timing the diagnosis: `(calibration CSV, real CSV)` of
/// about `points` real points. The truth is the model fitted to `measured`
/// plus the simulator's feed-dependent error of every drive
/// ([`crate::sim::paper_truth_effects`]), measured with 0.2 µm of noise:
/// the calibration is `measured` itself; the real runs are EXX1, EXX2, EYY,
/// TX at three saddle positions and TZ along Y, each at 1000, 3000 and
/// 6000 mm/min in both directions, in random order over 8 hours.
pub fn diagnosis_campaign(
    measured: &[u8],
    machine: &Machine,
    points: usize,
    seed: u64,
) -> Result<(String, String)> {
    use crate::core::components::Component::{self, *};
    use crate::effects::State;
    let m = Measurements::from_bytes(measured, Path::new("<bench>"))?;
    let model = ErrorModel::fit(&m, machine)?;
    let effects = crate::sim::paper_truth_effects();
    let mut rng = crate::analysis::predict::Rng::new(seed);
    let head = "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n";
    let cal = String::from_utf8_lossy(measured).into_owned();
    let specs: [(Component, usize, f64); 6] = [
        (EXX1, 0, 0.0),
        (EXX2, 0, 0.0),
        (EYY, 1, 0.0),
        (TX, 0, 0.0),
        (TX, 0, 0.5),
        (TZ, 1, 1.0),
    ];
    let mut runs: Vec<(Component, usize, f64, f64, f64)> = Vec::new();
    for &(c, axis, other) in &specs {
        for feed in [1000.0, 3000.0, 6000.0] {
            for dir in [1.0, -1.0] {
                runs.push((c, axis, other, feed, dir));
            }
        }
    }
    let per_run = (points / runs.len()).max(3);
    let mut order: Vec<usize> = (0..runs.len()).collect();
    for i in (1..order.len()).rev() {
        let j = ((rng.uniform() * (i + 1) as f64) as usize).min(i);
        order.swap(i, j);
    }
    let mut real = String::from(head);
    for (slot, &k) in order.iter().enumerate() {
        let (c, axis, other, feed, dir) = runs[k];
        let t = 8.0 * 3600.0 * slot as f64 / runs.len() as f64;
        let stroke = [machine.axes.x.stroke_mm, machine.axes.y.stroke_mm][axis];
        for j in 0..per_run {
            let u = j as f64 / (per_run - 1) as f64;
            let s = if dir > 0.0 { u } else { 1.0 - u } * stroke;
            let mut pos = [0.0; 3];
            pos[axis] = s;
            if axis == 0 {
                pos[1] = other * machine.axes.y.stroke_mm;
            } else {
                pos[0] = other * machine.axes.x.stroke_mm;
            }
            let mut d = [1.0; 3];
            d[axis] = dir;
            let mut f = [0.0; 3];
            f[axis] = feed;
            let state = State {
                pos_mm: pos,
                dir: d,
                feed_mm_min: f,
                time_s: t,
                temp_c: None,
            };
            let mut e = model.errors_at(pos);
            for eff in &effects {
                for (drive, de) in [EXX1, EXX2, EYY, EZZ]
                    .iter()
                    .zip(eff.drive_error_um(&state))
                {
                    e.set(*drive, e.get(*drive) + de);
                }
            }
            let tool = crate::model::first_order_tool_error_um(
                &e,
                pos,
                &machine.gantry,
                machine.tool.offset_mm,
            );
            let v = match c {
                TX => tool[0],
                TZ => tool[2],
                c => e.get(c),
            } + 0.2 * rng.normal();
            real.push_str(&format!(
                "r{slot},{c},{},{},{feed},{t},,{},{},{},{v}\n",
                ["x", "y"][axis],
                if dir > 0.0 { "+" } else { "-" },
                pos[0],
                pos[1],
                pos[2]
            ));
        }
    }
    Ok((cal, real))
}
