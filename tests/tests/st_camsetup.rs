//! `FB_<p>CamSetup` (TwinCAT dialect, NC-cam variant) run cycle by cycle in
//! the ST interpreter against mock Tc2_MC2 / Tc2_MC2_Camming blocks written
//! in ST (`mocks/*.st`). The mocks follow the documented PLCopen / Beckhoff command
//! semantics (Infosys TF5050 pages `MC_CamTableSelect` (TwinCAT 3 signature),
//! `MC_CamIn`, `MC_CamOut`, `MC_ReadCamTableSlaveDynamics`, `MC_StartMode`):
//! a rising edge of `Execute` starts a command, `Busy` while it runs, then
//! `Done` (`InSync` for `MC_CamIn`) or `Error` + `ErrorID`; the outputs stay
//! while `Execute` stays TRUE and are reset when it is FALSE (shown for one
//! cycle if the command ends with `Execute` already FALSE); an edge while a
//! command runs starts nothing. A cam can only be read or coupled once its
//! table is loaded into the NC. The mocks count what happened on the slave
//! axes so that the test can check the expected sequence, which follows
//! from those semantics and the FB's documented interface (`bCouple` edge:
//! couple, or when coupled decouple and couple again; `bReset` after an
//! error), not from the generated code.

use gantrycomp::backend::twincat::Dialect;
use gantrycomp::plan::CompensationPlan;
use gantrycomp_st_interp::{Frame, Program, Val};
use gantrycomp_tests::{golden, st_files};
use std::collections::BTreeMap;

/// Cycles an NC command of the mocks runs (start cycle included).
const NC_CYCLES: i64 = 3;

/// The mocks (ST text): types, `AXIS_REF` and the Tc2_MC2 blocks; the
/// NC's shared state; the camming blocks (TF5050 signatures).
const MOCK_MC2: &str = include_str!("mocks/mc2.st");
const MOCK_NC: &str = include_str!("mocks/gvl.st");
const MOCK_CAMMING: &str = include_str!("mocks/camming.st");

/// The value at `path` (`a.b.c`) of a struct value.
fn at(v: &Val, path: &str) -> Val {
    path.split('.').fold(v.clone(), |v, name| match v {
        Val::Struct(m) => m
            .get(name)
            .cloned()
            .unwrap_or_else(|| panic!("no field {name}")),
        v => panic!("{name} of {v:?}"),
    })
}

fn int(v: &Val) -> i64 {
    match v {
        Val::Int(n) => *n,
        v => panic!("not an integer: {v:?}"),
    }
}

fn boolean(v: &Val) -> bool {
    match v {
        Val::Bool(b) => *b,
        v => panic!("not a BOOL: {v:?}"),
    }
}

fn real(v: &Val) -> f64 {
    match v {
        Val::Real(x) => *x,
        v => panic!("not an LREAL: {v:?}"),
    }
}

/// The generated FB with its mocks, one instance, and a trace of cycles.
struct Rig {
    p: Program,
    fb: String,
    f: Frame,
    /// Slave names (`axCam<name>`).
    slaves: Vec<String>,
    masters: Vec<String>,
    cycle: usize,
    trace: Vec<String>,
}

impl Rig {
    /// `None` when the plan has no NC cam (no `FB_<p>CamSetup`).
    fn new(plan: &CompensationPlan, prefix: &str) -> Option<Rig> {
        Rig::with_nc_cycles(plan, prefix, NC_CYCLES)
    }

