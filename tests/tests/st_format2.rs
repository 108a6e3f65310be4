//! The terms of plan format 2 in the generated Structured Text of both
//! dialects, executed by the interpreter of `gantrycomp_st_interp`, cycle by
//! cycle: periodic tables (the position modulo the lead), 2-D tables,
//! tables over the time since power-on, velocity and temperature inputs,
//! on plans made here from the IR (the golden and random plans with such
//! terms added by hand).
//!
//! The expected offsets are the runtime's engine (supervision, directions,
//! fault hold) over the runtime's offsets of the plan's position terms plus
//! the reference [`CompensationPlan::term_um_at`] of each term of format 2,
//! in plan order, at the temperatures this test holds itself (a reading
//! that is not finite or outside its input's range keeps the last valid
//! one). The block computes the same operations in the same order, so
//! every nonzero offset must be equal bit for bit; a zero may differ in its
//! sign only (the generic `PlanView` multiplies by exact zeros the block
//! leaves out).

use gantrycomp::backend::twincat::Dialect;
use gantrycomp::plan::{CompensationPlan, Input, PlanInputs, Source, Term};
use gantrycomp_runtime::{self as rt, Engine, Offsets, PlanView, Status};
use gantrycomp_st_interp::{Frame, Program, Val};
use gantrycomp_tests::{builtin, golden, with_format2};
use proptest::prelude::*;
use std::cell::Cell;
use std::rc::Rc;

const DIALECTS: [Dialect; 2] = [Dialect::TwinCat, Dialect::Iec];

/// The status bit of a held temperature reading.
const TEMPERATURE_HELD: u16 = 0x0080;

/// Whether the runtime's layout leaves `t` out (the definition of format 2:
/// a periodic, 2-D or time table, or an input).
fn is_format2(t: &Term) -> bool {
    t.input.is_some()
        || matches!(
            t.source,
            Source::Periodic { .. } | Source::Table2d { .. } | Source::TimeTable { .. }
        )
}

fn stroke(p: &CompensationPlan, a: usize) -> f64 {
    p.masters[a].stroke_mm
}

/// The plan's position terms only: what the runtime's layout holds.
fn position_part(plan: &CompensationPlan) -> CompensationPlan {
    let mut p = plan.clone();
    for s in &mut p.slaves {
        s.terms.retain(|t| !is_format2(t));
    }
    p.temperatures.clear();
    p.periodic_tables.clear();
    p.tables_2d.clear();
    p.time_tables.clear();
    p
}

/// The expected block: the runtime's offsets of the position terms plus
/// the reference's terms of format 2 at the inputs of this cycle.
struct Model<'a> {
    view: PlanView<'a, f64>,
    plan: &'a CompensationPlan,
    inputs: Rc<Cell<PlanInputs>>,
}

impl Offsets<f64> for Model<'_> {
    fn slaves(&self) -> usize {
        self.view.slaves()
    }
    fn master_of(&self, s: usize) -> Option<usize> {
        self.view.master_of(s)
    }
    fn limits(&self) -> rt::Limits<f64> {
        self.view.limits()
    }
    fn direction_dependent(&self) -> bool {
        self.view.direction_dependent()
    }
    fn raw_offsets(
        &self,
        q: [f64; 3],
        reverse: [bool; 3],
        scratch: &mut [f64; rt::plan::SCRATCH_SLOTS],
    ) -> ([f64; rt::plan::MAX_SLAVES], bool) {
        let (mut raw, mut outside) = self.view.raw_offsets(q, reverse, scratch);
        let mut inputs = self.inputs.get();
        inputs.q_mm = q;
        inputs.reverse = reverse;
        for (r, s) in raw.iter_mut().zip(&self.plan.slaves) {
            for t in s.terms.iter().filter(|t| is_format2(t)) {
                *r += match t.source {
                    // The runtime's value of the position table (the
                    // block's), times the term's factors in the
                    // reference's order.
                    Source::Table { table } => {
                        let lever = t.lever.as_ref().map_or(1.0, |l| {
                            1e-3 * (l.offset_mm + l.axis.map_or(0.0, |a| q[a.index()]))
                        });
                        let input = match &t.input {
                            Some(Input::Velocity { axis }) => 1e-3 * inputs.v_mm_min[axis.index()],
                            Some(Input::Temperature {
                                sensor,
                                reference_c,
                            }) => inputs.temp_c[*sensor] - reference_c,
                            Some(Input::Direction { axis }) => gantrycomp::plan::direction_input(
                                inputs.v_mm_min[axis.index()],
                                self.plan.limits.direction_hysteresis_mm_min,
                            ),
                            None => 1.0,
                        };
                        // The runtime's own read of the table (the cycle's
                        // scratch is its working memory, not a result).
                        let m = self.view.def().tables[table].master as usize;
                        let v = self.view.table_value(table, q[m], reverse[m]).0;
                        t.gain * v * lever * input
                    }
                    _ => self.plan.term_um_at(t, &inputs),
                };
            }
        }
        // A master outside a 2-D table is outside its tables.
        for t in &self.plan.tables_2d {
            for k in 0..2 {
                let u = (q[t.masters[k].index()] - t.start_mm[k]) / t.spacing_mm[k];
                outside |= u < 0.0 || u > (t.len[k] - 1) as f64;
            }
        }
        (raw, outside)
    }
}

