//! `gantrycomp eval`: run a plan on the runtime at master positions from a
//! file, as the axis card would.

use crate::core::error::{Error, Result};
use crate::input::csv_field;
use crate::input::positions;
use crate::lower::RuntimePlan;
use crate::plan::{CompensationPlan, PLAN_FORMAT_VERSION};
use gantrycomp_runtime as rt;
use std::fmt;
use std::path::Path;

/// The runtime's number path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NumberPath {
    /// Double precision (the PLC's LREAL).
    F64,
    /// Single precision, from the binary image.
    F32,
}

/// What to evaluate.
#[derive(Debug, Clone, Copy)]
pub struct EvalRequest<'a> {
    /// Plan JSON written by `gantrycomp generate`.
    pub plan: &'a Path,
    /// Positions CSV (`input::positions`).
    pub positions: &'a Path,
    /// Number path.
    pub path: NumberPath,
    /// Rows are consecutive cycles (slew limit and fault hold apply);
    /// otherwise each row is a settled cycle (clamp only).
    pub sequence: bool,
}

/// One evaluated cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalRow {
    /// Master positions, mm.
    pub q_mm: [f64; 3],
    /// Offset of each slave, µm.
    pub offsets_um: Vec<f64>,
    /// The runtime's status word.
    pub status: u16,
}

/// The evaluation: one row per input row; prints as CSV with each slave's
/// offset (µm) and command (mm) and the status word.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Slave names, in plan order.
    pub slaves: Vec<String>,
    /// Master axis of each slave.
    pub masters: Vec<usize>,
    /// The cycles.
    pub rows: Vec<EvalRow>,
}

/// Evaluate a plan at the positions of a file.
pub fn eval(req: &EvalRequest<'_>) -> Result<Evaluation> {
    let plan = read_plan(req.plan)?;
    // What the checks of `read_plan` do not cover, the runtime refuses:
    // named with the file.
    let mut runtime = RuntimePlan::from_plan(&plan)
        .map_err(|e| Error::input(req.plan, None, None, e.to_string()))?;
    if !req.sequence {
        // A settled cycle: the slew limit can reach any clamped offset.
        runtime.limits.max_step_um = 2.0 * runtime.limits.max_offset_um;
    }
    let names: Vec<String> = plan.temperatures.iter().map(|t| t.name.clone()).collect();
    let rows = positions::read(req.positions, &names)?;
    let masters: Vec<usize> = runtime.slaves.iter().map(|s| s.master as usize).collect();
    let n = masters.len();
    let out = match req.path {
        NumberPath::F64 => {
            let view = runtime.view()?;
            run(view, &rows, req.sequence, |x| x, n)
        }
        NumberPath::F32 => {
            let image = runtime.image()?;
            // The axis card's buffers: what eval accepts, the card loads.
            let mut buf = Box::new(rt::image::CardPlanBuf::<f32>::new());
            let view = runtime.load_card_f32(&image, &mut buf)?;
            run(view, &rows, req.sequence, |x| x as f32, n)
        }
    };
    Ok(Evaluation {
        slaves: runtime.slave_names.clone(),
        masters,
        rows: out,
    })
}

/// Run the rows through an engine on `view` (a fresh engine per row unless
/// `sequence`).
fn run<T: rt::Real>(
    view: rt::PlanView<'_, T>,
    rows: &[positions::Row],
    sequence: bool,
    to: impl Fn(f64) -> T,
    slaves: usize,
) -> Vec<EvalRow> {
    let mut engine = rt::Engine::new(view);
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        if !sequence {
            engine = rt::Engine::new(view);
        }
        let x = rt::Inputs::new(r.q_mm.map(&to), r.v_mm_min.map(&to))
            .with_temperatures(r.temp_c.map(&to))
            .with_time_on(to(r.t_on_s));
        let o = engine.cycle_with(&x);
        out.push(EvalRow {
            q_mm: r.q_mm,
            offsets_um: o.offsets_um[..slaves].iter().map(|x| x.to_f64()).collect(),
            status: o.status.0,
        });
    }
    out
}

/// A plan written by `gantrycomp generate` (`plan.json`), of the layout
/// version this gantrycomp writes.
fn read_plan(path: &Path) -> Result<CompensationPlan> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.starts_with(&rt::image::MAGIC) {
        return Err(Error::input(
            path,
            None,
            None,
            "this is a binary plan image (runtime/plan.bin, for the axis card); eval reads the \
             plan JSON that generate writes beside it (plan.json)",
        ));
    }
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Err(Error::input(
            path,
            None,
            None,
            "not a plan JSON: the file is not UTF-8 text (eval reads the plan.json that generate \
             writes)",
        ));
    };
    // The version first: a plan of another layout may fail to parse for
    // reasons that would only confuse.
    let line_of = |key: &str| {
        text.lines()
            .position(|l| l.contains(&format!("\"{key}\"")))
            .map(|i| i as u64 + 1)
    };
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        Error::input(
            path,
            Some(e.line() as u64),
            None,
            format!("not a plan JSON: {e}"),
        )
    })?;
    match value
        .get("format_version")
        .and_then(serde_json::Value::as_u64)
    {
        // Format 1 (position terms only) reads as format 2 without its
        // optional parts.
        Some(v) if v == 1 || v == u64::from(PLAN_FORMAT_VERSION) => {}
        v => {
            return Err(Error::input(
                path,
                line_of("format_version"),
                Some("format_version"),
                format!(
                    "{}: this gantrycomp reads plan format_version 1 and \
                     {PLAN_FORMAT_VERSION} (regenerate the plan with it)",
                    v.map_or("missing or not a whole number".to_string(), |v| format!(
                        "format_version {v}"
                    ))
                ),
            ))
        }
    }
    let plan: CompensationPlan = serde_json::from_value(value)
        .map_err(|e| Error::input(path, None, None, format!("not a compensation plan: {e}")))?;
    // Format 1 has position terms only: a format-2 part in it is an edit
    // that the version does not admit.
    let format_2 = !plan.temperatures.is_empty()
        || !plan.periodic_tables.is_empty()
        || !plan.tables_2d.is_empty()
        || !plan.time_tables.is_empty()
        || plan
            .slaves
            .iter()
            .flat_map(|s| &s.terms)
            .any(|t| t.input.is_some() || t.effect.is_some());
    if plan.format_version == 1 && format_2 {
        return Err(Error::input(
            path,
            line_of("format_version"),
            Some("format_version"),
            "format_version 1 has no temperatures, periodic, 2-D or time tables or term \
             inputs, but the plan has some (write format_version 2)"
                .to_string(),
        ));
    }
    check_plan(path, text, &plan)?;
    Ok(plan)
}

