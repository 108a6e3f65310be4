//! Regression tests of the second round of robustness defects (issue 23),
//! named after their ids.

use super::*;

// ---------------------------------------------------------------- A1

/// A manifest entry that reaches through a symbolic link inside the output
/// folder: the file outside is kept, the entry is reported as left alone,
/// and an output whose folder is a link is refused before anything is
/// written.
#[test]
fn a1_the_clean_up_never_follows_a_symbolic_link() {
    let d = scratch("a1");
    std::fs::create_dir_all(d.join("victim")).unwrap();
    std::fs::write(d.join("victim/secret.txt"), "SECRET").unwrap();
    std::fs::create_dir_all(d.join("o")).unwrap();
    std::os::unix::fs::symlink(d.join("victim"), d.join("o/ext")).unwrap();
    // A link as the entry itself, to a file outside.
    std::os::unix::fs::symlink(d.join("victim/secret.txt"), d.join("o/link.txt")).unwrap();
    std::fs::write(
        d.join("o/.gantrycomp-manifest"),
        "generate ext/secret.txt\ngenerate link.txt\n",
    )
    .unwrap();
    let o = run_in(&d, &["generate", "--out", "o"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("victim/secret.txt")).unwrap(),
        "SECRET"
    );
    assert!(std::fs::symlink_metadata(d.join("o/link.txt"))
        .unwrap()
        .file_type()
        .is_symlink());
    let out = String::from_utf8_lossy(&o.stdout).into_owned() + &stderr(&o);
    assert!(out.contains("`ext` is a symbolic link"), "{out}");
    assert!(out.contains("`link.txt` is a symbolic link"), "{out}");
    // The new manifest no longer names them.
    let manifest = std::fs::read_to_string(d.join("o/.gantrycomp-manifest")).unwrap();
    assert!(!manifest.contains("secret.txt") && !manifest.contains("link.txt"));

    // An output folder (`plc`) that is a link to a folder outside: the
    // files there would be replaced and the old ones removed. Refused,
    // nothing written, the outside folder unchanged.
    let victim_plc = d.join("victim-plc");
    std::fs::create_dir_all(victim_plc.join("st")).unwrap();
    std::fs::write(victim_plc.join("README.md"), "THEIRS").unwrap();
    std::fs::create_dir_all(d.join("p")).unwrap();
    std::os::unix::fs::symlink(&victim_plc, d.join("p/plc")).unwrap();
    let o = run_in(&d, &["generate", "--out", "p"]);
    failed_with(&o, 1, &["`plc` is a symbolic link", "nothing was written"]);
    assert_eq!(tree(&victim_plc), BTreeSet::from(["README.md".to_string()]));
    assert_eq!(
        std::fs::read_to_string(victim_plc.join("README.md")).unwrap(),
        "THEIRS"
    );
    assert!(!d.join("p/plan.json").exists());
}

// ---------------------------------------------------------------- A3

/// The bundled data with the EXX1 value at x = 600 mm typed ten times too
/// large (−207 for −20.7 µm): the fit of all values, bent by it, left the
/// old median rule blind, and the F-test made EXX1 a constant.
fn decimal_slip() -> String {
    bundled_with("600", |l| {
        let (head, v) = l.rsplit_once(',').unwrap();
        assert_eq!(v, "-20.7", "the bundled value changed: {l}");
        format!("{head},-207")
    })
}

#[test]
fn a3_a_tenfold_slip_is_refused_at_its_row() {
    let d = scratch("a3");
    let m = format!("{DATA}/machine.toml");
    let text = decimal_slip();
    let line = line_of(&text, "exx1-t6,EXX1,x,+,2000,0,,600,");
    let c = write(&d, "slip.csv", &text);
    let o = generate(&d, &m, &c, "out");
    failed_with(
        &o,
        1,
        &[
            &format!("slip.csv:{line}: `value`"),
            "EXX1 at x = 600 mm",
            "-207",
            "faulty reading",
            "--drop-outliers",
        ],
    );
    assert!(!d.join("out").exists());
    // `fit` screens the same way (it said "the curve follows the data").
    let o = run_in(&d, &["fit", "--measured", &c, "--component", "EXX1"]);
    failed_with(
        &o,
        1,
        &[&format!("slip.csv:{line}: `value`"), "faulty reading"],
    );
}

