//! Unmodelled effects in the forms machines show, written from their physics
//! (not from the project's effect library). Every value is in µm and is the
//! change of a measured linear error relative to the calibration conditions.

use crate::truth::{Axis, Truth};
use std::f64::consts::TAU;

/// One of the four drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    /// X drive at `y_c − L/2`.
    X1,
    /// X drive at `y_c + L/2`.
    X2,
    /// Saddle drive.
    Y,
    /// Ram drive.
    Z,
}

impl Drive {
    /// The axis the drive moves.
    pub fn axis(self) -> Axis {
        match self {
            Drive::X1 | Drive::X2 => Axis::X,
            Drive::Y => Axis::Y,
            Drive::Z => Axis::Z,
        }
    }

    /// Short name (`x1`, `x2`, `y`, `z`).
    pub fn name(self) -> &'static str {
        match self {
            Drive::X1 => "x1",
            Drive::X2 => "x2",
            Drive::Y => "y",
            Drive::Z => "z",
        }
    }

    /// The drive's positioning component (`EXX1`, `EXX2`, `EYY`, `EZZ`).
    pub fn component(self) -> &'static str {
        match self {
            Drive::X1 => "EXX1",
            Drive::X2 => "EXX2",
            Drive::Y => "EYY",
            Drive::Z => "EZZ",
        }
    }

    /// All four, in the order of the drive commands (X1, X2, Y, Z).
    pub const ALL: [Drive; 4] = [Drive::X1, Drive::X2, Drive::Y, Drive::Z];

    /// How much of this drive's positioning error a component sees at `p`:
    /// 1 for its own positioning component, the beam interpolation
    /// `½ ∓ η` for the X drives in `TX`, 1 for Y in `TY` and Z in `TZ`.
    pub fn weight(self, truth: &Truth, component: &str, p: [f64; 3]) -> f64 {
        let eta = truth.eta(p[1]);
        match (self, component) {
            (Drive::X1, "EXX1") | (Drive::X2, "EXX2") => 1.0,
            (Drive::X1, "TX") => 0.5 - eta,
            (Drive::X2, "TX") => 0.5 + eta,
            (Drive::Y, "EYY") | (Drive::Y, "TY") => 1.0,
            (Drive::Z, "EZZ") | (Drive::Z, "TZ") => 1.0,
            _ => 0.0,
        }
    }
}

/// Everything an effect may depend on at one measured point.
#[derive(Debug, Clone)]
pub struct Point {
    /// Run id.
    pub run: String,
    /// Contract component name.
    pub component: &'static str,
    /// The axis that moves in the run.
    pub axis: Axis,
    /// +1 or −1: direction of travel.
    pub direction: f64,
    /// Feed of the run, mm/min.
    pub feed_mm_min: f64,
    /// Time of the point since the start of its campaign, s.
    pub time_s: f64,
    /// Start time of the run, s.
    pub run_start_s: f64,
    /// True machine temperature, °C (None: not logged and the machine is
    /// at the calibration temperature).
    pub temp_c: Option<f64>,
    /// Commanded position of every axis, mm.
    pub pos: [f64; 3],
    /// False for calibration points.
    pub real: bool,
    /// True when the run is a fine-stepped one.
    pub fine: bool,
}