/// What `generate` guarantees of a plan and a hand-edited one may break,
/// checked at the field (and its line) before the runtime sees it: the
/// runtime's own errors name neither the file nor, for a grid that
/// differs, the table that was changed (it named the first table it
/// compared with).
fn check_plan(path: &Path, text: &str, plan: &CompensationPlan) -> Result<()> {
    let line_of = |needle: &str| {
        text.lines()
            .position(|l| l.contains(needle))
            .map(|i| i as u64 + 1)
    };
    let bad =
        |key: &str, needle: &str, msg: String| Error::input(path, line_of(needle), Some(key), msg);
    if !(plan.cycle_time_s.is_finite() && plan.cycle_time_s > 0.0) {
        return Err(bad(
            "cycle_time_s",
            "\"cycle_time_s\"",
            format!(
                "{} s: the control cycle must be a positive time",
                plan.cycle_time_s
            ),
        ));
    }
    if plan.masters.is_empty() {
        return Err(bad(
            "masters",
            "\"masters\"",
            "no master axes: every table and slave follows one".into(),
        ));
    }
    for (i, m) in plan.masters.iter().enumerate() {
        if plan.masters[..i].iter().any(|n| n.axis == m.axis) {
            return Err(bad(
                "masters",
                "\"masters\"",
                format!("master axis {} is given twice", m.axis),
            ));
        }
        if !(m.stroke_mm.is_finite() && m.stroke_mm > 0.0) {
            return Err(bad(
                "masters",
                "\"stroke_mm\"",
                format!(
                    "master {}: stroke {} mm, must be positive",
                    m.axis, m.stroke_mm
                ),
            ));
        }
    }
    for (i, sl) in plan.slaves.iter().enumerate() {
        if plan.slaves[..i].iter().any(|o| o.name == sl.name) {
            return Err(bad(
                "slaves",
                &format!("\"{}\"", sl.name),
                format!(
                    "two slaves are named `{}`: every slave drive once (its offsets would be \
                     two columns of one name)",
                    sl.name
                ),
            ));
        }
    }
    // The tables of one master share one grid (the runtime indexes them
    // once per cycle): the table that differs from most of them is the
    // one named.
    for m in &plan.masters {
        let on: Vec<&crate::plan::Table> =
            plan.tables.iter().filter(|t| t.master == m.axis).collect();
        let grid = |t: &crate::plan::Table| {
            (
                t.start_mm.to_bits(),
                t.spacing_mm.to_bits(),
                t.values.len(),
                t.positions_mm
                    .as_ref()
                    .map(|p| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>()),
            )
        };
        let common = on
            .iter()
            .map(|t| grid(t))
            .max_by_key(|g| on.iter().filter(|t| grid(t) == *g).count());
        let Some(common) = common else { continue };
        let shared = on.iter().filter(|t| grid(t) == common).count();
        if let Some(t) = on.iter().find(|t| grid(t) != common) {
            return Err(bad(
                "tables",
                &format!("\"{}\"", t.name),
                format!(
                    "table {} has {} values from {} mm every {} mm, the other {} table{} of \
                     master {} {} from {} mm every {} mm: the tables of one master share \
                     one grid (was the table edited?)",
                    t.name,
                    t.values.len(),
                    t.start_mm,
                    t.spacing_mm,
                    shared,
                    if shared == 1 { "" } else { "s" },
                    m.axis,
                    if shared == 1 {
                        format!("has {}", common.2)
                    } else {
                        format!("have {}", common.2)
                    },
                    f64::from_bits(common.0),
                    f64::from_bits(common.1)
                ),
            ));
        }
        for t in &on {
            let n = t.values.len();
            let lens = [
                ("slopes", t.slopes.len()),
                ("curvatures", t.curvatures.len()),
            ];
            for (what, len) in lens {
                if len != 0 && len != n {
                    return Err(bad(
                        "tables",
                        &format!("\"{}\"", t.name),
                        format!("table {}: {len} {what} for {n} values", t.name),
                    ));
                }
            }
        }
    }
    Ok(())
}

impl fmt::Display for Evaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "x_mm,y_mm,z_mm")?;
        // Slave names come from the plan file: quoted where CSV needs it.
        for n in &self.slaves {
            write!(
                f,
                ",{},{}",
                csv_field(&format!("{n}_offset_um")),
                csv_field(&format!("{n}_command_mm"))
            )?;
        }
        writeln!(f, ",status")?;
        for r in &self.rows {
            let q = r.q_mm;
            write!(f, "{},{},{}", q[0], q[1], q[2])?;
            for (o, &m) in r.offsets_um.iter().zip(&self.masters) {
                write!(f, ",{o},{}", q[m] + o * 1e-3)?;
            }
            writeln!(f, ",{}", r.status)?;
        }
        Ok(())
    }
}
