//! The terms of the effects of an effects file (plan format 2): what each
//! effect the diagnosis found needs in the plan so that the compensation
//! subtracts it before the axes move.
//!
//! | effect | in the plan |
//! | --- | --- |
//! | reversal | the drive's own tables per direction: `±B/2` added to the error before inversion |
//! | servo lag | `k · v_cmd · 10⁻³` on the drive, `−B0 · d(v_cmd)` with `B0 = k·f_ref/1000` and `d` the direction outside the hysteresis band (0 at rest), and `−offset` |
//! | thermal (temperature) | `−α · (q − q_ref) · 10⁻³ · (T − T_ref)` on the drive |
//! | thermal (warm-up) | `−G · (q − q_ref) · 10⁻³ · w(t_on)`, `w = 1 − e^(−t/τ)` as a time table |
//! | pitch | `−A·sin(2π q/lead + φ)` as a periodic table of one lead |
//! | racking (linear) | `∓γ·L/2 · x · 10⁻⁶` on X1 / X2: the beam turned back |
//! | racking (drive difference) | `±c/2 · (EXX2 − EXX1)(x)` on X1 / X2 from direct tables |
//! | sag | a 2-D table of the Z offset over (x, y) on the Z drive |
//! | abbe | the lever added to the tool offset of the angle × lever terms |
//!
//! The signs follow from the contract's tool-centre relation `TX = EXX1·(½
//! − η) + EXX2·(½ + η) + …`: offsets `∓A` on X1 / X2 change TX by `2Aη`.

use super::ir::*;
use crate::core::components::{Axis, Component};
use crate::core::error::{PlanError, Result};
use crate::core::machine::{CamInterpolation, Machine};
use crate::effects::file::{Compensation, Sensor};
use crate::effects::{Drive, SagShape};
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// Node spacing of a warm-up table, in time constants: the linear
/// interpolation error of `1 − e^(−t/τ)` is at most `h²/(8τ²)` = 3.1·10⁻⁴.
const WARMUP_STEPS_PER_TAU: f64 = 20.0;
/// Time constants a warm-up table spans: past it the held end value is off
/// by `e^(−9.25)` < 10⁻⁴.
const WARMUP_SPAN_TAU: f64 = 9.25;

/// What the effects change in the drives' own tables: the extra error per
/// direction `[+, −]` (µm) of each positioning component, added to its
/// curve before the inverse table is built.
pub(super) fn own_shifts(effects: &[Compensation]) -> BTreeMap<Component, [f64; 2]> {
    let mut out: BTreeMap<Component, [f64; 2]> = BTreeMap::new();
    for e in effects {
        let (drive, [f, r]) = match *e {
            Compensation::Reversal {
                drive,
                b_um,
                offset_um,
            } => (drive, [offset_um + 0.5 * b_um, offset_um - 0.5 * b_um]),
            // A servo lag's direction-signed part is not a table shift: it
            // goes with the motion (a direction input, 0 at rest), see
            // `add_terms`.
            _ => continue,
        };
        let s = out.entry(drive.component()).or_insert([0.0; 2]);
        s[0] += f;
        s[1] += r;
    }
    out
}

/// The lever the Abbe effects add to the tool offset, mm.
pub(super) fn abbe_lever_mm(effects: &[Compensation]) -> [f64; 3] {
    let mut l = [0.0; 3];
    for e in effects {
        if let Compensation::Abbe { lever_mm } = e {
            for (a, b) in l.iter_mut().zip(lever_mm) {
                *a += b;
            }
        }
    }
    l
}

/// The slave of a drive (X1, X2, Y, Z order as `build_plan` makes them).
fn slave_name(d: Drive) -> &'static str {
    match d {
        Drive::X1 => "X1",
        Drive::X2 => "X2",
        Drive::Y => "Y",
        Drive::Z => "Z",
    }
}

fn master_of(d: Drive) -> Axis {
    Axis::ALL[d.axis()]
}

