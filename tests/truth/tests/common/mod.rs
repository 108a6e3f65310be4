//! Readers of the written files (CSV and TOML text), shared by the truth's
//! tests: written here, not taken from the crate, so a defect in the
//! generator's own bookkeeping cannot hide itself.
#![allow(dead_code)]

use gantrycomp_truth::{campaign, Campaign, Options};
use std::collections::BTreeMap;

pub const HEADER: [&str; 11] = [
    "run",
    "component",
    "axis",
    "direction",
    "feed_mm_min",
    "time_s",
    "temp_c",
    "x_mm",
    "y_mm",
    "z_mm",
    "value",
];

pub const NAMES: [&str; 25] = [
    "EXX1", "EXX2", "EYY", "EZZ", "EYX", "EZX", "EXY", "EZY", "EXZ", "EYZ", "EAX", "EBX", "ECX",
    "EAY", "EBY", "ECY", "EAZ", "EBZ", "ECZ", "EC0Y", "EB0Z", "EA0Z", "TX", "TY", "TZ",
];

#[derive(Debug, Clone)]
pub struct Row {
    pub run: String,
    pub component: String,
    pub axis: String,
    pub direction: f64,
    pub feed: f64,
    pub time: f64,
    pub temp: Option<f64>,
    pub pos: [f64; 3],
    pub value: f64,
}

/// Parse a measurement CSV by the contract, panicking with the line on any
/// violation.
pub fn parse(csv: &str) -> Vec<Row> {
    let mut lines = csv.lines().enumerate().filter(|(_, l)| !l.starts_with('#'));
    let (_, header) = lines.next().expect("a header line");
    assert_eq!(header.split(',').collect::<Vec<_>>(), HEADER);
    let mut rows = Vec::new();
    for (i, l) in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), HEADER.len(), "line {}: {l}", i + 1);
        let num = |s: &str| -> f64 {
            let v: f64 = s
                .parse()
                .unwrap_or_else(|e| panic!("line {}: {s:?}: {e}", i + 1));
            assert!(v.is_finite(), "line {}", i + 1);
            v
        };
        assert!(NAMES.contains(&f[1]), "line {}: component {}", i + 1, f[1]);
        assert!(["x", "y", "z"].contains(&f[2]), "line {}", i + 1);
        assert!(f[3] == "+" || f[3] == "-", "line {}", i + 1);
        let row = Row {
            run: f[0].to_string(),
            component: f[1].to_string(),
            axis: f[2].to_string(),
            direction: if f[3] == "+" { 1.0 } else { -1.0 },
            feed: num(f[4]),
            time: num(f[5]),
            temp: if f[6].is_empty() {
                None
            } else {
                Some(num(f[6]))
            },
            pos: [num(f[7]), num(f[8]), num(f[9])],
            value: num(f[10]),
        };
        assert!(row.feed > 0.0 && row.time >= 0.0, "line {}", i + 1);
        rows.push(row);
    }
    rows
}

/// `key = number` values of a TOML text, keyed `table.key`.
pub fn toml_numbers(text: &str) -> BTreeMap<String, f64> {
    let mut table = String::new();
    let mut out = BTreeMap::new();
    for l in text.lines() {
        let l = l.trim();
        if l.starts_with('[') {
            table = l.trim_matches(|c| c == '[' || c == ']').to_string();
        } else if let Some((k, v)) = l.split_once('=') {
            if let Ok(v) = v.trim().parse::<f64>() {
                out.insert(format!("{table}.{}", k.trim()), v);
            }
        }
    }
    out
}

pub fn noise_free() -> Options {
    Options {
        noise: false,
        effect: true,
        only_effect: None,
        ..Options::default()
    }
}

pub fn without_effect() -> Options {
    Options {
        noise: false,
        effect: false,
        only_effect: None,
        ..Options::default()
    }
}

/// Noise-free component values of a calibration, by component and the
/// position of its own axis.
pub fn cal_table(c: &Campaign) -> BTreeMap<(String, i64), f64> {
    parse(&c.calibration_csv)
        .into_iter()
        .filter(|r| r.direction > 0.0)
        .map(|r| {
            let own = own_axis(&r.component);
            ((r.component.clone(), key(r.pos[own])), r.value)
        })
        .collect()
}

pub fn key(v: f64) -> i64 {
    (v * 1000.0).round() as i64
}

pub fn own_axis(component: &str) -> usize {
    match component.as_bytes().get(2) {
        Some(b'X') => 0,
        Some(b'Y') => 1,
        Some(b'Z') => 2,
        _ => 0,
    }
}

/// Noise-free measured minus the same case without its effect, per run.
pub fn effect_by_run(
    kind: &str,
    i: usize,
    seed: u64,
) -> (Campaign, BTreeMap<String, Vec<(Row, f64)>>) {
    let with = campaign(kind, i, seed, noise_free());
    let without = campaign(kind, i, seed, without_effect());
    let mut runs: BTreeMap<String, Vec<(Row, f64)>> = BTreeMap::new();
    for (a, b) in parse(&with.measured_csv)
        .into_iter()
        .zip(parse(&without.measured_csv))
    {
        assert_eq!((&a.run, a.pos), (&b.run, b.pos));
        let d = a.value - b.value;
        runs.entry(a.run.clone()).or_default().push((a, d));
    }
    (with, runs)
}

pub fn is_angular_name(n: &str) -> bool {
    n.starts_with("EA") || n.starts_with("EB") || n.starts_with("EC")
}

