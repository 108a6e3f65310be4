//! The project's measurement CSV (`docs/contract.md`, §2): a header naming
//! the columns in any order, then one row per measured point; `#` starts a
//! comment line.
//!
//! Every rule of the format's "bad input" paragraph is an [`Error::Input`]
//! naming the file, the line and the column; on any error nothing is
//! returned, so no partial data reaches a fit.

use super::{Direction, FileRequest, Format, Measurements, MoveAxis, Parsed, Point};
use crate::core::components::{Axis, Component, Kind, UnknownComponent};
use crate::core::error::{Error, Result};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// The project CSV in the format table of [`crate::input`].
pub(super) const FORMAT: Format = Format {
    name: "measurement CSV",
    extensions: &["csv"],
    detect,
    parse: parse_file,
};

const REQUIRED: [&str; 10] = [
    "run",
    "component",
    "axis",
    "direction",
    "feed_mm_min",
    "time_s",
    "x_mm",
    "y_mm",
    "z_mm",
    "value",
];

/// Whether the first line that is not a comment or blank is a CSV header
/// naming the `component` and `value` columns.
fn detect(bytes: &[u8]) -> bool {
    let Some(header) = bytes
        .split(|&b| b == b'\n')
        .map(|l| l.trim_ascii())
        .find(|l| !l.is_empty() && l.first() != Some(&b'#'))
    else {
        return false;
    };
    let names: Vec<&[u8]> = header
        .split(|&b| b == b',')
        .map(|c| c.trim_ascii())
        .collect();
    names.contains(&&b"component"[..]) && names.contains(&&b"value"[..])
}

/// The CSV records everything the laser options supply: they are ignored.
fn parse_file(bytes: &[u8], req: &FileRequest<'_>) -> Result<Parsed> {
    Ok(Parsed {
        measurements: parse(bytes, req.path)?,
        start_s: None,
    })
}

/// Parse measurement CSV; `path` names it in errors.
fn parse(bytes: &[u8], path: &Path) -> Result<Measurements> {
    // Else "missing column `run`", which sends the user to the header.
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::input(
            path,
            None,
            None,
            if bytes.is_empty() {
                "the file is empty: no header, no measurements"
            } else {
                "the file holds only blank lines: no header, no measurements"
            },
        ));
    }
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(bytes);
    let headers = rdr
        .headers()
        .map_err(|e| csv_error(path, Some(1), &e, "cannot read the header line"))?
        .clone();
    let lines = Lines::new(bytes);
    let header_line = headers
        .position()
        .map(|p| lines.line_at(p.byte()))
        .unwrap_or(1);
    let columns = Columns::new(&headers, header_line, path)?;
    let mut points = Vec::new();
    let mut rec = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut rec) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                let line = e.position().map(|p| lines.line_at(p.byte()));
                return Err(csv_error(path, line, &e, "malformed row"));
            }
        }
        // csv counts lines without the comment lines; count them ourselves.
        let line = rec.position().map(|p| lines.line_at(p.byte())).unwrap_or(0);
        points.push(columns.point(&rec, line, path)?);
    }
    if points.is_empty() {
        return Err(Error::input(
            path,
            Some(header_line),
            None,
            "a header and no measurement rows: the file holds no data",
        ));
    }
    check_runs(&points, path)?;
    Ok(Measurements {
        file: path.to_path_buf(),
        points,
    })
}

/// Where each line of a file starts, to turn the byte offsets the csv reader
/// reports into line numbers in O(log n) (counting newlines from the start
/// for every record made reading quadratic in the file's length).
pub(super) struct Lines<'b> {
    bytes: &'b [u8],
    /// Byte offset of the start of every line; `starts[0] == 0`.
    starts: Vec<usize>,
}