/// An unmodelled effect with its parameters.
#[derive(Debug, Clone)]
pub enum Effect {
    /// Nothing beyond the truth curves.
    None,
    /// Backlash-like offset of a drive when travelling in −: `B·(1 + β·(s/S − ½))`
    /// (µm, β a small relative position dependence). Entries: drive, B, β.
    Reversal(Vec<(Drive, f64, f64)>),
    /// Residual following error of a moving drive: `−k·d·(f − f_cal)/1000`
    /// (k in µm per m/min, d the direction, f the feed in mm/min).
    ServoLag(Vec<(Drive, f64)>),
    /// Expansion with the machine temperature: `α·s/1000·(T − T_cal)` on the
    /// drives listed (α in µm/m/K, s mm).
    ThermalTemp {
        /// Affected drives.
        drives: Vec<Drive>,
        /// Expansion coefficient relative to the scale, µm/m/K.
        alpha_um_m_k: f64,
    },
    /// Warm-up without a temperature log: `G·s/1000·(1 − e^(−t/τ))`.
    ThermalTime {
        /// Affected drives.
        drives: Vec<Drive>,
        /// Saturated growth, µm per m of travel.
        growth_um_m: f64,
        /// Time constant, s.
        tau_s: f64,
    },
    /// Ball-screw periodic error `A·(sin(2π s/p + φ) − sin φ)` of one drive
    /// (present in every measurement, calibration too; the calibration grid
    /// is a multiple of the lead so it only sees the constant it absorbs).
    Pitch {
        /// The drive with the screw.
        drive: Drive,
        /// Screw lead `p`, mm.
        lead_mm: f64,
        /// Amplitude `A`, µm.
        amp_um: f64,
        /// Phase `φ`, rad.
        phase_rad: f64,
    },
    /// Beam yaw the rigid model lacks, growing with X travel:
    /// `TX += ρ·(x/S_x)·(y − y_c)·10⁻³` (ρ µrad at full stroke).
    Racking {
        /// Yaw at the end of the X stroke, µrad.
        rho_urad: f64,
    },
    /// Racking of a non-rigid beam: the beam's yaw at the saddle exceeds the
    /// rigid interpolation of the two drive-line errors by `c` times their
    /// difference, `TX += c·η·(EXX2(x) − EXX1(x))`, `η = (y − y_c)/L`. A
    /// function of the position (the calibrated curves at x), not of the
    /// drive commands: equalising the drives does not remove it.
    RackingBeam {
        /// Multiple of the drive difference, dimensionless.
        c: f64,
    },
    /// Crossbeam deflection under the saddle, simply supported at the drives:
    /// `δ(y) = −D·16u²(1−u)²`, `u = (y − y₁)/L`; `EZX` and `TZ` change by
    /// `δ(y) − δ(y_ref)`.
    Sag {
        /// Deflection with the saddle at mid-span, µm.
        sag_um: f64,
    },
    /// Crossbeam deflection with supports of unequal stiffness: the bending
    /// of [`Effect::Sag`] plus each drive's support sinking under its share
    /// of the saddle's weight, `δ(u) = −(D·16u²(1−u)² + S₁(1−u)² + S₂u²)`,
    /// `u = (y − y₁)/L`; `EZX` and `TZ` change by `δ(y) − δ(y_ref)`.
    SagSkew {
        /// Bending depth `D` with the saddle at mid-span, µm.
        bend_um: f64,
        /// Sinking `S₁`, `S₂` of the supports at x1 and x2 with the whole
        /// saddle weight on one of them, µm.
        sink_um: [f64; 2],
    },
    /// An unknown tool or arm offset `t` (mm) rotated by the machine's angular
    /// errors: tool-centre errors change by `(ω × t)·10⁻³`,
    /// `ω = (ΣEA, ΣEB, ΣEC)` over the three axes.
    Abbe {
        /// Lever vector, mm.
        lever_mm: [f64; 3],
    },
    /// Foreign: a step of a drive's positioning error beyond a position
    /// (a scale joint that moved after the calibration).
    Step {
        /// The drive.
        drive: Drive,
        /// Position beyond which the step applies, mm.
        at_mm: f64,
        /// Height, µm.
        height_um: f64,
    },
    /// Foreign: a constant shift of every later run of some components
    /// (a datum re-set between runs).
    Datum {
        /// Components shifted.
        components: Vec<&'static str>,
        /// Runs starting after this time are shifted, s.
        after_s: f64,
        /// Shift, µm.
        shift_um: f64,
    },
}

