//! The positions file of `gantrycomp eval`: CSV with the master positions
//! `x_mm,y_mm,z_mm` (mm) and optional velocities `vx,vy,vz` (mm/min, for
//! direction-dependent tables), one control cycle per row. Each column
//! once; positions within ±1e6 mm and velocities within ±1e7 mm/min (the
//! bounds of the measurement readers).

use super::{MAX_ABS_POSITION_MM, MAX_FEED_MM_MIN};
use crate::core::error::{show, Error, Result};
use std::path::Path;

/// One row: master positions (mm) and velocities (mm/min, 0 when not given).
pub type Row = ([f64; 3], [f64; 3]);

/// Read the rows of a positions file; errors name file, line and column.
pub fn read(path: &Path) -> Result<Vec<Row>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&bytes, path)
}

/// Parse the rows of a positions file; `path` names it in errors. Lines
/// starting with `#` are comments, as in the measurement CSV.
pub fn parse(bytes: &[u8], path: &Path) -> Result<Vec<Row>> {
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
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| lines.line_at(p.byte()));
            Error::input(path, line, None, e.to_string())
        })?;
        let line = rec.position().map(|p| lines.line_at(p.byte()));
        // Bounded as the measurement readers bound positions and feeds:
        // beyond them a value is a typo or a unit mix-up, and the f32 path
        // would see infinity where the f64 path sees a number (1e308
        // mm/min gave status 0 on one, 65 on the other).
        let num = |i: usize, name: &str, bound: f64| -> Result<f64> {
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
        let q = [
            num(cols[0], "x_mm", MAX_ABS_POSITION_MM)?,
            num(cols[1], "y_mm", MAX_ABS_POSITION_MM)?,
            num(cols[2], "z_mm", MAX_ABS_POSITION_MM)?,
        ];
        let mut v = [0.0; 3];
        for ((slot, c), name) in v.iter_mut().zip(vcols).zip(["vx", "vy", "vz"]) {
            if let Some(c) = c {
                if !rec.get(c).unwrap_or("").is_empty() {
                    *slot = num(c, name, MAX_FEED_MM_MIN)?;
                }
            }
        }
        rows.push((q, v));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocities_are_optional_per_column_and_cell() {
        let rows = parse(
            b"z_mm,x_mm,y_mm,vx\n3,1,2,600\n6,4,5,\n",
            Path::new("p.csv"),
        )
        .unwrap();
        assert_eq!(
            rows,
            vec![
                ([1.0, 2.0, 3.0], [600.0, 0.0, 0.0]),
                ([4.0, 5.0, 6.0], [0.0; 3])
            ]
        );
    }

    #[test]
    fn comment_lines_are_skipped_and_lines_counted() {
        let text = b"# positions of a check\nx_mm,y_mm,z_mm\n# first\n1,2,3\n\n1,x,3\n";
        let e = parse(text, Path::new("p.csv")).unwrap_err().to_string();
        assert_eq!(e, "p.csv:6: `y_mm`: `x` is not a finite number");
        let rows = parse(&text[..text.len() - 7], Path::new("p.csv")).unwrap();
        assert_eq!(rows, vec![([1.0, 2.0, 3.0], [0.0; 3])]);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse(b"x_mm,y_mm\n1,2\n", Path::new("p.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv:1: `z_mm`: missing column");
        let e = parse(b"x_mm,y_mm,z_mm\n1,2,3\n1,inf,3\n", Path::new("p.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(e, "p.csv:3: `y_mm`: `inf` is not a finite number");
    }
}