fn st_program(plan: &CompensationPlan, prefix: &str, dialect: Dialect) -> Program {
    let st: Vec<(String, String)> = gantrycomp_tests::st_files(plan, prefix, dialect)
        .into_iter()
        .filter(|(n, _)| !n.contains("Test") && !n.contains("CamSetup") && n != "MAIN")
        .collect();
    match dialect {
        Dialect::TwinCat => Program::load_twincat(&st),
        Dialect::Iec => Program::load_iec(&st),
    }
    .unwrap_or_else(|e| panic!("{dialect:?}: {e}"))
}

/// One cycle's inputs.
#[derive(Debug, Clone)]
struct Step {
    q: [f64; 3],
    v: [f64; 3],
    temp_c: [f64; 2],
    t_on_s: f64,
    ack: bool,
}

fn position(stroke: f64, lead: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => 0.0..=stroke,
        1 => Just(0.0),
        1 => Just(stroke),
        2 => (-0.05 * stroke)..(1.05 * stroke),
        // Whole leads from the origin, below and above it: phase 0 and −0.
        1 => (-40i32..400).prop_map(move |k| -2.5 + lead * f64::from(k)),
        // Far outside: the exact reduction by 2^30 and the integer phases.
        1 => prop_oneof![Just(1.0e12), Just(-3.3e11), Just(1.0e17), Just(-2.0e16)],
    ]
}

fn temperature(lo: f64, hi: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        8 => lo..=hi,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => (hi + 1e-9)..(hi + 50.0),
        1 => (lo - 50.0)..(lo - 1e-9),
        1 => Just(lo),
        1 => Just(hi),
    ]
}

fn steps(strokes: [f64; 3]) -> impl Strategy<Value = Vec<Step>> {
    let q = (
        position(strokes[0], 5.0),
        position(strokes[1], 3.3),
        position(strokes[2], 1.0),
    )
        .prop_map(|(a, b, c)| [a, b, c]);
    let v = proptest::array::uniform3(-6000.0f64..6000.0);
    let t_on = prop_oneof![
        8 => 0.0f64..800.0,
        1 => Just(0.0),
        1 => Just(600.0),
        1 => -100.0f64..0.0,
        1 => Just(f64::NAN),
    ];
    let step = (
        q,
        v,
        temperature(5.0, 45.0),
        temperature(0.0, 60.0),
        t_on,
        proptest::bool::weighted(0.1),
    )
        .prop_map(|(q, v, a, b, t_on_s, ack)| Step {
            q,
            v,
            temp_c: [a, b],
            t_on_s,
            ack,
        });
    proptest::collection::vec(step, 1..50)
}

fn real(v: &Val) -> f64 {
    match v {
        Val::Real(x) => *x,
        other => panic!("not an LREAL: {other:?}"),
    }
}