impl Effect {
    /// The contract's effect name, or None for controls and foreign effects.
    pub fn contract_name(&self) -> Option<&'static str> {
        Some(match self {
            Effect::Reversal(_) => "reversal",
            Effect::ServoLag(_) => "servo_lag",
            Effect::ThermalTemp { .. } | Effect::ThermalTime { .. } => "thermal_drift",
            Effect::Pitch { .. } => "pitch_periodic",
            Effect::Racking { .. } | Effect::RackingBeam { .. } => "racking",
            Effect::Sag { .. } | Effect::SagSkew { .. } => "sag",
            Effect::Abbe { .. } => "abbe",
            Effect::None | Effect::Step { .. } | Effect::Datum { .. } => return None,
        })
    }

    /// The change of the measured value at `p`, µm (0 for angular components).
    pub fn value(&self, truth: &Truth, p: &Point) -> f64 {
        let s = |d: Drive| p.pos[d.axis().index()];
        let stroke = |d: Drive| truth.stroke_mm[d.axis().index()];
        let moving = |d: Drive| p.axis == d.axis();
        let w = |d: Drive| d.weight(truth, p.component, p.pos);
        match self {
            Effect::None => 0.0,
            Effect::Reversal(list) => list
                .iter()
                .filter(|(d, _, _)| moving(*d) && p.direction < 0.0)
                .map(|(d, b, beta)| w(*d) * b * (1.0 + beta * (s(*d) / stroke(*d) - 0.5)))
                .sum(),
            Effect::ServoLag(list) => list
                .iter()
                .filter(|(d, _)| moving(*d))
                .map(|(d, k)| {
                    let f_cal = truth.cal_feed_mm_min[d.axis().index()];
                    -w(*d) * k * p.direction * (p.feed_mm_min - f_cal) / 1000.0
                })
                .sum(),
            Effect::ThermalTemp {
                drives,
                alpha_um_m_k,
            } => match (p.real, p.temp_c) {
                (true, Some(t)) => drives
                    .iter()
                    .map(|d| w(*d) * alpha_um_m_k * s(*d) / 1000.0 * (t - truth.cal_temp_c))
                    .sum(),
                _ => 0.0,
            },
            Effect::ThermalTime {
                drives,
                growth_um_m,
                tau_s,
            } => {
                if !p.real {
                    return 0.0;
                }
                let f = 1.0 - (-p.time_s / tau_s).exp();
                drives
                    .iter()
                    .map(|d| w(*d) * growth_um_m * s(*d) / 1000.0 * f)
                    .sum()
            }
            Effect::Pitch {
                drive,
                lead_mm,
                amp_um,
                phase_rad,
            } => {
                w(*drive)
                    * amp_um
                    * ((TAU * s(*drive) / lead_mm + phase_rad).sin() - phase_rad.sin())
            }
            Effect::Racking { rho_urad } => {
                if p.real && p.component == "TX" {
                    rho_urad
                        * (p.pos[0] / truth.stroke_mm[0])
                        * (p.pos[1] - truth.drive_centre_y_mm)
                        * 1e-3
                } else {
                    0.0
                }
            }
            Effect::Sag { sag_um } => {
                if !p.real || !(p.component == "EZX" || p.component == "TZ") {
                    return 0.0;
                }
                let g = |y: f64| {
                    let u = ((y - truth.x1_y_mm()) / truth.drive_spacing_mm).clamp(0.0, 1.0);
                    16.0 * u * u * (1.0 - u) * (1.0 - u)
                };
                -sag_um * (g(p.pos[1]) - g(truth.reference_mm[1]))
            }
            Effect::RackingBeam { c } => {
                if p.real && p.component == "TX" {
                    racking_beam_um(truth, *c, p.pos)
                } else {
                    0.0
                }
            }
            Effect::SagSkew { bend_um, sink_um } => {
                if !p.real || !(p.component == "EZX" || p.component == "TZ") {
                    return 0.0;
                }
                sag_skew_um(truth, *bend_um, *sink_um, p.pos[1])
            }
            Effect::Abbe { lever_mm } => {
                if !p.real || !p.component.starts_with('T') {
                    return 0.0;
                }
                let sum =
                    |names: [&str; 3]| -> f64 { names.iter().map(|n| truth.value(n, p.pos)).sum() };
                let wx = sum(["EAX", "EAY", "EAZ"]);
                let wy = sum(["EBX", "EBY", "EBZ"]);
                let wz = sum(["ECX", "ECY", "ECZ"]);
                let [tx, ty, tz] = *lever_mm;
                1e-3 * match p.component {
                    "TX" => wy * tz - wz * ty,
                    "TY" => wz * tx - wx * tz,
                    _ => wx * ty - wy * tx,
                }
            }
            Effect::Step {
                drive,
                at_mm,
                height_um,
            } => {
                if p.real && s(*drive) > *at_mm {
                    w(*drive) * height_um
                } else {
                    0.0
                }
            }
            Effect::Datum {
                components,
                after_s,
                shift_um,
            } => {
                if p.real && p.run_start_s > *after_s && components.contains(&p.component) {
                    *shift_um
                } else {
                    0.0
                }
            }
        }
    }

    /// Multiply the effect's size by `k` (every value scales by `k`).
    pub fn scale(&mut self, k: f64) {
        match self {
            Effect::None => {}
            Effect::Reversal(list) => list.iter_mut().for_each(|e| e.1 *= k),
            Effect::ServoLag(list) => list.iter_mut().for_each(|e| e.1 *= k),
            Effect::ThermalTemp { alpha_um_m_k, .. } => *alpha_um_m_k *= k,
            Effect::ThermalTime { growth_um_m, .. } => *growth_um_m *= k,
            Effect::Pitch { amp_um, .. } => *amp_um *= k,
            Effect::Racking { rho_urad } => *rho_urad *= k,
            Effect::Sag { sag_um } => *sag_um *= k,
            Effect::RackingBeam { c } => *c *= k,
            Effect::SagSkew { bend_um, sink_um } => {
                *bend_um *= k;
                sink_um.iter_mut().for_each(|v| *v *= k);
            }
            Effect::Abbe { lever_mm } => lever_mm.iter_mut().for_each(|v| *v *= k),
            Effect::Step { height_um, .. } => *height_um *= k,
            Effect::Datum { shift_um, .. } => *shift_um *= k,
        }
    }

    /// The parameters in words, with units.
    pub fn describe(&self) -> String {
        let drives = |d: &[Drive]| d.iter().map(|d| d.name()).collect::<Vec<_>>().join("+");
        match self {
            Effect::None => "no unmodelled effect".into(),
            Effect::Reversal(list) => list
                .iter()
                .map(|(d, b, beta)| format!("reversal {}: B = {b:.3} µm, β = {beta:.3}", d.name()))
                .collect::<Vec<_>>()
                .join("; "),
            Effect::ServoLag(list) => list
                .iter()
                .map(|(d, k)| format!("servo lag {}: k = {k:.4} µm per m/min", d.name()))
                .collect::<Vec<_>>()
                .join("; "),
            Effect::ThermalTemp {
                drives: d,
                alpha_um_m_k,
            } => format!(
                "thermal (temperature) {}: α = {alpha_um_m_k:.4} µm/m/K",
                drives(d)
            ),
            Effect::ThermalTime {
                drives: d,
                growth_um_m,
                tau_s,
            } => format!(
                "thermal (warm-up) {}: G = {growth_um_m:.4} µm/m, τ = {tau_s:.0} s",
                drives(d)
            ),
            Effect::Pitch {
                drive,
                lead_mm,
                amp_um,
                phase_rad,
            } => format!(
                "pitch {}: lead = {lead_mm} mm, A = {amp_um:.3} µm, φ = {phase_rad:.3} rad",
                drive.name()
            ),
            Effect::Racking { rho_urad } => format!("racking: ρ = {rho_urad:.3} µrad at full X"),
            Effect::Sag { sag_um } => format!("sag: D = {sag_um:.3} µm at mid-span"),
            Effect::RackingBeam { c } => {
                format!("racking (non-rigid beam): c = {c:.4} × (EXX2 − EXX1)·η")
            }
            Effect::SagSkew { bend_um, sink_um } => format!(
                "sag (skewed): D = {bend_um:.3} µm bending, supports S1 = {:.3} µm, S2 = {:.3} µm",
                sink_um[0], sink_um[1]
            ),
            Effect::Abbe { lever_mm } => format!(
                "abbe: lever = [{:.1}, {:.1}, {:.1}] mm",
                lever_mm[0], lever_mm[1], lever_mm[2]
            ),
            Effect::Step {
                drive,
                at_mm,
                height_um,
            } => format!(
                "foreign step {}: {height_um:.3} µm beyond {at_mm:.1} mm",
                drive.name()
            ),
            Effect::Datum {
                components,
                after_s,
                shift_um,
            } => format!(
                "foreign datum change: {} shifted {shift_um:.3} µm after {after_s:.0} s",
                components.join(",")
            ),
        }
    }
}