impl<'b> Lines<'b> {
    pub(super) fn new(bytes: &'b [u8]) -> Lines<'b> {
        let mut starts = Vec::with_capacity(bytes.len() / 32 + 1);
        starts.push(0);
        starts.extend(
            bytes
                .iter()
                .enumerate()
                .filter(|(_, &b)| b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Lines { bytes, starts }
    }

    /// The line of the record the csv reader reports at `byte`: it reports
    /// the byte where it started reading, which can be the start of comment
    /// or blank lines it skipped; the record's own line is the first one
    /// after them.
    pub(super) fn line_at(&self, byte: u64) -> u64 {
        let start = (byte as usize).min(self.bytes.len());
        // The last line starting at or before `start` (0-based).
        let mut i = self
            .starts
            .partition_point(|&s| s <= start)
            .saturating_sub(1);
        loop {
            let from = self
                .starts
                .get(i)
                .copied()
                .unwrap_or(self.bytes.len())
                .max(start);
            let next = self.starts.get(i + 1).copied();
            let end = next.map_or(self.bytes.len(), |n| n - 1);
            let text = self.bytes.get(from..end).unwrap_or(&[]);
            let skipped =
                text.first() == Some(&b'#') || text.iter().all(|b| b.is_ascii_whitespace());
            match next {
                Some(_) if skipped => i += 1,
                _ => return i as u64 + 1,
            }
        }
    }
}

/// Where each column is.
struct Columns {
    /// The index of each of [`REQUIRED`], in its order (looked up once,
    /// not by name for every field of 10⁶ rows).
    idx: [usize; REQUIRED.len()],
    temp: Option<usize>,
}

impl Columns {
    /// The columns of the header; every required one present, none twice.
    fn new(headers: &csv::StringRecord, header_line: u64, path: &Path) -> Result<Columns> {
        // A spreadsheet's export with another separator: one column.
        if let (1, Some(h)) = (headers.len(), headers.get(0)) {
            for (sep, name) in [(';', "semicolons"), ('\t', "tabs"), ('|', "bars")] {
                if h.contains(sep) {
                    return Err(Error::input(
                        path,
                        Some(header_line),
                        None,
                        format!(
                            "the header is separated by {name}: the measurement CSV is \
                             comma-separated with a decimal point (export with `,` as the \
                             separator and `.` as the decimal mark)"
                        ),
                    ));
                }
            }
        }
        let mut col = BTreeMap::new();
        for (i, h) in headers.iter().enumerate() {
            if col.insert(h.to_string(), i).is_some() && REQUIRED.contains(&h) {
                return Err(Error::input(
                    path,
                    Some(header_line),
                    Some(h),
                    "column appears twice in the header",
                ));
            }
        }
        for r in REQUIRED {
            if !col.contains_key(r) {
                return Err(Error::input(
                    path,
                    Some(header_line),
                    Some(r),
                    format!(
                        "missing column (the header must name {})",
                        REQUIRED.join(", ")
                    ),
                ));
            }
        }
        let temp = col.get("temp_c").copied();
        let mut idx = [0; REQUIRED.len()];
        for (slot, r) in idx.iter_mut().zip(REQUIRED) {
            *slot = col.get(r).copied().unwrap_or(0);
        }
        Ok(Columns { idx, temp })
    }

    /// One row as a point, every field checked.
    fn point(&self, rec: &csv::StringRecord, line: u64, path: &Path) -> Result<Point> {
        let field = |name: &str| {
            let i = REQUIRED.iter().position(|r| *r == name).unwrap_or(0);
            rec.get(self.idx[i]).unwrap_or("")
        };
        let err = |name: &str, msg: String| Error::input(path, Some(line), Some(name), msg);
        let parse = |name: &str, s: &str| -> Result<f64> {
            let v: f64 = s
                .parse()
                .map_err(|_| err(name, format!("`{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(name, format!("`{s}` is not a finite number")));
            }
            Ok(v)
        };
        let number = |name: &str| parse(name, field(name));
        let run = field("run").to_string();
        if run.is_empty() {
            return Err(err("run", "empty run id".into()));
        }
        let component: Component = field("component")
            .parse()
            .map_err(|e: UnknownComponent| err("component", e.to_string()))?;
        let axis = match field("axis") {
            "x" => MoveAxis::One(Axis::X),
            "y" => MoveAxis::One(Axis::Y),
            "z" => MoveAxis::One(Axis::Z),
            "xyz" => MoveAxis::Xyz,
            s => return Err(err("axis", format!("`{s}` is not one of x, y, z, xyz"))),
        };
        let direction = match field("direction") {
            "+" => Direction::Forward,
            "-" => Direction::Reverse,
            s => return Err(err("direction", format!("`{s}` is not + or -"))),
        };
        let feed_mm_min = number("feed_mm_min")?;
        if feed_mm_min <= 0.0 {
            return Err(err(
                "feed_mm_min",
                format!("feed must be > 0 (got {feed_mm_min})"),
            ));
        }
        let time_s = number("time_s")?;
        if time_s < 0.0 {
            return Err(err("time_s", format!("time must be ≥ 0 (got {time_s})")));
        }
        let temp_c = match self.temp.and_then(|i| rec.get(i)) {
            None | Some("") => None,
            Some(s) => Some(parse("temp_c", s)?),
        };
        let pos_mm = [number("x_mm")?, number("y_mm")?, number("z_mm")?];
        let value = number("value")?;
        if let Some(expected) = component.file_axis() {
            if axis != MoveAxis::One(expected) {
                return Err(err(
                    "axis",
                    format!(
                        "{component} is measured along axis {expected}, but the row says `{}`",
                        axis.name()
                    ),
                ));
            }
        }
        if component.kind() == Kind::Squareness && pos_mm != [0.0, 0.0, 0.0] {
            return Err(err(
                "x_mm",
                format!("{component} has no position: give it at the origin (0, 0, 0)"),
            ));
        }
        Ok(Point {
            run,
            component,
            axis,
            direction,
            feed_mm_min,
            time_s,
            temp_c,
            pos_mm,
            value,
            line,
        })
    }
}

/// Every run is one component, direction, axis and feed, and reads a
/// position once at a time.
fn check_runs(points: &[Point], path: &Path) -> Result<()> {
    check_consistent_runs(points, path)?;
    check_readings_once(points, path)
}

/// Two rows of one run at one position and one `time_s` are one reading
/// given twice (a copy, or a typo beside the real value), which the
/// profile would average silently. A run's readings at one position are a
/// time series only with their own times (a `.rtx` capture, converted);
/// a repeated pass is a run of its own. The key is the position to 1 nm,
/// as the profile groups targets.
fn check_readings_once(points: &[Point], path: &Path) -> Result<()> {
    let mut first: HashMap<(&str, [i64; 3], u64), &Point> = HashMap::with_capacity(points.len());
    for p in points {
        let pos = p.pos_mm.map(|x| (x * 1e6).round() as i64);
        // `+ 0.0` makes −0 and 0 one key.
        let key = (p.run.as_str(), pos, (p.time_s + 0.0).to_bits());
        let Some(f) = first.insert(key, p) else {
            continue;
        };
        let axis = match p.axis {
            MoveAxis::One(a) => a,
            MoveAxis::Xyz => Axis::X,
        };
        let [x, y, z] = p.pos_mm;
        return Err(Error::input(
            path,
            Some(p.line),
            Some(&format!("{}_mm", axis.name())),
            format!(
                "run `{}` has a second reading at x = {x}, y = {y}, z = {z} mm and time_s = {} \
                 (first on line {}): {} there, {} here; give each reading once (a repeated pass \
                 is a run of its own)",
                p.run, p.time_s, f.line, f.value, p.value
            ),
        ));
    }
    Ok(())
}

/// Every row of a run has the component, direction, axis and feed of its
/// first row.
fn check_consistent_runs(points: &[Point], path: &Path) -> Result<()> {
    let mut first: BTreeMap<&str, &Point> = BTreeMap::new();
    // A run's rows mostly follow each other: its first row is at hand.
    let mut last: Option<&Point> = None;
    for p in points {
        let f = match last.filter(|l| l.run == p.run) {
            Some(l) => l,
            None => match first.get(p.run.as_str()).copied() {
                Some(f) => f,
                None => {
                    first.insert(&p.run, p);
                    last = Some(p);
                    continue;
                }
            },
        };
        last = Some(f);
        let mix = |column: &str, what: &str, a: &str, b: &str| {
            Error::input(
                path,
                Some(p.line),
                Some(column),
                format!(
                    "run `{}` mixes {what}: `{b}` here, `{a}` on line {}",
                    p.run, f.line
                ),
            )
        };
        if p.component != f.component {
            return Err(mix(
                "component",
                "components",
                f.component.name(),
                p.component.name(),
            ));
        }
        if p.direction != f.direction {
            return Err(mix(
                "direction",
                "directions",
                f.direction.sign(),
                p.direction.sign(),
            ));
        }
        if p.axis != f.axis {
            return Err(mix("axis", "axes", f.axis.name(), p.axis.name()));
        }
        if p.feed_mm_min != f.feed_mm_min {
            return Err(mix(
                "feed_mm_min",
                "feeds",
                &f.feed_mm_min.to_string(),
                &p.feed_mm_min.to_string(),
            ));
        }
    }
    Ok(())
}

fn csv_error(path: &Path, line: Option<u64>, e: &csv::Error, what: &str) -> Error {
    let msg = match e.kind() {
        csv::ErrorKind::Utf8 { .. } => "the file is not valid UTF-8".to_string(),
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{what}: {len} fields where the header has {expected_len}"),
        _ => format!("{what}: {e}"),
    };
    Error::input(path, line, None, msg)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str =
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n";

    fn parse(body: &str) -> Result<Measurements> {
        Measurements::from_bytes(format!("{HEAD}{body}").as_bytes(), Path::new("m.csv"))
    }

    fn err(body: &str) -> String {
        parse(body).unwrap_err().to_string()
    }

    #[test]
    fn reads_rows_comments_and_free_column_order() {
        let text = "# a comment\nvalue,run,x_mm,y_mm,z_mm,component,axis,direction,feed_mm_min,time_s,extra\n\
                    -3.5,r1,200,0,0,EXX1,x,+,2000,0,ignored\n# another\n-9.2,r1,400,0,0,EXX1,x,+,2000,1.5,x\n";
        let m = Measurements::from_bytes(text.as_bytes(), Path::new("m.csv")).unwrap();
        assert_eq!(m.points.len(), 2);
        assert_eq!(m.points[1].pos_mm, [400.0, 0.0, 0.0]);
        assert_eq!(m.points[1].value, -9.2);
        assert_eq!(m.points[1].line, 5);
        assert_eq!(m.points[0].temp_c, None);
        let runs = m.runs();
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].component(), Component::EXX1);
    }

    #[test]
    fn temperature_is_optional_per_row() {
        let m =
            parse("a,EYY,y,-,1000,0,20.5,0,100,0,1.0\na,EYY,y,-,1000,5,,0,200,0,2.0\n").unwrap();
        assert_eq!(m.points[0].temp_c, Some(20.5));
        assert_eq!(m.points[1].temp_c, None);
        assert_eq!(m.points[0].direction, Direction::Reverse);
    }

    #[test]
    fn unknown_component_names_line_and_column() {
        let e = err("a,EXX1,x,+,2000,0,,0,0,0,1\na,EXX3,x,+,2000,0,,200,0,0,1\n");
        assert!(
            e.starts_with("m.csv:3: `component`: unknown component `EXX3`"),
            "{e}"
        );
    }

    #[test]
    fn non_numeric_nan_and_infinite_values() {
        let e = err("a,EXX1,x,+,2000,0,,0,0,0,abc\n");
        assert!(
            e.starts_with("m.csv:2: `value`: `abc` is not a number"),
            "{e}"
        );
        let e = err("a,EXX1,x,+,2000,0,,0,0,0,NaN\n");
        assert!(
            e.starts_with("m.csv:2: `value`: `NaN` is not a finite number"),
            "{e}"
        );
        let e = err("a,EXX1,x,+,2000,0,,inf,0,0,1\n");
        assert!(
            e.starts_with("m.csv:2: `x_mm`: `inf` is not a finite"),
            "{e}"
        );
        let e = err("a,EXX1,x,+,2000,0,warm,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `temp_c`:"), "{e}");
        let e = err("a,EXX1,x,+,-1,0,,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `feed_mm_min`:"), "{e}");
        let e = err("a,EXX1,x,+,1,-1,,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `time_s`:"), "{e}");
    }