/// A term of an effect.
fn term(component: Component, source: Source, gain: f64, effect: &Compensation) -> Term {
    Term {
        component,
        source,
        gain,
        lever: None,
        input: None,
        effect: Some(effect.name().to_string()),
    }
}

/// The components whose direct tables the effects read (built by the
/// caller with the plan's other tables), each with the index of the first
/// effect that needs it.
pub(super) fn direct_tables(effects: &[Compensation]) -> Vec<(usize, Component)> {
    match effects
        .iter()
        .position(|e| matches!(e, Compensation::RackingDriveDifference { .. }))
    {
        Some(i) => vec![(i, Component::EXX1), (i, Component::EXX2)],
        None => Vec::new(),
    }
}

/// Adds the effects' own terms and tables to `plan` (slaves already built);
/// `direct` holds the index in the plan's tables of each component of
/// [`direct_tables`].
pub(super) fn add_terms(
    plan: &mut CompensationPlan,
    effects: &[Compensation],
    machine: &Machine,
    temperature_range_c: [f64; 2],
    direct: &BTreeMap<Component, usize>,
) -> Result<()> {
    for (entry, e) in effects.iter().enumerate() {
        let effect_err = |message: String| PlanError::Effect { entry, message };
        let terms: Vec<(&str, Term)> =
            match *e {
                Compensation::Reversal { .. } | Compensation::Abbe { .. } => Vec::new(),
                // The error −k·v/1000 + B0·sign(v) + offset, B0 = k·f_ref/1000,
                // taken back: the lag while the drive moves, the direction part
                // only outside the hysteresis band (a drive at rest has no
                // following error), and what both directions share always.
                Compensation::ServoLag {
                    drive,
                    um_per_m_min,
                    reference_feed_mm_min,
                    offset_um,
                } => {
                    let axis = master_of(drive);
                    let mut lag = term(
                        drive.component(),
                        Source::Constant {
                            value: um_per_m_min,
                        },
                        1.0,
                        e,
                    );
                    lag.input = Some(Input::Velocity { axis });
                    let mut out = vec![(slave_name(drive), lag)];
                    let b0_um = um_per_m_min * reference_feed_mm_min / 1000.0;
                    if b0_um != 0.0 {
                        let mut t = term(
                            drive.component(),
                            Source::Constant { value: b0_um },
                            -1.0,
                            e,
                        );
                        t.input = Some(Input::Direction { axis });
                        out.push((slave_name(drive), t));
                    }
                    if offset_um != 0.0 {
                        let t = term(
                            drive.component(),
                            Source::Constant { value: offset_um },
                            -1.0,
                            e,
                        );
                        out.push((slave_name(drive), t));
                    }
                    out
                }
                Compensation::ThermalTemperature {
                    drive,
                    um_per_m_per_k,
                    reference_c,
                    position_ref_mm,
                    sensor,
                } => {
                    let index = temperature_input(plan, sensor, reference_c, temperature_range_c)
                        .map_err(effect_err)?;
                    let mut t = term(
                        drive.component(),
                        Source::Constant {
                            value: um_per_m_per_k,
                        },
                        -1.0,
                        e,
                    );
                    t.lever = Some(Lever {
                        axis: Some(master_of(drive)),
                        offset_mm: -position_ref_mm,
                    });
                    t.input = Some(Input::Temperature {
                        sensor: index,
                        reference_c,
                    });
                    vec![(slave_name(drive), t)]
                }
                Compensation::ThermalWarmup {
                    drive,
                    um_per_m,
                    tau_s,
                    position_ref_mm,
                } => {
                    let t = time_term(
                        plan,
                        drive,
                        warmup_table(drive, tau_s),
                        -um_per_m,
                        position_ref_mm,
                        e,
                    );
                    vec![(slave_name(drive), t)]
                }
                Compensation::ThermalRate {
                    drive,
                    um_per_m_per_h,
                    until_s: Some(until_s),
                } => {
                    let t = time_term(
                        plan,
                        drive,
                        rate_table(drive, until_s),
                        -um_per_m_per_h,
                        0.0,
                        e,
                    );
                    vec![(slave_name(drive), t)]
                }
                Compensation::ThermalRate { until_s: None, .. } => return Err(effect_err(
                    "thermal_drift of the rate form without `until_s` grows without end: a plan \
                     cannot hold it (give `until_s`, the last time the data saw, or a temperature \
                     or a warm-up form)"
                        .into(),
                )
                .into()),
                Compensation::Pitch {
                    drive,
                    amplitude_um,
                    lead_mm,
                    phase_rad,
                    points_per_lead,
                } => {
                    let table = plan.periodic_tables.len();
                    plan.periodic_tables.push(pitch_table(
                        drive,
                        amplitude_um,
                        lead_mm,
                        phase_rad,
                        points_per_lead,
                    ));
                    let t = term(drive.component(), Source::Periodic { table }, 1.0, e);
                    vec![(slave_name(drive), t)]
                }
                Compensation::RackingLinear { urad_per_m, y_c_mm } => {
                    // TX = −γ·x·(y − y_c')·10⁻⁶ = −γ·x·η·L·10⁻⁶ − γ·x·(y_c − y_c')·10⁻⁶:
                    // ∓A on X1 / X2 with A = γ·L/2·x·10⁻⁶ turns the beam back,
                    // and the part that does not depend on y moves both drives.
                    let g = &machine.gantry;
                    let shift_mm = g.drive_centre_y_mm - y_c_mm.unwrap_or(g.drive_centre_y_mm);
                    let mk = |value: f64, gain: f64| {
                        let mut t = term(Component::TX, Source::Constant { value }, gain, e);
                        t.lever = Some(Lever {
                            axis: Some(Axis::X),
                            offset_mm: 0.0,
                        });
                        t
                    };
                    let a = urad_per_m * g.drive_spacing_mm / 2.0 * 1e-3;
                    let mut v = vec![("X1", mk(a, -1.0)), ("X2", mk(a, 1.0))];
                    if shift_mm != 0.0 {
                        let b = urad_per_m * shift_mm * 1e-3;
                        v.push(("X1", mk(b, 1.0)));
                        v.push(("X2", mk(b, 1.0)));
                    }
                    v
                }
                Compensation::RackingDriveDifference { factor } => {
                    let index = |c: Component| {
                        direct.get(&c).copied().ok_or_else(|| {
                            effect_err(format!(
                            "racking as a multiple of the drive difference needs the calibrated \
                             {c} (no data of it)"
                        ))
                        })
                    };
                    let (e1, e2) = (index(Component::EXX1)?, index(Component::EXX2)?);
                    let h = 0.5 * factor;
                    let mk = |table: usize, c: Component, gain: f64| {
                        term(c, Source::Table { table }, gain, e)
                    };
                    vec![
                        ("X1", mk(e2, Component::EXX2, h)),
                        ("X1", mk(e1, Component::EXX1, -h)),
                        ("X2", mk(e2, Component::EXX2, -h)),
                        ("X2", mk(e1, Component::EXX1, h)),
                    ]
                }
                Compensation::Sag {
                    sag_um,
                    y0_mm,
                    span_mm,
                    shape,
                    reference_y_mm,
                    sag_at_x_end_um,
                    supports_um,
                } => {
                    let table = plan.tables_2d.len();
                    plan.tables_2d.push(sag_table(
                        machine,
                        [sag_um, sag_at_x_end_um.unwrap_or(sag_um)],
                        y0_mm,
                        span_mm,
                        shape,
                        reference_y_mm,
                        supports_um,
                    ));
                    vec![("Z", term(Component::TZ, Source::Table2d { table }, 1.0, e))]
                }
            };
        for (name, t) in terms {
            let Some(s) = plan.slaves.iter_mut().find(|s| s.name == name) else {
                return Err(effect_err(format!(
                    "{} acts on drive {name}, which the plan has no slave for (no data of its \
                     positioning component)",
                    e.name()
                ))
                .into());
            };
            s.terms.push(t);
        }
    }
    Ok(())
}