/// `TX` change of [`Effect::RackingBeam`] at `p`, µm.
fn racking_beam_um(truth: &Truth, c: f64, p: [f64; 3]) -> f64 {
    c * truth.eta(p[1]) * (truth.value("EXX2", p) - truth.value("EXX1", p))
}

/// `Z` change of [`Effect::SagSkew`] with the saddle at `y_mm`, relative to
/// the calibration's saddle position, µm.
fn sag_skew_um(truth: &Truth, bend_um: f64, sink_um: [f64; 2], y_mm: f64) -> f64 {
    let h = |y: f64| {
        let u = ((y - truth.x1_y_mm()) / truth.drive_spacing_mm).clamp(0.0, 1.0);
        let v = 1.0 - u;
        bend_um * 16.0 * u * u * v * v + sink_um[0] * v * v + sink_um[1] * u * u
    };
    -(h(y_mm) - h(truth.reference_mm[1]))
}

/// `Z` change of [`Effect::Sag`] with the saddle at `y_mm`, µm.
fn sag_um_at(truth: &Truth, sag_um: f64, y_mm: f64) -> f64 {
    let g = |y: f64| {
        let u = ((y - truth.x1_y_mm()) / truth.drive_spacing_mm).clamp(0.0, 1.0);
        16.0 * u * u * (1.0 - u) * (1.0 - u)
    };
    -sag_um * (g(y_mm) - g(truth.reference_mm[1]))
}