    /// [`Rig::new`] with NC commands of `nc_cycles` cycles each.
    fn with_nc_cycles(plan: &CompensationPlan, prefix: &str, nc_cycles: i64) -> Option<Rig> {
        let files = st_files(plan, prefix, Dialect::TwinCat);
        let fb = format!("FB_{prefix}CamSetup");
        files.get(&fb)?;
        // Mocks first: the loader keeps the given order within a rank.
        let mut st: Vec<(String, String)> = vec![
            ("Mock_Tc2_MC2".into(), MOCK_MC2.into()),
            (
                "GVL_MockNc".into(),
                MOCK_NC.replace(
                    &format!("nCycles : INT := {NC_CYCLES};"),
                    &format!("nCycles : INT := {nc_cycles};"),
                ),
            ),
            ("Mock_Camming".into(), MOCK_CAMMING.into()),
        ];
        st.extend(
            files
                .iter()
                .filter(|(n, _)| !n.contains("Test") && *n != "MAIN")
                .map(|(n, t)| (n.clone(), t.clone())),
        );
        let p = Program::load_twincat(&st).unwrap();
        assert_eq!(
            p.global("GVL_MockNc", "nCycles").unwrap(),
            Val::Int(nc_cycles)
        );
        let f = p.instance(&fb).unwrap();
        let names = |pre: &str| -> Vec<String> {
            f.keys()
                .filter_map(|k| k.strip_prefix(pre).map(str::to_string))
                .collect()
        };
        let (slaves, masters) = (names("axCam"), names("axMaster"));
        assert!(!slaves.is_empty() && !masters.is_empty());
        let mut rig = Rig {
            p,
            fb,
            f,
            slaves,
            masters,
            cycle: 0,
            trace: Vec::new(),
        };
        // Masters at standstill at distinct set positions.
        for (k, m) in rig.masters.clone().iter().enumerate() {
            rig.set_axis(
                &format!("axMaster{m}"),
                "NcToPlc.SetPos",
                Val::Real(100.0 + 25.0 * k as f64),
            );
        }
        Some(rig)
    }

    fn var(&self, name: &str) -> Val {
        self.p.get(&self.f, name).unwrap().clone()
    }

    fn out(&self, name: &str) -> Val {
        self.var(name)
    }

    fn inst(&self, fb: &str, s: &str, field: &str) -> Val {
        at(&self.var(&format!("{fb}{s}")), field)
    }

    /// Element `id` of the mock NC's array `name`.
    fn nc(&self, name: &str, id: i64) -> i64 {
        match self.p.global("GVL_MockNc", name).unwrap() {
            Val::Arr(a) => int(&a[id as usize]),
            v => panic!("{name}: {v:?}"),
        }
    }

    /// The cam table id of slave `s`.
    fn table_id(&self, s: &str) -> i64 {
        int(&self.inst("fbCamIn", s, "CamTableID"))
    }

    fn axis(&self, s: &str, field: &str) -> Val {
        at(&self.var(&format!("axCam{s}")), field)
    }

    /// Set a (nested) field of an axis in the FB's in-out variables.
    fn set_axis(&mut self, var: &str, field: &str, v: Val) {
        fn put(val: &mut Val, path: &[&str], v: Val) {
            let Val::Struct(m) = val else {
                panic!("not a struct")
            };
            let slot = m.get_mut(path[0]).unwrap();
            if path.len() == 1 {
                *slot = v;
            } else {
                put(slot, &path[1..], v);
            }
        }
        let mut a = self.var(var);
        put(&mut a, &field.split('.').collect::<Vec<_>>(), v);
        self.p.set(&mut self.f, var, a).unwrap();
    }

    fn input(&mut self, name: &str, b: bool) {
        self.p.set(&mut self.f, name, Val::Bool(b)).unwrap();
    }

    /// One PLC cycle, traced.
    fn step(&mut self) {
        let fb = self.fb.clone();
        self.p.call(&fb, &mut self.f).unwrap();
        self.cycle += 1;
        let b = |v: Val| if boolean(&v) { '1' } else { '0' };
        let mut line = format!(
            "{:3} in C{}D{}R{} | state {:3} coupled {} busy {} err {} id {} cam {} |",
            self.cycle,
            b(self.var("bCouple")),
            b(self.var("bDecouple")),
            b(self.var("bReset")),
            int(&self.out("nState")),
            b(self.out("bCoupled")),
            b(self.out("bBusy")),
            b(self.out("bError")),
            int(&self.out("nErrorId")),
            int(&self.out("nCamErrorId")),
        );
        for s in &self.slaves {
            line += &format!(
                " {s}: sel {}{}{} rd {}{} in {}{}{} out {}{} nc {}",
                b(self.inst("fbSelect", s, "Execute")),
                b(self.inst("fbSelect", s, "Busy")),
                b(self.inst("fbSelect", s, "Done")),
                b(self.inst("fbRead", s, "Execute")),
                b(self.inst("fbRead", s, "Done")),
                b(self.inst("fbCamIn", s, "Execute")),
                b(self.inst("fbCamIn", s, "InSync")),
                b(self.inst("fbCamIn", s, "Error")),
                b(self.inst("fbCamOut", s, "Execute")),
                b(self.inst("fbCamOut", s, "Done")),
                b(self.axis(s, "bCoupled")),
            );
        }
        self.trace.push(line);
    }