/// With `--drop-outliers` the reading is dropped with a warning at its
/// row, and the plan is the plan of the data without that row (generated
/// independently), not a plan bent by the slip.
#[test]
fn a3_drop_outliers_drops_the_reading_and_says_so() {
    let d = scratch("a3-drop");
    let m = format!("{DATA}/machine.toml");
    let text = decimal_slip();
    let line = line_of(&text, "exx1-t6,EXX1,x,+,2000,0,,600,");
    let c = write(&d, "slip.csv", &text);
    let o = run_in(
        &d,
        &[
            "generate",
            "--machine",
            &m,
            "--measured",
            &c,
            "--out",
            "dropped",
            "--drop-outliers",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("slip.csv:{line}")) && e.contains("dropped (--drop-outliers)"),
        "{e}"
    );
    let without: String = text
        .lines()
        .enumerate()
        .filter(|(i, _)| i + 1 != line)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let w = write(&d, "without.csv", &without);
    let o = generate(&d, &m, &w, "without");
    assert!(o.status.success(), "{}", stderr(&o));
    let tables = |dir: &str| {
        let p: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join(dir).join("plan.json")).unwrap()).unwrap();
        p["tables"].clone()
    };
    let (a, b) = (tables("dropped"), tables("without"));
    assert_eq!(a, b);
    // EXX1 keeps its inverse table (the slip had made it a constant).
    assert!(
        a.as_array()
            .unwrap()
            .iter()
            .any(|t| t["name"] == "EXX1_INV"),
        "{a}"
    );
}

// ---------------------------------------------------------------- A4

