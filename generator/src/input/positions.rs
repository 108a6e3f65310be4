//! The positions file of `gantrycomp eval`: CSV with the master positions
//! `x_mm,y_mm,z_mm` (mm), optional velocities `vx,vy,vz` (mm/min: the
//! direction of direction-dependent tables and the value of velocity
//! terms), optional temperatures (°C: `temp_c` for every temperature input
//! of the plan, `temp_<name>_c` for the input `<name>`, e.g. `temp_x1_c`,
//! which takes precedence) and the time since power-on `t_on_s` (s), one
//! control cycle per row. An absent or empty temperature or time is no
//! reading (the runtime holds the last valid one and says so). Each column
//! once; positions within ±1e6 mm and velocities within ±1e7 mm/min (the
//! bounds of the measurement readers).

use super::{MAX_ABS_POSITION_MM, MAX_FEED_MM_MIN};
use crate::core::error::{show, Error, Result};
use std::path::Path;

/// Most temperature inputs a row can carry: the plan's limit (the plan
/// layer checks that the two agree; this layer may not import it).
pub const MAX_TEMPERATURES: usize = 4;

/// One row: a control cycle's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Master positions, mm.
    pub q_mm: [f64; 3],
    /// Commanded master velocities, mm/min (0 when not given).
    pub v_mm_min: [f64; 3],
    /// Temperatures, °C, in the order of the plan's temperature inputs
    /// (NaN: no reading).
    pub temp_c: [f64; MAX_TEMPERATURES],
    /// Time since power-on, s (NaN: no reading).
    pub t_on_s: f64,
}

/// Read the rows of a positions file for a plan whose temperature inputs
/// are named `temperatures`; errors name file, line and column.
pub fn read(path: &Path, temperatures: &[String]) -> Result<Vec<Row>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, path, temperatures)
}

