//! `MAIN`, the wiring to the NC axes: virtual masters, each drive geared to
//! the sum of its masters, the compensation axes fed from `FB_<p>Comp`.

use super::super::decl::{Block, Declaration, Kind, Section, Type, Var, BOOL, DINT, LREAL};
use super::comp::per_slave;
use super::StIr;

/// The declaration of `MAIN`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let n = &ir.names;
    let axis = || Type::named("AXIS_REF");
    let mut v = vec![Var::new("bStart", BOOL).note(
        10,
        "TRUE: power, couple and compensate; FALSE: offsets ramp to 0",
    )];
    if ir.nc_cam {
        v.push(Var::new("bUseNcCam", BOOL).note(
            7,
            "rising edge with the masters at standstill: couple the NC cams (again); \
             falling edge: decouple",
        ));
    }
    for a in &ir.dir_axes {
        v.push(Var::new(format!("axVirtual{}", a.name), axis()).note(
            3,
            format!("virtual NC axis {} with the ideal positions", a.name),
        ));
    }
    for s in &ir.slaves {
        let sn = &s.name;
        v.push(Var::new(format!("axDrive{sn}"), axis()).note(3, format!("drive {sn}")));
        v.push(
            Var::new(format!("axComp{sn}"), axis())
                .note(4, format!("virtual axis of the compensation of {sn}")),
        );
        if s.cam.is_some() {
            v.push(Var::new(format!("axCam{sn}"), axis()).note(
                5,
                format!("virtual axis, NC cam slave of axVirtual{}", s.master),
            ));
        }
    }
    v.push(Var::new("axNone", axis()).note(
        6,
        "not linked (axis id 0): the unused masters of MC_GearInMultiMaster",
    ));
    let power = || Type::named("MC_Power");
    for a in &ir.dir_axes {
        v.push(Var::new(format!("fbPowerVirtual{}", a.name), power()));
    }
    for s in &ir.slaves {
        let sn = &s.name;
        v.push(Var::new(format!("fbPowerDrive{sn}"), power()));
        v.push(Var::new(format!("fbPowerComp{sn}"), power()));
        if s.cam.is_some() {
            v.push(Var::new(format!("fbPowerCam{sn}"), power()));
        }
        v.push(Var::new(
            format!("fbExtEnable{sn}"),
            Type::named("MC_ExtSetPointGenEnable"),
        ));
        v.push(Var::new(
            format!("fbGear{sn}"),
            Type::named("MC_GearInMultiMaster"),
        ));
    }
    v.push(Var::new("fbComp", Type::named(&n.fb_comp)));
    if ir.nc_cam {
        v.push(Var::new("fbCamSetup", Type::named(&n.fb_cam)));
    }
    v.push(Var::new("fbSupervision", Type::named(&n.fb_sup)));
    v.extend(["bPowered", "bExtEnabled", "bGeared"].map(|b| Var::new(b, BOOL)));
    v.extend(
        [
            "fQx",
            "fQy",
            "fQz",
            "fVx",
            "fVy",
            "fVz",
            "fSetPos_mm",
            "fSetVelo_mm_s",
        ]
        .map(|f| Var::new(f, LREAL)),
    );
    if !ir.f2.temperatures.is_empty() {
        v.push(
            Var::new("aTemp_C", ir.f2.per_temperature(&n.gvl_param)).note(
                2,
                format!(
                    "temperatures, degC, written by the application from its sensors; until \
                     a valid reading {} uses each input's initial value",
                    n.fb_comp
                ),
            ),
        );
    }
    if ir.time_on {
        v.push(Var::new("fCycles", LREAL).note(
            9,
            "cycles since the PLC started (counted exactly in LREAL up to 2^53)",
        ));
        v.push(Var::new("fTimeOn_s", LREAL).note(7, "time since power-on, s"));
    }
    v.push(Var::new("nDirection", DINT));
    v.push(Var::new("aOldPos_mm", per_slave(ir)));
    v.extend(["fOffsetX1_um", "fOffsetX2_um"].map(|f| Var::new(f, LREAL)));
    Declaration::new("MAIN", Kind::Program, vec![Block::new(Section::Local, v)])
}