/// What a drive does beyond its calibrated curve at one moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveState {
    /// Commanded velocity of the drive's axis, mm/min, signed (0: at rest,
    /// as in the calibration).
    pub vel_mm_min: f64,
    /// Machine temperature, °C.
    pub temp_c: f64,
    /// Time since power-on, s (0: the calibration's thermal state).
    pub t_on_s: f64,
}

/// One physical parameter of an effect's truth, as `expect.json` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Parameter name (`k`, `alpha`, `lever`, …).
    pub name: &'static str,
    /// What it belongs to: a drive's positioning component (`EXX1`, `EXX2`,
    /// `EYY`, `EZZ`), a tool-centre component, an axis (`x`, `y`, `z`) or
    /// `machine`.
    pub of: String,
    /// Value in `unit`.
    pub value: f64,
    /// Unit text (`µm`, `µm per m/min`, `µm/m/K`, `mm`, `s`, `°C`, `1`, …).
    pub unit: &'static str,
}

fn param(name: &'static str, of: &str, value: f64, unit: &'static str) -> Param {
    Param {
        name,
        of: of.to_string(),
        value,
        unit,
    }
}

impl Effect {
    /// The change of drive `d`'s positioning error at command `s_mm` in state
    /// `st`, relative to its calibrated curve, µm (the machine's kinematics;
    /// the same physics as [`Effect::value`] on the drive's own component).
    pub fn drive_delta_um(&self, truth: &Truth, d: Drive, s_mm: f64, st: &DriveState) -> f64 {
        let stroke = truth.stroke_mm[d.axis().index()];
        let dir = if st.vel_mm_min > 0.0 {
            1.0
        } else if st.vel_mm_min < 0.0 {
            -1.0
        } else {
            0.0
        };
        match self {
            Effect::Reversal(list) => list
                .iter()
                .filter(|(e, _, _)| *e == d && dir < 0.0)
                .map(|(_, b, beta)| b * (1.0 + beta * (s_mm / stroke - 0.5)))
                .sum(),
            Effect::ServoLag(list) => list
                .iter()
                .filter(|(e, _)| *e == d && dir != 0.0)
                .map(|(_, k)| {
                    let f_cal = truth.cal_feed_mm_min[d.axis().index()];
                    -k * dir * (st.vel_mm_min.abs() - f_cal) / 1000.0
                })
                .sum(),
            Effect::ThermalTemp {
                drives,
                alpha_um_m_k,
            } if drives.contains(&d) => {
                alpha_um_m_k * s_mm / 1000.0 * (st.temp_c - truth.cal_temp_c)
            }
            Effect::ThermalTime {
                drives,
                growth_um_m,
                tau_s,
            } if drives.contains(&d) => {
                growth_um_m * s_mm / 1000.0 * (1.0 - (-st.t_on_s / tau_s).exp())
            }
            Effect::Pitch {
                drive,
                lead_mm,
                amp_um,
                phase_rad,
            } if *drive == d => {
                amp_um * ((TAU * s_mm / lead_mm + phase_rad).sin() - phase_rad.sin())
            }
            Effect::Step {
                drive,
                at_mm,
                height_um,
            } if *drive == d && s_mm > *at_mm => *height_um,
            _ => 0.0,
        }
    }

