//! The NC-cam variant: which slaves get their own-axis table as a TF5050
//! cam (with consecutive table ids), and `FB_<p>CamSetup`, which couples
//! and decouples them.

use super::super::decl::{Block, Declaration, Kind, Section, Type, Var, BOOL, INT, LREAL, UDINT};
use super::comp::Slave;
use super::tables::Table;
use super::StIr;
use serde::Serialize;

/// The NC cam of a slave.
#[derive(Serialize, Clone)]
pub(super) struct Cam {
    /// The cam table array in the cam GVL.
    table: String,
    cam_type: &'static str,
    columns: u32,
    /// NC cam table id.
    pub(super) id: u32,
    /// Bound on |NC cam − the block's table|, µm.
    bound: String,
}

/// Give every slave with an own-axis table its cam, ids from `first_id`
/// on in slave order.
pub(super) fn assign(slaves: &mut [Slave], tables: &[Table], first_id: u32) {
    let mut next_id = first_id;
    for s in slaves {
        let Some(t) = s
            .own_table
            .and_then(|i| tables.iter().find(|t| t.index == i))
        else {
            continue;
        };
        s.cam = Some(Cam {
            table: t.cam_name.clone(),
            cam_type: t.cam.table_type,
            columns: t.cam.columns,
            id: next_id,
            bound: t.cam_bound.clone(),
        });
        next_id += 1;
    }
}

/// The declaration of `FB_<p>CamSetup`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let n = &ir.names;
    let mut in_out: Vec<Var> = ir
        .dir_axes
        .iter()
        .map(|a| Var::new(format!("axMaster{}", a.name), Type::named("AXIS_REF")))
        .collect();
    in_out.extend(ir.cam_slaves.iter().map(|s| {
        Var::new(format!("axCam{}", s.name), Type::named("AXIS_REF"))
            .note(3, format!("NC cam axis of drive {}", s.name))
    }));
    let inputs = vec![
        Var::new("bCouple", BOOL).note(
            5,
            "rising edge: couple, or re-couple with the current tables",
        ),
        Var::new("bDecouple", BOOL).note(3, "rising edge: decouple, also during a coupling"),
        Var::new("bReset", BOOL).note(
            6,
            "after an error: decouple what is still coupled, then decoupled",
        ),
    ];
    let outputs = vec![
        Var::new("bCoupled", BOOL).note(6, "every cam is in sync"),
        Var::new("bBusy", BOOL),
        Var::new("bError", BOOL),
        Var::new("nErrorId", UDINT).note(
            5,
            format!(
                "{}.CamSetup = 20, CamMasterMoving = 21, CamTimeout = 22",
                n.e_error
            ),
        ),
        Var::new("nCamErrorId", UDINT).note(2, "ErrorID of the failing NC block"),
        Var::new("nState", INT).note(
            9,
            "0 decoupled, 10 decoupling to re-couple, 20 selecting, 30 reading start values, \
             40 coupling, 50 decoupling, 100 coupled, 999 error",
        ),
    ];
    let mut locals = Vec::new();
    for s in &ir.cam_slaves {
        let sn = &s.name;
        for (prefix, ty) in [
            ("stCam", "MC_CAM_REF"),
            ("fbSelect", "MC_CamTableSelect"),
            ("fbRead", "MC_ReadCamTableSlaveDynamics"),
            ("fbCamIn", "MC_CamIn"),
            ("fbCamOut", "MC_CamOut"),
        ] {
            locals.push(Var::new(format!("{prefix}{sn}"), Type::named(ty)));
        }
        locals.push(
            Var::new(format!("fStart{sn}_mm"), LREAL)
                .note(3, "table value at the master position of coupling"),
        );
        locals.push(
            Var::new(format!("bOut{sn}"), BOOL)
                .note(3, "coupled when the decoupling started: MC_CamOut for it"),
        );
    }
    locals.extend(
        [
            "bSelect",
            "bRead",
            "bCamIn",
            "bCamOut",
            "bCoupleOld",
            "bDecoupleOld",
            "bStill",
            "bEdgeCouple",
            "bEdgeDecouple",
        ]
        .map(|v| Var::new(v, BOOL)),
    );
    locals.push(
        Var::new("nBusyCycles", UDINT).note(3, "cycles in the present run of states 10 to 50"),
    );
    Declaration::new(
        &n.fb_cam,
        Kind::FunctionBlock { extends: None },
        vec![
            Block::new(Section::InOut, in_out),
            Block::new(Section::Input, inputs),
            Block::new(Section::Output, outputs),
            Block::new(Section::Local, locals),
        ],
    )
}