/// The index of the temperature input of `sensor`, created on first use.
fn temperature_input(
    plan: &mut CompensationPlan,
    sensor: Sensor,
    reference_c: f64,
    range_c: [f64; 2],
) -> std::result::Result<usize, String> {
    let name = sensor.key().to_ascii_uppercase();
    if let Some(i) = plan.temperatures.iter().position(|t| t.name == name) {
        return Ok(i);
    }
    if plan.temperatures.len() == MAX_TEMPERATURES {
        return Err(format!(
            "more than {MAX_TEMPERATURES} temperature inputs (the runtime's limit)"
        ));
    }
    plan.temperatures.push(TemperatureInput {
        name,
        min_c: range_c[0],
        max_c: range_c[1],
        initial_c: reference_c.clamp(range_c[0], range_c[1]),
    });
    Ok(plan.temperatures.len() - 1)
}

/// The warm-up factor `w(t) = 1 − e^(−t/τ)` over `[0, 9.25 τ]` every τ/20:
/// linear interpolation within `max|w''| h²/8 = 1/3200`, the held end within
/// `e^(−9.25)`; the bound is their sum (dimensionless).
fn warmup_table(drive: Drive, tau_s: f64) -> TimeTable {
    let spacing_s = tau_s / WARMUP_STEPS_PER_TAU;
    let n = (WARMUP_SPAN_TAU * WARMUP_STEPS_PER_TAU).ceil() as usize + 1;
    let values = (0..n)
        .map(|i| 1.0 - (-(i as f64) * spacing_s / tau_s).exp())
        .collect();
    let interp = 1.0 / (8.0 * WARMUP_STEPS_PER_TAU * WARMUP_STEPS_PER_TAU);
    let tail = (-((n - 1) as f64) / WARMUP_STEPS_PER_TAU).exp();
    TimeTable {
        name: format!("WARMUP_{}", slave_name(drive)),
        spacing_s,
        values,
        interp_bound: interp + tail,
    }
}