    /// The change of the tool-centre error (TX, TY, TZ) at the axis
    /// positions `p` (mm) that is not a drive's positioning error: beam yaw,
    /// sag, an unknown lever, µm. A datum change is a measurement's, not the
    /// machine's: 0 here.
    pub fn tool_delta_um(&self, truth: &Truth, p: [f64; 3]) -> [f64; 3] {
        match self {
            Effect::Racking { rho_urad } => [
                rho_urad * (p[0] / truth.stroke_mm[0]) * (p[1] - truth.drive_centre_y_mm) * 1e-3,
                0.0,
                0.0,
            ],
            Effect::RackingBeam { c } => [racking_beam_um(truth, *c, p), 0.0, 0.0],
            Effect::Sag { sag_um } => [0.0, 0.0, sag_um_at(truth, *sag_um, p[1])],
            Effect::SagSkew { bend_um, sink_um } => {
                [0.0, 0.0, sag_skew_um(truth, *bend_um, *sink_um, p[1])]
            }
            Effect::Abbe { lever_mm } => {
                let sum =
                    |names: [&str; 3]| -> f64 { names.iter().map(|n| truth.value(n, p)).sum() };
                let wx = sum(["EAX", "EAY", "EAZ"]);
                let wy = sum(["EBX", "EBY", "EBZ"]);
                let wz = sum(["ECX", "ECY", "ECZ"]);
                let [tx, ty, tz] = *lever_mm;
                [
                    1e-3 * (wy * tz - wz * ty),
                    1e-3 * (wz * tx - wx * tz),
                    1e-3 * (wx * ty - wy * tx),
                ]
            }
            _ => [0.0; 3],
        }
    }

