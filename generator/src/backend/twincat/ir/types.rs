//! The data types: `E_<p>CompError`, the error codes of every block, and
//! `ST_<p>CompStatus`, the status word as one BOOL per bit.

use super::super::decl::{Declaration, EnumValue, Kind, Note, Var, BOOL, UDINT, WORD};
use super::StIr;

/// The declaration of `E_<p>CompError`.
pub(super) fn error_codes(ir: &StIr) -> Declaration {
    let v = |name: &str, value, gap, text: String| EnumValue {
        name: name.to_string(),
        value,
        note: Some(Note { gap, text }),
    };
    let cam_input = if ir.nc_cam {
        " or cam axis position"
    } else {
        ""
    };
    let time_input = if ir.time_on {
        ", the time since power-on"
    } else {
        ""
    };
    let mut values = vec![
        v("NoError", 0, 10, "no fault".into()),
        v(
            "NonFiniteInput",
            1,
            3,
            format!(
                "a master position or velocity{cam_input}{time_input} was NaN or infinite: \
                 outputs held"
            ),
        ),
        v(
            "NonFiniteOffset",
            2,
            2,
            "an offset came out non-finite (far outside the strokes): outputs held".into(),
        ),
        v(
            "SkewLimit",
            10,
            7,
            "x1 - x2 skew beyond the commanded difference exceeds the limit".into(),
        ),
        v(
            "NonFiniteSkew",
            11,
            4,
            "a supervision input was NaN, infinite or beyond +-1E9".into(),
        ),
    ];
    if ir.nc_cam {
        values.push(v(
            "CamSetup",
            20,
            8,
            "an NC cam command failed: see nCamErrorId".into(),
        ));
        values.push(v(
            "CamMasterMoving",
            21,
            1,
            "coupling or decoupling asked for while a master moves".into(),
        ));
        values.push(v(
            "CamTimeout",
            22,
            7,
            "an NC cam command did not end within fCamTimeout_s".into(),
        ));
    }
    if ir.dialect == super::super::decl::Dialect::TwinCat {
        // MAIN's life cycle (TwinCAT only: the IEC dialect has no MAIN).
        for (name, value, gap, text) in [
            (
                "Power",
                30,
                11,
                "an MC_Power reported an error: see nNcErrorId",
            ),
            (
                "ExtSetPoint",
                31,
                5,
                "MC_ExtSetPointGenEnable or -Disable failed: see nNcErrorId",
            ),
            (
                "Gear",
                32,
                12,
                "MC_GearInMultiMaster failed or was aborted, or a drive lost its coupling",
            ),
            ("GearOut", 33, 9, "MC_GearOut failed: see nNcErrorId"),
            (
                "SetPosition",
                34,
                5,
                "MC_SetPosition failed: see nNcErrorId",
            ),
            (
                "NotStandstill",
                35,
                3,
                "a master or drive moved while the gear was being coupled: refused",
            ),
            (
                "NotAligned",
                36,
                6,
                "a drive stands more than fMaxAlign_mm from its virtual axis: not coupled",
            ),
            ("Reset", 37, 11, "MC_Reset failed: see nNcErrorId"),
            (
                "NcTimeout",
                38,
                7,
                "an NC command or the ramp did not end within fNcTimeout_s",
            ),
            (
                "NonFiniteNcValue",
                39,
                0,
                "an NC set position was NaN or infinite: not used",
            ),
        ] {
            values.push(v(name, value, gap.max(1), text.into()));
        }
    }
    Declaration::new(
        &ir.names.e_error,
        Kind::Enum {
            base: UDINT,
            values,
        },
        Vec::new(),
    )
    .attribute("qualified_only")
    .attribute("strict")
}

/// The declaration of `ST_<p>CompStatus`.
pub(super) fn status(ir: &StIr) -> Declaration {
    let fields = [
        (
            "bFault",
            8,
            "bit 0: non-finite input or result this cycle, outputs held",
        ),
        (
            "bClamped",
            6,
            "bit 1: an offset was limited to fMaxOffset_um",
        ),
        (
            "bSlewLimited",
            2,
            "bit 2: an offset change was limited to fMaxStep_um",
        ),
        (
            "bOutOfRange",
            3,
            "bit 3: a master is outside its tables, end values held",
        ),
        (
            "bFaultLatched",
            1,
            "bit 6: a fault happened since the last bAcknowledge",
        ),
        (
            "bReverseX",
            5,
            "bit 8: master X moves -, its direction-dependent tables use the - values",
        ),
        ("bReverseY", 5, "bit 9"),
        ("bReverseZ", 5, "bit 10"),
    ]
    .map(|(n, gap, text)| Var::new(n, BOOL).note(gap, text))
    .into_iter()
    .chain((!ir.f2.temperatures.is_empty()).then(|| {
        Var::new("bTemperatureHeld", BOOL).note(
            1,
            "bit 7: a temperature reading was not finite or out of range, the last valid one used",
        )
    }))
    .chain([Var::new("nWord", WORD).note(9, "the status word itself")])
    .collect();
    Declaration::new(&ir.names.st_status, Kind::Struct { fields }, Vec::new())
}
