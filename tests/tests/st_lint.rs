//! What a PLC reviewer flags in generated code, scanned for in every
//! generated `.st` file of both dialects: locals that are declared but
//! never read (a store alone is no use), and constant boolean
//! sub-expressions (`IF FALSE OR …`, `… AND TRUE`, `NOT TRUE`, a condition
//! that is a constant, a comparison of two literals). The scanner is
//! written here from the ST syntax, independent of the generator.

use gantrycomp::backend::templates::Templates;
use gantrycomp::backend::twincat::{self, StOptions};
use gantrycomp::core::machine::StDialect;
use gantrycomp::plan::CompensationPlan;
use gantrycomp_tests::{builtin, golden, random_plan, with_format2};

/// The rest of `r` after a comment, pragma or string literal it opens.
fn skip<'a>(r: &'a str, open: &str, close: &str) -> Option<&'a str> {
    let after = r.strip_prefix(open)?;
    Some(after.find(close).map_or("", |e| &after[e + close.len()..]))
}

/// Comments, pragmas and string literals replaced by a space.
fn strip(src: &str) -> String {
    let mut out = String::with_capacity(src.len());
    let mut rest = src;
    while let Some(c) = rest.chars().next() {
        if let Some(r) = skip(rest, "(*", "*)")
            .or_else(|| skip(rest, "{", "}"))
            .or_else(|| skip(rest, "'", "'"))
        {
            out.push(' ');
            rest = r;
        } else {
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// Identifiers, numbers and the symbols `:=`, `<=`, `>=`, `<>` and single
/// characters.
fn tokens(src: &str) -> Vec<String> {
    let b: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_alphanumeric() || c == '_' {
            let s = i;
            while i < b.len() && (b[i].is_alphanumeric() || "_#.".contains(b[i])) {
                // A `.` continues a number (1.5) but ends a name (a.b).
                if b[i] == '.' && !b[s].is_ascii_digit() {
                    break;
                }
                if b[i] == '.' && b.get(i + 1) == Some(&'.') {
                    break;
                }
                i += 1;
            }
            out.push(b[s..i].iter().collect());
        } else {
            let two: String = b[i..(i + 2).min(b.len())].iter().collect();
            if [":=", "<=", ">=", "<>", ".."].contains(&two.as_str()) {
                out.push(two);
                i += 2;
            } else {
                out.push(c.to_string());
                i += 1;
            }
        }
    }
    out
}

fn is_kw(t: &str, k: &str) -> bool {
    t.eq_ignore_ascii_case(k)
}

/// The problems of one file: `unused local x of P`, `constant … in P`.
/// Instances of a TcUnit suite (`suites`) are used by being declared: the
/// suite registers itself with TcUnit (its `FB_init`), `TcUnit.RUN()` runs it.
fn problems(file: &str, text: &str, suites: &[String]) -> Vec<String> {
    let toks = tokens(&strip(text));
    let mut out = Vec::new();
    // Constant boolean sub-expressions.
    let constant = |t: &str| is_kw(t, "TRUE") || is_kw(t, "FALSE");
    let logic = |t: &str| ["AND", "OR", "XOR", "NOT"].iter().any(|k| is_kw(t, k));
    let cond = |t: &str| {
        ["IF", "ELSIF", "WHILE", "UNTIL"]
            .iter()
            .any(|k| is_kw(t, k))
    };
    let number = |t: &str| t.chars().next().is_some_and(|c| c.is_ascii_digit());
    let cmp = |t: &str| ["=", "<>", "<", ">", "<=", ">="].contains(&t);
    for (k, w) in toks.windows(2).enumerate() {
        let next_is_end = toks
            .get(k + 2)
            .is_some_and(|t| is_kw(t, "THEN") || is_kw(t, "DO"));
        if (logic(&w[0]) && constant(&w[1]))
            || (constant(&w[0]) && logic(&w[1]))
            || (cond(&w[0]) && constant(&w[1]) && next_is_end)
        {
            out.push(format!("{file}: constant condition `{} {}`", w[0], w[1]));
        }
    }
    for w in toks.windows(3) {
        if number(&w[0]) && cmp(&w[1]) && number(&w[2]) {
            out.push(format!(
                "{file}: comparison of literals `{} {} {}`",
                w[0], w[1], w[2]
            ));
        }
    }
    // Locals of each POU: declared in VAR … END_VAR, read in the body.
    let pou_kw = |t: &str| {
        ["FUNCTION_BLOCK", "FUNCTION", "PROGRAM"]
            .iter()
            .any(|k| is_kw(t, k))
    };
    let mut i = 0;
    while i < toks.len() {
        if !pou_kw(&toks[i]) {
            i += 1;
            continue;
        }
        let pou = toks.get(i + 1).cloned().unwrap_or_default();
        let end = (i..toks.len())
            .find(|&j| {
                ["END_FUNCTION_BLOCK", "END_FUNCTION", "END_PROGRAM"]
                    .iter()
                    .any(|k| is_kw(&toks[j], k))
            })
            .unwrap_or(toks.len());
        let mut locals = Vec::new();
        let mut body_start = i + 2;
        let mut j = i + 2;
        while j < end {
            if is_kw(&toks[j], "END_VAR") {
                body_start = j + 1;
            }
            if is_kw(&toks[j], "VAR") || is_kw(&toks[j], "VAR_TEMP") {
                // `name : type …;` until END_VAR.
                let mut k = j + 1;
                let mut at_name = true;
                while k < end && !is_kw(&toks[k], "END_VAR") {
                    if at_name {
                        let ty = toks.get(k + 2).cloned().unwrap_or_default();
                        if !suites.contains(&ty) {
                            locals.push(toks[k].clone());
                        }
                        at_name = false;
                    }
                    if toks[k] == ";" {
                        at_name = true;
                    }
                    k += 1;
                }
                j = k;
                continue;
            }
            j += 1;
        }
        let body = &toks[body_start..end];
        for l in &locals {
            let read = body.iter().enumerate().any(|(p, t)| {
                if t != l {
                    return false;
                }
                // A store: the first name of a statement, then `:=` after
                // its indices and fields. `FOR x :=` counts as a read, and
                // so does a store through a pointer (`p^ :=`).
                let starts = p == 0
                    || [";", ":", "THEN", "ELSE", "DO"]
                        .iter()
                        .any(|s| is_kw(&body[p - 1], s));
                if !starts {
                    return true;
                }
                let mut q = p + 1;
                let mut depth = 0;
                while q < body.len() {
                    match body[q].as_str() {
                        "[" | "(" => depth += 1,
                        "]" | ")" => depth -= 1,
                        ":=" if depth == 0 => return false,
                        "^" if depth == 0 => return true,
                        ";" if depth == 0 => return true,
                        _ => {}
                    }
                    q += 1;
                }
                true
            });
            if !read {
                out.push(format!("{file}: local `{l}` of {pou} is never read"));
            }
        }
        i = end + 1;
    }
    out
}

/// Every `.st` file `generate` writes for `plan` with `st_dialect`, with
/// and without the NC-cam variant.
fn st_texts(plan: &CompensationPlan, prefix: &str, st_dialect: StDialect) -> Vec<(String, String)> {
    let t = Templates::builtin().unwrap();
    [None, Some(1)]
        .into_iter()
        .flat_map(|cam| {
            let opts = StOptions {
                prefix: prefix.to_string(),
                max_skew_um: 100.0,
                nc_cam_first_table_id: cam,
                st_dialect,
            };
            twincat::generate(plan, &opts, &t).unwrap()
        })
        .filter(|(n, _)| n.ends_with(".st"))
        .collect()
}

#[test]
fn the_scanner_finds_unused_locals_and_constant_conditions() {
    let src = "FUNCTION_BLOCK FB\nVAR_INPUT a : BOOL; END_VAR\nVAR\n    x : LREAL;\n    h : LREAL;\n    n : INT;\n    arr : ARRAY[0..2] OF LREAL;\nEND_VAR\n\
               (* IF TRUE THEN *)\nh := 1.0;\narr[n] := x;\nIF FALSE OR a THEN n := 0; END_IF\nIF a AND TRUE THEN n := 1; END_IF\n\
               IF TRUE THEN n := 2; END_IF\nIF 1 = 1 THEN n := 3; END_IF\nEND_FUNCTION_BLOCK\n";
    let p = problems("x.st", src, &[]);
    assert_eq!(
        p,
        [
            "x.st: constant condition `FALSE OR`",
            "x.st: constant condition `AND TRUE`",
            "x.st: constant condition `IF TRUE`",
            "x.st: comparison of literals `1 = 1`",
            "x.st: local `h` of FB is never read",
            "x.st: local `arr` of FB is never read",
        ]
    );
    // Reads: operands, indices, FOR loops, calls and outputs of instances.
    let ok = "PROGRAM P\nVAR\n    k : INT;\n    fb : FB;\n    y : LREAL;\n    p : POINTER TO LWORD;\n    s : FB_S;\nEND_VAR\n\
              FOR k := 0 TO 2 DO\n    fb(a := TRUE);\nEND_FOR\ny := fb.x;\nfb.x := y;\np := ADR(y);\np^ := 16#0;\nEND_PROGRAM\n";
    assert_eq!(
        problems("ok.st", ok, &["FB_S".into()]),
        Vec::<String>::new()
    );
    assert_eq!(
        problems("ok.st", ok, &[]),
        ["ok.st: local `s` of P is never read"]
    );
}

#[test]
fn generated_st_has_no_unused_locals_and_no_constant_conditions() {
    let mut cases: Vec<(String, CompensationPlan, String)> = vec![
        ("builtin".into(), builtin().plan.clone(), "Gantry".into()),
        (
            "small".into(),
            golden::case("small").plan.clone(),
            "Small".into(),
        ),
        (
            "wide".into(),
            golden::case("wide").plan.clone(),
            "Wide".into(),
        ),
    ];
    for seed in 0..12 {
        cases.push((format!("random {seed}"), random_plan(seed).2, "Rnd".into()));
    }
    // With every kind of term of plan format 2.
    for (case, plan, prefix) in cases.clone() {
        if !case.starts_with("random") || case == "random 0" {
            cases.push((format!("{case} format 2"), with_format2(&plan), prefix));
        }
    }
    let mut bad = Vec::new();
    let mut scanned = 0;
    for (case, plan, prefix) in &cases {
        for dialect in [StDialect::Twincat, StDialect::Iec] {
            let texts = st_texts(plan, prefix, dialect);
            // The TcUnit suites among them.
            let suites: Vec<String> = texts
                .iter()
                .flat_map(|(_, t)| {
                    let toks = tokens(&strip(t));
                    (1..toks.len().saturating_sub(1))
                        .filter(|&k| is_kw(&toks[k], "EXTENDS") && toks[k + 1] == "TcUnit")
                        .map(|k| toks[k - 1].clone())
                        .collect::<Vec<_>>()
                })
                .collect();
            for (name, text) in &texts {
                scanned += 1;
                bad.extend(problems(
                    &format!("{case} {}: {name}", dialect.name()),
                    text,
                    &suites,
                ));
            }
        }
    }
    assert!(scanned > 400, "{scanned} files");
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
