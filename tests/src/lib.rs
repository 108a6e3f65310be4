//! Shared pieces of the cross-crate tests: the generated Rust plans of the
//! built-in machine (`out/paper-machine/runtime/plan.rs`, committed and kept
//! fresh by CI) and of the golden machines, compiled here so that tests and
//! benchmarks can run the generated straight-line code on the host; the
//! built-in machine's and the golden machines' plans built fresh; the plain
//! ST files of a plan's PLC code; random plans.

include!("../../out/paper-machine/runtime/plan.rs");

/// The generated Rust plan of the golden machine `tests/golden/small`,
/// which has direction-dependent tables.
pub mod small {
    include!("../golden/small/expected/runtime/plan.rs");
}

/// The generated Rust plan of the golden machine `tests/golden/wide`:
/// no Z tables, a tool offset, drives far apart.
pub mod wide {
    include!("../golden/wide/expected/runtime/plan.rs");
}

/// The generated Rust plan of [`effects_plan`] (the built-in machine with
/// a term of every format-2 kind), committed; the test
/// `effects_statics_are_fresh` (`tests/tests/effects_statics.rs`) checks it,
/// and `GANTRYCOMP_BLESS=1` rewrites it.
pub mod effects {
    include!("effects_plan.rs");
}

/// The generated Rust plan of [`cost_plan`] (the built-in machine with one
/// velocity, one temperature, one 2-D and one periodic term: the cycle whose
/// cost on the target the firmware reports), committed and checked like
/// [`effects`].
pub mod cost {
    include!("cost_plan.rs");
}

pub mod controllers;

pub mod diag_data;
pub mod reference;

use gantrycomp::app::pipeline::{self, Planned};
use gantrycomp::backend::templates::Templates;
use gantrycomp::backend::twincat::{self, Dialect, StOptions};
use gantrycomp::core::machine::{CamInterpolation, Machine, StDialect};
use gantrycomp::input::Measurements;
use gantrycomp::model::ErrorModel;
use gantrycomp::plan::{build_plan, CompensationPlan};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The built-in machine with its bundled data, fitted model and plan (built once).
pub fn builtin() -> &'static Planned {
    static P: OnceLock<Planned> = OnceLock::new();
    P.get_or_init(|| pipeline::load_and_plan(None, None).expect("the built-in machine plans"))
}

/// The golden cases: every folder of `tests/golden` with a `machine.toml`,
/// a `measurements.csv` and the files generated from them in `expected/`.
pub mod golden {
    use super::*;

    /// `tests/golden`.
    pub fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("golden")
    }

    /// The case folders, sorted.
    pub fn cases() -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root())
            .expect("tests/golden exists")
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.join("machine.toml").is_file())
            .collect();
        v.sort();
        v
    }

    /// One case's machine, measurements, model and plan, built fresh.
    pub fn planned(case: &Path) -> Planned {
        pipeline::load_and_plan(
            Some(&case.join("machine.toml")),
            Some(&case.join("measurements.csv")),
        )
        .unwrap_or_else(|e| panic!("golden case {}: {e}", case.display()))
    }

    /// One case by folder name, built once.
    pub fn case(name: &str) -> &'static Planned {
        static CASES: OnceLock<Vec<(String, Planned)>> = OnceLock::new();
        let all = CASES.get_or_init(|| {
            cases()
                .into_iter()
                .map(|c| {
                    let n = c.file_name().unwrap().to_string_lossy().into_owned();
                    (n, planned(&c))
                })
                .collect()
        });
        all.iter()
            .find(|(n, _)| n == name)
            .map(|(_, p)| p)
            .unwrap_or_else(|| panic!("no golden case {name}"))
    }
}