    fn coupled(&self) -> bool {
        boolean(&self.out("bCoupled"))
    }

    fn error(&self) -> bool {
        boolean(&self.out("bError"))
    }

    /// Steps until `done` holds (at most 200 cycles); the cycles taken.
    fn run_until(&mut self, done: impl Fn(&Rig) -> bool) -> usize {
        let start = self.cycle;
        for _ in 0..200 {
            self.step();
            self.invariants();
            if done(self) {
                return self.cycle - start;
            }
        }
        panic!("no progress in 200 cycles:\n{}", self.tail());
    }

    fn tail(&self) -> String {
        let from = self.trace.len().saturating_sub(60);
        self.trace[from..].join("\n")
    }

    /// Counts of every mock block of every slave: (select, read, camin,
    /// camout) starts.
    fn starts(&self) -> BTreeMap<String, [i64; 4]> {
        self.slaves
            .iter()
            .map(|s| {
                let n = |fb: &str| int(&self.inst(fb, s, "nStarts"));
                (
                    s.clone(),
                    [n("fbSelect"), n("fbRead"), n("fbCamIn"), n("fbCamOut")],
                )
            })
            .collect()
    }

    fn all_starts(&self, want: [i64; 4]) {
        for (s, got) in self.starts() {
            assert_eq!(
                got,
                want,
                "{s}: starts (select, read, camin, camout)\n{}",
                self.tail()
            );
        }
    }

    /// What must hold after every cycle: the FB reports coupled only when
    /// every slave is coupled and in sync; no table is created under a
    /// coupled slave; no command edge is lost on a running command.
    fn invariants(&self) {
        for s in &self.slaves {
            assert_eq!(
                self.nc("aSelectWhileCoupled", self.table_id(s)),
                0,
                "{s}: cam table (re)selected while its slave is coupled\n{}",
                self.tail()
            );
            for fb in ["fbSelect", "fbRead", "fbCamIn", "fbCamOut"] {
                assert_eq!(
                    int(&self.inst(fb, s, "nEdgesWhileBusy")),
                    0,
                    "{fb}{s}: an Execute edge while the command ran (lost)\n{}",
                    self.tail()
                );
            }
            if self.coupled() {
                assert!(
                    boolean(&self.axis(s, "bCoupled"))
                        && boolean(&self.inst("fbCamIn", s, "InSync")),
                    "{s}: FB reports coupled, the slave is not in sync\n{}",
                    self.tail()
                );
            }
        }
    }

    /// The coupling of every slave is the documented bumpless one: master
    /// absolute, slave relative, slave offset minus the table value at the
    /// master set position read before coupling; selected before coupled.
    fn check_couplings(&self) {
        let setpos: Vec<f64> = self
            .masters
            .iter()
            .map(|m| real(&at(&self.var(&format!("axMaster{m}")), "NcToPlc.SetPos")))
            .collect();
        for s in &self.slaves {
            let id = int(&self.inst("fbCamIn", s, "CamTableID"));
            assert_eq!(int(&self.inst("fbSelect", s, "CamTableID")), id, "{s}");
            assert_eq!(int(&self.inst("fbRead", s, "CamTableID")), id, "{s}");
            assert_eq!(int(&self.axis(s, "nCamTableId")), id, "{s}");
            assert_eq!(
                int(&self.axis(s, "nStartMode")),
                3,
                "{s}: MASTERABS_SLAVEREL"
            );
            let master = real(&self.inst("fbRead", s, "fMaster"));
            assert!(setpos.contains(&master), "{s}: read at {master}");
            let table = 0.001 * master + 0.01 * id as f64;
            assert_eq!(
                real(&self.axis(s, "fSlaveOffset")),
                -table,
                "{s}: not bumpless"
            );
            assert!(
                self.nc("aSelectedAt", id) < int(&self.axis(s, "nCoupledAt")),
                "{s}: coupled before its table was selected\n{}",
                self.tail()
            );
        }
    }
}

