//! The committed Rust statics of the effects plan (`tests/src/effects_plan.rs`,
//! which the other tests and the firmware compile) are what `generate`
//! would write for it today. Bless with `GANTRYCOMP_BLESS=1 cargo test -p
//! gantrycomp-tests --test effects_statics`.

use gantrycomp::backend::rust::rust_source;
use gantrycomp::backend::templates::Templates;
use std::path::Path;

#[test]
fn effects_statics_are_fresh() {
    let fresh = rust_source(
        gantrycomp_tests::effects_plan(),
        &Templates::builtin().unwrap(),
    )
    .unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/effects_plan.rs");
    if std::env::var_os("GANTRYCOMP_BLESS").is_some() {
        std::fs::write(&path, &fresh).unwrap();
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    assert!(
        committed == fresh,
        "{} is stale: bless with GANTRYCOMP_BLESS=1 if the change is intended",
        path.display()
    );
}