/// `table` added to the plan and the term `gain · (q − q_ref) · table(t_on)`
/// of `drive` (q its master position, mm).
fn time_term(
    plan: &mut CompensationPlan,
    drive: Drive,
    table: TimeTable,
    gain: f64,
    position_ref_mm: f64,
    e: &Compensation,
) -> Term {
    let index = plan.time_tables.len();
    plan.time_tables.push(table);
    let mut t = term(
        drive.component(),
        Source::TimeTable { table: index },
        gain,
        e,
    );
    t.lever = Some(Lever {
        axis: Some(master_of(drive)),
        offset_mm: -position_ref_mm,
    });
    t
}

/// The hours since power-on up to `until_s`, then held: two points, whose
/// linear interpolation is the line itself (bound 0).
fn rate_table(drive: Drive, until_s: f64) -> TimeTable {
    TimeTable {
        name: format!("RATE_{}", slave_name(drive)),
        spacing_s: until_s,
        values: vec![0.0, until_s / 3600.0],
        interp_bound: 0.0,
    }
}

/// One lead of the offset `−A·sin(2π q/lead + φ)`, cubic Hermite from the
/// exact slopes: the error is at most `h⁴/384 · max|f⁗| = A (2π/n)⁴/384`.
fn pitch_table(
    drive: Drive,
    amplitude_um: f64,
    lead_mm: f64,
    phase_rad: f64,
    n: u32,
) -> PeriodicTable {
    let n = n as usize;
    let h = lead_mm / n as f64;
    let w = TAU / lead_mm;
    let values = (0..n)
        .map(|i| -amplitude_um * (w * h * i as f64 + phase_rad).sin())
        .collect();
    let slopes = (0..n)
        .map(|i| -amplitude_um * w * (w * h * i as f64 + phase_rad).cos())
        .collect();
    PeriodicTable {
        name: format!("PITCH_{}", slave_name(drive)),
        component: drive.component(),
        master: master_of(drive),
        lead_mm,
        origin_mm: 0.0,
        interpolation: CamInterpolation::Cubic,
        values,
        slopes,
        interp_bound: amplitude_um.abs() * (TAU / n as f64).powi(4) / 384.0,
    }
}

