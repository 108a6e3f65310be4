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