/// Run `seq` on the block `fb` of `p` and on the model of `plan`.
fn compare(
    p: &mut Program,
    fb: &str,
    plan: &CompensationPlan,
    seq: &[Step],
) -> Result<(), TestCaseError> {
    let position = position_part(plan);
    let rp = gantrycomp::lower::RuntimePlan::from_plan(&position).unwrap();
    let inputs = Rc::new(Cell::new(PlanInputs::at(plan, [0.0; 3])));
    let mut engine = Engine::new(Model {
        view: rp.view().unwrap(),
        plan,
        inputs: inputs.clone(),
    });
    let mut f: Frame = p.instance(fb).unwrap();
    let mut held: Vec<f64> = plan.temperatures.iter().map(|t| t.initial_c).collect();
    let mut latched = 0i64;
    for (k, s) in seq.iter().enumerate() {
        // The reading of each input, held when invalid.
        let mut temp_bit = 0u16;
        for (i, t) in plan.temperatures.iter().enumerate() {
            let r = s.temp_c[i];
            if r.is_finite() && r >= t.min_c && r <= t.max_c {
                held[i] = r;
            } else {
                temp_bit = TEMPERATURE_HELD;
            }
        }
        let mut inp = inputs.get();
        inp.v_mm_min = s.v;
        inp.t_on_s = s.t_on_s;
        for (i, h) in held.iter().enumerate() {
            inp.temp_c[i] = *h;
        }
        inputs.set(inp);
        if s.ack {
            engine.acknowledge();
            latched = 0;
        }
        // A non-finite time since power-on is a non-finite input: the
        // engine sees it as one in the position.
        let mut q = s.q;
        if !s.t_on_s.is_finite() && !plan.time_tables.is_empty() {
            q[0] = f64::NAN;
        }
        let o = engine.cycle(q, s.v);
        if o.error.is_some() {
            latched = match o.error {
                Some(rt::RuntimeError::NonFiniteInput) => 1,
                _ => 2,
            };
        }
        for (n, x) in ["fQx", "fQy", "fQz"].iter().zip(s.q) {
            p.set(&mut f, n, Val::Real(x)).unwrap();
        }
        for (n, x) in ["fVx", "fVy", "fVz"].iter().zip(s.v) {
            p.set(&mut f, n, Val::Real(x)).unwrap();
        }
        for i in 0..plan.temperatures.len() {
            p.set_element(&mut f, "aTemp_C", i as i64, Val::Real(s.temp_c[i]))
                .unwrap();
        }
        if !plan.time_tables.is_empty() {
            p.set(&mut f, "fTimeOn_s", Val::Real(s.t_on_s)).unwrap();
        }
        p.set(&mut f, "bAcknowledge", Val::Bool(s.ack)).unwrap();
        p.call(fb, &mut f)
            .map_err(|e| TestCaseError::fail(format!("cycle {k}: {e}")))?;
        let Val::Arr(out) = p.get(&f, "aOffset_um").unwrap() else {
            panic!()
        };
        for (slave, (st, want)) in out.iter().map(real).zip(o.offsets_um).enumerate() {
            if want != 0.0 {
                prop_assert_eq!(
                    st.to_bits(),
                    want.to_bits(),
                    "cycle {} slave {} at {:?}: ST {} model {}",
                    k,
                    slave,
                    s,
                    st,
                    want
                );
            } else {
                prop_assert!(st == 0.0, "cycle {} slave {}: ST {} model 0", k, slave, st);
            }
        }
        let mask = Status::FAULT
            | Status::CLAMPED
            | Status::SLEW_LIMITED
            | Status::OUT_OF_RANGE
            | Status::FAULT_LATCHED
            | Status::reverse(0)
            | Status::reverse(1)
            | Status::reverse(2);
        let Val::Int(status) = p.get(&f, "nStatus").unwrap() else {
            panic!()
        };
        prop_assert_eq!(
            *status as u16,
            (o.status.0 & mask) | temp_bit,
            "cycle {}: status at {:?}",
            k,
            s
        );
        let Val::Int(code) = p.get(&f, "nErrorId").unwrap() else {
            panic!()
        };
        prop_assert_eq!(*code, latched, "cycle {}: error code", k);
        let Val::Struct(st) = p.get(&f, "stStatus").unwrap() else {
            panic!()
        };
        prop_assert_eq!(
            st.get("bTemperatureHeld"),
            Some(&Val::Bool(temp_bit != 0)),
            "cycle {}",
            k
        );
    }
    Ok(())
}