/// Couple, hold, re-couple; returns (cycles to couple, cycles to re-couple).
fn couple_and_recouple(rig: &mut Rig) -> (usize, usize) {
    // Nothing happens without an edge.
    for _ in 0..3 {
        rig.step();
    }
    rig.all_starts([0, 0, 0, 0]);
    assert!(!rig.coupled() && !rig.error());

    // 1. One edge couples: select, read the start value, couple.
    rig.input("bCouple", true);
    let first = rig.run_until(|r| r.coupled() || r.error());
    assert!(!rig.error(), "error while coupling\n{}", rig.tail());
    rig.all_starts([1, 1, 1, 0]);
    rig.check_couplings();
    // A held input restarts nothing.
    for _ in 0..20 {
        rig.step();
        rig.invariants();
    }
    assert!(rig.coupled() && !boolean(&rig.out("bBusy")));
    rig.all_starts([1, 1, 1, 0]);

    // 2. A second edge decouples, selects again (plan change) and couples.
    rig.input("bCouple", false);
    rig.step();
    rig.step();
    assert!(rig.coupled(), "a falling bCouple must not decouple");
    rig.input("bCouple", true);
    rig.step();
    assert!(
        !rig.coupled(),
        "still reports coupled after the re-couple edge\n{}",
        rig.tail()
    );
    let second = 1 + rig.run_until(|r| r.coupled() || r.error());
    assert!(!rig.error(), "error while re-coupling\n{}", rig.tail());
    rig.all_starts([2, 2, 2, 1]);
    for s in &rig.slaves {
        assert_eq!(int(&rig.axis(s, "nCouplings")), 2, "{s}");
        assert_eq!(
            int(&rig.axis(s, "nCamInWhileCoupled")),
            0,
            "{s}: coupled again without decoupling\n{}",
            rig.tail()
        );
        let (out, sel) = (
            int(&rig.axis(s, "nDecoupledAt")),
            rig.nc("aSelectedAt", rig.table_id(s)),
        );
        assert!(
            out > 0 && out < sel,
            "{s}: tables selected before CamOut ended"
        );
    }
    rig.check_couplings();
    (first, second)
}

/// Couples (from a coupled state) with the NC refusing the coupling of
/// one slave (ErrorID 4711); checks the report; returns that slave.
fn fail_coupling(rig: &mut Rig) -> String {
    let bad = rig.slaves[1].clone();
    rig.set_axis(&format!("axCam{bad}"), "nFailCamInId", Val::Int(4711));
    rig.input("bCouple", false);
    rig.step();
    rig.input("bCouple", true);
    rig.run_until(|r| r.error() || r.coupled());
    assert!(
        rig.error() && !rig.coupled(),
        "no error reported\n{}",
        rig.tail()
    );
    assert_eq!(int(&rig.out("nErrorId")), 20, "E_SmallCompError.CamSetup");
    assert_eq!(int(&rig.out("nCamErrorId")), 4711, "\n{}", rig.tail());
    assert!(!boolean(&rig.out("bBusy")));
    for _ in 0..5 {
        rig.step();
        rig.invariants();
    }
    assert!(rig.error(), "the error must stay until acknowledged");

    bad
}

