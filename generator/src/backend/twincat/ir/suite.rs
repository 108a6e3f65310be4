//! The TcUnit suite `FB_<p>Comp_Test` and `PRG_<p>Test`: fixed master
//! positions, and the offsets the runtime's f64 engine gives there after
//! the same number of cycles from the same initial state.

use super::super::decl::{Block, Bound, Declaration, Kind, Section, Type, Var, DINT, LREAL, LWORD};
use super::super::identifiers::st_literal;
use super::inputs::WithTerms;
use super::StIr;
use crate::lower::test_positions;
use crate::plan::{CompensationPlan, PlanInputs, TemperatureInput};
use gantrycomp_runtime as rt;
use serde::Serialize;

/// One test: positions, velocities, the expected offset of every slave.
#[derive(Serialize)]
pub(super) struct Vector {
    index: usize,
    q: [String; 3],
    v: [String; 3],
    expected: Vec<String>,
}

/// The time since power-on of every test, s (a time table's value
/// between its nodes).
pub(super) const TIME_ON_S: f64 = 1234.5;

/// The temperature of an input in every test, °C: 1.5 K above its initial
/// value, inside its range (else the initial value, which is).
pub(super) fn suite_temperature(t: &TemperatureInput) -> f64 {
    let c = t.initial_c + 1.5;
    if c <= t.max_c {
        c
    } else {
        t.initial_c
    }
}

/// The number of cycles a test runs: enough for the slew limit to reach
/// the largest offset, and two more.
pub(super) fn test_cycles(plan: &CompensationPlan) -> u32 {
    let max_abs = plan
        .slaves
        .iter()
        .flat_map(|s| test_positions(plan).into_iter().map(move |q| (s, q)))
        .map(|(s, q)| plan.offset_um(s, q).abs())
        .fold(0.0, f64::max)
        .min(plan.limits.max_offset_um);
    (max_abs / plan.limits.max_step_um).ceil() as u32 + 2
}

/// Eight tests spread over the test positions; the directions alternate so
/// that reverse tables are tested too.
pub(super) fn vectors(
    plan: &CompensationPlan,
    view: rt::PlanView<'_, f64>,
    cycles: u32,
) -> Vec<Vector> {
    let positions = test_positions(plan);
    let step = (positions.len() / 8).max(1);
    positions
        .iter()
        .step_by(step)
        .take(8)
        .enumerate()
        .map(|(index, q)| {
            let v: [f64; 3] = std::array::from_fn(|k| {
                if (index + k) % 2 == 1 {
                    -1000.0
                } else {
                    1000.0
                }
            });
            let mut inputs = PlanInputs::at(plan, *q);
            inputs.v_mm_min = v;
            inputs.t_on_s = TIME_ON_S;
            for (t, input) in inputs.temp_c.iter_mut().zip(&plan.temperatures) {
                *t = suite_temperature(input);
            }
            let mut e = rt::Engine::new(WithTerms { view, plan, inputs });
            let mut o = e.cycle(*q, v);
            for _ in 1..cycles {
                o = e.cycle(*q, v);
            }
            Vector {
                index,
                q: q.map(st_literal),
                v: v.map(st_literal),
                expected: o.offsets_um[..plan.slaves.len()]
                    .iter()
                    .map(|&v| st_literal(v))
                    .collect(),
            }
        })
        .collect()
}

/// The declaration of `FB_<p>Comp_Test`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let per_vector = |of: Type| of.array(Bound::Lit(0), Bound::Lit(ir.last_vector as i64));
    let comp = || Type::named(&ir.names.fb_comp);
    let vars = vec![
        Var::new("afbComp", per_vector(comp())),
        Var::new("anCycles", per_vector(DINT)).note(3, "cycles each test has run"),
        Var::new("fbNan", comp()),
        Var::new("fbInf", comp()),
        Var::new("nNanCycles", DINT),
        Var::new("nInfCycles", DINT),
        Var::new("fNan", LREAL),
        Var::new("fInf", LREAL),
        Var::new("pBits", Type::Pointer(Box::new(LWORD))),
    ];
    Declaration::new(
        &ir.names.fb_test,
        Kind::FunctionBlock {
            extends: Some("TcUnit.FB_TestSuite".into()),
        },
        vec![Block::new(Section::Local, vars)],
    )
}

/// The declaration of `PRG_<p>Test`.
pub(super) fn program(ir: &StIr) -> Declaration {
    Declaration::new(
        &ir.names.prg_test,
        Kind::Program,
        vec![Block::new(
            Section::Local,
            vec![Var::new("fbTest", Type::named(&ir.names.fb_test))],
        )],
    )
}