thread_local! {
    static PROGS: std::cell::RefCell<Vec<(String, Dialect, CompensationPlan, Program)>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

fn with_case<T>(
    case: &str,
    dialect: Dialect,
    f: impl FnOnce(&mut Program, &CompensationPlan) -> T,
) -> T {
    PROGS.with(|cell| {
        let mut progs = cell.borrow_mut();
        let at = match progs
            .iter()
            .position(|(c, d, _, _)| c == case && *d == dialect)
        {
            Some(i) => i,
            None => {
                let (base, prefix) = match case {
                    "builtin" => (&builtin().plan, "Gantry"),
                    "small" => (&golden::case("small").plan, "Small"),
                    _ => (&golden::case("wide").plan, "Wide"),
                };
                let mut plan = with_format2(base);
                // A slew limit that does not bind: every cycle's raw
                // offset shows (a slew-limited output hides its rounding).
                plan.limits.max_step_um = 2.0 * plan.limits.max_offset_um;
                let p = st_program(&plan, prefix, dialect);
                progs.push((case.to_string(), dialect, plan, p));
                progs.len() - 1
            }
        };
        let (_, _, plan, p) = &mut progs[at];
        f(p, plan)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(80))]
    /// The built-in machine and the golden ones (non-equidistant grid,
    /// cubic and quintic tables, direction tables) with terms of format 2.
    #[test]
    fn format2_terms_in_st_equal_runtime_plus_reference(
        b in steps([2000.0, 1000.0, 30.0]),
        s in steps([100.0, 50.0, 10.0]),
        w in steps([4000.0, 2500.0, 800.0]),
    ) {
        for dialect in DIALECTS {
            with_case("builtin", dialect, |p, plan| compare(p, "FB_GantryComp", plan, &b))?;
            with_case("small", dialect, |p, plan| compare(p, "FB_SmallComp", plan, &s))?;
            with_case("wide", dialect, |p, plan| compare(p, "FB_WideComp", plan, &w))?;
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn random_plans_with_format2_terms_in_st_equal_runtime_plus_reference(
        seed in 0u64..1_000_000,
        seq_seed in any::<u64>(),
    ) {
        let (_, _, base) = gantrycomp_tests::random_plan(seed);
        let plan = with_format2(&base);
        let strokes = [stroke(&plan, 0), stroke(&plan, 1), stroke(&plan, 2)];
        let mut runner = proptest::test_runner::TestRunner::new_with_rng(
            ProptestConfig::default(),
            proptest::test_runner::TestRng::from_seed(
                proptest::test_runner::RngAlgorithm::ChaCha,
                &seq_seed.to_le_bytes().repeat(4),
            ),
        );
        use proptest::strategy::ValueTree;
        let seq = steps(strokes).new_tree(&mut runner).unwrap().current();
        for dialect in DIALECTS {
            let mut p = st_program(&plan, "Rnd", dialect);
            compare(&mut p, "FB_RndComp", &plan, &seq)?;
        }
    }
}

/// The periodic table against its own definition, independently of the
/// reference code: at whole leads from the origin the value is the first
/// node's, half a segment on it is the cubic's midpoint
/// `(p0 + p1)/2 + h·(d0 − d1)/8`, in both dialects, far from the origin too.
#[test]
fn the_periodic_table_repeats_every_lead() {
    let plan = with_format2(&golden::case("small").plan);
    let mut only = plan.clone();
    // X1 with the periodic term alone, and no limits that bind.
    let periodic = plan.slaves[0]
        .terms
        .iter()
        .find(|t| matches!(t.source, Source::Periodic { .. }))
        .cloned()
        .unwrap();
    for s in &mut only.slaves {
        s.terms.clear();
    }
    only.slaves[0].terms.push(periodic);
    only.limits.max_step_um = 1e6;
    only.limits.max_offset_um = 1e6;
    let pt = &plan.periodic_tables[0];
    let n = pt.values.len();
    let h = pt.lead_mm / n as f64;
    for dialect in DIALECTS {
        let mut p = st_program(&only, "Per", dialect);
        let mut f = p.instance("FB_PerComp").unwrap();
        let mut at = |q: f64| -> f64 {
            p.set(&mut f, "fQx", Val::Real(q)).unwrap();
            p.call("FB_PerComp", &mut f).unwrap();
            let Val::Arr(o) = p.get(&f, "aOffset_um").unwrap() else {
                panic!()
            };
            real(&o[0])
        };
        for k in [-3i32, 0, 1, 7, 1000, 123_456] {
            let q0 = pt.origin_mm + pt.lead_mm * f64::from(k);
            assert!((at(q0) - pt.values[0]).abs() < 1e-9, "{dialect:?} k {k}");
            for i in [0, 3, n - 1] {
                let (p0, p1) = (pt.values[i], pt.values[(i + 1) % n]);
                let (d0, d1) = (pt.slopes[i], pt.slopes[(i + 1) % n]);
                let mid = 0.5 * (p0 + p1) + h * (d0 - d1) / 8.0;
                let q = q0 + h * (i as f64 + 0.5);
                assert!(
                    (at(q) - mid).abs() < 1e-9,
                    "{dialect:?} k {k} i {i}: {} vs {mid}",
                    at(q)
                );
            }
        }
    }
}

/// An invalid temperature never reaches arithmetic (TwinCAT with the trap
/// modelled) and the term keeps the last valid reading's value.
#[test]
fn an_invalid_temperature_holds_the_last_valid_one() {
    let base = golden::case("small").plan.clone();
    let mut plan = with_format2(&base);
    plan.limits.max_step_um = 1e6;
    let mut p = st_program(&plan, "Small", Dialect::TwinCat);
    let mut f = p.instance("FB_SmallComp").unwrap();
    let run = |p: &mut Program, f: &mut Frame, t0: f64| -> (f64, i64) {
        p.set(f, "fQx", Val::Real(40.0)).unwrap();
        p.set(f, "fQy", Val::Real(20.0)).unwrap();
        p.set(f, "fQz", Val::Real(5.0)).unwrap();
        p.set_element(f, "aTemp_C", 0, Val::Real(t0)).unwrap();
        p.set_element(f, "aTemp_C", 1, Val::Real(22.5)).unwrap();
        p.set(f, "fTimeOn_s", Val::Real(100.0)).unwrap();
        p.call("FB_SmallComp", f).unwrap();
        let Val::Arr(o) = p.get(f, "aOffset_um").unwrap() else {
            panic!()
        };
        let Val::Int(s) = p.get(f, "nStatus").unwrap() else {
            panic!()
        };
        (real(&o[0]), *s)
    };
    let (at_30, s) = run(&mut p, &mut f, 30.0);
    assert_eq!(s & i64::from(TEMPERATURE_HELD), 0);
    let (at_31, _) = run(&mut p, &mut f, 31.0);
    // 11.5 µm/m/K over the lever (40 − 100) mm, sign −1: +0.69 µm per K.
    assert!(
        (at_31 - at_30 - 11.5 * 0.06).abs() < 1e-9,
        "{at_30} {at_31}"
    );
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 45.5, 4.0] {
        let (o, s) = run(&mut p, &mut f, bad);
        assert_eq!(o, at_31, "reading {bad}");
        assert_ne!(s & i64::from(TEMPERATURE_HELD), 0, "reading {bad}");
        assert_eq!(s & i64::from(Status::FAULT), 0, "reading {bad}");
    }
}

/// Every PLC file of a plan with terms of format 2 (both dialects, with and
/// without NC cams): the block's interface and the table constants are in
/// the PLCopen export too. With `GANTRYCOMP_ST_DUMP=<dir>` the files are
/// written there for the syntax checks of `tests/st/check.py` and xmllint.
#[test]
fn format2_plc_files_declare_the_new_inputs_everywhere() {
    use gantrycomp::backend::templates::Templates;
    use gantrycomp::backend::twincat::{self, StOptions};
    use gantrycomp::core::machine::StDialect;
    let plan = with_format2(&builtin().plan);
    let templates = Templates::builtin().unwrap();
    for nc_cam in [None, Some(1)] {
        let opts = StOptions {
            prefix: "Gantry".into(),
            max_skew_um: 100.0,
            nc_cam_first_table_id: nc_cam,
            st_dialect: StDialect::Both,
        };
        let files = twincat::generate(&plan, &opts, &templates).unwrap();
        let text = |name: &str| -> &str {
            &files
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("no {name}"))
                .1
        };
        let xml = text("plcopen/project.xml");
        for needle in [
            "name=\"aTemp_C\"",
            "name=\"fTimeOn_s\"",
            "_nLastPITCH_X1\"",
            "_nLastSAG_0\"",
            "_aWARMUP_Y\"",
            "_nStatusTemperatureHeld\"",
            "name=\"bTemperatureHeld\"",
        ] {
            assert!(xml.contains(needle), "PLCopen: no {needle}");
        }
        let main = text("TwinCAT/POUs/MAIN.TcPOU");
        assert!(main.contains("aTemp_C := aTemp_C") && main.contains("fTimeOn_s := fTimeOn_s"));
        if let Some(dir) = std::env::var_os("GANTRYCOMP_ST_DUMP") {
            let root =
                std::path::Path::new(&dir).join(if nc_cam.is_some() { "nc" } else { "plain" });
            for (name, t) in &files {
                let path = root.join(name);
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(path, t).unwrap();
            }
        }
    }
}

/// Each table of format 2 as the block evaluates it (its locals `fPer<i>`,
/// `fSurf<i>`, `fTime<i>`) against the reference interpolation of the IR,
/// bit for bit and zero signs included: at whole leads on both sides of the
/// origin (a first value of −0, as a pitch of phase 0 has), between nodes,
/// outside the 2-D grid, far away, before, inside and after the time table.
#[test]
fn format2_table_values_equal_the_reference_bit_for_bit() {
    let mut plan = with_format2(&golden::case("small").plan);
    plan.periodic_tables[0].values[0] = -0.0;
    plan.periodic_tables[1].values[0] = -0.0;
    let get = |p: &Program, f: &Frame, n: &str| real(p.get(f, n).unwrap());
    let lead = plan.periodic_tables[0].lead_mm;
    let origin = plan.periodic_tables[0].origin_mm;
    let mut qs: Vec<f64> = (-12..12).map(|k| origin + lead * f64::from(k)).collect();
    qs.extend((-12..12).map(|k| 3.3 * f64::from(k)));
    qs.extend([
        0.0, -0.0, 0.3, 17.77, 49.99, 50.0, 100.0, 123.456, -11.0, 1.0e12, -3.3e11, 1.0e17,
    ]);
    let mut n = 0;
    for dialect in DIALECTS {
        let mut p = st_program(&plan, "Small", dialect);
        let mut f = p.instance("FB_SmallComp").unwrap();
        for (k, &x) in qs.iter().enumerate() {
            let y = qs[(k * 7 + 3) % qs.len()];
            let t_on = [-5.0, 0.0, 59.9, 60.0, 333.3, 600.0, 1e6][k % 7];
            for (name, v) in [("fQx", x), ("fQy", y), ("fQz", 1.0), ("fTimeOn_s", t_on)] {
                p.set(&mut f, name, Val::Real(v)).unwrap();
            }
            p.call("FB_SmallComp", &mut f).unwrap();
            let want = [
                ("fPer0", plan.periodic_tables[0].interpolate(x)),
                ("fPer1", plan.periodic_tables[1].interpolate(y)),
                ("fSurf0", plan.tables_2d[0].interpolate(x, y)),
                ("fTime0", plan.time_tables[0].interpolate(t_on)),
            ];
            for (name, w) in want {
                let got = get(&p, &f, name);
                assert_eq!(
                    got.to_bits(),
                    w.to_bits(),
                    "{dialect:?} {name} at x {x} y {y} t {t_on}: ST {got} reference {w}"
                );
                n += 1;
            }
        }
    }
    assert!(n > 400, "{n} values");
}

/// One test of the generated TcUnit suite, read back from its text: the
/// cycles it runs, the temperatures and the call it makes each cycle, and
/// the offsets it expects afterwards.
struct SuiteTest {
    cycles: usize,
    temps: Vec<(i64, f64)>,
    args: Vec<(String, f64)>,
    expected: Vec<(i64, f64, f64)>,
}

/// The number after `key` in `line` (up to `,`, `)`, `]`, `;` or a space).
fn number_after(line: &str, key: &str) -> Option<f64> {
    let rest = &line[line.find(key)? + key.len()..];
    let end = rest.find([',', ')', ']', ';', ' ']).unwrap_or(rest.len());
    rest[..end].trim().parse().ok()
}

fn suite_tests(suite: &str) -> Vec<SuiteTest> {
    suite
        .split("TEST('vector_")
        .skip(1)
        .map(|block| {
            let block = &block[..block.find("TEST_FINISHED").unwrap()];
            let mut t = SuiteTest {
                cycles: 0,
                temps: Vec::new(),
                args: Vec::new(),
                expected: Vec::new(),
            };
            for line in block.lines().map(str::trim) {
                if line.starts_with("IF anCycles[") {
                    t.cycles = number_after(line, "] < ").unwrap() as usize;
                } else if let Some(i) = line.find(".aTemp_C[") {
                    let k = number_after(&line[i..], "aTemp_C[").unwrap();
                    t.temps.push((k as i64, number_after(line, ":= ").unwrap()));
                } else if line.starts_with("afbComp[") && line.contains("(fQx") {
                    let inner = &line[line.find('(').unwrap() + 1..line.rfind(')').unwrap()];
                    for a in inner.split(", ") {
                        let (n, v) = a.split_once(" := ").unwrap();
                        t.args.push((n.to_string(), v.parse().unwrap()));
                    }
                } else if line.starts_with("AssertEquals_LREAL(") {
                    let slave = number_after(line, "aOffset_um[").unwrap() as i64;
                    t.expected.push((
                        slave,
                        number_after(line, "Expected := ").unwrap(),
                        number_after(line, "Delta := ").unwrap(),
                    ));
                }
            }
            t
        })
        .collect()
}

/// The generated TcUnit suite passes against the generated block: every
/// test, run in the interpreter as the suite runs it (its temperatures,
/// its call, its number of cycles), gives the offsets the suite expects
/// within its delta. The suite's expected values come from the runtime's
/// engine over what the block computes; on plans with every kind of format
/// 2 term, a position table times an input among them.
#[test]
fn the_tcunit_suite_of_format2_terms_holds_against_its_block() {
    for (base, prefix) in [
        (&builtin().plan, "Gantry"),
        (&golden::case("small").plan, "Small"),
        (&golden::case("wide").plan, "Wide"),
    ] {
        let plan = with_format2(base);
        let files = gantrycomp_tests::st_files(&plan, prefix, Dialect::TwinCat);
        let tests = suite_tests(&files[&format!("FB_{prefix}Comp_Test")]);
        assert!(tests.len() >= 4, "{prefix}: {} tests read", tests.len());
        let mut p = st_program(&plan, prefix, Dialect::TwinCat);
        let fb = format!("FB_{prefix}Comp");
        for (k, t) in tests.iter().enumerate() {
            assert!(t.cycles > 0 && !t.expected.is_empty(), "{prefix} test {k}");
            let mut f: Frame = p.instance(&fb).unwrap();
            for _ in 0..t.cycles {
                for &(i, v) in &t.temps {
                    p.set_element(&mut f, "aTemp_C", i, Val::Real(v)).unwrap();
                }
                for (n, v) in &t.args {
                    p.set(&mut f, n, Val::Real(*v)).unwrap();
                }
                p.call(&fb, &mut f).unwrap();
            }
            let Val::Arr(out) = p.get(&f, "aOffset_um").unwrap() else {
                panic!()
            };
            for &(s, want, delta) in &t.expected {
                let got = real(&out[s as usize]);
                assert!(
                    (got - want).abs() <= delta,
                    "{prefix} test {k} slave {s}: block {got}, suite expects {want}"
                );
            }
        }
    }
}
