//! Regression tests of the reliability defects of issue 16, one or more
//! per numbered defect (`dN_…`), and a table of bad inputs that must each
//! end in a clear error (exit 1, or 2 for usage), never a panic, an abort,
//! a partial output or exit 0.
//!
//! The second round's defects (issue 23, ids A1…C8) are in
//! `reliability/round2.rs`, one or more tests per id (`a1_…`).

#[path = "reliability/round2.rs"]
mod round2;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_gantrycomp");
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/paper-machine");
const HEAD: &str = "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value";

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gantrycomp-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn machine_toml() -> String {
    std::fs::read_to_string(format!("{DATA}/machine.toml")).unwrap()
}

fn measurements() -> String {
    std::fs::read_to_string(format!("{DATA}/measurements.csv")).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Every file under `dir`, relative, sorted.
fn tree(dir: &Path) -> BTreeSet<String> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeSet<String>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.insert(p.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut out = BTreeSet::new();
    if dir.exists() {
        walk(dir, dir, &mut out);
    }
    out
}

fn read_tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    tree(dir)
        .into_iter()
        .map(|p| {
            let b = std::fs::read(dir.join(&p)).unwrap();
            (p, b)
        })
        .collect()
}

/// `generate` of the bundled machine with `csv` into `out` (inside `dir`).
fn generate(dir: &Path, machine: &str, csv: &str, out: &str) -> Output {
    run_in(
        dir,
        &[
            "generate",
            "--machine",
            machine,
            "--measured",
            csv,
            "--out",
            out,
        ],
    )
}

fn failed_with(o: &Output, code: i32, parts: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    // Warnings (a stroke longer than the data) may come first.
    let first = e
        .lines()
        .find(|l| !l.starts_with("warning: "))
        .unwrap_or("");
    assert!(first.starts_with("error: "), "{e}");
    for p in parts {
        assert!(e.contains(p), "`{p}` not in: {e}");
    }
}

// ---------------------------------------------------------------- D1, D2

#[test]
fn d1_a_failed_generate_leaves_every_old_file() {
    let d = scratch("d1");
    let m = format!("{DATA}/machine.toml");
    let first = generate(&d, &m, &format!("{DATA}/measurements.csv"), "mix");
    assert!(first.status.success(), "{}", stderr(&first));
    let before = read_tree(&d.join("mix"));
    // Changed data: every output differs. The writes fail part-way at a
    // 50 KiB file size limit (project.xml is larger): a full disk.
    let changed: String = measurements()
        .lines()
        .map(|l| {
            if l.starts_with("exx1-t6,") {
                let (head, v) = l.rsplit_once(',').unwrap();
                format!("{head},{}\n", v.parse::<f64>().unwrap() - 10.0)
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    let c = write(&d, "changed.csv", &changed);
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 50; exec {BIN} generate --machine {m} --measured {c} --out mix"
        ))
        .current_dir(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("project.xml"), "{}", stderr(&o));
    assert_eq!(
        read_tree(&d.join("mix")),
        before,
        "a mix of old and new files"
    );
    // Without the limit the same run replaces every file.
    let o = generate(&d, &m, &c, "mix");
    assert!(o.status.success(), "{}", stderr(&o));
    let after = read_tree(&d.join("mix"));
    let changed_files = after
        .iter()
        .zip(&before)
        .filter(|(a, b)| a.0 == b.0 && a.1 != b.1)
        .count();
    assert!(changed_files >= 5, "{changed_files}");
}

#[test]
fn d1_a_file_where_a_folder_must_go_writes_nothing() {
    let d = scratch("d1-pf");
    std::fs::create_dir_all(d.join("pf")).unwrap();
    std::fs::write(d.join("pf/plc"), "mine").unwrap();
    let o = run_in(&d, &["generate", "--out", "pf"]);
    failed_with(
        &o,
        1,
        &[
            "pf/plc",
            "is a file where the folder",
            "nothing was written",
        ],
    );
    assert_eq!(tree(&d.join("pf")), BTreeSet::from(["plc".to_string()]));
    assert_eq!(std::fs::read_to_string(d.join("pf/plc")).unwrap(), "mine");
}

#[cfg(unix)]
#[test]
fn d1_a_move_that_fails_half_way_is_undone() {
    // `plc` a dangling symbolic link: no check before the moves sees it,
    // the folder cannot be made when plc/… is moved in, after model.json
    // and plan.json were: both must be the old ones again.
    let d = scratch("d1-undo");
    let o = run_in(&d, &["generate", "--out", "u"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let model = std::fs::read(d.join("u/model.json")).unwrap();
    let plan = std::fs::read(d.join("u/plan.json")).unwrap();
    std::fs::rename(d.join("u/plc"), d.join("plc-away")).unwrap();
    std::os::unix::fs::symlink(d.join("nowhere"), d.join("u/plc")).unwrap();
    let exx1: String = measurements()
        .lines()
        .filter(|l| !l.starts_with("exx1-t6,"))
        .map(|l| format!("{l}\n"))
        .collect();
    let c = write(&d, "no-exx1.csv", &exx1);
    let o = generate(&d, &format!("{DATA}/machine.toml"), &c, "u");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("u/model.json")).unwrap(), model);
    assert_eq!(std::fs::read(d.join("u/plan.json")).unwrap(), plan);
    assert!(!d.join("u/.gantrycomp-staging").exists());
}

#[test]
fn d2_stale_outputs_are_removed_and_other_files_kept() {
    let d = scratch("d2");
    let m = format!("{DATA}/machine.toml");
    let o = generate(&d, &m, &format!("{DATA}/measurements.csv"), "st");
    assert!(o.status.success(), "{}", stderr(&o));
    let full = tree(&d.join("st"));
    assert!(full.contains("plc/st/F_GantryFillEXX2_INV.st"));
    // A user's files in the folder and in a generated subfolder.
    std::fs::write(d.join("st/notes.txt"), "mine").unwrap();
    std::fs::write(d.join("st/plc/st/F_Mine.st"), "mine").unwrap();
    let exx1: String = std::iter::once(format!("{HEAD}\n"))
        .chain(
            measurements()
                .lines()
                .filter(|l| l.starts_with("exx1-t6,"))
                .map(|l| format!("{l}\n")),
        )
        .collect();
    let c = write(&d, "exx1only.csv", &exx1);
    let o = generate(&d, &m, &c, "st");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("removed"), "{}", stderr(&o));
    let now = tree(&d.join("st"));
    assert!(!now.contains("plc/st/F_GantryFillEXX2_INV.st"), "{now:?}");
    assert!(now.contains("plc/st/F_GantryFillEXX1_INV.st"));
    assert!(now.contains("notes.txt") && now.contains("plc/st/F_Mine.st"));
    // Every fill function the GVL does not declare is gone.
    let gvl = std::fs::read_to_string(d.join("st/plc/st/GVL_GantryTables.st")).unwrap();
    for f in now.iter().filter(|f| f.starts_with("plc/st/F_GantryFill")) {
        let table = f
            .trim_start_matches("plc/st/F_GantryFill")
            .trim_end_matches(".st");
        if table != "Tables" {
            assert!(gvl.contains(&format!("a{table}")), "{f} fills a{table}");
        }
    }
    // The manifest lists exactly what this run wrote, and nothing else.
    let manifest = std::fs::read_to_string(d.join("st/.gantrycomp-manifest")).unwrap();
    let listed: BTreeSet<String> = manifest
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.strip_prefix("generate ").unwrap().to_string())
        .collect();
    let mut written = now.clone();
    for f in [".gantrycomp-manifest", "notes.txt", "plc/st/F_Mine.st"] {
        written.remove(f);
    }
    assert_eq!(listed, written);
}