/// The plain `.st` files of the PLC code of `plan` in `dialect` by object
/// name, objects named with `prefix`; TwinCAT: the NC-cam variant (cam
/// tables and `aCamPos_mm` in), which the IEC dialect does not have.
pub fn st_files(
    plan: &CompensationPlan,
    prefix: &str,
    dialect: Dialect,
) -> BTreeMap<String, String> {
    let opts = StOptions {
        prefix: prefix.to_string(),
        max_skew_um: 100.0,
        nc_cam_first_table_id: Some(1),
        st_dialect: match dialect {
            Dialect::TwinCat => StDialect::Twincat,
            Dialect::Iec => StDialect::Iec,
        },
    };
    let templates = Templates::builtin().expect("the built-in templates load");
    twincat::generate(plan, &opts, &templates)
        .expect("the PLC code generates")
        .into_iter()
        .filter_map(|(n, t)| {
            n.strip_prefix("st/")
                .and_then(|n| n.strip_suffix(".st"))
                .map(|n| (n.to_string(), t))
        })
        .collect()
}

/// A machine with its model and plan, for the controller-export tests.
pub struct ExportCase {
    /// What the case is, for failure messages.
    pub name: String,
    /// The machine (the test sets its exports).
    pub machine: Machine,
    /// Its fitted model.
    pub model: ErrorModel,
    /// Its plan.
    pub plan: CompensationPlan,
}

/// The export tests' machines: the built-in one calibrated one way and
/// both ways (reverse tables on every own axis), every golden machine, and
/// the random plans of `random_seeds`.
pub fn export_cases(random_seeds: &[u64]) -> Vec<ExportCase> {
    let case =
        |name: String, machine: &Machine, model: &ErrorModel, plan: &CompensationPlan| ExportCase {
            name,
            machine: machine.clone(),
            model: model.clone(),
            plan: plan.clone(),
        };
    let b = builtin();
    let bi = pipeline::load_and_plan(
        None,
        Some(
            &Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../out/paper-machine/sim/calibration-bidirectional.csv"),
        ),
    )
    .expect("the bidirectional calibration plans");
    assert!(bi.plan.direction_dependent());
    let mut out = vec![
        case("built-in".into(), &b.machine, &b.model, &b.plan),
        case(
            "built-in bidirectional".into(),
            &bi.machine,
            &bi.model,
            &bi.plan,
        ),
    ];
    for c in golden::cases() {
        let p = golden::planned(&c);
        out.push(case(c.display().to_string(), &p.machine, &p.model, &p.plan));
    }
    for &seed in random_seeds {
        let (m, model, plan) = random_plan(seed);
        out.push(case(format!("random {seed}"), &m, &model, &plan));
    }
    out
}