/// The calibration's value of a component at the point `p` (own axis), if
/// the calibration has that target.
pub fn cal_at(cal: &BTreeMap<(String, i64), f64>, name: &str, p: [f64; 3]) -> Option<f64> {
    cal.get(&(name.to_string(), key(p[own_axis(name)])))
        .copied()
}

/// Solve a 3×3 system by Cramer's rule.
pub fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    [0, 1, 2].map(|k| {
        let mut m = a;
        for r in 0..3 {
            m[r][k] = b[r];
        }
        det(m) / d
    })
}

/// A JSON value (the tests' own reader of `expect.json`).
#[derive(Debug, Clone, PartialEq)]
pub enum Json {
    Null,
    Bool(bool),
    Num(f64),
    Str(String),
    Arr(Vec<Json>),
    Obj(Vec<(String, Json)>),
}

impl Json {
    /// Member `k` of an object.
    pub fn get(&self, k: &str) -> Option<&Json> {
        match self {
            Json::Obj(m) => m.iter().find(|(n, _)| n == k).map(|(_, v)| v),
            _ => None,
        }
    }
    pub fn num(&self) -> Option<f64> {
        match self {
            Json::Num(v) => Some(*v),
            _ => None,
        }
    }
    pub fn str(&self) -> Option<&str> {
        match self {
            Json::Str(s) => Some(s),
            _ => None,
        }
    }
    pub fn arr(&self) -> &[Json] {
        match self {
            Json::Arr(a) => a,
            _ => &[],
        }
    }
}

/// Parse a JSON text strictly (RFC 8259 subset this crate writes: no
/// exotic escapes), panicking with the byte offset on an error.
pub fn json(text: &str) -> Json {
    let b = text.as_bytes();
    let mut i = 0;
    let v = json_value(b, &mut i);
    ws(b, &mut i);
    assert_eq!(i, b.len(), "trailing text at byte {i}");
    v
}

fn ws(b: &[u8], i: &mut usize) {
    while *i < b.len() && b[*i].is_ascii_whitespace() {
        *i += 1;
    }
}

fn json_value(b: &[u8], i: &mut usize) -> Json {
    ws(b, i);
    assert!(*i < b.len(), "unexpected end");
    match b[*i] {
        b'{' => {
            *i += 1;
            let mut m = Vec::new();
            ws(b, i);
            if b[*i] == b'}' {
                *i += 1;
                return Json::Obj(m);
            }
            loop {
                ws(b, i);
                let Json::Str(k) = json_value(b, i) else {
                    panic!("object key at byte {i}")
                };
                ws(b, i);
                assert_eq!(b[*i], b':', "':' at byte {i}");
                *i += 1;
                let v = json_value(b, i);
                assert!(!m.iter().any(|(n, _)| *n == k), "duplicate key {k}");
                m.push((k, v));
                ws(b, i);
                match b[*i] {
                    b',' => *i += 1,
                    b'}' => {
                        *i += 1;
                        return Json::Obj(m);
                    }
                    c => panic!("{:?} at byte {i} in an object", c as char),
                }
            }
        }
        b'[' => {
            *i += 1;
            let mut a = Vec::new();
            ws(b, i);
            if b[*i] == b']' {
                *i += 1;
                return Json::Arr(a);
            }
            loop {
                a.push(json_value(b, i));
                ws(b, i);
                match b[*i] {
                    b',' => *i += 1,
                    b']' => {
                        *i += 1;
                        return Json::Arr(a);
                    }
                    c => panic!("{:?} at byte {i} in an array", c as char),
                }
            }
        }
        b'"' => {
            *i += 1;
            let mut s = Vec::new();
            while b[*i] != b'"' {
                if b[*i] == b'\\' {
                    *i += 1;
                    s.push(match b[*i] {
                        b'"' => b'"',
                        b'\\' => b'\\',
                        b'/' => b'/',
                        b'n' => b'\n',
                        b't' => b'\t',
                        c => panic!("escape \\{} at byte {i}", c as char),
                    });
                } else {
                    assert!(b[*i] >= 0x20, "control character in a string at byte {i}");
                    s.push(b[*i]);
                }
                *i += 1;
            }
            *i += 1;
            Json::Str(String::from_utf8(s).expect("UTF-8"))
        }
        b't' if b[*i..].starts_with(b"true") => {
            *i += 4;
            Json::Bool(true)
        }
        b'f' if b[*i..].starts_with(b"false") => {
            *i += 5;
            Json::Bool(false)
        }
        b'n' if b[*i..].starts_with(b"null") => {
            *i += 4;
            Json::Null
        }
        _ => {
            let start = *i;
            while *i < b.len() && (b[*i].is_ascii_digit() || b"+-.eE".contains(&b[*i])) {
                *i += 1;
            }
            let t = std::str::from_utf8(&b[start..*i]).expect("ASCII");
            // JSON numbers: no leading '+', no leading zeros, digits around '.'.
            assert!(
                !t.starts_with('+') && !t.is_empty(),
                "number {t:?} at byte {start}"
            );
            let digits = t.trim_start_matches('-');
            assert!(
                !(digits.len() > 1 && digits.starts_with('0') && !digits.starts_with("0.")),
                "number {t:?}"
            );
            assert!(!t.contains(".e") && !t.ends_with('.'), "number {t:?}");
            Json::Num(t.parse().unwrap_or_else(|e| panic!("number {t:?}: {e}")))
        }
    }
}
