//! The command line end to end, on the bundled data and on bad input.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_gantrycomp");
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/paper-machine");

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gantrycomp-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The files under `dir`, in its subfolders too, as `/`-separated paths
/// relative to it, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut todo = vec![PathBuf::new()];
    while let Some(rel) = todo.pop() {
        for e in std::fs::read_dir(dir.join(&rel)).unwrap().flatten() {
            let r = rel.join(e.file_name());
            if e.file_type().unwrap().is_dir() {
                todo.push(r);
            } else {
                out.push(r.to_string_lossy().replace('\\', "/"));
            }
        }
    }
    out.sort();
    out
}

fn close(v: &Value, want: f64, tol: f64) {
    let got = v.as_f64().unwrap();
    assert!((got - want).abs() <= tol, "{got} vs {want}");
}

#[test]
fn fit_reproduces_table_6_anova() {
    let f = format!("{DATA}/measurements.csv");
    let v = json(&run(&[
        "fit",
        "--measured",
        &f,
        "--component",
        "EXX1",
        "--format",
        "json",
    ]));
    assert_eq!(v["component"], "EXX1");
    assert_eq!(v["points"], 11);
    assert_eq!(v["order"], 4);
    // Σσ = −471.2 over 11 points; B₁ = −1078.9, S₁ = 110: p₁ = B₁²/S₁.
    close(&v["beta0"], -471.2 / 11.0, 1e-9);
    close(&v["terms"][0]["ss"], 1078.9f64.powi(2) / 110.0, 1e-6);
    close(&v["terms"][0]["beta"], -1078.9 / 110.0, 1e-9);
    // Σσ² − (Σσ)²/n
    close(&v["total_ss"], 30844.66 - 471.2f64.powi(2) / 11.0, 1e-6);
    assert_eq!(v["terms"][4]["kept"], false);
    close(&v["residual_band_um"][0], -0.951, 5e-4);
    close(&v["residual_band_um"][1], 0.903, 5e-4);
}

