//! Renishaw `.rtl` (LaserXL / CARTO linear data, ASCII export): sections
//! opened by `NAME::` marker lines (`HEADER`, `TARGET DATA`, `USER-TEXT`,
//! `RUNS`, `DEVIATIONS`, optional `ENVIRONMENT`, others skipped), `Key:
//! value` lines, the table `run target deviation`, `EOF::` at the end.
//!
//! Mapping (`docs/contract.md` §8): one row per reading, in file order;
//! the deviation is µm, actual − target (the contract's sign; `negate`
//! flips it); odd runs travel in the order of the `Targets` list, even runs
//! back (unless `Flags` mark the file unidirectional), and the order of the
//! list gives the sign: ascending is `+`. Readings are keyed by run and
//! target index, never by row position (reverse runs are stored in travel
//! order). Run ids `<file stem>/r<run>`. `time_s` and `temp_c` are
//! interpolated over the readings between the start and end values of the
//! `ENVIRONMENT` section (`Date Time`; the fitted `Mat temp` sensors).

use super::laser::{self, At};
use super::{
    Direction, FileRequest, Format, Measurements, MoveAxis, Parsed, Point, MAX_ABS_POSITION_MM,
    TRAVEL_TOLERANCE_MM,
};
use crate::core::components::Component;
use crate::core::error::{show, Result};
use std::collections::BTreeMap;

/// `.rtl` in the format table of [`crate::input`].
pub(super) const FORMAT: Format = Format {
    name: "Renishaw .rtl",
    extensions: &["rtl"],
    detect,
    parse,
};

/// A material sensor at this value, start and end, is not fitted.
const NO_SENSOR_C: f64 = -10.0;
/// The material temperatures a reading may have, °C: the span of the
/// sensors a laser system fits to a machine, with margin. Beyond it (below
/// absolute zero, a sentinel of another writer, a unit mix-up) the mean
/// would be a number no machine had, silently.
const MATERIAL_RANGE_C: [f64; 2] = [-40.0, 100.0];

/// The first non-blank line is `HEADER::` (the `.rtx` format, which starts
/// the same way, is tried first).
fn detect(bytes: &[u8]) -> bool {
    laser::starts_with_header(bytes)
}

/// One section: the line of its marker and its non-blank lines, trimmed.
struct Section<'a> {
    line: u64,
    lines: Vec<(u64, &'a str)>,
}

/// One reading of the table.
struct Reading<'a> {
    line: u64,
    run: i64,
    target: usize,
    deviation: &'a str,
}

/// Reads one `.rtl` file: its frame, its sections, the runs checked
/// complete, then one point per reading.
fn parse(bytes: &[u8], req: &FileRequest<'_>) -> Result<Parsed> {
    let at = At(req.path);
    let text = laser::decode(bytes);
    let body: Vec<(u64, &str)> = laser::lines(&text)
        .into_iter()
        .enumerate()
        .map(|(i, l)| (i as u64 + 1, l.trim()))
        .collect();
    let last_line = (body.len() as u64).max(1);
    check_frame(at, &body, last_line)?;
    let sections = sections(at, &body)?;
    let section = |name: &str| {
        sections
            .get(name)
            .ok_or_else(|| at.at(last_line, name, format!("section `{name}::` is missing")))
    };
    let (target_data, runs, deviations) = (
        section("TARGET DATA")?,
        section("RUNS")?,
        section("DEVIATIONS")?,
    );

    for sec in [target_data, runs] {
        unique_keys(at, sec, |_| true)?;
    }
    if let Some(sec) = sections.get("ENVIRONMENT") {
        unique_keys(at, sec, |_| true)?;
    }
    // Free text otherwise: only the key this reader takes from it.
    if let Some(sec) = sections.get("USER-TEXT") {
        unique_keys(at, sec, |k| k == "axis")?;
    }
    let targets = Targets::read(at, target_data)?;
    let axis_text = sections.get("USER-TEXT").and_then(|sec| {
        sec.lines.iter().find_map(|&(n, s)| {
            laser::key_value(s).and_then(|(k, _, v)| (k == "axis").then_some((n, v)))
        })
    });
    let (run_count, run_count_line) = run_count(at, runs)?;
    let (table_line, mut readings) = table(at, deviations, run_count, targets.positions.len())?;
    let env = Environment::read(at, sections.get("ENVIRONMENT"))?;

    let present = complete_runs(
        at,
        &readings,
        (run_count, run_count_line),
        table_line,
        targets.positions.len(),
    )?;

    let component = laser::drive_component(req, axis_text, last_line)?;
    targets.check_travel(at, component, req.options.travel_mm)?;
    let feed_mm_min = laser::feed(req)?;
    if req.options.full_rows && env.clock_s.is_none() {
        (req.options.warn)(&at.warning(
            None,
            "Date Time",
            "the file has no ENVIRONMENT `Date Time`: its readings get time_s = 0",
        ));
    }

    if targets.unidirectional {
        drop_placeholder_runs(req, &present, &mut readings, table_line)?;
    }

    let points = points(req, &targets, &env, component, feed_mm_min, &readings)?;
    Ok(Parsed {
        measurements: Measurements {
            file: req.path.to_path_buf(),
            points,
        },
        start_s: env.clock_s.map(|[s, _]| s),
    })
}