/// The Z offset of a sag over (x, y): `s(x) · (g(u(y)) − g(u(y_ref)))`,
/// `s` linear from `sizes[0]` at x = 0 to `sizes[1]` at the X stroke, `g`
/// the shape. Bilinear interpolation is exact along x (linear) and within
/// `max|s| · (h²/8 · max|g''| + h/4 · the slope jump of a span end inside
/// the grid)` along y, on the Y axis's cam spacing.
fn sag_table(
    machine: &Machine,
    sizes: [f64; 2],
    y0_mm: f64,
    span_mm: f64,
    shape: SagShape,
    reference_y_mm: Option<f64>,
    supports_um: [f64; 2],
) -> Table2d {
    let sx = machine.axes.x.stroke_mm;
    let cy = &machine.axes.y;
    let ny = ((cy.stroke_mm / cy.cam_spacing_mm).ceil() as usize).max(1) + 1;
    let hy = cy.stroke_mm / (ny - 1) as f64;
    let g = |y: f64| shape.at((y - y0_mm) / span_mm);
    let g_ref = reference_y_mm.map_or(0.0, g);
    // The supports' sinking, the same at every x: S1·(1 − u)² + S2·u²
    // (u clamped to the span, as the diagnosis's columns have it).
    let [s1, s2] = supports_um;
    let sink = |y: f64| {
        let u = ((y - y0_mm) / span_mm).clamp(0.0, 1.0);
        s1 * (1.0 - u) * (1.0 - u) + s2 * u * u
    };
    let sink_ref = reference_y_mm.map_or(0.0, sink);
    let mut values = Vec::with_capacity(2 * ny);
    for j in 0..ny {
        let y = hy * j as f64;
        let d = g(y) - g_ref;
        let e = sink(y) - sink_ref;
        values.push(sizes[0] * d + e);
        values.push(sizes[1] * d + e);
    }
    // max|g''| over the span, per mm²: the second derivative of the shape
    // in u over span².
    let g2 = shape.max_second_derivative() / (span_mm * span_mm);
    let ends_inside = [y0_mm, y0_mm + span_mm]
        .iter()
        .filter(|&&y| y > 0.0 && y < cy.stroke_mm)
        .count() as f64;
    let jump = shape.end_slope() / span_mm;
    let s_max = sizes[0].abs().max(sizes[1].abs());
    Table2d {
        name: "SAG".into(),
        component: Component::TZ,
        masters: [Axis::X, Axis::Y],
        start_mm: [0.0, 0.0],
        spacing_mm: [sx, hy],
        len: [2, ny],
        values,
        // The supports' part: |d²/dy²| ≤ 2(|S1| + |S2|)/span², and a slope
        // jump of at most 2·max(|S1|, |S2|)/span where the span ends inside.
        interp_bound: s_max * (hy * hy / 8.0 * g2 + ends_inside * hy / 4.0 * jump)
            + hy * hy / 8.0 * 2.0 * (s1.abs() + s2.abs()) / (span_mm * span_mm)
            + ends_inside * hy / 4.0 * 2.0 * s1.abs().max(s2.abs()) / span_mm,
    }
}