/// Parse the rows of a positions file; `path` names it in errors. Lines
/// starting with `#` are comments, as in the measurement CSV.
pub fn parse(bytes: &[u8], path: &Path, temperatures: &[String]) -> Result<Vec<Row>> {
    let lines = super::csv::Lines::new(bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(path, Some(1), None, e.to_string()))?
        .clone();
    let header_line = headers
        .position()
        .map(|p| lines.line_at(p.byte()))
        .unwrap_or(1);
    // A column given twice: one of the two would be read, silently.
    for (i, h) in headers.iter().enumerate() {
        if headers.iter().take(i).any(|g| g == h) {
            return Err(Error::input(
                path,
                Some(header_line),
                Some(h),
                format!("column `{h}` is given twice: give each column once"),
            ));
        }
    }
    let col = |name: &str| headers.iter().position(|h| h == name);
    let mut cols = [0usize; 3];
    for (c, name) in cols.iter_mut().zip(["x_mm", "y_mm", "z_mm"]) {
        *c = col(name)
            .ok_or_else(|| Error::input(path, Some(header_line), Some(name), "missing column"))?;
    }
    let vcols = [col("vx"), col("vy"), col("vz")];
    // Each temperature input's column: its own, else the common one.
    let tnames: Vec<String> = temperatures
        .iter()
        .map(|n| format!("temp_{}_c", n.to_ascii_lowercase()))
        .collect();
    for h in headers
        .iter()
        .filter(|h| h.starts_with("temp_") && *h != "temp_c")
    {
        if !tnames.iter().any(|n| n == h) {
            return Err(Error::input(
                path,
                Some(header_line),
                Some(h),
                format!(
                    "the plan has no temperature input of this name (its inputs: {})",
                    if tnames.is_empty() {
                        "none".to_string()
                    } else {
                        tnames.join(", ")
                    }
                ),
            ));
        }
    }
    let tcols: Vec<(Option<usize>, &str)> = tnames
        .iter()
        .map(|n| match col(n) {
            Some(c) => (Some(c), n.as_str()),
            None => (col("temp_c"), "temp_c"),
        })
        .collect();
    let time_col = col("t_on_s");
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| lines.line_at(p.byte()));
            Error::input(path, line, None, e.to_string())
        })?;
        let line = rec.position().map(|p| lines.line_at(p.byte()));
        // Positions and velocities are bounded as the measurement readers
        // bound them: beyond that a value is a typo or a unit mix-up, and
        // the f32 path would see infinity where the f64 path sees a number
        // (1e308 mm/min gave status 0 on one, 65 on the other).
        let bounded = |i: usize, name: &str, bound: f64| -> Result<f64> {
            let s = rec.get(i).unwrap_or("");
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v.abs() <= bound => Ok(v),
                Ok(v) if v.is_finite() => Err(Error::input(
                    path,
                    line,
                    Some(name),
                    format!("{} is beyond ±{bound:e}", show(v)),
                )),
                _ => Err(Error::input(
                    path,
                    line,
                    Some(name),
                    format!("`{s}` is not a finite number"),
                )),
            }
        };
        let num = |i: usize, name: &str| -> Result<f64> {
            let s = rec.get(i).unwrap_or("");
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(Error::input(
                    path,
                    line,
                    Some(name),
                    format!("`{s}` is not a finite number"),
                )),
            }
        };
        let q = [
            bounded(cols[0], "x_mm", MAX_ABS_POSITION_MM)?,
            bounded(cols[1], "y_mm", MAX_ABS_POSITION_MM)?,
            bounded(cols[2], "z_mm", MAX_ABS_POSITION_MM)?,
        ];
        let mut v = [0.0; 3];
        for ((slot, c), name) in v.iter_mut().zip(vcols).zip(["vx", "vy", "vz"]) {
            if let Some(c) = c {
                if !rec.get(c).unwrap_or("").is_empty() {
                    *slot = bounded(c, name, MAX_FEED_MM_MIN)?;
                }
            }
        }
        let optional = |c: Option<usize>, name: &str| -> Result<f64> {
            match c {
                Some(c) if !rec.get(c).unwrap_or("").is_empty() => num(c, name),
                _ => Ok(f64::NAN),
            }
        };
        let mut temp_c = [f64::NAN; MAX_TEMPERATURES];
        for (slot, (c, name)) in temp_c.iter_mut().zip(&tcols) {
            *slot = optional(*c, name)?;
        }
        let t_on_s = optional(time_col, "t_on_s")?;
        if t_on_s < 0.0 {
            return Err(Error::input(
                path,
                line,
                Some("t_on_s"),
                format!("time since power-on {t_on_s} s is negative"),
            ));
        }
        rows.push(Row {
            q_mm: q,
            v_mm_min: v,
            temp_c,
            t_on_s,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qv(rows: &[Row]) -> Vec<([f64; 3], [f64; 3])> {
        rows.iter().map(|r| (r.q_mm, r.v_mm_min)).collect()
    }

    #[test]
    fn velocities_are_optional_per_column_and_cell() {
        let rows = parse(
            b"z_mm,x_mm,y_mm,vx\n3,1,2,600\n6,4,5,\n",
            Path::new("p.csv"),
            &[],
        )
        .unwrap();
        assert_eq!(
            qv(&rows),
            vec![
                ([1.0, 2.0, 3.0], [600.0, 0.0, 0.0]),
                ([4.0, 5.0, 6.0], [0.0; 3])
            ]
        );
        assert!(rows
            .iter()
            .all(|r| r.t_on_s.is_nan() && r.temp_c[0].is_nan()));
    }

    #[test]
    fn temperatures_by_input_name_or_common_and_time_on() {
        let names = ["MACHINE".to_string(), "X1".to_string()];
        let rows = parse(
            b"x_mm,y_mm,z_mm,temp_c,temp_x1_c,t_on_s\n1,2,3,21.5,24,600\n1,2,3,,25,\n",
            Path::new("p.csv"),
            &names,
        )
        .unwrap();
        assert_eq!(rows[0].temp_c[..2], [21.5, 24.0]);
        assert_eq!(rows[0].t_on_s, 600.0);
        assert!(rows[1].temp_c[0].is_nan() && rows[1].temp_c[1] == 25.0);
        assert!(rows[1].t_on_s.is_nan());
        let e = parse(
            b"x_mm,y_mm,z_mm,temp_y_c\n1,2,3,20\n",
            Path::new("p.csv"),
            &names,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("p.csv:1: `temp_y_c`: the plan has no temperature input"),
            "{e}"
        );
        let e = parse(
            b"x_mm,y_mm,z_mm,t_on_s\n1,2,3,-1\n",
            Path::new("p.csv"),
            &names,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("p.csv:2: `t_on_s`:"), "{e}");
    }

    #[test]
    fn comment_lines_are_skipped_and_lines_counted() {
        let text = b"# positions of a check\nx_mm,y_mm,z_mm\n# first\n1,2,3\n\n1,x,3\n";
        let e = parse(text, Path::new("p.csv"), &[])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv:6: `y_mm`: `x` is not a finite number");
        let rows = parse(&text[..text.len() - 7], Path::new("p.csv"), &[]).unwrap();
        assert_eq!(qv(&rows), vec![([1.0, 2.0, 3.0], [0.0; 3])]);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse(b"x_mm,y_mm\n1,2\n", Path::new("p.csv"), &[])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv:1: `z_mm`: missing column");
        let e = parse(b"x_mm,y_mm,z_mm\n1,2,3\n1,inf,3\n", Path::new("p.csv"), &[])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv:3: `y_mm`: `inf` is not a finite number");
    }
}
