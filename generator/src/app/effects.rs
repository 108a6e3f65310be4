//! The effects file of a run: which one (`--effects` or the machine's
//! `[effects] file`, relative to the machine file), that it belongs to the
//! machine, and its problems found while planning at the entry's line.

use crate::core::error::{Error, PlanError, Result};
use crate::core::machine::Machine;
use crate::effects::file::{Compensation, EffectsFile};
use crate::input::Measurements;
use crate::plan::EffectSet;
use std::path::{Path, PathBuf};

/// The effects file to use: `cli` (a path as given) if set, else the
/// machine's `[effects] file` resolved against the folder of `machine_path`
/// (the built-in machine's relative to the working folder); none if neither.
pub fn path(machine_path: Option<&Path>, machine: &Machine, cli: Option<&Path>) -> Option<PathBuf> {
    if let Some(p) = cli {
        return Some(p.to_path_buf());
    }
    let f = machine.effects.file.as_ref()?;
    let base = machine_path
        .and_then(Path::parent)
        .unwrap_or_else(|| Path::new(""));
    Some(base.join(f))
}

/// Read the effects file of [`path`] and check that it belongs to
/// `machine` (a file that names another machine is refused: its drives,
/// levers and sensors are another machine's).
pub fn load(
    machine_path: Option<&Path>,
    machine: &Machine,
    cli: Option<&Path>,
) -> Result<Option<EffectsFile>> {
    let Some(p) = path(machine_path, machine, cli) else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(&p).map_err(|source| Error::Io {
        path: p.clone(),
        source,
    })?;
    let file = EffectsFile::from_toml_str(&text, &p)?;
    if let Some(name) = &file.machine {
        if *name != machine.name {
            let line = text
                .lines()
                .position(|l| l.trim_start().starts_with("machine"))
                .map(|i| i as u64 + 1);
            return Err(Error::input(
                &p,
                line,
                Some("machine"),
                format!(
                    "the effects were found on machine {name:?}, this is {:?}: use that \
                     machine's effects file, or remove the line if the effects are meant for \
                     this machine",
                    machine.name
                ),
            ));
        }
    }
    Ok(Some(file))
}

/// What a plan adds from `file` (none without a file).
pub fn set(file: Option<&EffectsFile>) -> (Vec<Compensation>, [f64; 2]) {
    match file {
        Some(f) => (
            f.entries.iter().map(|e| e.effect.clone()).collect(),
            f.temperature_range_c,
        ),
        None => (Vec::new(), EffectSet::NONE.temperature_range_c),
    }
}

/// Take the static effects of `file` out of the calibration rows before the
/// model is fitted, so that the plan holds each once: a screw's pitch is a
/// function of position that the calibration sampled at its own steps
/// (partly absorbed into the fitted curve, aliased where the steps are
/// coarse); with the sinusoid taken out of the rows the curve is the rest,
/// and the periodic table adds all of it. (Every other effect is relative
/// to the calibration's own state: its direction, feed, temperature,
/// saddle position.)
pub fn correct_rows(m: &mut Measurements, file: Option<&EffectsFile>) {
    let Some(file) = file else {
        return;
    };
    for e in &file.entries {
        if let Compensation::Pitch {
            drive,
            amplitude_um,
            lead_mm,
            phase_rad,
            ..
        } = e.effect
        {
            for p in m
                .points
                .iter_mut()
                .filter(|p| p.component == drive.component())
            {
                let q = p.pos_mm[drive.axis()];
                p.value -= amplitude_um * (std::f64::consts::TAU * q / lead_mm + phase_rad).sin();
            }
        }
    }
}

/// A planning error of one of `file`'s effects at its entry's line, named
/// by the entry's `kind`; other errors as they are.
pub fn locate(e: Error, file: Option<&EffectsFile>) -> Error {
    match (e, file) {
        (Error::Plan(PlanError::Effect { entry, message }), Some(f)) => {
            let line = f.entries.get(entry).and_then(|x| x.line);
            Error::input(&f.path, line, Some("kind"), message)
        }
        (e, _) => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_file_names_the_effects_file_relative_to_its_folder() {
        let mut m = Machine::builtin();
        assert_eq!(path(Some(Path::new("m/machine.toml")), &m, None), None);
        m.effects.file = Some("e/effects.toml".into());
        assert_eq!(
            path(Some(Path::new("m/machine.toml")), &m, None),
            Some(PathBuf::from("m/e/effects.toml"))
        );
        assert_eq!(
            path(
                Some(Path::new("m/machine.toml")),
                &m,
                Some(Path::new("x.toml"))
            ),
            Some(PathBuf::from("x.toml")),
            "--effects replaces the machine's"
        );
    }

    #[test]
    fn another_machines_effects_are_refused_at_their_line() {
        let dir = std::env::temp_dir().join(format!("gc-effects-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("effects.toml");
        std::fs::write(
            &p,
            "format_version = 1\nmachine = \"other\"\n\n[[effect]]\nkind = \"reversal\"\ndrive = \"x1\"\nb_um = 2.0\n",
        )
        .unwrap();
        let e = load(None, &Machine::builtin(), Some(&p))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("effects.toml:2:") && e.contains("`machine`") && e.contains("other"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