/// What a plan's effect terms add to each slave's interpolation bound, µm:
/// the table bounds times the largest lever and input they are multiplied
/// by over the strokes (temperatures over their valid range).
pub(super) fn bound_um(plan: &CompensationPlan, t: &Term, machine: &Machine) -> f64 {
    let table_bound = match &t.source {
        Source::Periodic { table } => plan.periodic_tables[*table].interp_bound,
        Source::Table2d { table } => plan.tables_2d[*table].interp_bound,
        Source::TimeTable { table } => plan.time_tables[*table].interp_bound,
        Source::Table { .. } | Source::Constant { .. } => return 0.0,
    };
    let lever = t.lever.as_ref().map_or(1.0, |l| {
        1e-3 * (l.offset_mm.abs() + l.axis.map_or(0.0, |a| machine.axes.get(a).stroke_mm))
    });
    let input = match &t.input {
        None => 1.0,
        Some(Input::Velocity { axis }) => 1e-3 * machine.axes.get(*axis).max_feed_mm_min,
        Some(Input::Direction { .. }) => 1.0,
        Some(Input::Temperature {
            sensor,
            reference_c,
        }) => {
            let s = &plan.temperatures[*sensor];
            (s.max_c - reference_c)
                .abs()
                .max((s.min_c - reference_c).abs())
        }
    };
    t.gain.abs() * table_bound * lever * input
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warmup_table_is_within_its_bound() {
        let t = warmup_table(Drive::X1, 3600.0);
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let s = k as f64 * 3.0;
            let exact = 1.0 - (-s / 3600.0f64).exp();
            worst = worst.max((t.interpolate(s) - exact).abs());
        }
        assert!(worst <= t.interp_bound, "{worst} > {}", t.interp_bound);
        // The bound is not loose by more than the tail's share.
        assert!(worst > 0.5 * (1.0 / 3200.0), "{worst}");
    }

    #[test]
    fn pitch_table_is_within_its_bound_over_many_leads() {
        let t = pitch_table(Drive::X1, 2.0, 16.0, 0.7, 12);
        let mut worst: f64 = 0.0;
        for k in 0..40_000 {
            let q = k as f64 * 0.05;
            let exact = -2.0 * (TAU * q / 16.0 + 0.7).sin();
            worst = worst.max((t.interpolate(q) - exact).abs());
        }
        assert!(worst <= t.interp_bound, "{worst} > {}", t.interp_bound);
        assert!(
            worst > 0.1 * t.interp_bound,
            "{worst} vs {}",
            t.interp_bound
        );
    }

    #[test]
    fn sag_table_is_within_its_bound() {
        let m = Machine::builtin();
        for (shape, y0, span, yref, [s1, s2]) in [
            (SagShape::PointLoad, -100.0, 1200.0, Some(500.0), [0.0, 0.0]),
            (SagShape::Parabola, 100.0, 700.0, None, [0.0, 0.0]),
            (SagShape::PointLoad, 150.0, 700.0, Some(420.0), [4.0, -2.5]),
        ] {
            let t = sag_table(&m, [12.0, 15.0], y0, span, shape, yref, [s1, s2]);
            let g = |y: f64| shape.at((y - y0) / span);
            // The supports' sinking, written from the file's form.
            let sink = |y: f64| {
                let u = ((y - y0) / span).clamp(0.0, 1.0);
                s1 * (1.0 - u).powi(2) + s2 * u.powi(2)
            };
            let mut worst: f64 = 0.0;
            for i in 0..=40 {
                for j in 0..=2000 {
                    let (x, y) = (50.0 * i as f64, 0.5 * j as f64);
                    let s = 12.0 + 3.0 * x / 2000.0;
                    let exact = s * (g(y) - yref.map_or(0.0, g)) + sink(y) - yref.map_or(0.0, sink);
                    worst = worst.max((t.interpolate(x, y) - exact).abs());
                }
            }
            assert!(
                worst <= t.interp_bound,
                "{shape:?}: {worst} > {}",
                t.interp_bound
            );
        }
    }

    #[test]
    fn reversal_shifts_the_own_tables_per_direction_and_servo_lag_does_not() {
        let s = own_shifts(&[
            Compensation::Reversal {
                drive: Drive::Y,
                b_um: 3.0,
                offset_um: 0.0,
            },
            Compensation::ServoLag {
                drive: Drive::Y,
                um_per_m_min: 2.0,
                reference_feed_mm_min: 1500.0,
                offset_um: 0.0,
            },
        ]);
        // B/2 = 1.5 per direction; the lag's B0 goes with the motion.
        assert_eq!(s[&Component::EYY], [1.5, -1.5]);
        let s = own_shifts(&[Compensation::Reversal {
            drive: Drive::X2,
            b_um: 3.0,
            offset_um: -1.5,
        }]);
        // A forward calibration holds the + run: all of B moving −.
        assert_eq!(s[&Component::EXX2], [0.0, -3.0]);
    }
}