#[test]
fn golden_machine_cam_setup_couples_recouples_and_recovers() {
    let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
    assert_eq!(rig.slaves.len(), 3, "EXX1, EXX2, EYY as NC cams");
    let (first, second) = couple_and_recouple(&mut rig);
    // Select, read, couple: three commands of NC_CYCLES each plus one cycle
    // per hand-over; re-couple adds the CamOut.
    eprintln!("cycles to couple {first}, to re-couple {second}");
    assert!(first >= 3 * NC_CYCLES as usize && second >= 4 * NC_CYCLES as usize);

    let bad = fail_coupling(&mut rig);

    // 4. Recovery: the fault is gone, bReset acknowledges (the FB's
    // documented input), a new bCouple edge couples every slave again.
    rig.set_axis(&format!("axCam{bad}"), "nFailCamInId", Val::Int(0));
    rig.input("bCouple", false);
    rig.input("bReset", true);
    rig.step();
    rig.invariants();
    rig.input("bReset", false);
    assert!(
        !rig.error(),
        "bReset did not clear the error\n{}",
        rig.tail()
    );
    // The slaves that coupled before the fault are decoupled first: the FB
    // is busy until the NC reports every slave decoupled.
    let settle = rig.run_until(|r| !boolean(&r.out("bBusy")));
    eprintln!("cycles to decouple after bReset {settle}");
    for s in rig.slaves.clone() {
        assert!(
            !boolean(&rig.axis(&s, "bCoupled")),
            "{s}: still coupled in the NC after bReset\n{}",
            rig.tail()
        );
    }
    assert_eq!(int(&rig.out("nState")), 0, "{}", rig.tail());
    rig.input("bCouple", true);
    let third = rig.run_until(|r| r.coupled() || r.error());
    eprintln!("cycles to couple after the error {third}");
    assert!(!rig.error(), "error after recovery\n{}", rig.tail());
    for s in rig.slaves.clone() {
        assert_eq!(
            int(&rig.axis(&s, "nCamInWhileCoupled")),
            0,
            "{s}: coupled again without decoupling\n{}",
            rig.tail()
        );
    }
    rig.check_couplings();
}

#[test]
fn golden_machine_cam_setup_refuses_a_moving_master() {
    let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
    let m = rig.masters[0].clone();
    rig.set_axis(&format!("axMaster{m}"), "bMoving", Val::Bool(true));
    rig.input("bCouple", true);
    rig.step();
    assert!(rig.error(), "coupling with a moving master\n{}", rig.tail());
    assert_eq!(int(&rig.out("nErrorId")), 21, "CamMasterMoving");
    for _ in 0..10 {
        rig.step();
    }
    rig.all_starts([0, 0, 0, 0]);
}

#[test]
fn random_plans_cam_setup_couples_and_recouples() {
    let mut rigs = 0;
    for seed in 0..6 {
        let (_, _, plan) = gantrycomp_tests::random_plan(seed);
        let Some(mut rig) = Rig::new(&plan, "Rnd") else {
            continue;
        };
        couple_and_recouple(&mut rig);
        rigs += 1;
    }
    assert!(rigs >= 2, "only {rigs} random plans with NC cams");
}

/// The other recovery the FB documents: a bDecouple edge in the error
/// state decouples what is coupled, then a bCouple edge couples again.
#[test]
fn golden_machine_cam_setup_recovers_by_decoupling() {
    let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
    couple_and_recouple(&mut rig);
    let bad = fail_coupling(&mut rig);
    rig.set_axis(&format!("axCam{bad}"), "nFailCamInId", Val::Int(0));
    rig.input("bCouple", false);
    rig.input("bDecouple", true);
    // Decoupling ends in state 0; the error stays latched until the next
    // command (the bCouple edge clears it).
    let out = rig.run_until(|r| int(&r.out("nState")) == 0);
    eprintln!("cycles to decouple after the error {out}");
    for s in &rig.slaves {
        assert!(
            !boolean(&rig.axis(s, "bCoupled")),
            "{s} still coupled\n{}",
            rig.tail()
        );
    }
    rig.input("bDecouple", false);
    rig.step();
    rig.input("bCouple", true);
    rig.run_until(|r| r.coupled() || r.error());
    assert!(!rig.error(), "error after recovery\n{}", rig.tail());
    rig.check_couplings();
}

/// Steps `rig` until its state is `state` (at most 200 cycles).
fn run_to_state(rig: &mut Rig, state: i64) {
    rig.run_until(|r| int(&r.out("nState")) == state);
}

