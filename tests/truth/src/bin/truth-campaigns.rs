//! Write an independent-truth suite to a folder, one sub-folder per case
//! (`machine.toml`, `calibration.csv`, `measured.csv`, `expect.json`,
//! `held_out.csv`, `held_out_truth.csv`), or score a compensation plan's
//! commands on a written case's machine.
//!
//! Usage:
//!   `truth-campaigns --out DIR [--cases N] [--pairs M] [--seed S]
//!    [--geometry varied|wide|all] [--kind KIND]...`
//!   (N cases per single kind, default 24; M per pair kind, default 4; seed
//!   default 1; both geometries by default; KIND a kind, `singles`, `pairs`
//!   or `legacy` — the first suite's twelve kinds.) `--effect-scale K`
//!   multiplies every effect after its sizing; `--no-effect` writes the same
//!   cases without their effects (the same machine, noise and states: the
//!   floor a plan reaches where there is nothing to diagnose).
//!
//!   `truth-campaigns tool-centre --case DIR --eval EVAL.csv [--out FILE]`
//!   (EVAL.csv: what `gantrycomp eval --plan P --positions DIR/held_out.csv`
//!   prints; writes per state the compensated and uncompensated tool-centre
//!   errors, µm, and a summary on standard error.)

use gantrycomp_truth::{
    all_kinds, case, held_out, kind_name, suite_specs, write_case, CaseSpec, Geometry, Options,
    KINDS, PAIR_KINDS, SINGLE_KINDS,
};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: truth-campaigns --out DIR [--cases N] [--pairs M] [--seed S] [--geometry varied|wide|all] [--kind KIND]... [--effect-scale K] [--no-effect]\n       truth-campaigns tool-centre --case DIR --eval EVAL.csv [--out FILE]";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = if args.first().map(String::as_str) == Some("tool-centre") {
        tool_centre(&args[1..])
    } else {
        write_suite(&args)
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, e)) => {
            eprintln!("truth-campaigns: {e}");
            ExitCode::from(code)
        }
    }
}

type Fail = (u8, String);

fn usage(e: impl Into<String>) -> Fail {
    (2, e.into())
}

/// The value after a flag.
fn value<'a>(it: &mut impl Iterator<Item = &'a String>, flag: &str) -> Result<&'a str, Fail> {
    it.next()
        .map(String::as_str)
        .ok_or_else(|| usage(format!("{flag} needs a value")))
}

fn number<T: std::str::FromStr>(v: &str, flag: &str) -> Result<T, Fail>
where
    T::Err: std::fmt::Display,
{
    v.parse().map_err(|e| usage(format!("{flag} {v}: {e}")))
}

fn write_suite(args: &[String]) -> Result<(), Fail> {
    let mut out: Option<PathBuf> = None;
    let (mut cases, mut pairs, mut seed) = (24usize, 4usize, 1u64);
    let mut geometries = Geometry::ALL.to_vec();
    let mut only: Vec<&'static str> = Vec::new();
    let mut opts = Options::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(value(&mut it, a)?)),
            "--cases" => cases = number(value(&mut it, a)?, a)?,
            "--pairs" => pairs = number(value(&mut it, a)?, a)?,
            "--seed" => seed = number(value(&mut it, a)?, a)?,
            "--effect-scale" => {
                opts.effect_scale = number(value(&mut it, a)?, a)?;
                if !(opts.effect_scale.is_finite() && opts.effect_scale > 0.0) {
                    return Err(usage(format!(
                        "--effect-scale {}: a positive number",
                        opts.effect_scale
                    )));
                }
            }
            "--no-effect" => opts.effect = false,
            "--geometry" => {
                let v = value(&mut it, a)?;
                geometries = match v {
                    "all" => Geometry::ALL.to_vec(),
                    g => vec![Geometry::from_name(g)
                        .ok_or_else(|| usage(format!("--geometry {g}: varied, wide or all")))?],
                };
            }
            "--kind" => {
                let v = value(&mut it, a)?;
                match v {
                    "singles" => only.extend(SINGLE_KINDS),
                    "pairs" => only.extend(PAIR_KINDS),
                    "legacy" => only.extend(KINDS),
                    k => only.push(kind_name(k).ok_or_else(|| {
                        usage(format!(
                            "unknown kind {k} (kinds: {}; or singles, pairs, legacy)",
                            all_kinds().join(", ")
                        ))
                    })?),
                }
            }
            "-h" | "--help" => {
                println!("{USAGE}\nkinds: {}", all_kinds().join(", "));
                return Ok(());
            }
            other => return Err(usage(format!("unknown argument {other}\n{USAGE}"))),
        }
    }
    let out = out.ok_or_else(|| usage(format!("--out DIR is required\n{USAGE}")))?;
    let specs: Vec<CaseSpec> = suite_specs(cases, pairs, seed, &geometries)
        .into_iter()
        .filter(|s| only.is_empty() || only.contains(&s.kind.as_str()))
        .collect();
    for s in &specs {
        let c = case(s, opts);
        write_case(&out, &c)
            .map_err(|e| (1, format!("writing {}: {e}", out.join(&c.name).display())))?;
    }
    eprintln!("wrote {} cases to {}", specs.len(), out.display());
    Ok(())
}

