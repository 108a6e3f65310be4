//! `GVL_<p>Param`, the parameter list: sizes, grids, limits, NC cam table
//! ids and status bits, the constants every other object is sized by.

use super::super::decl::{
    Block, Bound, Declaration, GlobalRef, Kind, Section, Value, Var, DINT, INT, LREAL, UDINT, WORD,
};
use super::{StIr, AXIS_NAMES};

/// The status bits of `nStatus`, `(name, bit value, comment)`.
const STATUS_BITS: [(&str, u16, Option<&str>); 8] = [
    ("Fault", 0x0001, None),
    ("Clamped", 0x0002, None),
    ("SlewLimited", 0x0004, None),
    ("OutOfRange", 0x0008, None),
    ("FaultLatched", 0x0040, None),
    (
        "ReverseX",
        0x0100,
        Some("master moves -: the - tables are used"),
    ),
    ("ReverseY", 0x0200, None),
    ("ReverseZ", 0x0400, None),
];

/// The status bit of a held temperature reading (plans with temperature
/// inputs only; bit 7 is the first the runtime's status word leaves free).
pub(super) const TEMPERATURE_HELD: (&str, u16, Option<&str>) = (
    "TemperatureHeld",
    0x0080,
    Some("a temperature reading was not finite or out of range: the last valid one is used"),
);

/// The longest an NC cam command may take, s: table selection and
/// coupling take a few NC cycles, a table of 10 000 points some 100 ms.
const CAM_TIMEOUT_S: f64 = 10.0;

/// The longest an NC command of `MAIN`'s life cycle may take, s (power,
/// set-point generator, alignment, coupling, decoupling, reset: a few NC
/// cycles each; the ramp of the offsets to 0: fMaxOffset_um / fMaxStep_um
/// cycles, under a second for the usual limits).
const NC_TIMEOUT_S: f64 = 10.0;

/// How far a drive's set position may be from its virtual axis' after the
/// alignment, mm: the gear coupling keeps any difference as a permanent
/// shift, so only rounding is allowed (1 µm).
const MAX_ALIGN_MM: f64 = 0.001;

/// The declaration of `GVL_<p>Param`.
pub(super) fn declaration(ir: &StIr) -> Declaration {
    let real = |n: &str, v: f64| Var::new(n, LREAL).init(Value::Real(v));
    let mut v = vec![
        Var::new("nSlaves", INT).init(Value::Int(ir.slaves.len() as i64)),
        Var::new("nLastSlave", INT).init(Value::Int(ir.last_slave as i64)),
    ];
    for a in &ir.axes {
        let x = AXIS_NAMES[a.k];
        v.push(
            Var::new(format!("nLast{x}"), DINT)
                .init(Value::Int(i64::from(a.last)))
                .note(13, format!("last index of every {x} table")),
        );
        v.push(real(&format!("fLast{x}"), f64::from(a.last)));
        v.push(real(&format!("fStart{x}_mm"), a.start_mm));
        v.push(real(&format!("fInvSpacing{x}"), a.inv_spacing).note(2, "1 / table spacing, 1/mm"));
        v.push(real(&format!("fSpacing{x}_mm"), a.spacing_mm));
    }
    let l = &ir.limits;
    v.push(real("fMaxOffset_um", l.max_offset_um));
    v.push(real("fMaxStep_um", l.max_step_um).note(10, "per cycle"));
    v.push(real("fHysteresis_mm_min", l.hysteresis_mm_min));
    v.push(real("fMaxSkew_um", l.max_skew_um));
    v.push(real("fDriveSpacing_mm", l.drive_spacing_mm));
    v.push(real("fCycleTime_s", l.cycle_time_s));
    if ir.dialect == super::super::decl::Dialect::TwinCat {
        v.push(
            real("fNcTimeout_s", NC_TIMEOUT_S)
                .note(3, "longest NC command or ramp of MAIN's life cycle"),
        );
        v.push(
            Var::new("nNcTimeoutCycles", UDINT)
                .init(Value::Int((NC_TIMEOUT_S / l.cycle_time_s).ceil() as i64))
                .note(3, "fNcTimeout_s in cycles"),
        );
        v.push(real("fMaxAlign_mm", MAX_ALIGN_MM).note(
            3,
            "largest drive - virtual axis set position difference at coupling",
        ));
    }
    if ir.nc_cam {
        v.push(real("fCamTimeout_s", CAM_TIMEOUT_S).note(
            2,
            "longest NC cam command of the cam setup (select, read, couple, decouple)",
        ));
        v.push(
            Var::new("nCamTimeoutCycles", UDINT)
                .init(Value::Int((CAM_TIMEOUT_S / l.cycle_time_s).ceil() as i64))
                .note(3, "fCamTimeout_s in cycles"),
        );
    }
    for s in &ir.cam_slaves {
        let id = s.cam.as_ref().map_or(0, |c| c.id);
        v.push(
            Var::new(format!("nCamTableId{}", s.name), UDINT)
                .init(Value::Int(i64::from(id)))
                .note(3, format!("NC cam table id of drive {}", s.name)),
        );
    }
    let f = &ir.f2;
    if !f.temperatures.is_empty() {
        v.push(
            Var::new("nLastTemperature", INT)
                .init(Value::Int(f.temperatures.len() as i64 - 1))
                .note(3, "last index of aTemp_C"),
        );
    }
    for t in &f.temperatures {
        v.push(
            real(&format!("fTempMin{}_C", t.name), t.min_c)
                .note(2, format!("valid readings of {}, degC", t.name)),
        );
        v.push(real(&format!("fTempMax{}_C", t.name), t.max_c));
    }
    for a in &f.arrays {
        // A table's arrays share one constant.
        if !v.iter().any(|x| x.name == a.last) {
            v.push(
                Var::new(&a.last, DINT)
                    .init(Value::Int(a.last_value))
                    .note(3, a.note.clone().unwrap_or_default()),
            );
        }
    }
    let temperature_bit = (!f.temperatures.is_empty()).then_some(TEMPERATURE_HELD);
    for (name, bit, note) in STATUS_BITS.into_iter().chain(temperature_bit) {
        let var = Var::new(format!("nStatus{name}"), WORD).init(Value::Word(bit));
        v.push(match note {
            Some(text) => var.note(3, text),
            None => var,
        });
    }
    Declaration::new(
        &ir.names.gvl_param,
        Kind::Gvl,
        vec![Block::new(Section::GlobalConstant, v)],
    )
    .attribute("qualified_only")
}

impl StIr {
    /// `GVL_<p>Param.nLastSlave`, the last slave index.
    pub(super) fn last_slave_bound(&self) -> Bound {
        Bound::Const(
            GlobalRef::new(&self.names.gvl_param, "nLastSlave"),
            self.last_slave as i64,
        )
    }
}