#[test]
fn d2_commands_sharing_a_folder_keep_each_others_files() {
    let d = scratch("d2-share");
    let o = run_in(&d, &["generate", "--out", "s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let generated = tree(&d.join("s"));
    let o = run_in(&d, &["report", "--out", "s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let now = tree(&d.join("s"));
    assert!(generated.is_subset(&now), "report removed generate's files");
    assert!(now.contains("index.html"));
    // Generating again keeps the report's files.
    let o = run_in(&d, &["generate", "--out", "s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(tree(&d.join("s")), now);
}

#[test]
fn d2_the_committed_outputs_carry_their_manifests() {
    // CI regenerates out/ and checks it is unchanged: the manifests must be
    // there and list exactly the files next to them (the other folders'
    // files excepted).
    // `loop/` is the README's loop: `generate --effects` into it, `simulate
    // --effects` into `loop/sim`, and the effects file `diagnose` wrote (a
    // single-file output, which no manifest lists).
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../out/paper-machine");
    for (folder, command) in [
        ("", "generate"),
        ("sim", "simulate"),
        ("report", "report"),
        ("loop", "generate"),
        ("loop/sim", "simulate"),
    ] {
        let dir = root.join(folder);
        let text = std::fs::read_to_string(dir.join(".gantrycomp-manifest")).unwrap();
        let listed: BTreeSet<String> = text
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(|l| l.strip_prefix(&format!("{command} ")).unwrap().to_string())
            .collect();
        let files: BTreeSet<String> = tree(&dir)
            .into_iter()
            .filter(|f| {
                !f.starts_with("sim/")
                    && !f.starts_with("report/")
                    && !f.starts_with("loop/")
                    && !f.ends_with("manifest")
                    && (folder != "loop" || f != "effects.toml")
            })
            .collect();
        assert_eq!(listed, files, "{folder}");
    }
}

// ---------------------------------------------------------------- D3

#[test]
fn d3_configuration_values_are_bounded_with_the_bound_in_the_error() {
    let d = scratch("d3");
    let text = machine_toml();
    let cases = [
        (
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = 1e-6",
            "axes.x.measurement_interval_mm",
            "at most 1000 intervals",
        ),
        (
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = 1e-3",
            "axes.x.measurement_interval_mm",
            "must be between 2 and 2000",
        ),
        (
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = 1e-3",
            "axes.x.cam_spacing_mm",
            "at most 100000 intervals",
        ),
        (
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [1.0]",
            "axes.x.feeds_mm_min",
            "limited to 600 s: feeds from 200 mm/min",
        ),
        (
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0]",
            "axes.x.feeds_mm_min",
            "at most 12 feeds",
        ),
    ];
    for (from, to, key, bound) in cases {
        let line = text.lines().position(|l| l == from).unwrap() + 1;
        let m = write(&d, "m.toml", &text.replacen(from, to, 1));
        for cmd in ["simulate", "generate", "report"] {
            let o = run_in(
                &d,
                &[
                    cmd,
                    "--machine",
                    &m,
                    "--measured",
                    &format!("{DATA}/measurements.csv"),
                ],
            );
            failed_with(&o, 1, &[&format!("m.toml:{line}: `{key}`"), bound]);
        }
    }
}

#[test]
fn d3_simulate_names_the_stroke_a_fixed_feed_move_cannot_cover() {
    // The space move runs at 1000 mm/min whatever the feeds: over a 12 m
    // stroke it would last 720 s.
    let d = scratch("d3-sim");
    let text = machine_toml()
        .replacen("stroke_mm = 2000.0", "stroke_mm = 12000.0", 1)
        .replacen("max_feed_mm_min = 10000.0", "max_feed_mm_min = 30000.0", 1)
        .replacen("cam_spacing_mm = 20.0", "cam_spacing_mm = 100.0", 1)
        .replacen(
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [20000.0]",
            1,
        );
    let line = text
        .lines()
        .position(|l| l == "stroke_mm = 12000.0")
        .unwrap()
        + 1;
    let m = write(&d, "m.toml", &text);
    let o = run_in(
        &d,
        &[
            "simulate",
            "--machine",
            &m,
            "--measured",
            &format!("{DATA}/measurements.csv"),
            "--out",
            "sim",
        ],
    );
    failed_with(
        &o,
        1,
        &[
            &format!("m.toml:{line}: `axes.x.stroke_mm`"),
            "at 1000 mm/min",
            "at most 600 s",
        ],
    );
    assert!(!d.join("sim").exists());
}

#[test]
fn d3_the_simulator_refuses_moves_over_its_limit() {
    use gantrycomp::sim::{paper_truth_effects, simulate_move, Move, SimSettings, Strategy, Truth};
    let p = gantrycomp::app::pipeline::load_and_plan(None, None).unwrap();
    let truth = Truth {
        model: &p.model,
        effects: paper_truth_effects(),
    };
    // 12 000 mm at 1000 mm/min: 720 s, over the 600 s limit; 9 000 mm fits.
    let mv = |x: f64| Move {
        from: [0.0; 3],
        to: [x, 0.0, 0.0],
        feed_mm_min: 1000.0,
    };
    let s = SimSettings::default();
    let e = simulate_move(
        &p.machine,
        &truth,
        &p.plan,
        Strategy::None,
        &mv(12_000.0),
        &s,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`axes.x.stroke_mm`") && e.contains("at most 600 s"),
        "{e}"
    );
    assert!(e.contains("720 s"), "{e}");
}

// ---------------------------------------------------------------- D4

#[test]
fn d4_the_csv_reader_numbers_lines_with_comments_and_blanks_everywhere() {
    // The bench command times 10⁶ rows; here the line index must find the
    // right line of every record between comment and blank lines.
    let rows = gantrycomp::bench::measurement_csv(30_000);
    let text = String::from_utf8(rows).unwrap();
    let mut with_gaps = String::new();
    for (i, l) in text.lines().enumerate() {
        with_gaps.push_str(l);
        with_gaps.push('\n');
        if i % 7 == 3 {
            with_gaps.push_str("\n# gap\n\n");
        }
    }
    let m = gantrycomp::input::parse(with_gaps.as_bytes(), Path::new("big.csv")).unwrap();
    assert_eq!(m.points.len(), 30_000);
    let lines: Vec<&str> = with_gaps.lines().collect();
    for p in m.points.iter().step_by(997) {
        let l = lines[p.line as usize - 1];
        assert!(
            l.starts_with(&format!("{},EXX1,", p.run)),
            "line {}: {l}",
            p.line
        );
        assert!(
            l.ends_with(&format!("{:.4}", p.value)),
            "line {}: {l}",
            p.line
        );
    }
    // An error on the last row names its line.
    with_gaps.push_str("r9,EXX1,x,+,2000,0,,0,0,0,oops\n");
    let n = with_gaps.lines().count();
    let e = gantrycomp::input::parse(with_gaps.as_bytes(), Path::new("big.csv"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with(&format!("big.csv:{n}: `value`")), "{e}");
}

// ---------------------------------------------------------------- D5

/// The IEC 61131-3 identifier rule, written here from the standard: a
/// letter or `_` first, then letters, digits and `_`, never two `_` in a row.
fn iec_identifier(s: &str) -> bool {
    let b = s.as_bytes();
    !b.is_empty()
        && (b[0].is_ascii_alphabetic() || b[0] == b'_')
        && b.iter().all(|c| c.is_ascii_alphanumeric() || *c == b'_')
        && !s.contains("__")
}

/// The machine's output files of `name` and `prefix`, rendered in memory.
fn outputs(name: &str, prefix: &str) -> gantrycomp::Result<Vec<gantrycomp::backend::OutputFile>> {
    use gantrycomp::app::pipeline::{machine_from_toml_str, Inputs};
    let text = machine_toml()
        .replace("name = \"paper-machine\"", &format!("name = {name:?}"))
        .replace("[plc]\n", &format!("[plc]\nprefix = {prefix:?}\n"));
    let machine = machine_from_toml_str(&text, Path::new("m.toml"))?;
    let measurements = gantrycomp::input::builtin::measurements()?;
    let p = Inputs {
        machine,
        measurements,
        builtin: false,
    }
    .plan()?;
    p.generate(&gantrycomp::backend::templates::Templates::builtin()?)
}

#[test]
fn d5_names_reach_every_writer_safely() {
    // Edge cases of the machine name rule: accepted ones at its limits,
    // rejected ones with the key in the message.
    let long = "x".repeat(64);
    let accepted = ["a", "9", "line-3", "A_b-C_d", "x-", "con1", &long];
    let rejected = [
        "line--3",
        "-rf",
        "_x",
        "",
        "a b",
        "a.b",
        "a/b",
        "CON",
        "nul",
        "LPT1",
        "é",
        "a\"b",
        "a<b",
        "a--",
        &"x".repeat(65),
    ];
    // This machine exports every controller: twincat-nc's FB_<p>CrossComp
    // takes the prefix plus "Cross" to the PLC's 24-character limit.
    let prefixes_ok = ["Gantry", "G", "A1", &"P".repeat(19)];
    let prefixes_bad = [
        "1A",
        "_G",
        "G_",
        "Ga ntry",
        "G-1",
        "Gäntry",
        &"P".repeat(25),
        "",
    ];
    for name in rejected {
        let e = outputs(name, "Gantry").unwrap_err().to_string();
        assert!(e.contains("`name`"), "{name:?}: {e}");
    }
    for prefix in prefixes_bad {
        let e = outputs("m", prefix).unwrap_err().to_string();
        assert!(e.contains("`plc.prefix`"), "{prefix:?}: {e}");
    }
    let e = outputs("m", &"P".repeat(20)).unwrap_err().to_string();
    assert!(
        e.contains("`plc.prefix`") && e.contains("twincat-nc") && e.contains("19"),
        "{e}"
    );
    let mut combos: Vec<(&str, &str)> = accepted.iter().map(|n| (*n, "Gantry")).collect();
    combos.extend(prefixes_ok.iter().map(|p| ("line-3", *p)));
    for (name, prefix) in combos {
        let files = outputs(name, prefix).unwrap_or_else(|e| panic!("{name} {prefix}: {e}"));
        let mut xml = 0;
        for f in &files {
            // File names: every part a plain name, none that differ by case.
            for part in f.path.split('/') {
                assert!(
                    !part.is_empty()
                        && !part.starts_with(['.', '-'])
                        && part
                            .bytes()
                            .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b)),
                    "{name}/{prefix}: file {}",
                    f.path
                );
            }
            let text = String::from_utf8(f.bytes.clone());
            let Ok(text) = text else { continue };
            if text.starts_with("<?xml") {
                // Every XML file parses, its comments included.
                let doc = roxmltree::Document::parse(&text)
                    .unwrap_or_else(|e| panic!("{name}/{prefix}: {}: {e}", f.path));
                for n in doc.descendants().filter(|n| n.is_comment()) {
                    let c = n.text().unwrap_or("");
                    assert!(!c.contains("--") && !c.ends_with('-'), "{}: {c}", f.path);
                }
                xml += 1;
            }
            if f.path.ends_with(".st") {
                // ST: comments balanced (no comment closed by a name), and
                // every object and variable named from the prefix an
                // identifier.
                assert_eq!(
                    text.matches("(*").count(),
                    text.matches("*)").count(),
                    "{}",
                    f.path
                );
                let stem = f.path.rsplit('/').next().unwrap().trim_end_matches(".st");
                assert!(iec_identifier(stem), "{}", f.path);
                for word in text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')) {
                    if word.contains(prefix) {
                        assert!(iec_identifier(word), "{}: {word}", f.path);
                    }
                }
            }
            if f.path.ends_with(".rs") {
                // Rust: the name only in line comments, on one line.
                for l in text.lines().filter(|l| l.contains(&format!("`{name}`"))) {
                    assert!(l.trim_start().starts_with("//"), "{}: {l}", f.path);
                }
            }
        }
        assert!(xml >= 10, "{name}: {xml} XML files");
    }
}

#[test]
fn d5_the_report_and_the_output_folder_take_every_accepted_name() {
    let d = scratch("d5");
    let text = machine_toml();
    for name in ["line-3", "x-"] {
        let m = write(
            &d,
            "m.toml",
            &text.replace("name = \"paper-machine\"", &format!("name = {name:?}")),
        );
        let csv = format!("{DATA}/measurements.csv");
        let o = run_in(&d, &["generate", "--machine", &m, "--measured", &csv]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(d.join("out").join(name).join("plan.json").is_file());
        let o = run_in(&d, &["report", "--machine", &m, "--measured", &csv]);
        assert!(o.status.success(), "{}", stderr(&o));
        let html =
            std::fs::read_to_string(d.join("out").join(name).join("report/index.html")).unwrap();
        assert!(html.contains(&format!("<title>gantrycomp report: {name}</title>")));
        // The SVG figures are XML.
        for f in tree(&d.join("out").join(name).join("report")) {
            if f.ends_with(".svg") {
                let t = std::fs::read_to_string(d.join("out").join(name).join("report").join(&f))
                    .unwrap();
                roxmltree::Document::parse(&t).unwrap_or_else(|e| panic!("{f}: {e}"));
            }
        }
    }
}

// ---------------------------------------------------------------- D6–D9

fn exx1_rows() -> Vec<String> {
    measurements()
        .lines()
        .filter(|l| l.starts_with("exx1-t6,"))
        .map(str::to_string)
        .collect()
}

/// The bundled data with the EXX1 row at `x` changed by `f`.
fn bundled_with(x: &str, f: impl Fn(&str) -> String) -> String {
    measurements()
        .lines()
        .map(|l| {
            if l.starts_with("exx1-t6,") && l.split(',').nth(7) == Some(x) {
                f(l)
            } else {
                l.to_string()
            }
        })
        .map(|l| l + "\n")
        .collect()
}

fn line_of(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

#[test]
fn d6_positions_outside_the_travel_are_errors_at_their_row() {
    let d = scratch("d6");
    let m = format!("{DATA}/machine.toml");
    for (x, bad, want) in [
        (
            "200",
            "20000",
            "20000 mm is outside the travel of axis x, 0 … 2000 mm",
        ),
        ("200", "-200", "-200 mm is outside the travel of axis x"),
        ("200", "1e308", "beyond ±1e6 mm"),
    ] {
        let text = bundled_with(x, |l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[7] = bad;
            f.join(",")
        });
        let line = line_of(&text, &format!("exx1-t6,EXX1,x,+,2000,0,,{bad},"));
        let c = write(&d, "beyond.csv", &text);
        let o = generate(&d, &m, &c, "out");
        failed_with(&o, 1, &[&format!("beyond.csv:{line}: `x_mm`"), want]);
        assert!(!d.join("out").exists(), "written on bad input");
    }
}

#[test]
fn d6_an_outlier_far_beyond_the_fits_spread_is_an_error() {
    let d = scratch("d6-outlier");
    let m = format!("{DATA}/machine.toml");
    let text = bundled_with("200", |l| {
        let (head, _) = l.rsplit_once(',').unwrap();
        format!("{head},1e6")
    });
    let line = line_of(&text, "exx1-t6,EXX1,x,+,2000,0,,200,");
    let c = write(&d, "outlier.csv", &text);
    let o = generate(&d, &m, &c, "out");
    failed_with(
        &o,
        1,
        &[
            &format!("outlier.csv:{line}: `value`"),
            "EXX1 at x = 200 mm",
            "faulty reading",
        ],
    );
    assert!(!d.join("out").exists());
    // A realistic slip of 2 µm is no outlier: the plan is made.
    let text = bundled_with("200", |l| {
        let (head, v) = l.rsplit_once(',').unwrap();
        format!("{head},{}", v.parse::<f64>().unwrap() + 2.0)
    });
    let c = write(&d, "slip.csv", &text);
    let o = generate(&d, &m, &c, "out");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn d7_tables_hold_their_end_values_beyond_the_measured_range() {
    let d = scratch("d7");
    let text = machine_toml().replacen("stroke_mm = 2000.0", "stroke_mm = 4000.0", 1);
    let m = write(&d, "s4000.toml", &text);
    let o = generate(&d, &m, &format!("{DATA}/measurements.csv"), "s4000");
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: ")
            && e.contains("EXX1 is measured over 0 … 2000 mm of the 0 … 4000 mm travel of axis x"),
        "{e}"
    );
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("s4000/plan.json")).unwrap()).unwrap();
    let mut seen = 0;
    for t in plan["tables"].as_array().unwrap() {
        if t["master"] != "x" {
            continue;
        }
        seen += 1;
        let v: Vec<f64> = t["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // 20 mm spacing: node 100 is x = 2000, the end of the data.
        assert_eq!(v.len(), 201);
        for (i, &x) in v.iter().enumerate().skip(100) {
            assert_eq!(x, v[100], "{} node {i}", t["name"]);
        }
        assert_eq!(
            t["measured_mm"],
            serde_json::json!([0.0, 2000.0]),
            "{}",
            t["name"]
        );
    }
    assert!(seen >= 4);
    // The inverse at the end of the data solves the drive equation there.
    let p = gantrycomp::app::pipeline::load_and_plan(
        Some(Path::new(&m)),
        Some(Path::new(&format!("{DATA}/measurements.csv"))),
    )
    .unwrap();
    let curve = &p.model.components[&gantrycomp::core::components::Component::EXX1].curve;
    let t = p.plan.tables.iter().find(|t| t.name == "EXX1_INV").unwrap();
    let c = 2000.0 + t.values[100] * 1e-3;
    assert!((c + curve.eval_extended(c) * 1e-3 - 2000.0).abs() < 1e-12);
    // Interpolation between the nodes stays within the proven bound (the
    // kink at the end of the data included): the held value beyond it.
    for k in 0..=40_000 {
        let q = 4000.0 * k as f64 / 40_000.0;
        let exact = if q <= 2000.0 {
            let mut c = q;
            for _ in 0..80 {
                c = q - curve.eval_extended(c) * 1e-3;
            }
            (c - q) * 1e3
        } else {
            t.values[100]
        };
        assert!((t.interpolate(q) - exact).abs() <= t.interp_bound, "{q}");
    }
    // A stroke of 100 m: no divergence; the tables must fit the card.
    let text = machine_toml()
        .replacen("stroke_mm = 2000.0", "stroke_mm = 1e5", 1)
        .replacen("cam_spacing_mm = 20.0", "cam_spacing_mm = 1000.0", 1)
        .replacen(
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [10000.0]",
            1,
        );
    let m = write(&d, "s1e5.toml", &text);
    let o = generate(&d, &m, &format!("{DATA}/measurements.csv"), "s1e5");
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn d8_empty_inputs_are_errors() {
    let d = scratch("d8");
    let m = format!("{DATA}/machine.toml");
    let tx: String = std::iter::once(format!("{HEAD}\n"))
        .chain((0..5).map(|i| format!("t,TX,xyz,+,1000,0,,{},{},0,1.5\n", i * 100, i * 50)))
        .collect();
    for (file, text, want) in [
        (
            "hdr.csv",
            format!("{HEAD}\n"),
            "hdr.csv:1: a header and no measurement rows".to_string(),
        ),
        (
            "hdr-comments.csv",
            format!("# a campaign\n{HEAD}\n# nothing yet\n"),
            "hdr-comments.csv:2: a header and no measurement rows".into(),
        ),
        (
            "empty.csv",
            String::new(),
            "empty.csv: the file is empty".into(),
        ),
        (
            "blank.csv",
            "\n  \n".into(),
            "blank.csv: the file holds only blank lines".into(),
        ),
        (
            "tx.csv",
            tx,
            "tx.csv: `component`: no geometric component to fit (the data hold TX)".into(),
        ),
    ] {
        let c = write(&d, file, &text);
        let o = generate(&d, &m, &c, "out");
        failed_with(&o, 1, &[&want]);
        assert!(!d.join("out").exists());
    }
}

#[test]
fn d9_huge_values_are_errors_not_inf_or_nan() {
    let d = scratch("d9");
    let mut rows = exx1_rows();
    rows[1] = rows[1].rsplit_once(',').unwrap().0.to_string() + ",1e308";
    let c = write(&d, "bigv.csv", &format!("{HEAD}\n{}\n", rows.join("\n")));
    let o = run_in(&d, &["fit", "--measured", &c, "--component", "EXX1"]);
    failed_with(&o, 1, &["bigv.csv:3: `value`", "beyond ±1e7 µm"]);
    assert!(o.stdout.is_empty());
    // generate names file, line and column too.
    let text = bundled_with("400", |l| {
        l.rsplit_once(',').unwrap().0.to_string() + ",1e308"
    });
    let line = line_of(&text, "exx1-t6,EXX1,x,+,2000,0,,400,");
    let c = write(&d, "bigv_all.csv", &text);
    let o = generate(&d, &format!("{DATA}/machine.toml"), &c, "out");
    failed_with(&o, 1, &[&format!("bigv_all.csv:{line}: `value`")]);
    for (series, want) in [
        (
            "1e308,1e308,1e308,1e308",
            "value 1 of the series, 1e308, is beyond ±1e9",
        ),
        // Finite inputs whose grey model overflows over 1000 steps.
        ("1,1000,1000000,1000000000", "overflows on this series"),
    ] {
        let o = run_in(
            &d,
            &[
                "predict", "--series", series, "--method", "gm11", "--steps", "1000", "--format",
                "json",
            ],
        );
        failed_with(&o, 1, &[want]);
        assert!(o.stdout.is_empty());
    }
}

// ---------------------------------------------------------------- D10

#[test]
fn d10_a_plan_over_the_card_limit_is_refused_at_generate() {
    let d = scratch("d10");
    let text = machine_toml().replacen("cam_spacing_mm = 20.0", "cam_spacing_mm = 2.0", 1);
    let m = write(&d, "c2.toml", &text);
    let o = generate(&d, &m, &format!("{DATA}/measurements.csv"), "c2");
    failed_with(
        &o,
        1,
        &[
            "at most 32 tables, 64 terms and 4096 values",
            "GC_MAX_VALUES",
            "axes.x.cam_spacing_mm",
        ],
    );
    assert!(!d.join("c2").exists());
    // eval --path f32 loads into the card's buffers: the same limit. Its
    // plan.json from the library (the JSON backend alone writes it).
    let p = gantrycomp::app::pipeline::load_and_plan(
        Some(Path::new(&m)),
        Some(Path::new(&format!("{DATA}/measurements.csv"))),
    )
    .unwrap();
    let plan = write(&d, "plan.json", &serde_json::to_string(&p.plan).unwrap());
    let pos = write(&d, "pos.csv", "x_mm,y_mm,z_mm\n1000,500,15\n");
    let o = run_in(
        &d,
        &[
            "eval",
            "--plan",
            &plan,
            "--positions",
            &pos,
            "--path",
            "f32",
        ],
    );
    failed_with(&o, 1, &["4096 values"]);
    let o = run_in(&d, &["eval", "--plan", &plan, "--positions", &pos]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The header and the runtime agree on the limit.
    let header = include_str!("../../runtime/include/gantrycomp.h");
    assert!(header.contains(&format!(
        "#define GC_MAX_VALUES {}",
        gantrycomp_runtime::image::CARD_MAX_VALUES
    )));
}

// ---------------------------------------------------------------- D12

#[test]
fn d12_iso230_after_on_other_targets_is_an_error() {
    let d = scratch("d12-iso");
    let s =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../out/paper-machine/sim/iso230-x-none.csv");
    let text = std::fs::read_to_string(&s).unwrap();
    let mut shifted = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            shifted.push_str(l);
        } else {
            let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
            f[7] = (f[7].parse::<f64>().unwrap() + 50.0).to_string();
            shifted.push_str(&f.join(","));
        }
        shifted.push('\n');
    }
    let a = write(&d, "shifted.csv", &shifted);
    let s = s.display().to_string();
    let o = run_in(&d, &["iso230", "--measured", &s, "--after", &a]);
    failed_with(&o, 1, &["shifted.csv: `x_mm`: --after", "the same targets"]);
    let o = run_in(&d, &["iso230", "--measured", &s, "--after", &s]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn d12_eval_reads_only_plans_it_understands() {
    let d = scratch("d12-eval");
    let o = run_in(&d, &["generate", "--out", "g"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan_text = std::fs::read_to_string(d.join("g/plan.json")).unwrap();
    let pos = write(&d, "pos.csv", "# a check\nx_mm,y_mm,z_mm\n1000,500,15\n");
    let v2 = write(
        &d,
        "v2.json",
        &plan_text.replacen("\"format_version\": 2", "\"format_version\": 3", 1),
    );
    let line = line_of(&plan_text, "  \"format_version\"");
    let o = run_in(&d, &["eval", "--plan", &v2, "--positions", &pos]);
    failed_with(
        &o,
        1,
        &[&format!(
            "v2.json:{line}: `format_version`: format_version 3"
        )],
    );
    // A format-1 plan reads; one with a format-2 part is refused.
    let v1_text = plan_text.replacen("\"format_version\": 2", "\"format_version\": 1", 1);
    let v1 = write(&d, "v1.json", &v1_text);
    let o = run_in(&d, &["eval", "--plan", &v1, "--positions", &pos]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut p: serde_json::Value = serde_json::from_str(&v1_text).unwrap();
    p["temperatures"] =
        serde_json::json!([{"name": "MACHINE", "min_c": 0.0, "max_c": 60.0, "initial_c": 20.0}]);
    let v1x_text = serde_json::to_string_pretty(&p).unwrap();
    let v1x = write(&d, "v1x.json", &v1x_text);
    let o = run_in(&d, &["eval", "--plan", &v1x, "--positions", &pos]);
    let line = line_of(&v1x_text, "  \"format_version\"");
    failed_with(
        &o,
        1,
        &[
            &format!("v1x.json:{line}: `format_version`"),
            "write format_version 2",
        ],
    );
    let bin = d.join("g/runtime/plan.bin").display().to_string();
    let o = run_in(&d, &["eval", "--plan", &bin, "--positions", &pos]);
    failed_with(&o, 1, &["binary plan image", "plan.json"]);
    // A hand-edited plan: the runtime's reasons in words, no Rust names.
    let mut p: serde_json::Value = serde_json::from_str(&plan_text).unwrap();
    p["slaves"] = serde_json::json!([]);
    let noslaves = write(&d, "noslaves.json", &p.to_string());
    let o = run_in(&d, &["eval", "--plan", &noslaves, "--positions", &pos]);
    failed_with(&o, 1, &["a plan needs 1 to 4 slaves"]);
    let mut p: serde_json::Value = serde_json::from_str(&plan_text).unwrap();
    p["slaves"][0]["terms"][0]["source"] = serde_json::json!({"type": "table", "table": 99});
    let badtable = write(&d, "badtable.json", &p.to_string());
    let o = run_in(&d, &["eval", "--plan", &badtable, "--positions", &pos]);
    failed_with(&o, 1, &["a term names a table that does not exist"]);
    let mut p: serde_json::Value = serde_json::from_str(&plan_text).unwrap();
    p["tables"][0]["values"][3] = serde_json::json!(1e300);
    let huge = write(&d, "huge.json", &p.to_string());
    let o = run_in(
        &d,
        &[
            "eval",
            "--plan",
            &huge,
            "--positions",
            &pos,
            "--path",
            "f32",
        ],
    );
    failed_with(&o, 1, &["single precision", "NaN or infinite"]);
    for o in [&o] {
        let e = stderr(o);
        for rust in ["SlaveCount", "TableIndex", "NonFinite", "Some(", "Err("] {
            assert!(!e.contains(rust), "{e}");
        }
    }
    // Positions with comments; slave names that need quoting are quoted.
    let mut p: serde_json::Value = serde_json::from_str(&plan_text).unwrap();
    p["slaves"][0]["name"] = serde_json::json!("X,1");
    let named = write(&d, "named.json", &p.to_string());
    let o = run_in(&d, &["eval", "--plan", &named, "--positions", &pos]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    let mut rdr = csv::Reader::from_reader(out.as_bytes());
    let h = rdr.headers().unwrap().clone();
    assert_eq!(&h[3], "X,1_offset_um");
    assert_eq!(rdr.records().count(), 1);
}

#[test]
fn d12_spreadsheet_exports_get_their_own_message() {
    let d = scratch("d12-csv");
    let rows = exx1_rows();
    for (sep, name) in [(";", "semicolons"), ("\t", "tabs")] {
        let text = format!(
            "{}\n{}\n",
            HEAD.replace(',', sep),
            rows.join("\n").replace(',', sep)
        );
        let c = write(&d, "semi.csv", &text);
        let o = run_in(&d, &["fit", "--measured", &c, "--component", "EXX1"]);
        failed_with(&o, 1, &["semi.csv:1: the header is separated by", name]);
    }
}

#[test]
fn d12_usage_errors_exit_2() {
    let d = scratch("d12-usage");
    let csv = format!("{DATA}/measurements.csv");
    let m = format!("{DATA}/machine.toml");
    for args in [
        vec!["fit", "--measured", &csv, "--component", "FOO"],
        vec!["predict", "--method", "gm11"],
        vec!["generate", "--machine", &m],
        vec!["simulate", "--machine", &m],
        vec!["iso230", "--measured", &csv, "--component", "EXX9"],
        vec!["frobnicate"],
    ] {
        let o = run_in(&d, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
}

// ---------------------------------------------------------------- all

/// One bad input: the command line, the files it needs and a part of the
/// message it must give.
struct Bad {
    what: &'static str,
    args: Vec<String>,
    files: Vec<(&'static str, String)>,
    message: &'static str,
}

fn bad_inputs() -> Vec<Bad> {
    let csv = format!("{DATA}/measurements.csv");
    let toml = machine_toml();
    let meas = measurements();
    let rows = exx1_rows().join("\n");
    let gen = |what, files: Vec<(&'static str, String)>, message| {
        let machine = files.iter().any(|f| f.0 == "m.toml");
        let measured = files.iter().any(|f| f.0 == "d.csv");
        let mut args = vec!["generate".to_string(), "--out".into(), "out".into()];
        if machine || measured {
            args.extend([
                "--machine".into(),
                if machine {
                    "m.toml".into()
                } else {
                    format!("{DATA}/machine.toml")
                },
            ]);
            args.extend([
                "--measured".into(),
                if measured {
                    "d.csv".into()
                } else {
                    csv.clone()
                },
            ]);
        }
        Bad {
            what,
            args,
            files,
            message,
        }
    };
    let machine = |what, from: &str, to: &str, message| {
        assert!(toml.contains(from), "{from}");
        gen(what, vec![("m.toml", toml.replacen(from, to, 1))], message)
    };
    let data = |what, text: String, message| gen(what, vec![("d.csv", text)], message);
    let row =
        |what, f: &dyn Fn(&str) -> String, message| data(what, bundled_with("400", f), message);
    let field = |i: usize, v: &'static str| {
        move |l: &str| {
            let mut f: Vec<&str> = l.split(',').collect();
            f[i] = v;
            f.join(",")
        }
    };
    let mut v = vec![
        machine(
            "interval 1e-6",
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = 1e-6",
            "at most 1000 intervals",
        ),
        machine(
            "interval 0",
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = 0.0",
            "measurement_interval_mm",
        ),
        machine(
            "interval NaN",
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = nan",
            "measurement_interval_mm",
        ),
        machine(
            "interval > stroke",
            "measurement_interval_mm = 200.0",
            "measurement_interval_mm = 3000.0",
            "measurement_interval_mm",
        ),
        machine(
            "cam spacing tiny",
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = 1e-9",
            "at most 100000 intervals",
        ),
        machine(
            "cam spacing over the card",
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = 2.0",
            "4096 values",
        ),
        machine(
            "cam spacing inf",
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = inf",
            "cam_spacing_mm",
        ),
        machine(
            "stroke 0",
            "stroke_mm = 2000.0",
            "stroke_mm = 0.0",
            "stroke_mm",
        ),
        machine(
            "stroke 1e6",
            "stroke_mm = 2000.0",
            "stroke_mm = 1e6",
            "stroke_mm",
        ),
        machine(
            "stroke -1",
            "stroke_mm = 2000.0",
            "stroke_mm = -1.0",
            "stroke_mm",
        ),
        machine(
            "feed 0",
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [0.0]",
            "feeds_mm_min",
        ),
        machine(
            "feed too slow",
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [10.0]",
            "limited to 600 s",
        ),
        machine(
            "feed over max",
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [1e5]",
            "feeds_mm_min",
        ),
        machine(
            "13 feeds",
            "feeds_mm_min = [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]",
            "feeds_mm_min = [1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3,1e3]",
            "at most 12 feeds",
        ),
        machine(
            "cycle 1 s",
            "cycle_time_s = 0.001",
            "cycle_time_s = 1.0",
            "cycle_time_s",
        ),
        machine(
            "cycle 0",
            "cycle_time_s = 0.001",
            "cycle_time_s = 0.0",
            "cycle_time_s",
        ),
        machine(
            "kv 1e9",
            "kv_m_min_per_mm = 1.0",
            "kv_m_min_per_mm = 1e9",
            "kv_m_min_per_mm",
        ),
        machine("tn 0", "tn_s = 0.008", "tn_s = 0.0", "tn_s"),
        machine(
            "drive spacing 0",
            "drive_spacing_mm = 1200.0",
            "drive_spacing_mm = 0.0",
            "drive_spacing_mm",
        ),
        machine(
            "centre 1e300",
            "drive_centre_y_mm = 500.0",
            "drive_centre_y_mm = 1e300",
            "drive_centre_y_mm",
        ),
        machine(
            "tool offset huge",
            "offset_mm = [0.0, 0.0, 0.0]",
            "offset_mm = [0.0, 0.0, 1e9]",
            "offset_mm",
        ),
        machine(
            "max offset 0",
            "max_offset_um = 250.0",
            "max_offset_um = 0.0",
            "max_offset_um",
        ),
        machine(
            "max step > offset",
            "max_step_um = 0.5",
            "max_step_um = 500.0",
            "max_step_um",
        ),
        machine("max order 0", "max_order = 5", "max_order = 0", "max_order"),
        machine(
            "max order 99",
            "max_order = 5",
            "max_order = 99",
            "max_order",
        ),
        machine("alpha 0.9", "alpha = 0.05", "alpha = 0.9", "alpha"),
        machine(
            "name line--3",
            "name = \"paper-machine\"",
            "name = \"line--3\"",
            "`--`",
        ),
        machine(
            "name -rf",
            "name = \"paper-machine\"",
            "name = \"-rf\"",
            "start with a letter or digit",
        ),
        machine(
            "name CON",
            "name = \"paper-machine\"",
            "name = \"CON\"",
            "device name",
        ),
        machine(
            "name empty",
            "name = \"paper-machine\"",
            "name = \"\"",
            "`name`",
        ),
        machine(
            "name ../x",
            "name = \"paper-machine\"",
            "name = \"../x\"",
            "`name`",
        ),
        machine(
            "prefix 1A",
            "[plc]\n",
            "[plc]\nprefix = \"1A\"\n",
            "plc.prefix",
        ),
        machine(
            "prefix with space",
            "[plc]\n",
            "[plc]\nprefix = \"A B\"\n",
            "plc.prefix",
        ),
        machine(
            "unknown key",
            "[plc]\n",
            "[plc]\ncycle_tme_s = 1\n",
            "cycle_tme_s",
        ),
        machine(
            "cam positions not ascending",
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = 20.0\ncam_positions_mm = [0.0, 5.0, 3.0, 2000.0]",
            "cam_positions_mm",
        ),
        machine(
            "bad interpolation",
            "cam_spacing_mm = 20.0",
            "cam_spacing_mm = 20.0\ncam_interpolation = \"spline\"",
            "spline",
        ),
        machine("not toml", "name = \"paper-machine\"", "name = ", "m.toml:"),
        data("header only", format!("{HEAD}\n"), "no measurement rows"),
        data("empty file", String::new(), "the file is empty"),
        data("blank file", "\n\n".into(), "only blank lines"),
        data(
            "only tool centre",
            format!("{HEAD}\nt,TX,xyz,+,1000,0,,0,0,0,1\nt,TX,xyz,+,1000,0,,10,5,0,1\n"),
            "no geometric component",
        ),
        data(
            "semicolons",
            format!("{}\n{}\n", HEAD.replace(',', ";"), rows.replace(',', ";")),
            "separated by semicolons",
        ),
        data(
            "tabs",
            format!("{}\n{}\n", HEAD.replace(',', "\t"), rows.replace(',', "\t")),
            "separated by tabs",
        ),
        data(
            "missing column",
            format!("{}\n", HEAD.replace(",value", "")),
            "missing column",
        ),
        data(
            "duplicate column",
            format!("{HEAD},value\n{rows}\n"),
            "appears twice",
        ),
        data(
            "decimal comma",
            format!("{HEAD}\nr,EXX1,x,+,2000,0,,0,0,0,\"1,5\"\n"),
            "is not a number",
        ),
        data(
            "ragged row",
            format!("{HEAD}\nr,EXX1,x,+,2000,0,,0,0,0\n"),
            "fields where the header has",
        ),
        data(
            "NUL byte",
            format!("{HEAD}\nr,EXX1,x,+,2000,0,,0,0,0,\u{0}\n"),
            "is not a number",
        ),
        data(
            "feed 1e300",
            format!("{HEAD}\nr,EXX1,x,+,1e300,0,,0,0,0,1\n"),
            "mm/min is beyond",
        ),
        data(
            "unknown component",
            meas.replacen("exx1-t6,EXX1", "exx1-t6,EXX7", 1),
            "unknown component `EXX7`",
        ),
        data(
            "run mixes components",
            format!("{HEAD}\nr,EXX1,x,+,2000,0,,0,0,0,1\nr,EXX2,x,+,2000,0,,200,0,0,1\n"),
            "mixes components",
        ),
        row(
            "x beyond the stroke",
            &field(7, "20000"),
            "outside the travel of axis x",
        ),
        row(
            "x negative",
            &field(7, "-200"),
            "outside the travel of axis x",
        ),
        row(
            "y beyond the stroke",
            &field(8, "5000"),
            "outside the travel of axis y",
        ),
        row(
            "z negative",
            &field(9, "-1"),
            "outside the travel of axis z",
        ),
        row("x 1e308", &field(7, "1e308"), "beyond ±1e6 mm"),
        row("x inf", &field(7, "inf"), "not a finite number"),
        row("value NaN", &field(10, "NaN"), "not a finite number"),
        row("value 1e308", &field(10, "1e308"), "beyond ±1e7"),
        row("value -1e8", &field(10, "-1e8"), "beyond ±1e7"),
        row("value 1e6 outlier", &field(10, "1e6"), "faulty reading"),
        row("feed 0", &field(4, "0"), "feed must be > 0"),
        row("time -1", &field(5, "-1"), "time must be ≥ 0"),
        row("time 1e300", &field(5, "1e300"), "s is beyond"),
        row("temperature 1e6", &field(6, "1e6"), "°C is outside"),
        row("temperature warm", &field(6, "warm"), "is not a number"),
        row("direction ?", &field(3, "?"), "is not + or -"),
        row("axis w", &field(2, "w"), "is not one of x, y, z, xyz"),
    ];
    let usage = |what, args: &[&str], message| Bad {
        what,
        args: args.iter().map(|s| s.to_string()).collect(),
        files: vec![],
        message,
    };
    v.extend([
        usage(
            "fit --component FOO",
            &["fit", "--measured", &csv, "--component", "FOO"],
            "unknown component",
        ),
        usage(
            "predict without a series",
            &["predict"],
            "give either --series",
        ),
        usage(
            "predict --series 1e308",
            &[
                "predict",
                "--series",
                "1e308,1e308,1e308,1e308",
                "--method",
                "gm11",
            ],
            "beyond ±1e9",
        ),
        usage(
            "predict --series NaN",
            &["predict", "--series", "1,NaN,2,3"],
            "NaN or infinite",
        ),
        usage(
            "predict --steps 0",
            &["predict", "--series", "1,2,3,4", "--steps", "0"],
            "steps must be",
        ),
        usage(
            "--machine without --measured",
            &["generate", "--machine", &format!("{DATA}/machine.toml")],
            "--machine needs --measured",
        ),
        usage(
            "missing measured file",
            &["fit", "--measured", "nope.csv", "--component", "EXX1"],
            "nope.csv",
        ),
        usage(
            "missing machine file",
            &["generate", "--machine", "nope.toml", "--measured", &csv],
            "nope.toml",
        ),
        usage(
            "fit a component not measured",
            &["fit", "--measured", &csv, "--component", "TX"],
            "TX",
        ),
    ]);
    v.push(Bad {
        what: "eval on plan.bin",
        args: ["eval", "--plan", "plan.bin", "--positions", "p.csv"]
            .map(String::from)
            .to_vec(),
        files: vec![
            ("plan.bin", "GCPL\u{1}\u{0}".into()),
            ("p.csv", "x_mm,y_mm,z_mm\n1,2,3\n".into()),
        ],
        message: "binary plan image",
    });
    v.push(Bad {
        what: "eval plan without a version",
        args: ["eval", "--plan", "plan.json", "--positions", "p.csv"]
            .map(String::from)
            .to_vec(),
        files: vec![
            ("plan.json", "{}".into()),
            ("p.csv", "x_mm,y_mm,z_mm\n1,inf,3\n".into()),
        ],
        message: "format_version",
    });
    v.push(Bad {
        what: "eval plan not JSON",
        args: ["eval", "--plan", "plan.json", "--positions", "p.csv"]
            .map(String::from)
            .to_vec(),
        files: vec![
            ("plan.json", "plan".into()),
            ("p.csv", "x_mm,y_mm,z_mm\n1,2,3\n".into()),
        ],
        message: "not a plan JSON",
    });
    v.push(Bad {
        what: "output folder is a file",
        args: ["generate", "--out", "f"].map(String::from).to_vec(),
        files: vec![("f", "mine".into())],
        message: "is a file, not a folder",
    });
    v
}

#[test]
fn bad_inputs_are_handled_cleanly() {
    let cases = bad_inputs();
    let mut clean = 0;
    let mut failures = Vec::new();
    for (i, b) in cases.iter().enumerate() {
        let d = scratch(&format!("bad-{i}"));
        for (name, text) in &b.files {
            std::fs::write(d.join(name), text).unwrap();
        }
        let before = tree(&d);
        let args: Vec<&str> = b.args.iter().map(String::as_str).collect();
        let o = run_in(&d, &args);
        let e = stderr(&o);
        let code = o.status.code();
        let ok = matches!(code, Some(1) | Some(2))
            && e.starts_with("error: ")
            && e.contains(b.message)
            && !e.contains("panicked")
            && tree(&d) == before;
        if ok {
            clean += 1;
        } else {
            failures.push(format!("{}: exit {code:?}: {e}", b.what));
        }
        let _ = std::fs::remove_dir_all(&d);
    }
    println!("{} bad inputs, {clean} handled cleanly", cases.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn d11_diagnose_refuses_identical_and_disjoint_files() {
    let d = scratch("d11");
    let cal = format!("{DATA}/measurements.csv");
    let text = std::fs::read_to_string(&cal).unwrap();
    // The same rows under another name, in another order: still the same.
    let mut lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    let header = lines.remove(0);
    lines.reverse();
    let same = write(&d, "same.csv", &format!("{header}\n{}\n", lines.join("\n")));
    let o = run_in(
        &d,
        &["diagnose", "--calibration", &cal, "--measured", &same],
    );
    failed_with(
        &o,
        1,
        &["same.csv", "the same measurements as the calibration"],
    );
    assert!(o.stdout.is_empty());
    // One value changed: a real comparison, answered.
    let changed = text.replacen(",EXX1,x,+,2000,0,,400,", ",EXX1,x,+,2000,0,,400,1", 1);
    assert_ne!(changed, text);
    let other = write(&d, "other.csv", &changed);
    let o = run_in(
        &d,
        &["diagnose", "--calibration", &cal, "--measured", &other],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // No component in common: EYY runs against an EXX1 calibration.
    let only = |c: &str| {
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.contains(&format!(",{c},")))
            .collect();
        format!("{header}\n{}\n", rows.join("\n"))
    };
    let exx1 = write(&d, "exx1.csv", &only("EXX1"));
    let eyy = write(&d, "eyy.csv", &only("EYY"));
    let o = run_in(
        &d,
        &["diagnose", "--calibration", &exx1, "--measured", &eyy],
    );
    failed_with(
        &o,
        1,
        &[
            "eyy.csv: `component`",
            "no component in common",
            "it holds EYY, the calibration EXX1",
        ],
    );
    // An empty calibration is an error of its own, not a diagnosis.
    let empty = write(&d, "empty.csv", &format!("{header}\n"));
    let o = run_in(
        &d,
        &["diagnose", "--calibration", &empty, "--measured", &cal],
    );
    failed_with(&o, 1, &["empty.csv", "no measurement rows"]);
}