/// Random plans: fitted curves of random shape, random spacings, grids,
/// interpolations, limits and drive spacing.
pub fn random_plan(seed: u64) -> (Machine, ErrorModel, CompensationPlan) {
    let mut rng = gantrycomp::analysis::predict::Rng::new(seed);
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.uniform();
    let mut machine = Machine::builtin();
    machine.axes.x.stroke_mm = u(200.0, 3000.0);
    machine.axes.y.stroke_mm = u(100.0, 1500.0);
    machine.axes.z.stroke_mm = u(10.0, 500.0);
    machine.gantry.drive_spacing_mm = u(500.0, 2500.0);
    machine.gantry.drive_centre_y_mm = machine.axes.y.stroke_mm * u(0.3, 0.7);
    machine.compensation.max_offset_um = u(20.0, 300.0);
    machine.compensation.max_step_um = u(0.05, 5.0);
    machine.tool.offset_mm = [u(-50.0, 50.0), u(-50.0, 50.0), u(-300.0, 0.0)];
    let kinds = [
        CamInterpolation::Linear,
        CamInterpolation::Cubic,
        CamInterpolation::Quintic,
    ];
    for (i, cfg) in [
        &mut machine.axes.x,
        &mut machine.axes.y,
        &mut machine.axes.z,
    ]
    .into_iter()
    .enumerate()
    {
        let n = (u(4.0, 60.0)) as usize;
        cfg.cam_spacing_mm = cfg.stroke_mm / n as f64;
        cfg.cam_interpolation = kinds[(u(0.0, 2.999)) as usize];
        if u(0.0, 1.0) < 0.3 {
            let mut p: Vec<f64> = (0..=n)
                .map(|k| cfg.stroke_mm * (k as f64 / n as f64).powf(1.0 + 0.3 * i as f64))
                .collect();
            p[n] = cfg.stroke_mm;
            cfg.cam_positions_mm = Some(p);
        }
    }
    // Measurements: random smooth curves sampled at 11 points.
    let mut rows = String::from(
        "run,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n",
    );
    use gantrycomp::core::components::Component::*;
    let comps = [
        EXX1, EXX2, EYY, EZZ, EYX, EZX, EXY, EZY, EXZ, EYZ, EAX, EBX, ECX, EAY, EBY, ECY, EAZ, EBZ,
        ECZ,
    ];
    // Two plans in three have direction-dependent components.
    let directional = u(0.0, 1.0) < 0.67;
    for c in comps {
        let axis = c.moving_axis().unwrap();
        let stroke = machine.axes.get(axis).stroke_mm;
        let (a, b, cc) = (u(-60.0, 60.0), u(-40.0, 40.0), u(-20.0, 20.0));
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            let val = a * s + b * s * s + cc * (3.0 * s).sin();
            let mut pos = [0.0; 3];
            pos[axis.index()] = stroke * s;
            rows.push_str(&format!(
                "r{c},{c},{},+,1000,0,,{},{},{},{val}\n",
                axis.name(),
                pos[0],
                pos[1],
                pos[2]
            ));
        }
        // Some components differ by direction: a reversal and a slope change.
        if directional && u(0.0, 1.0) < 0.3 {
            let d0 = u(2.0, 8.0) * if u(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
            let d1 = u(-3.0, 3.0);
            for k in 0..=10 {
                let s = k as f64 / 10.0;
                let val = a * s + b * s * s + cc * (3.0 * s).sin() + d0 + d1 * s;
                let mut pos = [0.0; 3];
                pos[axis.index()] = stroke * s;
                rows.push_str(&format!(
                    "q{c},{c},{},-,1000,1,,{},{},{},{val}\n",
                    axis.name(),
                    pos[0],
                    pos[1],
                    pos[2]
                ));
            }
        }
    }
    for (c, a) in [("EC0Y", "y"), ("EB0Z", "z"), ("EA0Z", "z")] {
        rows.push_str(&format!(
            "s{c},{c},{a},+,1000,0,,0,0,0,{}\n",
            u(-80.0, 80.0)
        ));
    }
    let m = Measurements::from_bytes(rows.as_bytes(), Path::new("random.csv"))
        .expect("random measurements parse");
    let model = ErrorModel::fit(&m, &machine).expect("random measurements fit");
    let plan = build_plan(&model, &machine).expect("random plan builds");
    (machine, model, plan)
}

