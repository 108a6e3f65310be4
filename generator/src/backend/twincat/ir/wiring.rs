//! `MAIN`, the wiring to the NC axes and its life cycle: virtual masters,
//! each drive geared to the sum of its masters, the compensation axes fed
//! from `FB_<p>Comp`; start, stop, restart, errors and their acknowledge.

use super::super::decl::{
    Block, Declaration, Kind, Section, Type, Value, Var, BOOL, DINT, INT, LREAL, UDINT,
};
use super::comp::per_slave;
use super::StIr;

/// The declaration of `MAIN`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let n = &ir.names;
    let axis = || Type::named("AXIS_REF");
    let mut v = vec![
        Var::new("bStart", BOOL).note(
            10,
            "rising edge: power, couple and compensate; FALSE: offsets to 0, decouple, power off",
        ),
        Var::new("bCompensate", BOOL).init(Value::Bool(true)).note(
            4,
            "FALSE: the offsets ramp to 0, axes stay powered and coupled",
        ),
        Var::new("bAcknowledge", BOOL).note(
            5,
            "rising edge: acknowledge; after an NC error MC_Reset of every axis, then shut down",
        ),
    ];
    if ir.nc_cam {
        v.push(Var::new("bUseNcCam", BOOL).note(
            7,
            "TRUE while compensating, masters at standstill: couple the NC cams; FALSE: \
             decouple",
        ));
    }
    let inputs = std::mem::take(&mut v);
    v.push(Var::new("nState", INT).note(
        11,
        "0 off, 10 powering, 20 waiting for homing, 30/35 decoupling what an earlier run left, \
         40 set-point generators on, 50 ramping out, 55 aligning, 60 coupling, 70 compensating, \
         100 ramping out, 105 decoupling the NC cams, 110/115 MC_GearOut, 120 set-point \
         generators off, 130 power off, 900 MC_Reset, 999 error",
    ));
    v.push(Var::new("bCompensating", BOOL).note(3, "state 70 with the compensation on"));
    v.push(Var::new("bError", BOOL));
    v.push(Var::new("nErrorId", UDINT).note(
        8,
        format!(
            "{} code: the life cycle's (30 to 39) first, else the blocks'",
            n.e_error
        ),
    ));
    v.push(Var::new("nNcErrorId", UDINT).note(6, "ErrorID of the failing NC block"));
    let outputs = std::mem::take(&mut v);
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
    let fb = |name: String, ty: &str| Var::new(name, Type::named(ty));
    for a in &ir.dir_axes {
        v.push(fb(format!("fbPowerVirtual{}", a.name), "MC_Power"));
        v.push(fb(format!("fbResetVirtual{}", a.name), "MC_Reset"));
    }
    for a in &ir.align_axes {
        v.push(fb(format!("fbSetPos{}", a.name), "MC_SetPosition"));
    }
    for s in &ir.slaves {
        let sn = &s.name;
        v.push(fb(format!("fbPowerDrive{sn}"), "MC_Power"));
        v.push(fb(format!("fbPowerComp{sn}"), "MC_Power"));
        v.push(fb(format!("fbResetDrive{sn}"), "MC_Reset"));
        v.push(fb(format!("fbResetComp{sn}"), "MC_Reset"));
        if s.cam.is_some() {
            v.push(fb(format!("fbPowerCam{sn}"), "MC_Power"));
            v.push(fb(format!("fbResetCam{sn}"), "MC_Reset"));
        }
        v.push(fb(format!("fbExtEnable{sn}"), "MC_ExtSetPointGenEnable"));
        v.push(fb(format!("fbExtDisable{sn}"), "MC_ExtSetPointGenDisable"));
        v.push(fb(format!("fbGear{sn}"), "MC_GearInMultiMaster"));
        v.push(fb(format!("fbGearOut{sn}"), "MC_GearOut"));
    }
    v.push(Var::new("fbComp", Type::named(&n.fb_comp)));
    if ir.nc_cam {
        v.push(Var::new("fbCamSetup", Type::named(&n.fb_cam)));
    }
    v.push(Var::new("fbSupervision", Type::named(&n.fb_sup)));
    v.extend(
        [
            "bPower", "bReset", "bExtOn", "bExtOff", "bSetPos", "bGearOn", "bGearOut",
        ]
        .map(|b| Var::new(b, BOOL)),
    );
    for s in &ir.slaves {
        v.push(
            Var::new(format!("bOut{}", s.name), BOOL)
                .note(3, "coupled when MC_GearOut started: decoupled by it"),
        );
    }
    v.extend(
        [
            "bAckPulse",
            "bStartOld",
            "bAcknowledgeOld",
            "bEdgeStart",
            "bEdgeAck",
            "bStill",
            "bPowered",
            "bUnpowered",
            "bHomed",
            "bAllCoupled",
            "bAnyCoupled",
            "bSettled",
            "bAligned",
            "bFinite",
            "bFeed",
            "bEnableComp",
        ]
        .map(|b| Var::new(b, BOOL)),
    );
    if ir.nc_cam {
        v.push(Var::new("bCamDecouple", BOOL));
    }
    v.push(Var::new("nStateOld", INT));
    v.push(Var::new("nCycles", UDINT).note(6, "cycles in the present state"));
    v.push(Var::new("nMainError", UDINT).note(3, "the life cycle's own error code"));
    v.push(Var::new("nTask", DINT));
    v.push(Var::new("fTaskCycle_s", LREAL).note(
        3,
        "set cycle time of this task (_TaskInfo), else fCycleTime_s",
    ));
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
            "fA_mm",
            "fB_mm",
        ]
        .map(|f| Var::new(f, LREAL)),
    );
    if ir.nc_cam {
        v.push(Var::new("fSum_um", LREAL).note(3, "offset + cam axis"));
    }
    for a in &ir.align_axes {
        v.push(
            Var::new(format!("fAlign{}_mm", a.name), LREAL)
                .note(3, format!("set position of drive {} to align to", a.drive)),
        );
    }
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
    v.push(Var::new("aBase_mm", per_slave(ir)).note(
        3,
        "compensation axis set position less its offset when the feed started",
    ));
    v.push(Var::new("aOldPos_mm", per_slave(ir)));
    v.extend(["fOffsetX1_um", "fOffsetX2_um"].map(|f| Var::new(f, LREAL)));
    Declaration::new(
        "MAIN",
        Kind::Program,
        vec![
            Block::new(Section::Input, inputs),
            Block::new(Section::Output, outputs),
            Block::new(Section::Local, v),
        ],
    )
}