/// A bDecouple edge honoured in every state of a coupling: selecting,
/// reading the start values, coupling, and decoupling to re-couple. The FB
/// ends decoupled, with no slave coupled in the NC and no error, and
/// couples again on the next bCouple edge.
#[test]
fn golden_machine_cam_setup_decouples_in_every_state() {
    for (from_coupled, state) in [(false, 20), (false, 30), (false, 40), (true, 10)] {
        let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
        if from_coupled {
            rig.input("bCouple", true);
            rig.run_until(|r| r.coupled() || r.error());
            rig.input("bCouple", false);
            rig.step();
        }
        rig.input("bCouple", true);
        run_to_state(&mut rig, state);
        rig.input("bDecouple", true);
        rig.run_until(|r| int(&r.out("nState")) == 0);
        assert!(!rig.error(), "state {state}: error\n{}", rig.tail());
        for _ in 0..2 * NC_CYCLES {
            rig.step();
            rig.invariants();
        }
        assert_eq!(int(&rig.out("nState")), 0, "state {state}\n{}", rig.tail());
        for s in rig.slaves.clone() {
            assert!(
                !boolean(&rig.axis(&s, "bCoupled")),
                "state {state}: {s} still coupled\n{}",
                rig.tail()
            );
        }
        rig.input("bDecouple", false);
        rig.input("bCouple", false);
        rig.step();
        rig.input("bCouple", true);
        rig.run_until(|r| r.coupled() || r.error());
        assert!(
            rig.coupled(),
            "state {state}: no coupling after\n{}",
            rig.tail()
        );
        rig.check_couplings();
    }
}

/// A master that starts moving after the coupling began but before
/// MC_CamIn: refused with CamMasterMoving, no MC_CamIn started.
#[test]
fn golden_machine_cam_setup_rechecks_standstill_up_to_the_coupling() {
    for state in [20, 30] {
        let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
        rig.input("bCouple", true);
        run_to_state(&mut rig, state);
        let m = rig.masters[1].clone();
        rig.set_axis(&format!("axMaster{m}"), "bMoving", Val::Bool(true));
        rig.run_until(|r| r.error());
        assert_eq!(
            int(&rig.out("nErrorId")),
            21,
            "state {state}: CamMasterMoving"
        );
        for _ in 0..2 * NC_CYCLES {
            rig.step();
            rig.invariants();
        }
        assert_eq!(int(&rig.out("nState")), 0, "{}", rig.tail());
        for (s, got) in rig.starts() {
            assert_eq!(got[2], 0, "{s}: MC_CamIn started\n{}", rig.tail());
        }
    }
}

/// An MC_CamIn that the NC aborts (another command took the slave over)
/// ends the coupling in the error state instead of waiting for InSync.
#[test]
fn golden_machine_cam_setup_leaves_an_aborted_coupling() {
    let mut rig = Rig::new(&golden::case("small").plan, "Small").expect("NC-cam FB");
    rig.input("bCouple", true);
    run_to_state(&mut rig, 40);
    let s = rig.slaves[0].clone();
    // A newer coupling of the slave, as another MC_CamIn would make it.
    let n = int(&rig.axis(&s, "nCouplings"));
    rig.set_axis(&format!("axCam{s}"), "nCouplings", Val::Int(n + 1));
    rig.run_until(|r| r.error());
    assert_eq!(int(&rig.out("nErrorId")), 20, "CamSetup\n{}", rig.tail());
    assert_eq!(int(&rig.out("nState")), 999);
    assert!(!rig.coupled());
}

/// An NC command that never ends: the FB leaves the coupling after
/// nCamTimeoutCycles with CamTimeout, and bReset then decouples.
#[test]
fn golden_machine_cam_setup_times_out() {
    let plan = &golden::case("small").plan;
    let mut rig = Rig::with_nc_cycles(plan, "Small", 30_000).expect("NC-cam FB");
    let timeout = int(&rig.p.global("GVL_SmallParam", "nCamTimeoutCycles").unwrap());
    // Derived independently: 10 s over the plan's cycle time.
    assert_eq!(timeout, (10.0 / plan.cycle_time_s).ceil() as i64);
    rig.input("bCouple", true);
    let mut cycles = 0;
    while !rig.error() {
        rig.step();
        cycles += 1;
        assert!(cycles <= timeout + 2, "no timeout\n{}", rig.tail());
    }
    assert!(
        cycles > timeout,
        "timed out after {cycles} of {timeout} cycles"
    );
    assert_eq!(int(&rig.out("nErrorId")), 22, "CamTimeout");
    assert_eq!(int(&rig.out("nState")), 999);
}