/// The built-in machine's plan with the terms of every effect kind that
/// needs a format-2 part: servo lag on X1 and X2 (velocity terms), thermal
/// growth of X1 with its own sensor and of Y with the machine's
/// (temperature terms, two inputs), a warm-up on Z (a time table), a screw
/// pitch error on Y (a cubic periodic table) and a crossbeam sag (a 2-D
/// table on Z). The parameters are of the size `diagnose` finds on the
/// paper's machine (built once).
pub fn effects_plan() -> &'static CompensationPlan {
    use gantrycomp::effects::file::{Compensation, Sensor};
    use gantrycomp::effects::{Drive, SagShape};
    use gantrycomp::plan::{build_plan_with, EffectSet};
    static P: OnceLock<CompensationPlan> = OnceLock::new();
    P.get_or_init(|| {
        let effects = [
            Compensation::Reversal {
                drive: Drive::Y,
                b_um: 3.0,
                offset_um: 0.0,
            },
            Compensation::ServoLag {
                drive: Drive::X1,
                um_per_m_min: 4.9,
                reference_feed_mm_min: 2000.0,
                offset_um: 0.0,
            },
            Compensation::ServoLag {
                drive: Drive::X2,
                um_per_m_min: 6.0,
                reference_feed_mm_min: 2000.0,
                offset_um: 0.0,
            },
            Compensation::ThermalTemperature {
                drive: Drive::X1,
                um_per_m_per_k: 11.5,
                reference_c: 20.0,
                position_ref_mm: 0.0,
                sensor: Sensor::Drive(Drive::X1),
            },
            Compensation::ThermalTemperature {
                drive: Drive::Y,
                um_per_m_per_k: 10.0,
                reference_c: 20.0,
                position_ref_mm: 500.0,
                sensor: Sensor::Machine,
            },
            Compensation::ThermalWarmup {
                drive: Drive::Z,
                um_per_m: 40.0,
                tau_s: 1800.0,
                position_ref_mm: 0.0,
            },
            Compensation::Pitch {
                drive: Drive::Y,
                amplitude_um: 1.5,
                lead_mm: 10.0,
                phase_rad: 0.4,
                points_per_lead: 8,
            },
            Compensation::Sag {
                sag_um: 6.0,
                y0_mm: 0.0,
                span_mm: 1000.0,
                shape: SagShape::PointLoad,
                reference_y_mm: None,
                sag_at_x_end_um: Some(4.0),
                supports_um: [0.0, 0.0],
            },
        ];
        let b = builtin();
        let set = EffectSet {
            effects: &effects,
            temperature_range_c: gantrycomp::effects::file::DEFAULT_TEMPERATURE_RANGE_C,
        };
        build_plan_with(&b.model, &b.machine, &set).expect("the effects plan builds")
    })
}
/// The built-in machine's plan with exactly the terms whose cost on the
/// axis card is specified: one velocity term (a servo lag on X1, whose
/// direction-signed part comes with it), one temperature term (thermal
/// growth of X1, the machine's sensor), one 2-D table (a crossbeam sag on
/// Z) and one periodic table (a screw pitch error on Y). Parameters of the
/// size `diagnose` finds on the paper's machine (built once).
pub fn cost_plan() -> &'static CompensationPlan {
    use gantrycomp::effects::file::{Compensation, Sensor};
    use gantrycomp::effects::{Drive, SagShape};
    use gantrycomp::plan::{build_plan_with, EffectSet};
    static P: OnceLock<CompensationPlan> = OnceLock::new();
    P.get_or_init(|| {
        let effects = [
            Compensation::ServoLag {
                drive: Drive::X1,
                um_per_m_min: 4.9,
                reference_feed_mm_min: 2000.0,
                offset_um: 0.0,
            },
            Compensation::ThermalTemperature {
                drive: Drive::X1,
                um_per_m_per_k: 11.5,
                reference_c: 20.0,
                position_ref_mm: 0.0,
                sensor: Sensor::Machine,
            },
            Compensation::Pitch {
                drive: Drive::Y,
                amplitude_um: 1.5,
                lead_mm: 10.0,
                phase_rad: 0.4,
                points_per_lead: 8,
            },
            Compensation::Sag {
                sag_um: 6.0,
                y0_mm: 0.0,
                span_mm: 1000.0,
                shape: SagShape::PointLoad,
                reference_y_mm: None,
                sag_at_x_end_um: Some(4.0),
                supports_um: [0.0, 0.0],
            },
        ];
        let b = builtin();
        let set = EffectSet {
            effects: &effects,
            temperature_range_c: gantrycomp::effects::file::DEFAULT_TEMPERATURE_RANGE_C,
        };
        build_plan_with(&b.model, &b.machine, &set).expect("the cost plan builds")
    })
}