/// A single-file output at a symbolic link writes the link's target (the
/// link stays); at a FIFO it writes into the FIFO (a reader gets the
/// bytes, the FIFO stays); at a link that leads nowhere or a folder it is
/// an error and nothing is created.
#[test]
fn a4_a_single_file_output_never_replaces_what_is_at_its_path() {
    let d = scratch("a4");
    let ms = format!("{DATA}/measurements.csv");
    std::fs::write(d.join("target.csv"), "KEEP").unwrap();
    std::os::unix::fs::symlink("target.csv", d.join("link.csv")).unwrap();
    let o = run_in(&d, &["convert", "--measured", &ms, "--out", "link.csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(d.join("link.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    let written = std::fs::read_to_string(d.join("target.csv")).unwrap();
    assert!(written.starts_with(HEAD), "{written}");

    // A FIFO: a reader on the other end receives the SVG.
    let status = Command::new("mkfifo")
        .arg(d.join("plot.svg"))
        .status()
        .unwrap();
    assert!(status.success());
    let fifo = d.join("plot.svg");
    let reader = std::thread::spawn(move || std::fs::read(fifo).unwrap());
    let o = run_in(
        &d,
        &[
            "diagnose",
            "--calibration",
            &ms,
            "--measured",
            &format!("{DATA}/velocity-dependence.csv"),
            "--plot",
            "plot.svg",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let got = reader.join().unwrap();
    assert!(String::from_utf8_lossy(&got).contains("<svg"), "{got:?}");
    {
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(d.join("plot.svg"))
            .unwrap()
            .file_type()
            .is_fifo());
    }

    // A dangling link: refused, its target not created.
    std::os::unix::fs::symlink("nowhere/x.csv", d.join("dangling.csv")).unwrap();
    let o = run_in(&d, &["convert", "--measured", &ms, "--out", "dangling.csv"]);
    failed_with(&o, 1, &["dangling.csv", "leads nowhere"]);
    assert!(!d.join("nowhere").exists());
    // A folder.
    std::fs::create_dir(d.join("folder.csv")).unwrap();
    let o = run_in(&d, &["convert", "--measured", &ms, "--out", "folder.csv"]);
    failed_with(&o, 1, &["folder.csv", "is a folder"]);
}

// ---------------------------------------------------------------- B1

/// Files at the outputs' paths that no manifest lists are the user's:
/// refused, each named, nothing written; `--force` replaces them.
#[test]
fn b1_files_no_manifest_lists_are_not_overwritten_without_force() {
    let d = scratch("b1");
    std::fs::create_dir_all(d.join("o/plc")).unwrap();
    std::fs::write(d.join("o/plan.json"), "USER PLAN").unwrap();
    std::fs::write(d.join("o/plc/README.md"), "MY NOTES").unwrap();
    let o = run_in(&d, &["generate", "--out", "o"]);
    failed_with(
        &o,
        1,
        &[
            "plan.json",
            "plc/README.md",
            "--force",
            "nothing was written",
        ],
    );
    assert_eq!(
        tree(&d.join("o")),
        BTreeSet::from(["plan.json".to_string(), "plc/README.md".to_string()])
    );
    assert_eq!(
        std::fs::read_to_string(d.join("o/plan.json")).unwrap(),
        "USER PLAN"
    );
    // A second run of gantrycomp's own files is no such case.
    let o = run_in(&d, &["generate", "--out", "p"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run_in(&d, &["generate", "--out", "p"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // --force: replaced.
    let o = run_in(&d, &["generate", "--out", "o", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(
        std::fs::read_to_string(d.join("o/plan.json")).unwrap(),
        "USER PLAN"
    );
    assert_eq!(read_tree(&d.join("o")), read_tree(&d.join("p")));
}

// ---------------------------------------------------------------- B2, B3, C5, C8

/// The small bidirectional `.rtl` of the laser tests.
fn base_rtl() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/laser/rtl/small_bidi_x1.rtl"
    ))
    .unwrap()
}

fn convert_rtl(d: &Path, name: &str, text: &str) -> Output {
    let p = write(d, name, text);
    run_in(
        d,
        &[
            "convert",
            "--measured",
            &p,
            "--feed-mm-min",
            "1000",
            "--out",
            &format!("{name}.csv"),
        ],
    )
}

/// 200 000 targets are read in well under the time the quadratic
/// duplicate check took for 160 000 (17 s, release build): the check is
/// one pass over neighbours.
#[test]
fn b2_rtl_reading_is_linear_in_the_targets() {
    let d = scratch("b2");
    let n = 200_000;
    let mut t = String::from("HEADER::\nFile type  : rtl\n\nTARGET DATA::\nFiletype  : ISO\n");
    t += &format!("Target-count: {n}\nTargets :\n");
    t += &(0..n)
        .map(|i| format!("{:.3}", i as f64 * 0.001))
        .collect::<Vec<_>>()
        .join(" ");
    t += "\nFlags: 0 1 2 0\n\nUSER-TEXT::\nAxis: X1\n\nRUNS::\nRun-count: 1\n\nDEVIATIONS::\n";
    t += "Run Target Data:\n";
    for i in 0..n {
        t += &format!("1 {} {:.2}\n", i + 1, ((i * 7) % 13) as f64 * 0.1 - 0.6);
    }
    t += "\nEOF::\n";
    let start = std::time::Instant::now();
    let o = convert_rtl(&d, "big.rtl", &t);
    let s = start.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(s < 10.0, "{n} targets took {s} s");
    // One row per reading.
    let rows = std::fs::read_to_string(d.join("big.rtl.csv")).unwrap();
    assert_eq!(rows.lines().count(), n + 1);
}

/// Targets out of order are refused at their line (a run would approach
/// some of them from the other side than its label says); a descending
/// list is read with the odd runs travelling `-`; a target given twice
/// still is named as such.
#[test]
fn b3_rtl_targets_must_be_in_travel_order() {
    let d = scratch("b3");
    let list = "0.000  100.000  200.000  300.000  400.000";
    let base = base_rtl();
    assert!(base.contains(list));
    let line = line_of(&base, "0.000  100.000");
    let o = convert_rtl(
        &d,
        "unordered.rtl",
        &base.replace(list, "0.000  200.000  100.000  300.000  400.000"),
    );
    failed_with(
        &o,
        1,
        &[
            &format!("unordered.rtl:{line}: `Targets`"),
            "out of order",
            "targets[2] = 200 mm to targets[3] = 100 mm",
        ],
    );
    let o = convert_rtl(
        &d,
        "twice.rtl",
        &base.replace(list, "0.000  100.000  100.000  300.000  400.000"),
    );
    failed_with(&o, 1, &["targets[2] and targets[3] are both 100 mm"]);
    // Descending: run 1 travels from 400 to 0, in the − direction.
    let o = convert_rtl(
        &d,
        "down.rtl",
        &base.replace(list, "400.000  300.000  200.000  100.000  0.000"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("down.rtl.csv")).unwrap();
    let dirs: BTreeSet<(String, String)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].to_string(), f[3].to_string())
        })
        .collect();
    let run1: Vec<&String> = dirs
        .iter()
        .filter(|(r, _)| r.ends_with('1'))
        .map(|(_, dir)| dir)
        .collect();
    assert_eq!(run1, ["-"], "{csv}");
}

/// Keys given twice are refused at the second; a one-sided −10 sentinel
/// and a temperature no machine has are errors at their line.
#[test]
fn c5_rtl_keys_once_and_material_temperatures_in_range() {
    let d = scratch("c5");
    let base = base_rtl();
    let env = |lines: &str| {
        base.replace(
            "EOF::",
            &format!(
                "ENVIRONMENT::\nDate Time: \"09:00 Mar 04 2024\" \"10:00 Mar 04 2024\"\n{lines}\nEOF::"
            ),
        )
    };
    let o = convert_rtl(
        &d,
        "runs.rtl",
        &base.replace("Run-count: 4", "Run-count: 4\nRun-count: 2"),
    );
    let line = line_of(&base, "Run-count: 4") + 1;
    failed_with(
        &o,
        1,
        &[&format!("runs.rtl:{line}"), "`Run-count` is given twice"],
    );
    let o = convert_rtl(
        &d,
        "axis.rtl",
        &base.replace("Axis: X1", "Axis: X1\nAxis: Y"),
    );
    failed_with(&o, 1, &["is given twice"]);
    let o = convert_rtl(
        &d,
        "sensor.rtl",
        &env("Mat temp 1: 20.1 20.3\nMat temp 1: 99 99\nMat temp 2: 20.2 20.4"),
    );
    failed_with(&o, 1, &["`Mat temp 1` is given twice"]);
    let o = convert_rtl(&d, "onesided.rtl", &env("Mat temp 1: -10 20.3"));
    failed_with(&o, 1, &["-10 °C at the start", "not fitted, at both ends"]);
    let o = convert_rtl(&d, "cold.rtl", &env("Mat temp 1: -300 -300"));
    failed_with(&o, 1, &["-300 °C at the start is no material temperature"]);
    // Both ends −10: a sensor not fitted, read.
    let o = convert_rtl(
        &d,
        "absent.rtl",
        &env("Mat temp 1: 20.1 20.3\nMat temp 2: -10 -10"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("absent.rtl.csv")).unwrap();
    let temp: f64 = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(6)
        .unwrap()
        .parse()
        .unwrap();
    // The one fitted sensor's mean over the test, (20.1 + 20.3) / 2 at
    // most, at least its start.
    assert!((20.1..=20.3).contains(&temp), "{temp}");
}

/// A target value error is reported at the target's line and index, not
/// at the readings that use it.
#[test]
fn c8_rtl_target_errors_at_their_own_line() {
    let d = scratch("c8");
    let base = base_rtl();
    let line = line_of(&base, "0.000  100.000");
    let o = convert_rtl(
        &d,
        "big.rtl",
        &base.replace("300.000  400.000", "300.000  4000000000.000"),
    );
    failed_with(&o, 1, &[&format!("big.rtl:{line}: `targets[5]`")]);
}

// ---------------------------------------------------------------- B4

/// Two rows of one run at one position are one reading given twice:
/// refused at the second with both values, never averaged.
#[test]
fn b4_a_csv_reading_given_twice_is_refused() {
    let d = scratch("b4");
    let m = format!("{DATA}/machine.toml");
    let text = bundled_with("600", |l| {
        format!("{l}\nexx1-t6,EXX1,x,+,2000,0,,600,0,0,99.9")
    });
    let first = line_of(&text, "exx1-t6,EXX1,x,+,2000,0,,600,");
    let c = write(&d, "dup.csv", &text);
    let o = generate(&d, &m, &c, "out");
    failed_with(
        &o,
        1,
        &[
            &format!("dup.csv:{}: `x_mm`", first + 1),
            &format!("first on line {first}"),
            "-20.7 there, 99.9 here",
        ],
    );
    assert!(!d.join("out").exists());
    // The same position at another time is a time series: read.
    let text = bundled_with("600", |l| {
        format!("{l}\nexx1-t6,EXX1,x,+,2000,5,,600,0,0,-20.6")
    });
    let c = write(&d, "series.csv", &text);
    let o = run_in(&d, &["fit", "--measured", &c, "--component", "EXX1"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

// ---------------------------------------------------------------- B6

/// While another process holds the folder's lock, a run into it is an
/// error that says so and writes nothing; a lock file left by a run that
/// ended (no holder) does not stop the next run, which removes it.
#[test]
fn b6_a_second_run_into_a_locked_folder_says_another_run_is_writing() {
    let d = scratch("b6");
    let o = run_in(&d, &["generate", "--out", "o"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = read_tree(&d.join("o"));
    assert!(!d.join("o/.gantrycomp-lock").exists());
    // This test holds the lock (an OS lock on the file, as a running
    // gantrycomp does).
    let holder = std::fs::File::create(d.join("o/.gantrycomp-lock")).unwrap();
    holder.lock().unwrap();
    let o = run_in(&d, &["generate", "--out", "o"]);
    drop(holder);
    failed_with(&o, 1, &["another gantrycomp run is writing to this folder"]);
    let mut after = read_tree(&d.join("o"));
    after.retain(|(p, _)| p != ".gantrycomp-lock");
    assert_eq!(after, before);
    // The holder is gone, its lock file stays: the next run takes it.
    assert!(d.join("o/.gantrycomp-lock").exists());
    let o = run_in(&d, &["generate", "--out", "o"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!d.join("o/.gantrycomp-lock").exists());
}

// ---------------------------------------------------------------- C4, C6, C7

/// A table step finer than the finest cam spacing is an error at its key.
#[test]
fn c4_cam_positions_steps_are_bounded_at_their_key() {
    let d = scratch("c4");
    let toml = machine_toml();
    assert!(toml.contains("cam_spacing_mm = 20.0\n"));
    let t = toml.replacen(
        "cam_spacing_mm = 20.0\n",
        "cam_spacing_mm = 20.0\ncam_positions_mm = [0.0, 1e-300, 2000.0]\n",
        1,
    );
    let line = line_of(&t, "cam_positions_mm");
    let m = write(&d, "cam.toml", &t);
    let o = generate(&d, &m, &format!("{DATA}/measurements.csv"), "out");
    failed_with(
        &o,
        1,
        &[
            &format!("cam.toml:{line}: `axes.x.cam_positions_mm`"),
            "1e-300 mm apart",
            "at least 0.02 mm",
        ],
    );
}

#[test]
fn c6_option_ranges_are_usage_errors() {
    let d = scratch("c6");
    let ms = format!("{DATA}/measurements.csv");
    for (opt, v) in [("--alpha", "1.5"), ("--alpha", "0"), ("--max-order", "0")] {
        let o = run_in(
            &d,
            &["fit", "--measured", &ms, "--component", "EXX1", opt, v],
        );
        assert_eq!(o.status.code(), Some(2), "{opt} {v}: {}", stderr(&o));
        assert!(stderr(&o).contains(opt), "{}", stderr(&o));
    }
}

/// Files of two positioning components without `--component`: a usage
/// error naming both, never the first alone.
#[test]
fn c7_iso230_names_the_components_it_cannot_choose_between() {
    let d = scratch("c7");
    let base = base_rtl();
    let x1 = write(&d, "x1.rtl", &base);
    let x2 = write(&d, "x2.rtl", &base.replace("Axis: X1", "Axis: X2"));
    let o = run_in(&d, &["iso230", "--measured", &x2, &x1]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("EXX1") && e.contains("EXX2") && e.contains("--component"),
        "{e}"
    );
    let o = run_in(
        &d,
        &["iso230", "--measured", &x2, &x1, "--component", "EXX2"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

// ---------------------------------------------------------------- B5

/// Tool-centre runs at y = 500, z = 15 mm against a calibration of the X
/// components only: TX there depends on EXY, EXZ, EBY, EC0Y and EB0Z
/// (contract §1), which the simulation would read as zero and the
/// diagnosis as a gap (it found an Abbe lever of −1 544 mm). An error
/// naming them; with the full calibration the same runs are diagnosed.
#[test]
fn b5_diagnose_names_the_components_the_calibration_lacks() {
    let d = scratch("b5");
    let ms = measurements();
    let x_only = ["EXX1", "EXX2", "EYX", "EZX", "EAX", "EBX", "ECX"];
    let cal: String = ms
        .lines()
        .filter(|l| l.starts_with("run,") || x_only.contains(&l.split(',').nth(1).unwrap_or("")))
        .map(|l| format!("{l}\n"))
        .collect();
    let cal = write(&d, "cal_x.csv", &cal);
    // TX = −0.05 µm/mm · x with ±0.3 µm of alternating noise, three runs.
    let mut tc = format!("{HEAD}\n");
    for r in 0..3 {
        for i in 0..11 {
            let x = 200 * i;
            let noise = if (i + r) % 2 == 0 { 0.3 } else { -0.3 };
            tc += &format!(
                "tx-r{r},TX,x,+,3000,{},,{x},500,15,{}\n",
                600 * r,
                -0.05 * x as f64 + noise
            );
        }
    }
    let tc = write(&d, "tc.csv", &tc);
    let o = run_in(&d, &["diagnose", "--calibration", &cal, "--measured", &tc]);
    failed_with(
        &o,
        1,
        &[
            "tc.csv:2: `component`",
            "TX at x = 0, y = 500, z = 15 mm depends on EXY, EXZ, EBY, EC0Y, EB0Z",
            "cal_x.csv",
        ],
    );
    let full = format!("{DATA}/measurements.csv");
    let o = run_in(&d, &["diagnose", "--calibration", &full, "--measured", &tc]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A measured geometric component the calibration lacks (EZZ is not in
    // the bundled data), beside one it holds.
    assert!(!ms.contains(",EZZ,"));
    let mut both = format!("{HEAD}\n");
    for i in 0..11 {
        both += &format!("a,EXX1,x,+,3000,0,,{},0,0,{}\n", 200 * i, i as f64 * -3.0);
        both += &format!("b,EZZ,z,+,3000,0,,0,0,{},{}\n", 3 * i, i as f64 * 0.5);
    }
    let both = write(&d, "both.csv", &both);
    let o = run_in(
        &d,
        &["diagnose", "--calibration", &full, "--measured", &both],
    );
    failed_with(
        &o,
        1,
        &["both.csv:3: `component`: EZZ at x = 0, y = 0, z = 0 mm depends on EZZ"],
    );
}

// ---------------------------------------------------------------- A2

/// 55 000 rows as 5 000 runs of 11 points: the offset-per-run description
/// and the datum-change search were runs × runs (per fold) and runs ×
/// points: 2 000 runs took 37 s and 457 MB in this build, 18 182 runs 24 GB.
/// Now within 1.5 GB of address space and a time linear in the rows.
#[test]
fn a2_diagnose_stays_linear_with_many_short_runs() {
    let d = scratch("a2");
    let csv = write(
        &d,
        "runs.csv",
        &gantrycomp::bench::many_runs_campaign(55_000, 3),
    );
    let cal = format!("{DATA}/measurements.csv");
    let start = std::time::Instant::now();
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1500000; exec {BIN} diagnose --calibration {cal} --measured {csv} --format json"
        ))
        .current_dir(&d)
        .output()
        .unwrap();
    let s = start.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(s < 30.0, "5000 runs took {s} s");
    // The report still finds the 1.5 µm reversal of the campaign.
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["gap"]["points"], 55_000);
    assert_eq!(r["cause"][0]["effect"], "reversal", "{r}");
}

// ---------------------------------------------------------------- C1, C2, C3

/// A plan generated into `d/o`, its JSON, and a positions file.
fn plan_and_positions(d: &Path) -> (serde_json::Value, String) {
    let o = run_in(d, &["generate", "--out", "o"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = serde_json::from_slice(&std::fs::read(d.join("o/plan.json")).unwrap()).unwrap();
    let pos = write(d, "pos.csv", "x_mm,y_mm,z_mm\n1000,500,15\n");
    (plan, pos)
}

fn eval_edited(d: &Path, name: &str, plan: &serde_json::Value, pos: &str) -> Output {
    let p = write(d, name, &serde_json::to_string_pretty(plan).unwrap());
    run_in(d, &["eval", "--plan", &p, "--positions", pos])
}

/// A table cut short by hand: the error names the file and that table
/// (it named EXX2_INV, the first table compared with, and no file).
#[test]
fn c1_eval_names_the_file_and_the_edited_table() {
    let d = scratch("c1");
    let (mut plan, pos) = plan_and_positions(&d);
    let t = &mut plan["tables"][0];
    assert_eq!(t["name"], "EXX1_INV");
    let vals = t["values"].as_array().unwrap()[..50].to_vec();
    t["values"] = serde_json::Value::Array(vals);
    let o = eval_edited(&d, "short.json", &plan, &pos);
    failed_with(
        &o,
        1,
        &["short.json:", "`tables`", "table EXX1_INV has 50 values"],
    );
}

/// A negative cycle time, no masters, two slaves of one name: each an
/// error at its field.
#[test]
fn c2_eval_refuses_nonsense_plan_fields() {
    let d = scratch("c2");
    let (plan, pos) = plan_and_positions(&d);
    let mut p = plan.clone();
    p["cycle_time_s"] = serde_json::json!(-1.0);
    let o = eval_edited(&d, "cycle.json", &p, &pos);
    failed_with(&o, 1, &["cycle.json:", "`cycle_time_s`", "positive"]);
    let mut p = plan.clone();
    p["masters"] = serde_json::json!([]);
    let o = eval_edited(&d, "masters.json", &p, &pos);
    failed_with(&o, 1, &["masters.json:", "`masters`", "no master axes"]);
    let mut p = plan.clone();
    p["slaves"][1]["name"] = p["slaves"][0]["name"].clone();
    let o = eval_edited(&d, "slaves.json", &p, &pos);
    failed_with(
        &o,
        1,
        &["slaves.json:", "`slaves`", "two slaves are named `X1`"],
    );
    // The plan as generated evaluates.
    let o = eval_edited(&d, "plan.json", &plan, &pos);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A column given twice is an error at the header; a velocity beyond the
/// readers' bound an error at its cell (it gave status 0 on f64, 65 on
/// f32); at the bound both paths agree.
#[test]
fn c3_eval_positions_columns_once_and_bounded() {
    let d = scratch("c3");
    let (_, _) = plan_and_positions(&d);
    let plan = d.join("o/plan.json").display().to_string();
    let dup = write(&d, "dup.csv", "x_mm,y_mm,z_mm,x_mm\n1000,500,15,0\n");
    let o = run_in(&d, &["eval", "--plan", &plan, "--positions", &dup]);
    failed_with(&o, 1, &["dup.csv:1: `x_mm`", "given twice"]);
    let big = write(&d, "big.csv", "x_mm,y_mm,z_mm,vx\n1000,500,15,1e308\n");
    let o = run_in(&d, &["eval", "--plan", &plan, "--positions", &big]);
    failed_with(&o, 1, &["big.csv:2: `vx`", "beyond"]);
    let edge = write(
        &d,
        "edge.csv",
        "x_mm,y_mm,z_mm,vx\n1000,500,15,1e7\n1000,500,15,-1e7\n",
    );
    let status = |path: &str| {
        let o = run_in(
            &d,
            &[
                "eval",
                "--plan",
                &plan,
                "--positions",
                &edge,
                "--path",
                path,
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .skip(1)
            .map(|l| l.rsplit(',').next().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(status("f64"), status("f32"));
}