    #[test]
    fn missing_column() {
        let text = "run,component,axis,direction,feed_mm_min,time_s,x_mm,y_mm,z_mm\na,EXX1,x,+,1,0,0,0,0\n";
        let e = Measurements::from_bytes(text.as_bytes(), Path::new("m.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("m.csv:1: `value`: missing column"), "{e}");
    }

    #[test]
    fn run_that_mixes_components_or_directions() {
        let e = err("a,EXX1,x,+,2000,0,,0,0,0,1\na,EXX2,x,+,2000,0,,200,0,0,1\n");
        assert!(
            e.starts_with("m.csv:3: `component`: run `a` mixes components"),
            "{e}"
        );
        let e = err(
            "a,EXX1,x,+,2000,0,,0,0,0,1\nb,EYY,y,+,1,0,,0,0,0,1\na,EXX1,x,-,2000,0,,200,0,0,1\n",
        );
        assert!(
            e.starts_with("m.csv:4: `direction`: run `a` mixes directions"),
            "{e}"
        );
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn axis_must_match_component_and_bad_axis_direction() {
        let e = err("a,EXX1,y,+,2000,0,,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `axis`:"), "{e}");
        let e = err("a,EXX1,w,+,2000,0,,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `axis`: `w`"), "{e}");
        let e = err("a,EXX1,x,up,2000,0,,0,0,0,1\n");
        assert!(e.starts_with("m.csv:2: `direction`:"), "{e}");
        // Squareness: the second axis, at the origin.
        assert!(parse("s,EC0Y,y,+,1000,0,,0,0,0,82.5\n").is_ok());
        assert!(err("s,EB0Z,z,+,1000,0,,0,5,0,1\n").contains("origin"));
        // Tool-centre runs may be space-diagonal.
        assert!(parse("t,TX,xyz,+,1000,0,,10,5,1,3\n").is_ok());
    }

    #[test]
    fn ragged_row_and_bad_utf8() {
        let e = err("a,EXX1,x,+,2000,0,,0,0,0\n");
        assert!(e.starts_with("m.csv:2:"), "{e}");
        let mut bytes = HEAD.as_bytes().to_vec();
        bytes.extend_from_slice(b"a,EXX1,x,+,2000,0,,0,0,0,\xff\n");
        let e = Measurements::from_bytes(&bytes, Path::new("m.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.csv:2") && e.contains("UTF-8"), "{e}");
    }
}