    /// Which form of its effect this is (`expect.json`'s `form`).
    pub fn form(&self) -> &'static str {
        match self {
            Effect::None => "none",
            Effect::Reversal(_) => "backlash",
            Effect::ServoLag(_) => "feed",
            Effect::ThermalTemp { .. } => "temperature",
            Effect::ThermalTime { .. } => "warm-up",
            Effect::Pitch { .. } => "sine",
            Effect::Racking { .. } => "linear",
            Effect::RackingBeam { .. } => "drive-difference",
            Effect::Sag { .. } => "symmetric",
            Effect::SagSkew { .. } => "skewed",
            Effect::Abbe { .. } => "lever",
            Effect::Step { .. } => "step",
            Effect::Datum { .. } => "datum",
        }
    }

    /// The true parameters, each with what it belongs to and its unit (the
    /// README's "Parameters" section defines every one).
    pub fn parameters(&self, truth: &Truth) -> Vec<Param> {
        let comp = |d: &Drive| d.component();
        match self {
            Effect::None => vec![],
            Effect::Reversal(list) => list
                .iter()
                .flat_map(|(d, b, beta)| {
                    [
                        param("B", comp(d), *b, "µm"),
                        param("beta", comp(d), *beta, "1"),
                    ]
                })
                .collect(),
            Effect::ServoLag(list) => list
                .iter()
                .flat_map(|(d, k)| {
                    let f_cal = truth.cal_feed_mm_min[d.axis().index()];
                    [
                        param("k", comp(d), *k, "µm per m/min"),
                        param("B0", comp(d), k * f_cal / 1000.0, "µm"),
                        param("feed_cal", comp(d), f_cal, "mm/min"),
                    ]
                })
                .collect(),
            Effect::ThermalTemp {
                drives,
                alpha_um_m_k,
            } => {
                let mut v: Vec<Param> = drives
                    .iter()
                    .map(|d| param("alpha", comp(d), *alpha_um_m_k, "µm/m/K"))
                    .collect();
                v.push(param("T_cal", "machine", truth.cal_temp_c, "°C"));
                v
            }
            Effect::ThermalTime {
                drives,
                growth_um_m,
                tau_s,
            } => {
                let mut v: Vec<Param> = drives
                    .iter()
                    .map(|d| param("growth", comp(d), *growth_um_m, "µm/m"))
                    .collect();
                v.push(param("tau", "machine", *tau_s, "s"));
                v
            }
            Effect::Pitch {
                drive,
                lead_mm,
                amp_um,
                phase_rad,
            } => vec![
                param("lead", comp(drive), *lead_mm, "mm"),
                param("amplitude", comp(drive), *amp_um, "µm"),
                param("phase", comp(drive), *phase_rad, "rad"),
            ],
            Effect::Racking { rho_urad } => vec![
                param(
                    "gamma",
                    "TX",
                    rho_urad / (truth.stroke_mm[0] / 1000.0),
                    "µrad/m",
                ),
                param("rho", "TX", *rho_urad, "µrad"),
            ],
            Effect::RackingBeam { c } => vec![param("c", "TX", *c, "1")],
            Effect::Sag { sag_um } => vec![
                param("D", "TZ", *sag_um, "µm"),
                param("S1", "TZ", 0.0, "µm"),
                param("S2", "TZ", 0.0, "µm"),
                param("y_ref", "y", truth.reference_mm[1], "mm"),
            ],
            Effect::SagSkew { bend_um, sink_um } => vec![
                param("D", "TZ", *bend_um, "µm"),
                param("S1", "TZ", sink_um[0], "µm"),
                param("S2", "TZ", sink_um[1], "µm"),
                param("y_ref", "y", truth.reference_mm[1], "mm"),
            ],
            Effect::Abbe { lever_mm } => ["x", "y", "z"]
                .iter()
                .zip(lever_mm)
                .map(|(a, v)| param("lever", a, *v, "mm"))
                .collect(),
            Effect::Step {
                drive,
                at_mm,
                height_um,
            } => vec![
                param("height", comp(drive), *height_um, "µm"),
                param("at", comp(drive), *at_mm, "mm"),
            ],
            Effect::Datum {
                components,
                after_s,
                shift_um,
            } => {
                let mut v: Vec<Param> = components
                    .iter()
                    .map(|c| param("shift", c, *shift_um, "µm"))
                    .collect();
                v.push(param("after", "machine", *after_s, "s"));
                v
            }
        }
    }

    /// The `Z` change of a sag along Y (relative to the calibration's saddle
    /// position), µm; None for other effects.
    pub fn sag_profile_um(&self, truth: &Truth, y_mm: f64) -> Option<f64> {
        match self {
            Effect::Sag { sag_um } => Some(sag_um_at(truth, *sag_um, y_mm)),
            Effect::SagSkew { bend_um, sink_um } => {
                Some(sag_skew_um(truth, *bend_um, *sink_um, y_mm))
            }
            _ => None,
        }
    }
}