/// Terms of plan format 2 made by hand from the IR, for the tests of the
/// backends that carry them.
mod format2 {
    use gantrycomp::core::components::{Axis, Component};
    use gantrycomp::core::machine::CamInterpolation;
    use gantrycomp::plan::{
        CompensationPlan, Input, Lever, PeriodicTable, Source, Table2d, TemperatureInput, Term,
        TimeTable,
    };

    /// `base` with terms of every kind of format 2 added (by slave index, the
    /// last slave taking those of missing ones).
    pub fn with_format2(base: &CompensationPlan) -> CompensationPlan {
        let mut p = base.clone();
        let (sx, sy) = (p.masters[0].stroke_mm, p.masters[1].stroke_mm);
        p.temperatures = vec![
            TemperatureInput {
                name: "MACHINE".into(),
                min_c: 5.0,
                max_c: 45.0,
                initial_c: 20.0,
            },
            TemperatureInput {
                name: "X2".into(),
                min_c: 0.0,
                max_c: 60.0,
                initial_c: 22.5,
            },
        ];
        let lead = 5.0;
        let n = 8;
        let w = std::f64::consts::TAU / lead;
        let h = lead / n as f64;
        p.periodic_tables = vec![
            PeriodicTable {
                name: "PITCH_X1".into(),
                component: Component::EXX1,
                master: Axis::X,
                lead_mm: lead,
                origin_mm: -2.5,
                interpolation: CamInterpolation::Cubic,
                values: (0..n)
                    .map(|i| -1.7 * (w * h * i as f64 + 0.3).sin())
                    .collect(),
                slopes: (0..n)
                    .map(|i| -1.7 * w * (w * h * i as f64 + 0.3).cos())
                    .collect(),
                interp_bound: 0.01,
            },
            PeriodicTable {
                name: "PITCH_Y".into(),
                component: Component::EYY,
                master: Axis::Y,
                lead_mm: 3.3,
                origin_mm: 0.0,
                interpolation: CamInterpolation::Linear,
                values: vec![0.4, -0.25, 0.9, 0.0, -0.6],
                slopes: Vec::new(),
                interp_bound: 0.1,
            },
        ];
        let len = [3, 4];
        p.tables_2d = vec![Table2d {
            name: "SAG".into(),
            component: Component::TZ,
            masters: [Axis::X, Axis::Y],
            start_mm: [0.0, -10.0],
            spacing_mm: [sx / 2.0, (sy + 20.0) / 3.0],
            len,
            values: (0..12)
                .map(|k| -3.0 * ((k % 3) as f64 + 1.0) * ((k / 3) as f64 - 1.3).powi(2) + 0.7)
                .collect(),
            interp_bound: 0.5,
        }];
        p.time_tables = vec![TimeTable {
            name: "WARMUP_Y".into(),
            spacing_s: 60.0,
            values: (0..11).map(|i| 1.0 - (-(i as f64) / 3.0).exp()).collect(),
            interp_bound: 0.01,
        }];
        let t = |source: Source, gain: f64, lever: Option<Lever>, input: Option<Input>| Term {
            component: Component::TX,
            source,
            gain,
            lever,
            input,
            effect: Some("test".into()),
        };
        let lever = |axis: Option<Axis>, offset_mm: f64| Some(Lever { axis, offset_mm });
        let temp = |sensor, reference_c| {
            Some(Input::Temperature {
                sensor,
                reference_c,
            })
        };
        let vel = |axis| Some(Input::Velocity { axis });
        // A position table (direction-dependent where the plan has one) times
        // a velocity: the block's own evaluation of that table, by direction.
        let dir_table = p
            .tables
            .iter()
            .position(|t| t.reverse.is_some())
            .unwrap_or(0);
        let dir_axis = p.tables[dir_table].master;
        let add: Vec<(usize, Term)> = vec![
            (0, t(Source::Periodic { table: 0 }, 1.0, None, None)),
            (
                0,
                t(
                    Source::Constant { value: 11.5 },
                    -1.0,
                    lever(Some(Axis::X), -100.0),
                    temp(0, 20.0),
                ),
            ),
            (
                0,
                t(
                    Source::Table { table: dir_table },
                    0.01,
                    None,
                    vel(dir_axis),
                ),
            ),
            (
                1,
                t(Source::Constant { value: 5.15 }, 1.0, None, vel(Axis::X)),
            ),
            (
                1,
                t(
                    Source::Constant { value: 10.3 },
                    -1.0,
                    None,
                    Some(Input::Direction { axis: Axis::X }),
                ),
            ),
            (
                1,
                t(Source::Constant { value: 3.0 }, 1.0, None, temp(1, 22.5)),
            ),
            (
                1,
                t(
                    Source::Constant { value: 0.8 },
                    -0.5,
                    lever(None, 250.0),
                    temp(0, 21.0),
                ),
            ),
            (2, t(Source::Periodic { table: 1 }, -0.5, None, None)),
            (
                2,
                t(
                    Source::TimeTable { table: 0 },
                    -4.0,
                    lever(Some(Axis::Y), -20.0),
                    None,
                ),
            ),
            (
                2,
                t(Source::Constant { value: 6.05 }, 1.0, None, vel(Axis::Y)),
            ),
            (3, t(Source::Table2d { table: 0 }, 1.0, None, None)),
        ];
        let last = p.slaves.len() - 1;
        for (s, term) in add {
            p.slaves[s.min(last)].terms.push(term);
        }
        p
    }
}
pub use format2::with_format2;