/// Checks the frame of the file before its content: the first non-blank
/// line is `HEADER::` and an `EOF::` line exists. A truncated file's last
/// row is usually broken too, so "truncated" is said before anything else.
fn check_frame(at: At<'_>, body: &[(u64, &str)], last_line: u64) -> Result<()> {
    match body.iter().find(|(_, s)| !s.is_empty()) {
        None => return Err(at.at(1, "HEADER", "empty file")),
        Some((n, s)) if *s != "HEADER::" => {
            return Err(at.at(
                *n,
                "HEADER",
                format!(
                    "expected `HEADER::` as the first line, found `{}`",
                    short(s)
                ),
            ))
        }
        Some(_) => {}
    }
    if !body.iter().any(|(_, s)| *s == "EOF::") {
        return Err(at.at(
            last_line,
            "EOF",
            "file is truncated: it ends without the `EOF::` line",
        ));
    }
    Ok(())
}

/// Splits the numbered, trimmed lines into sections by their `NAME::`
/// markers, keyed by name. Lines before the first marker are ignored;
/// nothing but blank lines may follow `EOF::`, and no section appears twice.
fn sections<'a>(at: At<'_>, body: &[(u64, &'a str)]) -> Result<BTreeMap<&'a str, Section<'a>>> {
    let mut sections: BTreeMap<&str, Section<'_>> = BTreeMap::new();
    let mut current: Option<&str> = None;
    let mut after_eof = false;
    for &(n, s) in body {
        if after_eof {
            if !s.is_empty() {
                return Err(at.at(
                    n,
                    "EOF",
                    format!("content after the `EOF::` line: `{}`", short(s)),
                ));
            }
            continue;
        }
        if let Some(name) = laser::marker(s) {
            if name == "EOF" {
                after_eof = true;
                continue;
            }
            if sections.contains_key(name) {
                return Err(at.at(n, name, format!("section `{name}::` appears twice")));
            }
            sections.insert(
                name,
                Section {
                    line: n,
                    lines: Vec::new(),
                },
            );
            current = Some(name);
            continue;
        }
        if let Some(sec) = current.and_then(|c| sections.get_mut(c)) {
            if !s.is_empty() {
                sec.lines.push((n, s));
            }
        }
    }
    Ok(sections)
}

/// No key of `sec` for which `checked` holds (its lower-cased, blank
/// collapsed form) is given twice: the reader would take one of the two
/// values without a word (a repeated `Mat temp 1` was a third sensor).
fn unique_keys(at: At<'_>, sec: &Section<'_>, checked: impl Fn(&str) -> bool) -> Result<()> {
    let mut first: BTreeMap<String, u64> = BTreeMap::new();
    for &(n, s) in &sec.lines {
        let Some((key, raw, _)) = laser::key_value(s) else {
            continue;
        };
        if !checked(&key) {
            continue;
        }
        if let Some(line) = first.insert(key, n) {
            return Err(at.at(
                n,
                raw,
                format!("`{raw}` is given twice (first on line {line}): give it once"),
            ));
        }
    }
    Ok(())
}

/// The sorted run numbers of the readings, checked against `Run-count`
/// (value and line): every run in 1..Run-count is present, each with a
/// reading at every one of the `target_count` targets.
fn complete_runs(
    at: At<'_>,
    readings: &[Reading<'_>],
    (run_count, run_count_line): (i64, u64),
    table_line: u64,
    target_count: usize,
) -> Result<Vec<i64>> {
    let present: Vec<i64> = {
        let mut r: Vec<i64> = readings.iter().map(|r| r.run).collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    if present.len() as i64 != run_count {
        let list = present
            .iter()
            .map(i64::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        return Err(at.at(
            run_count_line,
            "Run-count",
            format!(
                "says {run_count} runs, DEVIATIONS hold {} (runs {list})",
                present.len()
            ),
        ));
    }
    let mut seen = vec![vec![false; target_count]; present.len()];
    for r in readings {
        let i = present.binary_search(&r.run).unwrap_or(0);
        if let Some(slot) = seen.get_mut(i).and_then(|v| v.get_mut(r.target)) {
            *slot = true;
        }
    }
    for (run, have) in present.iter().zip(&seen) {
        if let Some(t) = have.iter().position(|h| !h) {
            return Err(at.at(
                table_line,
                "target",
                format!("run {run} has no reading at target {}", t + 1),
            ));
        }
    }
    Ok(present)
}

/// Drops the runs of a unidirectional file whose readings are all zero,
/// with a warning each: one public writer stores such placeholder runs as
/// its "reverse" runs. A file of nothing but placeholders is an error.
fn drop_placeholder_runs(
    req: &FileRequest<'_>,
    present: &[i64],
    readings: &mut Vec<Reading<'_>>,
    table_line: u64,
) -> Result<()> {
    let at = At(req.path);
    let mut kept = Vec::new();
    for &run in present {
        let mut rows = readings.iter().filter(|r| r.run == run);
        let first = rows.clone().map(|r| r.line).min().unwrap_or(table_line);
        if rows.all(|r| r.deviation.parse::<f64>().is_ok_and(|v| v == 0.0)) {
            (req.options.warn)(&at.warning(
                Some(first),
                "run",
                format!(
                    "run {run} of a unidirectional file has only zero readings: \
                     placeholder, skipped"
                ),
            ));
        } else {
            kept.push(run);
        }
    }
    if kept.is_empty() {
        return Err(at.at(
            table_line,
            "run",
            "every run of this unidirectional file is an all-zero placeholder",
        ));
    }
    readings.retain(|r| kept.contains(&r.run));
    Ok(())
}

/// One point per reading, in file order: odd runs (all runs of a
/// unidirectional file) travel in list order, even runs back; `time_s`
/// (s from the start) and `temp_c` (°C) are interpolated linearly over the
/// readings between the environment's start and end values.
fn points(
    req: &FileRequest<'_>,
    targets: &Targets,
    env: &Environment,
    component: Component,
    feed_mm_min: f64,
    readings: &[Reading<'_>],
) -> Result<Vec<Point>> {
    let at = At(req.path);
    let forward = targets.forward();
    let reverse = match forward {
        Direction::Forward => Direction::Reverse,
        Direction::Reverse => Direction::Forward,
    };
    let stem = laser::stem(req.path);
    let axis = component.moving_axis();
    let move_axis = component.file_axis().map_or(MoveAxis::Xyz, MoveAxis::One);
    let n = readings.len();
    let mut points = Vec::with_capacity(n);
    for (k, r) in readings.iter().enumerate() {
        let frac = if n > 1 {
            k as f64 / (n - 1) as f64
        } else {
            0.0
        };
        let deviation = at.number(r.line, "deviation", r.deviation)?;
        let target_mm = targets.positions.get(r.target).copied().unwrap_or(0.0);
        points.push(Point {
            run: format!("{stem}/r{}", r.run),
            component,
            axis: move_axis,
            direction: if targets.unidirectional || r.run % 2 == 1 {
                forward
            } else {
                reverse
            },
            feed_mm_min,
            time_s: env.clock_s.map_or(0.0, |[s, e]| (e - s) * frac),
            temp_c: env.material_c.map(|[s, e]| s + (e - s) * frac),
            pos_mm: laser::position(req, axis, target_mm),
            value: if req.options.negate {
                -deviation
            } else {
                deviation
            },
            line: r.line,
        });
    }
    Ok(points)
}

/// At most 30 characters of a line, for messages.
fn short(s: &str) -> String {
    s.chars().take(30).collect()
}

/// The `TARGET DATA::` section.
struct Targets {
    /// Target positions in list order, mm.
    positions: Vec<f64>,
    /// The line of each target.
    lines: Vec<u64>,
    /// `Flags` with 1 as its second value.
    unidirectional: bool,
}

impl Targets {
    fn read(at: At<'_>, sec: &Section<'_>) -> Result<Targets> {
        let mut count: Option<(i64, u64)> = None;
        let mut list: Option<u64> = None;
        let mut positions = Vec::new();
        let mut lines = Vec::new();
        let mut flags = Vec::new();
        let mut in_list = false;
        for &(n, s) in &sec.lines {
            let numbers = match laser::key_value(s) {
                Some((key, _, value)) => {
                    in_list = false;
                    match key.as_str() {
                        "target-count" => count = Some((at.integer(n, "Target-count", value)?, n)),
                        "flags" => {
                            flags = value
                                .split_whitespace()
                                .map(|t| at.integer(n, "Flags", t))
                                .collect::<Result<_>>()?;
                        }
                        "targets" => {
                            list = Some(n);
                            in_list = true;
                        }
                        _ => {}
                    }
                    if !in_list {
                        continue;
                    }
                    value
                }
                None if in_list => s,
                None => {
                    return Err(at.at(n, "TARGET DATA", format!("unexpected line `{}`", short(s))))
                }
            };
            for tok in numbers.split_whitespace() {
                let field = format!("targets[{}]", positions.len() + 1);
                let p = at.number(n, &field, tok)?;
                if p.abs() > MAX_ABS_POSITION_MM {
                    return Err(at.at(
                        n,
                        &field,
                        format!("{} mm is beyond ±{MAX_ABS_POSITION_MM:e} mm", show(p)),
                    ));
                }
                positions.push(p);
                lines.push(n);
            }
        }
        let Some((count, count_line)) = count else {
            return Err(at.at(sec.line, "Target-count", "missing in TARGET DATA"));
        };
        let Some(list_line) = list else {
            return Err(at.at(sec.line, "Targets", "missing in TARGET DATA"));
        };
        if count < 1 {
            return Err(at.at(count_line, "Target-count", "must be at least 1"));
        }
        if positions.len() as i64 != count {
            return Err(at.at(
                count_line,
                "Target-count",
                format!(
                    "says {count} targets, the Targets list holds {}",
                    positions.len()
                ),
            ));
        }
        check_order(at, &positions, &lines, list_line)?;
        Ok(Targets {
            positions,
            lines,
            unidirectional: flags.get(1) == Some(&1),
        })
    }

    /// Every target within the travel of the component's axis (when the
    /// data are read for a machine), at the target's own line: the reading
    /// rows only repeat its index.
    fn check_travel(
        &self,
        at: At<'_>,
        component: Component,
        travel_mm: Option<[f64; 3]>,
    ) -> Result<()> {
        let (Some(travel), Some(axis)) = (travel_mm, component.moving_axis()) else {
            return Ok(());
        };
        let stroke = travel[axis.index()];
        let a = axis.name();
        for (i, (&p, &n)) in self.positions.iter().zip(&self.lines).enumerate() {
            if p < -TRAVEL_TOLERANCE_MM || p > stroke + TRAVEL_TOLERANCE_MM {
                return Err(at.at(
                    n,
                    &format!("targets[{}]", i + 1),
                    format!(
                        "{p} mm is outside the travel of axis {a}, 0 … {stroke} mm \
                         (`axes.{a}.stroke_mm` of the machine)"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The direction of the runs that travel in list order: `+` when the
    /// list ascends (or has one target), `-` when it descends.
    fn forward(&self) -> Direction {
        match (self.positions.first(), self.positions.last()) {
            (Some(a), Some(b)) if b < a => Direction::Reverse,
            _ => Direction::Forward,
        }
    }
}

/// The targets strictly ascending or strictly descending, in one pass:
/// odd runs travel the list in order and even runs back, so a list out of
/// order would make a run approach some targets from the other side than
/// its direction says (ISO 230-2 approaches every target of a run from one
/// side). Two equal targets are named as such.
fn check_order(at: At<'_>, positions: &[f64], lines: &[u64], list_line: u64) -> Result<()> {
    let ascending = match positions {
        [a, b, ..] => b > a,
        _ => return Ok(()),
    };
    for (i, w) in positions.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let line = lines.get(i + 1).copied().unwrap_or(list_line);
        if a == b {
            return Err(at.at(
                line,
                "Targets",
                format!(
                    "targets[{}] and targets[{}] are both {a} mm: positions must differ",
                    i + 1,
                    i + 2
                ),
            ));
        }
        if (b > a) != ascending {
            let (first, then) = if ascending {
                ("ascends", "descends")
            } else {
                ("descends", "ascends")
            };
            return Err(at.at(
                line,
                "Targets",
                format!(
                    "the Targets list is out of order: it {first} from targets[1], then {then} \
                     from targets[{}] = {a} mm to targets[{}] = {b} mm. Runs travel the list in \
                     order (odd runs) and back (even runs), so every target of a run must be \
                     approached from the same side: list the targets in travel order",
                    i + 1,
                    i + 2
                ),
            ));
        }
    }
    Ok(())
}

/// `Run-count` of the `RUNS::` section and its line.
fn run_count(at: At<'_>, sec: &Section<'_>) -> Result<(i64, u64)> {
    let found = sec.lines.iter().find_map(|&(n, s)| {
        laser::key_value(s).and_then(|(k, _, v)| (k == "run-count").then_some((n, v)))
    });
    let Some((line, v)) = found else {
        return Err(at.at(sec.line, "Run-count", "missing in RUNS"));
    };
    let count = at.integer(line, "Run-count", v)?;
    if count < 1 {
        return Err(at.at(line, "Run-count", "must be at least 1"));
    }
    Ok((count, line))
}

/// The table of `DEVIATIONS::`: the line of `Run Target Data:` and the
/// readings in file order, each checked (run and target in range, no
/// reading twice). Target indices come back 0-based.
fn table<'a>(
    at: At<'_>,
    sec: &Section<'a>,
    run_count: i64,
    target_count: usize,
) -> Result<(u64, Vec<Reading<'a>>)> {
    let mut lines = sec.lines.iter();
    let table_line = match lines.next() {
        Some(&(n, s)) => match laser::key_value(s) {
            Some((k, _, _)) if k == "run target data" => n,
            _ => {
                return Err(at.at(
                    n,
                    "DEVIATIONS",
                    format!("expected `Run Target Data:`, found `{}`", short(s)),
                ))
            }
        },
        None => return Err(at.at(sec.line, "Run Target Data", "missing in DEVIATIONS")),
    };
    let mut readings: Vec<Reading<'a>> = Vec::new();
    let mut first_at: BTreeMap<(i64, usize), u64> = BTreeMap::new();
    for &(n, s) in lines {
        let f: Vec<&str> = s.split_whitespace().collect();
        let [run, target, deviation] = f[..] else {
            return Err(at.at(
                n,
                "DEVIATIONS",
                format!(
                    "a reading has 3 fields (run target deviation), this line has {}",
                    f.len()
                ),
            ));
        };
        let run = at.integer(n, "run", run)?;
        let target = at.integer(n, "target", target)?;
        at.number(n, "deviation", deviation)?;
        if !(1..=run_count).contains(&run) {
            return Err(at.at(
                n,
                "run",
                format!("run {run} is outside 1..{run_count} (Run-count)"),
            ));
        }
        if !(1..=target_count as i64).contains(&target) {
            return Err(at.at(
                n,
                "target",
                format!("target index {target} is outside 1..{target_count} (Target-count)"),
            ));
        }
        let target = (target - 1) as usize;
        if let Some(first) = first_at.insert((run, target), n) {
            return Err(at.at(
                n,
                "target",
                format!(
                    "run {run} has a second reading at target {} (first at line {first})",
                    target + 1
                ),
            ));
        }
        readings.push(Reading {
            line: n,
            run,
            target,
            deviation,
        });
    }
    Ok((table_line, readings))
}

/// A fitted material sensor's start and end temperatures, °C: −10 at one
/// end only is the mark of a missing sensor beside a reading (a sensor is
/// fitted for the whole test or not at all; as −10 °C it would pull the
/// mean down by degrees), and each within [`MATERIAL_RANGE_C`].
fn check_sensor(at: At<'_>, n: u64, raw: &str, pair: [f64; 2]) -> Result<[f64; 2]> {
    if pair.contains(&NO_SENSOR_C) {
        return Err(at.at(
            n,
            raw,
            format!(
                "{} °C at the start, {} °C at the end: {NO_SENSOR_C} marks a sensor that is not \
                 fitted, at both ends; at one end only it is no temperature (write \
                 `{NO_SENSOR_C} {NO_SENSOR_C}` for a sensor not fitted, or the reading)",
                pair[0], pair[1]
            ),
        ));
    }
    let [lo, hi] = MATERIAL_RANGE_C;
    for (v, when) in pair.iter().zip(["start", "end"]) {
        if !(lo..=hi).contains(v) {
            return Err(at.at(
                n,
                raw,
                format!(
                    "{} °C at the {when} is no material temperature of a machine (expected \
                     {lo} … {hi} °C; {NO_SENSOR_C} at both ends marks a sensor not fitted)",
                    show(*v)
                ),
            ));
        }
    }
    Ok(pair)
}

/// What the `ENVIRONMENT::` section gives the rows.
#[derive(Default)]
struct Environment {
    /// Start and end of the test, s since 1970 (`Date Time`).
    clock_s: Option<[f64; 2]>,
    /// Mean of the fitted material sensors at the start and the end, °C.
    material_c: Option<[f64; 2]>,
}

impl Environment {
    fn read(at: At<'_>, sec: Option<&Section<'_>>) -> Result<Environment> {
        let Some(sec) = sec else {
            return Ok(Environment::default());
        };
        let mut env = Environment::default();
        let mut sensors: Vec<[f64; 2]> = Vec::new();
        for &(n, s) in &sec.lines {
            let Some((key, raw, value)) = laser::key_value(s) else {
                continue;
            };
            if key.starts_with("mat temp") {
                let v: Vec<&str> = value.split_whitespace().collect();
                let (Some(start), Some(end)) = (v.first(), v.get(1)) else {
                    return Err(at.at(n, raw, "expected the start and the end temperature"));
                };
                let pair = [at.number(n, raw, start)?, at.number(n, raw, end)?];
                if pair != [NO_SENSOR_C; 2] {
                    sensors.push(check_sensor(at, n, raw, pair)?);
                }
            } else if key == "date time" {
                let quoted: Vec<&str> = value.split('"').skip(1).step_by(2).collect();
                let [start, end] = quoted[..] else {
                    return Err(at.at(
                        n,
                        "Date Time",
                        "expected two quoted times, start and end: \"HH:MM Mon DD YYYY\"",
                    ));
                };
                let (Some(s), Some(e)) = (laser::clock_time_s(start), laser::clock_time_s(end))
                else {
                    return Err(at.at(
                        n,
                        "Date Time",
                        format!("cannot read `{start}` / `{end}` as `HH:MM Mon DD YYYY`"),
                    ));
                };
                if e < s {
                    return Err(at.at(
                        n,
                        "Date Time",
                        format!("the test ends (`{end}`) before it starts (`{start}`)"),
                    ));
                }
                env.clock_s = Some([s, e]);
            }
        }
        if !sensors.is_empty() {
            let k = sensors.len() as f64;
            env.material_c = Some([
                sensors.iter().map(|p| p[0]).sum::<f64>() / k,
                sensors.iter().map(|p| p[1]).sum::<f64>() / k,
            ]);
        }
        Ok(env)
    }
}