#[test]
fn fit_text_and_one_run() {
    let f = format!("{DATA}/measurements.csv");
    let out = run(&[
        "fit",
        "--measured",
        &f,
        "--component",
        "EYY",
        "--run",
        "eyy-eq",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("EYY: 11 positions"), "{text}");
    let out = run(&[
        "fit",
        "--measured",
        &f,
        "--component",
        "EYY",
        "--run",
        "nope",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no run `nope`"));
}

#[test]
fn predict_matches_the_formats_example() {
    let v = json(&run(&[
        "predict",
        "--series",
        "31.9,32.1,32.4,32.2,32.6",
        "--method",
        "gm11",
        "--format",
        "json",
    ]));
    assert_eq!(v["method"], "gm11");
    close(&v["a"], -0.004024140052, 1e-11);
    close(&v["u"], 31.937123200715, 1e-9);
    close(&v["forecast"][0], 32.65146684, 1e-7);
}

#[test]
fn predict_reads_a_series_from_a_file() {
    let f = format!("{DATA}/drift-x800.csv");
    let v = json(&run(&[
        "predict",
        "--measured",
        &f,
        "--component",
        "EXX1",
        "--position-mm",
        "800",
        "--method",
        "last",
        "--format",
        "json",
    ]));
    assert_eq!(v["forecast"][0], -33.6);
    assert_eq!(v["fitted"].as_array().unwrap().len(), 5);
}

#[test]
fn generate_is_deterministic_and_matches_the_committed_output() {
    let a = scratch("gen-a");
    let b = scratch("gen-b");
    for d in [&a, &b] {
        let out = run(&["generate", "--out", d.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../out/paper-machine");
    for name in ["model.json", "plan.json"] {
        let x = std::fs::read(a.join(name)).unwrap();
        assert_eq!(
            x,
            std::fs::read(b.join(name)).unwrap(),
            "{name} differs between runs"
        );
        assert_eq!(
            x,
            std::fs::read(committed.join(name)).unwrap(),
            "out/paper-machine/{name} is stale: run `cargo run --release --bin gantrycomp -- generate`"
        );
    }
    // The built-in machine exports every controller's tables.
    for c in [
        "heidenhain",
        "linuxcnc",
        "sinumerik-cec",
        "sinumerik-lec",
        "tf5200",
        "twincat-nc",
    ] {
        let files = files_under(&a.join(c));
        assert!(files.len() >= 2, "{c}");
        for rel in files {
            let name = format!("{c}/{rel}");
            let x = std::fs::read(a.join(&name)).unwrap();
            assert_eq!(x, std::fs::read(b.join(&name)).unwrap(), "{name} differs");
            assert_eq!(
                x,
                std::fs::read(committed.join(&name)).unwrap(),
                "out/paper-machine/{name} is stale: run `cargo run --release --bin gantrycomp -- generate`"
            );
        }
    }
    let plan: Value = serde_json::from_slice(&std::fs::read(a.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["unmodelled"], serde_json::json!(["EZZ"]));
}

#[test]
fn generate_exports_the_controllers_asked_for() {
    let d = scratch("export");
    let o = run(&[
        "generate",
        "--export",
        "linuxcnc,sinumerik",
        "--sign-test",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for c in ["linuxcnc", "sinumerik-lec", "sinumerik-cec"] {
        assert!(d.join(c).join("README.md").is_file(), "{c}");
    }
    // --sign-test: the sets next to the tables (none for LEC, whose sign
    // is documented), named in the README's Sign check.
    for f in [
        "linuxcnc/sign-test/y.comp",
        "linuxcnc/sign-test/gantrycomp.ini",
        "sinumerik-cec/sign-test/NC_CEC.INI",
    ] {
        assert!(d.join(f).is_file(), "{f}");
    }
    assert!(!d.join("sinumerik-lec/sign-test").exists());
    let readme = std::fs::read_to_string(d.join("sinumerik-cec/README.md")).unwrap();
    assert!(
        readme.contains("## Sign check") && readme.contains("`sign-test/NC_CEC.INI`"),
        "{readme}"
    );
    for c in ["tf5200", "twincat-nc", "heidenhain"] {
        assert!(!d.join(c).exists(), "{c}");
    }
    assert!(d.join("linuxcnc/x1.comp").is_file() && d.join("linuxcnc/x2.comp").is_file());
    // The summary prints every table's points, spacing and bound, and what
    // each drive leaves uncompensated.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("linuxcnc x1.comp JOINT_0 (X1"), "{err}");
    assert!(
        err.contains("points, spacing") && err.contains("bound"),
        "{err}"
    );
    assert!(err.contains("linuxcnc X1: within"), "{err}");
    // An unknown controller is a usage error; nothing is written.
    let bad = d.join("bad");
    let o = run(&[
        "generate",
        "--export",
        "fanuc",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--export: unknown controller `fanuc`"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!bad.exists());
    // In the machine file: at the key's line.
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/small");
    let text = std::fs::read_to_string(golden.join("machine.toml")).unwrap();
    let toml = d.join("m.toml");
    std::fs::write(
        &toml,
        text.replace("controllers = [\"all\"]", "controllers = [\"fanuc\"]"),
    )
    .unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("controllers = "))
        .unwrap()
        + 1;
    let o = run(&[
        "generate",
        "--machine",
        toml.to_str().unwrap(),
        "--measured",
        golden.join("measurements.csv").to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with(&format!(
            "error: {}:{line}: `export.controllers`: unknown controller `fanuc`",
            toml.display()
        )),
        "{err}"
    );
    assert!(!bad.exists());
}

#[test]
fn bad_measurements_name_file_line_column_and_write_nothing() {
    let d = scratch("bad");
    let csv = d.join("bad.csv");
    std::fs::write(
        &csv,
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n\
         a,EXX1,x,+,2000,0,,0,0,0,1.0\n\
         a,EXX1,x,+,2000,0,,200,0,0,NaN\n",
    )
    .unwrap();
    let out_dir = d.join("out");
    let out = run(&[
        "generate",
        "--measured",
        csv.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:3: `value`"), "{err}");
    assert!(!out_dir.exists(), "nothing may be written on bad input");
}

#[test]
fn usage_errors_exit_with_2_and_missing_files_with_1() {
    assert_eq!(run(&["fit", "--bogus"]).status.code(), Some(2));
    let out = run(&[
        "fit",
        "--measured",
        "/nonexistent.csv",
        "--component",
        "EXX1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.csv"));
    let out = run(&[
        "fit",
        "--measured",
        "/nonexistent.csv",
        "--component",
        "EQQ",
    ]);
    // An unknown component is a usage error (README: exit 2), found before
    // the file is read.
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("EQQ"));
}

#[test]
fn predict_study_reports_every_method_per_scenario() {
    let v = json(&run(&[
        "predict-study",
        "--seeds",
        "20",
        "--format",
        "json",
    ]));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 15);
    // On pure noise the last value has error variance 2σ²: MAE = 2σ/√π.
    let last = rows
        .iter()
        .find(|r| r["scenario"] == "noise-only" && r["method"] == "last")
        .unwrap();
    let want = 2.0 * 0.3 / std::f64::consts::PI.sqrt();
    close(&last["mae_um"], want, 0.05);
}

#[test]
fn generate_for_a_user_toml_writes_the_golden_files() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/small");
    let out = scratch("user");
    let o = run(&[
        "generate",
        "--machine",
        golden.join("machine.toml").to_str().unwrap(),
        "--measured",
        golden.join("measurements.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in [
        "plan.json",
        "plc/TwinCAT/POUs/FB_SmallComp.TcPOU",
        "plc/plcopen/project.xml",
        "runtime/plan.bin",
    ] {
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(golden.join("expected").join(name)).unwrap(),
            "{name}"
        );
    }
    // --machine without --measured is a usage error naming the reason.
    let o = run(&[
        "generate",
        "--machine",
        golden.join("machine.toml").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--measured"));
}

#[test]
fn simulate_runs_the_experiments_for_the_builtin_and_a_user_machine() {
    let out = scratch("sim");
    let v = json(&run(&[
        "simulate",
        "--no-effects",
        "--format",
        "json",
        "--out",
        out.to_str().unwrap(),
    ]));
    let rows = v["experiments"].as_array().unwrap();
    assert_eq!(rows.len(), 6 * 2 + 6 + 3 * 4);
    // The drift campaigns: static and the four predictors, per scenario.
    let drift = v["drift_campaign"].as_array().unwrap();
    assert_eq!(drift.len(), 2);
    assert!(drift
        .iter()
        .all(|d| d["rows"].as_array().unwrap().len() == 5));
    for r in rows
        .iter()
        .filter(|r| r["experiment"] == "space" && r["drive"] != "skew")
    {
        // Truth = model: non-delay leaves only the plan's bounds.
        assert!(r["non_delay_um"].as_f64().unwrap().abs() < 0.1, "{r}");
        assert!(r["none_um"].as_f64().unwrap().abs() > 10.0, "{r}");
    }
    for f in [
        "results.csv",
        "space-non-delay.svg",
        "x-move-delayed.svg",
        "trace-space-1000-none.csv",
        "drift-campaign.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/small");
    let out2 = scratch("sim-user");
    let o = run(&[
        "simulate",
        "--machine",
        golden.join("machine.toml").to_str().unwrap(),
        "--measured",
        golden.join("measurements.csv").to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("space"));
}

#[test]
fn iso230_evaluates_before_and_after() {
    let out = scratch("iso");
    assert!(run(&["simulate", "--out", out.to_str().unwrap()])
        .status
        .success());
    let before = out.join("iso230-x-none.csv");
    let after = out.join("iso230-x-non-delay.csv");
    let v = json(&run(&[
        "iso230",
        "--measured",
        before.to_str().unwrap(),
        "--after",
        after.to_str().unwrap(),
        "--format",
        "json",
    ]));
    let a_before = v["before"]["accuracy_um"][2].as_f64().unwrap();
    let a_after = v["after"]["accuracy_um"][2].as_f64().unwrap();
    assert!(
        a_before > 50.0 && a_after < a_before / 5.0,
        "{a_before} → {a_after}"
    );
    // The feed-dependent error is signed by direction: a reversal remains.
    assert!(v["after"]["reversal_um"][0].as_f64().unwrap() > 5.0);
    let text = run(&["iso230", "--measured", before.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("A accuracy"));
    let o = run(&[
        "iso230",
        "--measured",
        before.to_str().unwrap(),
        "--component",
        "EYX",
    ]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn report_writes_a_page_with_every_figure_inline() {
    let out = scratch("report");
    let o = run(&["report", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let svgs = std::fs::read_dir(&out)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert_eq!(html.matches("<svg").count(), svgs);
    assert!(svgs >= 20, "{svgs}");
    assert!(html.contains("ISO 230-2") && html.contains("fit-EXX1.svg"));
}

/// The paper's loop end to end, as the README runs it: the diagnosis of the
/// bundled velocity data into an effects file, then the experiments with the
/// plan that holds its terms. The non-delay improvement over the delayed
/// loop must reach 90 % on every axis at every feed of both experiments;
/// without the effect terms the X move at 6000 mm/min must not (the truth's
/// X lag of 4.9 / 6.0 µm per m/min leaves about 22 µm there), or the test
/// would not show the terms doing anything.
#[test]
fn the_papers_loop_compensates_every_axis_at_every_feed() {
    let dir = scratch("paper-loop");
    let effects = dir.join("effects.toml");
    let o = run(&[
        "diagnose",
        "--calibration",
        &format!("{DATA}/measurements.csv"),
        "--measured",
        &format!("{DATA}/velocity-dependence.csv"),
        "--effects-out",
        effects.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json(&run(&[
        "simulate",
        "--effects",
        effects.to_str().unwrap(),
        "--format",
        "json",
        "--out",
        dir.join("sim").to_str().unwrap(),
    ]));
    let rows: Vec<&Value> = v["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["drive"] != "skew")
        .collect();
    // x-move and y-move at 1000–6000, the space move's three axes at
    // 1000–3000 mm/min.
    assert_eq!(rows.len(), 6 + 6 + 3 * 3);
    for r in &rows {
        let eta = r["improvement_effects_pct"].as_f64().unwrap();
        assert!(eta >= 90.0, "{r}");
    }
    let x6000 = rows
        .iter()
        .find(|r| r["experiment"] == "x-move" && r["feed_mm_min"] == 6000.0)
        .unwrap();
    assert!(x6000["improvement_pct"].as_f64().unwrap() < 50.0, "{x6000}");
}

/// `simulate --truth-effects`: the file's entries are the truth machine's
/// effects. The paper's X lag written as a file gives the default run's
/// numbers exactly; a Y lag nobody measured stays in the y-move's residual
/// with either plan, at the size worked by hand; an entry the experiments
/// cannot exercise is refused at its line.
#[test]
fn simulate_takes_the_truth_from_an_effects_file() {
    let dir = scratch("truth-effects");
    let lag = |drive: &str, k: f64| {
        format!(
            "\n[[effect]]\nkind = \"servo_lag\"\ndrive = \"{drive}\"\num_per_m_min = {k}\n\
             reference_feed_mm_min = 2000.0\n"
        )
    };
    let x = format!("format_version = 1\n{}{}", lag("x1", 4.9), lag("x2", 6.0));
    let xy = format!("{x}{}", lag("y", -1.75));
    let sim = |truth: Option<&str>, name: &str| {
        let mut args = vec![
            "simulate".to_string(),
            "--format".into(),
            "json".into(),
            "--out".into(),
            dir.join(name).to_str().unwrap().into(),
        ];
        if let Some(t) = truth {
            let f = dir.join(format!("{name}.toml"));
            std::fs::write(&f, t).unwrap();
            args.extend(["--truth-effects".into(), f.to_str().unwrap().into()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        json(&run(&args))["experiments"].clone()
    };
    assert_eq!(sim(None, "default"), sim(Some(&x), "x"));
    let rows = sim(Some(&xy), "xy");
    let y6000 = rows
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["experiment"] == "y-move" && r["feed_mm_min"] == 6000.0)
        .unwrap();
    // −k·(v − f_ref)/1000 with k = −1.75 µm per m/min at 6000 mm/min: +7.0 µm
    // on top of the static residual (below 0.1 µm without the lag).
    let nd = y6000["non_delay_um"].as_f64().unwrap();
    assert!((nd - 7.0).abs() < 0.1, "{y6000}");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "format_version = 1\n\n[[effect]]\nkind = \"abbe\"\nlever_mm = [0.0, 0.0, -100.0]\n",
    )
    .unwrap();
    let o = run(&[
        "simulate",
        "--truth-effects",
        bad.to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml:3") && err.contains("`kind`"),
        "{err}"
    );
    assert!(!dir.join("bad").exists());
}

#[test]
fn diagnose_finds_the_papers_velocity_dependence() {
    let cal = format!("{DATA}/measurements.csv");
    let real = format!("{DATA}/velocity-dependence.csv");
    let plot = scratch("diag").join("gap.svg");
    let v = json(&run(&[
        "diagnose",
        "--calibration",
        &cal,
        "--measured",
        &real,
        "--format",
        "json",
        "--plot",
        plot.to_str().unwrap(),
    ]));
    // The report of docs/contract.md (§5).
    for k in ["gap", "where", "cause", "after"] {
        assert!(v.get(k).is_some(), "{k} missing: {v}");
    }
    assert_eq!(v["gap"]["points"], 8);
    assert_eq!(v["cause"][0]["effect"], "servo_lag");
    assert_eq!(v["where"][0]["component"], "EXX1");
    assert_eq!(v["where"][0]["feed_mm_min"], 6000.0);
    assert!(v["after"]["shrink_pct"].as_f64().unwrap() > 50.0);
    // Eight runs of one point: every run held out once.
    assert_eq!(v["after"]["scheme"], "leave-one-run-out");
    assert_eq!(v["after"]["folds"], 8);
    // The lag of each X drive, in µm per m/min (the text's 1000 → 6000
    // mm/min change of x1 is −23.6 µm: 4.7 µm per m/min).
    let k = |of: &str| {
        v["cause"][0]["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == "k" && p["of"] == of)
            .unwrap()["value"]
            .as_f64()
            .unwrap()
    };
    assert!((3.5..7.0).contains(&k("EXX1")), "{}", k("EXX1"));
    assert!((3.5..8.0).contains(&k("EXX2")), "{}", k("EXX2"));
    assert!(std::fs::read_to_string(plot).unwrap().starts_with("<svg"));
    // Bad input names the file.
    let o = run(&[
        "diagnose",
        "--calibration",
        &cal,
        "--measured",
        "/nonexistent.csv",
    ]);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn fit_tests_the_two_directions_and_generate_builds_reverse_tables() {
    // A backlash: forward 0, 2, 0 µm, reverse 4, 6, 4 µm at 0 / 1000 /
    // 2000 mm. One mean for all against one per direction: F = 18 on (1, 4)
    // degrees of freedom (hand computation in model/directions.rs).
    let d = scratch("directions");
    let csv = d.join("m.csv");
    let mut text = String::from(
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n",
    );
    for (i, (f, r)) in [(0.0, 4.0), (2.0, 6.0), (0.0, 4.0)].iter().enumerate() {
        let x = 1000.0 * i as f64;
        text += &format!("f,EXX1,x,+,1000,{i},,{x},0,0,{f}\n");
        text += &format!("r,EXX1,x,-,1000,{},,{x},0,0,{r}\n", 10 + i);
    }
    std::fs::write(&csv, text).unwrap();
    let csv_s = csv.to_str().unwrap();
    let v = json(&run(&[
        "fit",
        "--measured",
        csv_s,
        "--component",
        "EXX1",
        "--format",
        "json",
    ]));
    close(&v["directions"]["f"], 18.0, 1e-9);
    assert_eq!(v["directions"]["significant"], true);
    close(&v["directions"]["max_difference"], 4.0, 1e-9);
    let out = d.join("out");
    let o = run(&[
        "generate",
        "--measured",
        csv_s,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("EXX1: directions differ"));
    let plan: Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    let t = plan["tables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["name"] == "EXX1_INV")
        .unwrap();
    // Forward −e = 0 − 2/3, reverse −(4 + 2/3): the inverse tables of the
    // two constant curves (the fit keeps the means only).
    close(&t["values"][0], -2.0 / 3.0, 1e-9);
    close(&t["reverse"]["values"][0], -14.0 / 3.0, 1e-9);
    let st = std::fs::read_to_string(out.join("plc/st/FB_GantryComp.st")).unwrap();
    assert!(st.contains("bRevX := TRUE;") && st.contains("aEXX1_INV_R["));
}

#[test]
fn fit_and_generate_say_when_the_polynomial_lacks_fit() {
    // Two passes over 21 targets of a curve no quintic follows (2.5 waves
    // over the stroke), 0.05 µm either side of the mean at every target:
    // pure error SS = 21·2·0.05² = 0.105 on 21 degrees of freedom.
    let d = scratch("lack-of-fit");
    let csv = d.join("m.csv");
    let mut text = String::from(
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n",
    );
    for pass in 0..2 {
        for i in 0..=20 {
            let x = 100.0 * i as f64;
            let v = 3.0 * (std::f64::consts::TAU * x / 800.0).sin()
                + if pass == 0 { 0.05 } else { -0.05 };
            text += &format!("p{pass},EXX1,x,+,2000,{},,{x},0,0,{v}\n", 100 * pass + i);
        }
    }
    std::fs::write(&csv, text).unwrap();
    let csv_s = csv.to_str().unwrap();
    let v = json(&run(&[
        "fit",
        "--measured",
        csv_s,
        "--component",
        "EXX1",
        "--format",
        "json",
    ]));
    let l = &v["lack_of_fit"];
    assert_eq!(l["test"], "pure_error");
    let terms = 1 + v["terms"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["kept"] == true)
        .count() as u64;
    assert_eq!(l["df"][0].as_u64().unwrap(), 21 - terms);
    assert_eq!(l["df"][1], 21);
    assert_eq!(l["significant"], true);
    // F = (SS_lack/df)/(0.105/21), SS_lack = 2·Σ residual² of the means.
    let ss_lack = 2.0 * 21.0 * l["residual_rms"].as_f64().unwrap().powi(2);
    close(
        &l["statistic"],
        ss_lack / l["df"][0].as_f64().unwrap() / (0.105 / 21.0),
        1e-6 * l["statistic"].as_f64().unwrap(),
    );
    let o = run(&["fit", "--measured", csv_s, "--component", "EXX1"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("does not follow the data"));
    let out = d.join("out");
    let o = run(&[
        "generate",
        "--measured",
        csv_s,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("EXX1: lack of fit"));
    let model: Value =
        serde_json::from_slice(&std::fs::read(out.join("model.json")).unwrap()).unwrap();
    assert_eq!(
        model["components"]["EXX1"]["lack_of_fit"]["significant"],
        true
    );
}

/// `--st-dialect` picks the folders and the dialect of `st/` over the
/// machine's `plc.st_dialect`, and the PLC sources of another dialect left
/// in the folder go; a wrong value is a usage error naming it.
#[test]
fn generate_writes_the_st_dialect_asked_for() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/small");
    let out = scratch("dialect");
    let gen = |dialect: &str| {
        let o = run(&[
            "generate",
            "--machine",
            golden.join("machine.toml").to_str().unwrap(),
            "--measured",
            golden.join("measurements.csv").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--st-dialect",
            dialect,
        ]);
        (o, out.clone())
    };
    let (o, out) = gen("twincat");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let comp = std::fs::read_to_string(out.join("plc/st/FB_SmallComp.st")).unwrap();
    assert!(comp.contains("Tc2_Utilities.LrealIsFinite(fQx)"));
    assert!(out.join("plc/TwinCAT/POUs/MAIN.TcPOU").is_file());
    assert!(out.join("plc/st/MAIN.st").is_file());
    let (o, out) = gen("iec");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let comp = std::fs::read_to_string(out.join("plc/st/FB_SmallComp.st")).unwrap();
    assert!(comp.contains("F_SmallIsFinite(fQx)") && !comp.contains("Tc2_"));
    assert!(!out.join("plc/TwinCAT").exists() && !out.join("plc/st/MAIN.st").exists());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("removed") && stderr.contains("MAIN.st"),
        "{stderr}"
    );
    assert!(out.join("plc/st/F_SmallIsFinite.st").is_file());
    let xml = std::fs::read_to_string(out.join("plc/plcopen/project.xml")).unwrap();
    assert!(xml.contains("GVL_SmallParam_nLastX") && !xml.contains("\"MAIN\""));
    let (o, _) = gen("codesys");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`codesys` is not a dialect"));
}

#[test]
fn a_bad_plc_prefix_is_reported_at_its_key_by_every_command() {
    // The TwinCAT backend checks the prefix; loading a machine runs every
    // backend's check, so each command reports it at the key's line.
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden/small");
    let text = std::fs::read_to_string(golden.join("machine.toml")).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("prefix = "))
        .unwrap()
        + 1;
    let d = scratch("prefix");
    let toml = d.join("m.toml");
    std::fs::write(
        &toml,
        text.replace("prefix = \"Small\"", "prefix = \"1st\""),
    )
    .unwrap();
    let measured = golden.join("measurements.csv");
    for cmd in ["generate", "simulate", "report"] {
        let out = d.join(cmd);
        let o = run(&[
            cmd,
            "--machine",
            toml.to_str().unwrap(),
            "--measured",
            measured.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with(&format!(
                "error: {}:{line}: `plc.prefix`: `1st` must be an ASCII letter",
                toml.display()
            )),
            "{cmd}: {err}"
        );
        assert!(!out.exists(), "{cmd} wrote files");
    }
}

#[test]
fn eval_runs_the_plan_as_the_runtime_would() {
    use gantrycomp::plan::CompensationPlan;
    let d = scratch("eval");
    let gen = d.join("gen");
    assert!(run(&["generate", "--out", gen.to_str().unwrap()])
        .status
        .success());
    let plan_path = gen.join("plan.json");
    let plan: CompensationPlan =
        serde_json::from_slice(&std::fs::read(&plan_path).unwrap()).unwrap();
    let positions = d.join("q.csv");
    let qs = [
        [0.0, 0.0, 0.0],
        [1234.5, 678.9, 12.3],
        [2000.0, 1000.0, 30.0],
    ];
    let mut text = String::from("x_mm,y_mm,z_mm\n");
    for q in qs {
        text += &format!("{},{},{}\n", q[0], q[1], q[2]);
    }
    std::fs::write(&positions, text).unwrap();
    for path in ["f64", "f32"] {
        let o = run(&[
            "eval",
            "--plan",
            plan_path.to_str().unwrap(),
            "--positions",
            positions.to_str().unwrap(),
            "--path",
            path,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let out = String::from_utf8(o.stdout).unwrap();
        let mut lines = out.lines();
        assert_eq!(
            lines.next().unwrap(),
            "x_mm,y_mm,z_mm,X1_offset_um,X1_command_mm,X2_offset_um,X2_command_mm,\
             Y_offset_um,Y_command_mm,Z_offset_um,Z_command_mm,status"
        );
        // Settled cycles: the plan's own semantics; f32 within its rounding
        // bound, at most 0.02 µm for the built-in plan.
        let tol = if path == "f64" { 1e-9 } else { 2e-2 };
        for (line, q) in lines.zip(qs) {
            let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
            for (k, s) in plan.slaves.iter().enumerate() {
                let want = plan.offset_um(s, q);
                let (offset, command) = (cells[3 + 2 * k], cells[4 + 2 * k]);
                assert!(
                    (offset - want).abs() <= tol,
                    "{path} {}: {offset} vs {want}",
                    s.name
                );
                let m = s.master.index();
                assert!((command - (q[m] + offset * 1e-3)).abs() <= 1e-9);
            }
        }
    }
}

/// The diagnosis splits its work over threads; the answer must not depend
/// on how many: the JSON of one thread and of three is the same bytes, on
/// a campaign large enough for every parallel part (20 000 points).
#[test]
fn diagnose_gives_the_same_bytes_on_one_thread_and_on_three() {
    let dir = scratch("threads");
    let machine = gantrycomp::core::machine::Machine::builtin();
    let cal = std::fs::read(Path::new(DATA).join("measurements.csv")).unwrap();
    let (cal, real) = gantrycomp::bench::diagnosis_campaign(&cal, &machine, 20_000, 3).unwrap();
    std::fs::write(dir.join("cal.csv"), cal).unwrap();
    std::fs::write(dir.join("real.csv"), real).unwrap();
    let on = |threads: &str| {
        let out = Command::new(BIN)
            .env("GANTRYCOMP_THREADS", threads)
            .args(["diagnose", "--format", "json", "--calibration"])
            .arg(dir.join("cal.csv"))
            .arg("--measured")
            .arg(dir.join("real.csv"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    let one = on("1");
    let v: Value = serde_json::from_slice(&one).unwrap();
    assert!(v["cause"][0]["effect"].is_string(), "{v}");
    assert!(
        one == on("3"),
        "the diagnosis depends on the number of threads"
    );
}