/// A top-level string or whole-number field of `expect.json` (the file this
/// crate writes: one `"key": value` per line).
fn json_field<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("\"{key}\": ");
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("  {pat}")))
        .map(|v| v.trim_end_matches(',').trim_matches('"'))
}

/// Rebuild a written case from its `expect.json` and check that its
/// `held_out.csv` is what this version writes.
fn rebuild(dir: &std::path::Path) -> Result<gantrycomp_truth::Campaign, Fail> {
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .map_err(|e| (1, format!("{}: {e}", dir.join(f).display())))
    };
    let expect = read("expect.json")?;
    let field = |k: &str| {
        json_field(&expect, k).ok_or_else(|| {
            (
                1,
                format!(
                    "{}: no \"{k}\" (written by an older truth-campaigns?)",
                    dir.join("expect.json").display()
                ),
            )
        })
    };
    let bad = |k: &str, v: &str| {
        (
            1,
            format!("{}: \"{k}\": {v}", dir.join("expect.json").display()),
        )
    };
    let kind = field("kind")?;
    let geometry = Geometry::from_name(field("geometry")?)
        .ok_or_else(|| bad("geometry", "not varied or wide"))?;
    let spec = CaseSpec {
        kind: kind_name(kind)
            .ok_or_else(|| bad("kind", "unknown"))?
            .to_string(),
        index: field("index")?
            .parse()
            .map_err(|_| bad("index", "not a whole number"))?,
        seed: field("seed")?
            .parse()
            .map_err(|_| bad("seed", "not a whole number"))?,
        geometry,
    };
    // Optional keys: absent in a case of the default options.
    let opts = Options {
        effect_scale: match json_field(&expect, "effect_scale") {
            Some(v) => v.parse().map_err(|_| bad("effect_scale", "not a number"))?,
            None => 1.0,
        },
        effect: json_field(&expect, "effect_applied") != Some("false"),
        ..Options::default()
    };
    let c = case(&spec, opts);
    if c.name != field("case")? || c.held_out_csv != read("held_out.csv")? {
        return Err((
            1,
            format!(
                "{}: the case's files are not what this truth-campaigns writes for {} (rewrite the suite)",
                dir.display(),
                c.name
            ),
        ));
    }
    Ok(c)
}

fn tool_centre(args: &[String]) -> Result<(), Fail> {
    let (mut dir, mut eval, mut out) = (None, None, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--case" => dir = Some(PathBuf::from(value(&mut it, a)?)),
            "--eval" => eval = Some(PathBuf::from(value(&mut it, a)?)),
            "--out" => out = Some(PathBuf::from(value(&mut it, a)?)),
            other => return Err(usage(format!("unknown argument {other}\n{USAGE}"))),
        }
    }
    let dir = dir.ok_or_else(|| usage(format!("tool-centre needs --case DIR\n{USAGE}")))?;
    let eval = eval.ok_or_else(|| usage(format!("tool-centre needs --eval EVAL.csv\n{USAGE}")))?;
    let c = rebuild(&dir)?;
    let text =
        std::fs::read_to_string(&eval).map_err(|e| (1, format!("{}: {e}", eval.display())))?;
    let comp = c
        .compensated_um(&text)
        .map_err(|e| (1, format!("{}: {e}", eval.display())))?;
    let unc = c.uncompensated_um();
    let mut s =
        String::from("x_mm,y_mm,z_mm,tx_um,ty_um,tz_um,tx_uncomp_um,ty_uncomp_um,tz_uncomp_um\n");
    for ((st, a), b) in c.held_out.iter().zip(&comp).zip(&unc) {
        let f = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{}", x + 0.0))
                .collect::<Vec<_>>()
                .join(",")
        };
        s.push_str(&format!("{},{},{}\n", f(&st.pos_mm), f(a), f(b)));
    }
    match out {
        Some(p) => std::fs::write(&p, s).map_err(|e| (1, format!("{}: {e}", p.display())))?,
        None => print!("{s}"),
    }
    let (rc, mc) = held_out::rms_max_um(&comp);
    let (ru, mu) = held_out::rms_max_um(&unc);
    eprintln!(
        "{}: {} states; tool-centre error RMS {rc:.4} µm (max {mc:.4}) with the plan, {ru:.4} µm (max {mu:.4}) uncompensated; noise σ {:.4} µm",
        c.name,
        c.held_out.len(),
        c.noise_um
    );
    Ok(())
}