/// A TwinCAT 3 source file (`.TcPOU`, `.TcGVL`, `.TcDUT`) as a plain `.st`
/// file, read as TwinCAT's import reads it: the object's `Name` attribute,
/// and the `<Declaration>` CDATA followed by the `<ST>` CDATA of the
/// implementation and the POU's end keyword (which a TwinCAT source leaves
/// implicit). An error names what is missing.
pub fn tc_source_st(xml: &str) -> Result<(String, String), String> {
    let cdata_after = |tag: &str| -> Result<Option<&str>, String> {
        let Some(i) = xml.find(&format!("<{tag}><![CDATA[")) else {
            return Ok(None);
        };
        let rest = &xml[i + tag.len() + 11..];
        let end = rest
            .find("]]>")
            .ok_or(format!("<{tag}>: unterminated CDATA"))?;
        Ok(Some(&rest[..end]))
    };
    let (kind, head) = ["POU", "GVL", "DUT"]
        .iter()
        .find_map(|k| xml.find(&format!("<{k} Name=\"")).map(|i| (*k, &xml[i..])))
        .ok_or("no <POU>, <GVL> or <DUT> element")?;
    let name = head
        .split('"')
        .nth(1)
        .ok_or("no Name attribute")?
        .to_string();
    let decl = cdata_after("Declaration")?.ok_or(format!("{name}: no declaration"))?;
    let mut st = decl.trim_end().to_string();
    st.push('\n');
    if kind == "POU" {
        let body = cdata_after("ST")?.ok_or(format!("{name}: no implementation"))?;
        let end = decl
            .lines()
            .map(str::trim_start)
            .find_map(|l| {
                [
                    ("FUNCTION_BLOCK ", "END_FUNCTION_BLOCK"),
                    ("FUNCTION ", "END_FUNCTION"),
                    ("PROGRAM ", "END_PROGRAM"),
                ]
                .iter()
                .find(|(k, _)| l.starts_with(k))
                .map(|(_, e)| *e)
            })
            .ok_or(format!("{name}: no FUNCTION_BLOCK, FUNCTION or PROGRAM"))?;
        st.push_str(body.trim_end());
        st.push('\n');
        st.push_str(end);
        st.push('\n');
    }
    Ok((name, st))
}
