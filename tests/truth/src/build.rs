//! Building one case: the machine, the two campaigns, the effects at their
//! sizes, the held-out states and the expected diagnosis.
//!
//! The legacy kinds on the varied geometry ([`crate::KINDS`]) are built with
//! the very draws of the first suite, so a seed gives the same cases as
//! before; every other case (new kinds, pairs, the wide geometry) is of the
//! field style: one or two calibration passes in random order, angular
//! components at coarse steps with 0.2–0.3 µrad noise. Held-out states come
//! from a stream of their own, so they change no campaign.

use crate::effect::{Drive, Effect, Point};
use crate::expect::EffectTruth;
use crate::held_out;
use crate::machine::TruthMachine;
use crate::plan::{near, schedule, targets, Run, RunSpec};
use crate::rng::{hash_str, splitmix64, Rng};
use crate::truth::{is_angular, wide_steps, Axis, Geometry, Truth, CURVE_COMPONENTS, SQUARENESS};
use crate::{Campaign, CaseSpec, Expect, Options, KINDS};

/// Held-out states per case.
pub const HELD_OUT_STATES: usize = 160;

/// Salt of the held-out states' stream.
const HELD_OUT_SALT: u64 = 0x4845_4C44_5F4F_5554;

/// The seed of one case: independent of the other kinds and cases, so
/// adding a kind or changing the suite size does not change existing cases.
fn case_seed(kind: &str, index: usize, seed: u64) -> u64 {
    let mut s =
        hash_str(kind) ^ seed.rotate_left(29) ^ (index as u64).wrapping_mul(0xA24B_AED4_963E_E407);
    splitmix64(&mut s)
}

/// Linear positioning components and their drives.
const POSITIONING: [(&str, Drive); 4] = [
    ("EXX1", Drive::X1),
    ("EXX2", Drive::X2),
    ("EYY", Drive::Y),
    ("EZZ", Drive::Z),
];

/// Contract order of all names, for sorted component lists.
const ORDER: [&str; 25] = [
    "EXX1", "EXX2", "EYY", "EZZ", "EYX", "EZX", "EXY", "EZY", "EXZ", "EYZ", "EAX", "EBX", "ECX",
    "EAY", "EBY", "ECY", "EAZ", "EBZ", "ECZ", "EC0Y", "EB0Z", "EA0Z", "TX", "TY", "TZ",
];

/// Pitch cases: the screw and the fine step that resolves its lead.
#[derive(Debug, Clone, Copy)]
struct Screw {
    drive: Drive,
    lead_mm: f64,
    fine_step_mm: f64,
}

/// The kind of a case resolved into the effect kinds it holds (internal
/// names: the single kinds, `pitch_fine` for a pair's pitch, a racking or
/// sag form drawn for a pair's racking or sag).
fn members(kind: &str, rng: &mut Rng) -> Vec<&'static str> {
    let Some((a, b)) = kind.split_once('+') else {
        let k = crate::SINGLE_KINDS
            .iter()
            .copied()
            .find(|k| *k == kind)
            .unwrap_or_else(|| panic!("unknown case kind {kind}"));
        return vec![k];
    };
    [a, b]
        .into_iter()
        .map(|m| match m {
            "pitch" => "pitch_fine",
            "racking" => {
                if rng.chance(0.5) {
                    "racking"
                } else {
                    "racking_beam"
                }
            }
            "sag" => {
                if rng.chance(0.5) {
                    "sag"
                } else {
                    "sag_skew"
                }
            }
            other => crate::PAIR_MEMBERS
                .iter()
                .copied()
                .find(|k| *k == other)
                .unwrap_or_else(|| panic!("unknown pair member {other}")),
        })
        .collect()
}

/// The screw of a pitch case: lead, drive and the fine step that resolves it
/// (the wide machine takes only leads its strokes' step options allow).
fn draw_screw(members: &[&str], rng: &mut Rng, geometry: Geometry) -> Option<Screw> {
    if !members.iter().any(|m| m.starts_with("pitch")) {
        return None;
    }
    let leads: Vec<f64> = [5.0, 10.0, 16.0, 20.0, 25.0, 32.0, 40.0].to_vec();
    let (lead_mm, drive) = match geometry {
        Geometry::Varied => {
            let lead_mm = rng.pick(&leads);
            (lead_mm, rng.pick(&[Drive::X1, Drive::X2, Drive::Y]))
        }
        Geometry::Wide => {
            let drive = rng.pick(&[Drive::X1, Drive::X2, Drive::Y]);
            let ok: Vec<f64> = leads
                .into_iter()
                .filter(|p| !wide_steps(drive.axis(), Some(*p)).is_empty())
                .collect();
            (rng.pick(&ok), drive)
        }
    };
    let fine: Vec<f64> = [0.5, 1.0, 1.25, 2.0, 2.5, 4.0, 5.0, 8.0, 10.0]
        .into_iter()
        .filter(|s| *s >= lead_mm / 10.0 && *s <= lead_mm / 3.5)
        .collect();
    let fine_step_mm = rng.pick(&fine);
    Some(Screw {
        drive,
        lead_mm,
        fine_step_mm,
    })
}

/// The machine of a case: the legacy draws (the calibration grid of the
/// screw's axis aligned with the lead, standard leads dividing the usual
/// spacings, so coarse runs see only a constant the calibration absorbs) or
/// the field style's.
fn draw_truth(legacy: bool, geometry: Geometry, rng: &mut Rng, screw: Option<Screw>) -> Truth {
    if !legacy {
        return Truth::field(rng, geometry, screw.map(|s| (s.drive.axis(), s.lead_mm)));
    }
    let align = |rng: &mut Rng, lo: f64, hi: f64, axis: Axis| {
        screw
            .filter(|s| s.drive.axis() == axis)
            .map(|s| s.lead_mm * (rng.range(lo, hi) / s.lead_mm).round().max(1.0))
    };
    let x_step = align(rng, 100.0, 200.0, Axis::X);
    let y_step = align(rng, 50.0, 100.0, Axis::Y);
    Truth::random(rng, x_step, y_step)
}

/// How the effects of a case are sized: a single effect's RMS where it
/// shows is `ratio` × noise; a pair's smaller one `ratio` (10–14) × noise
/// there, the larger `pair_ratio` × the smaller's contribution (RMS over all
/// real points), and at least 10 × noise where it shows.
#[derive(Debug, Clone, Copy)]
struct Sizing {
    ratio: f64,
    pair_ratio: f64,
    larger: usize,
}

/// One case (see [`crate::case`]).
pub fn build(spec: &CaseSpec, opts: Options) -> Campaign {
    let legacy = spec.geometry == Geometry::Varied && KINDS.contains(&spec.kind.as_str());
    let kind =
        crate::kind_name(&spec.kind).unwrap_or_else(|| panic!("unknown case kind {}", spec.kind));
    let key = match spec.geometry {
        Geometry::Varied => kind.to_string(),
        Geometry::Wide => format!("wide-{kind}"),
    };
    let name = format!("{key}-{:02}", spec.index);
    let cs = case_seed(&key, spec.index, spec.seed);
    let mut rng = Rng::new(cs);
    let members = members(kind, &mut rng);
    let screw = draw_screw(&members, &mut rng, spec.geometry);
    let mut truth = draw_truth(legacy, spec.geometry, &mut rng, screw);
    let passes = if legacy { 1 } else { rng.int(1, 2) };
    let repeats = rng.chance(0.5);
    let temp_logged = if members.contains(&"thermal_temp") {
        true
    } else if members.contains(&"thermal_time") {
        false
    } else {
        rng.chance(1.0 / 3.0)
    };
    let sizing = if members.len() == 1 {
        Sizing {
            ratio: rng.range(3.0, 10.0),
            pair_ratio: 1.0,
            larger: 0,
        }
    } else {
        Sizing {
            ratio: rng.range(10.0, 14.0),
            pair_ratio: rng.range(1.5, 4.0),
            larger: rng.int(0, 1),
        }
    };
    let drawn: Vec<(Effect, f64)> = members
        .iter()
        .map(|m| draw_effect(m, &truth, &mut rng, screw, legacy))
        .collect();
    let mut effects: Vec<Effect> = drawn.iter().map(|d| d.0.clone()).collect();

    let cal_specs = plan_calibration(&truth, &effects, &mut rng, screw, passes);
    let real_specs = plan_real(&members, &truth, &mut rng, screw);
    let real_specs: Vec<(RunSpec, usize)> = real_specs
        .into_iter()
        .map(|s| {
            let n = if repeats { rng.int(2, 3) } else { 1 };
            (s, n)
        })
        .collect();
    let cal_runs = schedule(cal_specs, &mut rng, !legacy, "cal-");
    let real_runs = schedule(real_specs, &mut rng, true, "");
    let duration_s = real_runs.last().map(Run::end_s).unwrap_or(1.0);
    for (e, (_, frac)) in effects.iter_mut().zip(&drawn) {
        set_times(e, *frac, duration_s, &real_runs);
    }
    let climate = Climate {
        logged: temp_logged,
        cal_c: truth.cal_temp_c,
        start_offset_c: rng.range(-0.15, 0.15),
        rise_c: rng.range(1.5, 5.0),
        tau_s: rng.range(0.15, 0.4) * duration_s,
    };
    let cal_points = points(&cal_runs, &climate, false);
    let real_points = points(&real_runs, &climate, true);
    size_effects(&mut effects, &mut truth, &real_points, sizing, &name);
    // Exact at 1: the default cases stay as they were.
    for e in effects.iter_mut() {
        scale_effect(e, &mut truth, opts.effect_scale);
    }
    // By contribution, largest first (a single effect stays where it is).
    let contribution: Vec<f64> = effects
        .iter()
        .map(|e| all_rms(e, &truth, &real_points))
        .collect();
    let mut order: Vec<usize> = (0..effects.len()).collect();
    order.sort_by(|a, b| contribution[*b].total_cmp(&contribution[*a]));
    let effects: Vec<Effect> = order.iter().map(|i| effects[*i].clone()).collect();

    let expect = expected(kind, &effects, &truth, &real_points, screw);
    let truths = effect_truths(&effects, &truth, &real_points);
    let notes = notes(
        legacy,
        &effects,
        &truth,
        &real_points,
        real_runs.len(),
        repeats,
        temp_logged,
        passes,
    );
    let applied: Vec<Effect> = match (opts.effect, opts.only_effect) {
        (false, _) => vec![],
        (true, Some(i)) => effects.get(i).cloned().into_iter().collect(),
        (true, None) => effects.clone(),
    };
    let calibration_csv = to_csv(
        &name,
        "calibration",
        &truth,
        &applied,
        &cal_points,
        &mut rng,
        opts,
    );
    let measured_csv = to_csv(
        &name,
        "real",
        &truth,
        &applied,
        &real_points,
        &mut rng,
        opts,
    );
    let machine = TruthMachine::new(truth.clone(), applied);
    let mut held = Rng::new(cs ^ HELD_OUT_SALT);
    let held_out = held_out::draw_states(&truth, duration_s, &mut held, HELD_OUT_STATES);
    Campaign {
        machine_toml: truth.machine_toml(&format!("truth-{}", name.replace('+', "-and-"))),
        held_out_csv: held_out::states_csv(&name, &held_out),
        held_out_truth_csv: held_out::truth_csv(&name, &machine, &held_out),
        name,
        kind,
        geometry: spec.geometry,
        index: spec.index,
        seed: spec.seed,
        calibration_csv,
        measured_csv,
        expect,
        effects: truths,
        notes,
        noise_um: truth.noise_um,
        noise_urad: truth.noise_urad,
        calibration_passes: passes,
        effect_scale: opts.effect_scale,
        effect_applied: opts.effect,
        machine,
        held_out,
        real_points,
    }
}

/// Time-dependent parameters, once the campaign's length is known.
fn set_times(effect: &mut Effect, time_frac: f64, duration_s: f64, real_runs: &[Run]) {
    match effect {
        Effect::ThermalTime { tau_s, .. } => *tau_s = (time_frac * duration_s).round(),
        Effect::Datum {
            after_s,
            components,
            ..
        } => {
            // Between two runs of the shifted components, so some runs of
            // each side exist whatever the order.
            let starts: Vec<f64> = real_runs
                .iter()
                .filter(|r| components.contains(&r.spec.component))
                .map(|r| r.start_s)
                .collect();
            let j = ((time_frac * starts.len() as f64).round() as usize).clamp(1, starts.len() - 1);
            *after_s = (0.5 * (starts[j - 1] + starts[j])).round();
        }
        _ => {}
    }
}

/// Scale an effect by `k`; an Abbe lever keeps its drawn length and the size
/// goes to the angular curves, which the calibration then measures at that
/// size.
fn scale_effect(e: &mut Effect, truth: &mut Truth, k: f64) {
    if matches!(e, Effect::Abbe { .. }) {
        truth.scale_angular(k);
    } else {
        e.scale(k);
    }
}

/// Bring the effects to their sizes (see [`Sizing`]).
fn size_effects(effects: &mut [Effect], truth: &mut Truth, pts: &[Point], s: Sizing, name: &str) {
    let sigma = truth.noise_um;
    for e in effects.iter() {
        if !matches!(e, Effect::None) {
            assert!(
                shown_rms(e, truth, pts) > 0.0,
                "{name}: the effect shows nowhere"
            );
        }
    }
    match effects {
        [] => {}
        [e] => {
            if !matches!(e, Effect::None) {
                let rms = shown_rms(e, truth, pts);
                scale_effect(e, truth, s.ratio * sigma / rms);
            }
        }
        [a, b] => {
            let (small, large) = if s.larger == 0 { (b, a) } else { (a, b) };
            let k = s.ratio * sigma / shown_rms(small, truth, pts);
            scale_effect(small, truth, k);
            let want = s.pair_ratio * all_rms(small, truth, pts);
            let k = want / all_rms(large, truth, pts);
            scale_effect(large, truth, k);
            let shown = shown_rms(large, truth, pts);
            if shown < 10.0 * sigma {
                let k = 10.0 * sigma / shown;
                scale_effect(small, truth, k);
                scale_effect(large, truth, k);
            }
        }
        _ => unreachable!("a case holds at most two effects"),
    }
}

/// The expected top cause: the largest effect.
fn expected(
    kind: &str,
    effects: &[Effect],
    truth: &Truth,
    pts: &[Point],
    screw: Option<Screw>,
) -> Expect {
    let top = effects.first().unwrap_or(&Effect::None);
    match (kind, top.contract_name()) {
        ("control", _) => Expect::None,
        (k, _) if k.starts_with("foreign") => Expect::Unexplained,
        (_, Some(e)) => Expect::Effect {
            effect: e,
            components: showing_components(top, truth, pts),
            period_mm: screw.filter(|_| e == "pitch_periodic").map(|s| s.lead_mm),
        },
        (k, None) => unreachable!("kind {k} without an effect"),
    }
}

/// The truth of every effect for `expect.json`, in the given order.
fn effect_truths(effects: &[Effect], truth: &Truth, pts: &[Point]) -> Vec<EffectTruth> {
    let ss: Vec<f64> = effects
        .iter()
        .map(|e| all_rms(e, truth, pts).powi(2))
        .collect();
    let total: f64 = ss.iter().sum();
    effects
        .iter()
        .filter(|e| !matches!(e, Effect::None))
        .zip(&ss)
        .map(|(e, s)| {
            let shown = shown_rms(e, truth, pts);
            EffectTruth {
                effect: e.contract_name().unwrap_or("unexplained"),
                form: e.form(),
                components: showing_components(e, truth, pts),
                parameters: e.parameters(truth),
                shown_rms_um: shown,
                rms_um: s.sqrt(),
                share: if total > 0.0 { s / total } else { 0.0 },
                ratio_to_noise: shown / truth.noise_um,
                sag_profile: sag_profile(e, truth),
            }
        })
        .collect()
}

/// A sag's Z change at the Y calibration targets: (y mm, µm).
fn sag_profile(e: &Effect, truth: &Truth) -> Vec<(f64, f64)> {
    truth
        .grid(Axis::Y)
        .into_iter()
        .filter_map(|y| e.sag_profile_um(truth, y).map(|v| (y, v)))
        .collect()
}

/// The truth in words: effect parameters with units, noise, size ratio.
#[allow(clippy::too_many_arguments)]
fn notes(
    legacy: bool,
    effects: &[Effect],
    truth: &Truth,
    pts: &[Point],
    runs: usize,
    repeats: bool,
    temp_logged: bool,
    passes: usize,
) -> String {
    let none = Effect::None;
    let describe = |e: &Effect| {
        let shown = shown_rms(e, truth, pts);
        format!(
            "{}; noise σ = {:.3} µm, {:.3} µrad; effect RMS = {:.3} µm = {:.2} σ over the runs where it shows",
            e.describe(),
            truth.noise_um,
            truth.noise_urad,
            shown,
            shown / truth.noise_um
        )
    };
    let head = if effects.is_empty() {
        describe(&none)
    } else if legacy {
        describe(&effects[0])
    } else {
        effects
            .iter()
            .map(|e| {
                let shown = shown_rms(e, truth, pts);
                format!(
                    "{} (RMS {:.3} µm = {:.2} σ where it shows)",
                    e.describe(),
                    shown,
                    shown / truth.noise_um
                )
            })
            .collect::<Vec<_>>()
            .join(" + ")
            + &format!(
                "; noise σ = {:.3} µm, {:.3} µrad",
                truth.noise_um, truth.noise_urad
            )
    };
    let mut s = format!(
        "{head}; {runs} real runs ({}), temperature {}",
        if repeats {
            "repeated conditions"
        } else {
            "one run per condition"
        },
        if temp_logged { "logged" } else { "not logged" },
    );
    if !legacy {
        s.push_str(&format!(
            "; calibration {passes} pass{} in random order, angular steps {} mm",
            if passes == 1 { "" } else { "es" },
            truth.angular_step_mm.map(|v| format!("{v}")).join("/")
        ));
    }
    s
}

/// The effect of a kind at a nominal size (scaled later), and the fraction of
/// the campaign's length for its time parameter (warm-up τ, datum change).
fn draw_effect(
    kind: &str,
    truth: &Truth,
    rng: &mut Rng,
    screw: Option<Screw>,
    legacy: bool,
) -> (Effect, f64) {
    let frac = match kind {
        "foreign_datum" => rng.range(0.35, 0.65),
        _ => rng.range(0.15, 0.4),
    };
    let x_pair = |rng: &mut Rng, k: f64| vec![(Drive::X1, k), (Drive::X2, k * rng.range(0.6, 1.4))];
    let e = match kind {
        "control" => Effect::None,
        "reversal" => {
            let beta = |rng: &mut Rng| rng.range(-0.3, 0.3);
            Effect::Reversal(match rng.int(0, 3) {
                0 => vec![
                    (Drive::X1, 1.0, beta(rng)),
                    (Drive::X2, rng.range(0.5, 1.5), beta(rng)),
                ],
                1 => vec![(Drive::X1, 1.0, beta(rng))],
                2 => vec![(Drive::Y, 1.0, beta(rng))],
                _ => vec![(Drive::Z, 1.0, beta(rng))],
            })
        }
        "servo_lag" => Effect::ServoLag(match rng.int(0, 3) {
            0 | 1 => x_pair(rng, 1.0),
            2 => vec![(Drive::Y, 1.0)],
            _ => vec![(Drive::Z, 1.0)],
        }),
        "thermal_temp" | "thermal_time" => {
            let drives = if rng.chance(0.7) {
                vec![Drive::X1, Drive::X2]
            } else {
                vec![Drive::Y]
            };
            let size = rng.sign();
            if kind == "thermal_temp" {
                Effect::ThermalTemp {
                    drives,
                    alpha_um_m_k: size,
                }
            } else {
                Effect::ThermalTime {
                    drives,
                    growth_um_m: size,
                    tau_s: 1.0,
                }
            }
        }
        "pitch_fine" | "pitch_sparse" => {
            let s = screw.unwrap_or_else(|| unreachable!("pitch kinds draw a screw"));
            Effect::Pitch {
                drive: s.drive,
                lead_mm: s.lead_mm,
                amp_um: 1.0,
                phase_rad: rng.range(0.0, std::f64::consts::TAU),
            }
        }
        "racking" => Effect::Racking {
            rho_urad: rng.sign(),
        },
        "racking_beam" => Effect::RackingBeam { c: rng.sign() },
        "sag" => Effect::Sag { sag_um: 1.0 },
        "sag_skew" => {
            // One support noticeably softer than the other.
            let soft = rng.range(0.4, 1.0);
            let stiff = rng.range(0.0, 0.15);
            Effect::SagSkew {
                bend_um: 1.0,
                sink_um: if rng.chance(0.5) {
                    [soft, stiff]
                } else {
                    [stiff, soft]
                },
            }
        }
        "abbe" if !legacy => {
            // A tool length (down), an arm along Y, less often along X.
            let len = rng.range(80.0, 400.0).round();
            let u = rng.unit();
            Effect::Abbe {
                lever_mm: if u < 0.4 {
                    [0.0, 0.0, -len]
                } else if u < 0.8 {
                    [0.0, rng.sign() * len, 0.0]
                } else {
                    [rng.sign() * len, 0.0, 0.0]
                },
            }
        }
        "abbe" => {
            // A tool length (pointing down) or a measuring arm along X or Y.
            let len = rng.range(50.0, 300.0).round();
            Effect::Abbe {
                lever_mm: match rng.int(0, 2) {
                    0 => [0.0, 0.0, -len],
                    1 => [0.0, rng.sign() * len, 0.0],
                    _ => [rng.sign() * len, 0.0, 0.0],
                },
            }
        }
        "foreign_step" => {
            let drive = rng.pick(&[Drive::X1, Drive::X2, Drive::Y]);
            let a = drive.axis().index();
            let n = (truth.stroke_mm[a] / truth.step_mm[a]).round();
            let k = (rng.range(0.3, 0.7) * n).floor();
            Effect::Step {
                drive,
                at_mm: (k + rng.range(0.2, 0.8)) * truth.step_mm[a],
                height_um: rng.sign(),
            }
        }
        "foreign_datum" => Effect::Datum {
            components: match rng.int(0, 3) {
                0 => vec!["TX"],
                1 => vec!["TY"],
                2 => vec!["TZ"],
                _ => vec!["TX", "TY", "TZ"],
            },
            after_s: 0.0,
            shift_um: rng.sign(),
        },
        other => unreachable!("unknown kind {other}"),
    };
    (e, frac)
}

/// Every component once under calibration conditions: calibration feed,
/// forward (some positioning components also backward, unless their drive
/// carries the reversal under test), other axes at the reference positions.
fn plan_calibration(
    truth: &Truth,
    effects: &[Effect],
    rng: &mut Rng,
    screw: Option<Screw>,
    passes: usize,
) -> Vec<(RunSpec, usize)> {
    let mut specs = Vec::new();
    let reversed_here = |name: &str| {
        effects.iter().any(|e| match e {
            Effect::Reversal(list) => list.iter().any(|(d, _, _)| d.component() == name),
            _ => false,
        })
    };
    for (name, axis) in CURVE_COMPONENTS {
        let a = axis.index();
        let positioning = POSITIONING.iter().any(|(n, _)| *n == name);
        let pitch_axis = screw.map(|s| s.drive.axis()) == Some(axis);
        let finer = positioning && !pitch_axis && rng.chance(0.3);
        let step = if finer {
            truth.step_mm[a] / 2.0
        } else if is_angular(name) {
            truth.angular_step_mm[a]
        } else {
            truth.step_mm[a]
        };
        let spec = RunSpec {
            component: name,
            axis,
            direction: 1.0,
            feed_mm_min: truth.cal_feed_mm_min[a],
            fixed_mm: truth.reference_mm,
            targets_mm: targets(0.0, truth.stroke_mm[a], step, usize::MAX),
            fine: false,
        };
        let both = positioning && rng.chance(0.4) && !reversed_here(name);
        if both {
            let mut back = spec.clone();
            back.direction = -1.0;
            specs.push((spec, passes));
            specs.push((back, passes));
        } else {
            specs.push((spec, passes));
        }
    }
    for (name, axis) in SQUARENESS {
        specs.push((
            RunSpec {
                component: name,
                axis,
                direction: 1.0,
                feed_mm_min: truth.cal_feed_mm_min[axis.index()],
                fixed_mm: [0.0; 3],
                targets_mm: vec![0.0],
                fine: false,
            },
            passes,
        ));
    }
    specs
}

/// The real campaign's conditions: positioning at other feeds and both
/// directions, straightness at other positions of the other axes, tool-centre
/// runs along every axis, plus what the kind needs to show itself.
fn plan_real(kinds: &[&str], truth: &Truth, rng: &mut Rng, screw: Option<Screw>) -> Vec<RunSpec> {
    let has = |k: &str| kinds.contains(&k);
    let mut specs = Vec::new();
    let grid = |axis: Axis| truth.grid(axis);
    let fine_window = |rng: &mut Rng, s: Screw| {
        let a = s.drive.axis().index();
        let max_points = 200;
        let window = (s.fine_step_mm * (max_points - 1) as f64).min(truth.stroke_mm[a]);
        let slots = ((truth.stroke_mm[a] - window) / truth.step_mm[a]).floor() as usize;
        let start = truth.step_mm[a] * rng.int(0, slots) as f64;
        targets(start, truth.stroke_mm[a], s.fine_step_mm, max_points)
    };
    let pitch_comp = screw.map(|s| s.drive.component());
    for (name, drive) in POSITIONING {
        let axis = drive.axis();
        let a = axis.index();
        let f_cal = truth.cal_feed_mm_min[a];
        let mut others: Vec<f64> = truth.feeds_mm_min[a]
            .iter()
            .copied()
            .filter(|f| *f != f_cal)
            .collect();
        rng.shuffle(&mut others);
        others.truncate(rng.int(1, 2));
        others.sort_by(f64::total_cmp);
        let mut conds = Vec::new();
        if rng.chance(0.6) {
            conds.push((1.0, f_cal));
        }
        conds.push((-1.0, f_cal));
        for f in others {
            conds.push((1.0, f));
            conds.push((-1.0, f));
        }
        let pitch_axis = screw.map(|s| s.drive.axis()) == Some(axis);
        for (direction, feed) in conds {
            let (targets_mm, fine) = match screw {
                Some(s) if has("pitch_fine") && pitch_comp == Some(name) => {
                    (fine_window(rng, s), true)
                }
                _ if !pitch_axis && rng.chance(0.15) => (
                    targets(0.0, truth.stroke_mm[a], truth.step_mm[a] / 2.0, usize::MAX),
                    false,
                ),
                _ => (grid(axis), false),
            };
            specs.push(RunSpec {
                component: name,
                axis,
                direction,
                feed_mm_min: feed,
                fixed_mm: truth.reference_mm,
                targets_mm,
                fine,
            });
        }
    }
    if let (Some(s), true) = (screw, has("pitch_sparse")) {
        for _ in 0..rng.int(1, 2) {
            let a = s.drive.axis().index();
            specs.push(RunSpec {
                component: s.drive.component(),
                axis: s.drive.axis(),
                direction: rng.sign(),
                feed_mm_min: rng.pick(&truth.feeds_mm_min[a]),
                fixed_mm: truth.reference_mm,
                targets_mm: fine_window(rng, s),
                fine: true,
            });
        }
    }

    // Straightness at other positions of the other axes.
    let other = |axis: Axis, frac: f64| {
        let v = near(truth, axis, frac);
        if v == truth.reference_mm[axis.index()] {
            near(
                truth,
                axis,
                if frac < 0.5 { frac + 0.2 } else { frac - 0.2 },
            )
        } else {
            v
        }
    };
    let mut straight = vec![
        ("EZX", Axis::X, Axis::Y, 0.2),
        ("EZX", Axis::X, Axis::Y, 0.8),
        ("EYX", Axis::X, Axis::Y, 0.7),
        ("EZY", Axis::Y, Axis::X, 0.3),
        ("EXY", Axis::Y, Axis::X, 0.75),
    ];
    if has("sag") || has("sag_skew") {
        straight.push(("EZX", Axis::X, Axis::Y, 0.5));
    }
    for (name, axis, at_axis, frac) in straight {
        let mut fixed = truth.reference_mm;
        fixed[at_axis.index()] = other(at_axis, frac);
        specs.push(RunSpec {
            component: name,
            axis,
            direction: if rng.chance(0.8) { 1.0 } else { -1.0 },
            feed_mm_min: truth.cal_feed_mm_min[axis.index()],
            fixed_mm: fixed,
            targets_mm: grid(axis),
            fine: false,
        });
    }

    // Tool-centre runs: (component, moving axis, fractions of the other axes).
    let mut tc: Vec<(&'static str, Axis, [f64; 3])> = vec![
        ("TX", Axis::X, [0.0, 0.1, -1.0]),
        ("TX", Axis::X, [0.0, 0.5, -1.0]),
        ("TX", Axis::X, [0.0, 0.9, -1.0]),
        ("TY", Axis::X, [0.0, 0.5, -1.0]),
        ("TZ", Axis::X, [0.0, 0.2, -1.0]),
        ("TZ", Axis::X, [0.0, 0.8, -1.0]),
        ("TX", Axis::Y, [0.25, 0.0, -1.0]),
        ("TX", Axis::Y, [0.75, 0.0, -1.0]),
        ("TY", Axis::Y, [0.5, 0.0, -1.0]),
        ("TZ", Axis::Y, [0.3, 0.0, -1.0]),
        ("TZ", Axis::Y, [0.7, 0.0, -1.0]),
        ("TX", Axis::Z, [0.5, 0.5, 0.0]),
        ("TY", Axis::Z, [0.5, 0.5, 0.0]),
        ("TZ", Axis::Z, [0.5, 0.5, 0.0]),
    ];
    for kind in kinds {
        match *kind {
            "racking" | "racking_beam" => {
                tc.push(("TX", Axis::X, [0.0, 0.3, -1.0]));
                tc.push(("TX", Axis::X, [0.0, 0.7, -1.0]));
            }
            "sag" | "sag_skew" => tc.push(("TZ", Axis::Y, [0.5, 0.0, -1.0])),
            "abbe" => {
                tc.push(("TX", Axis::Y, [0.5, 0.0, -1.0]));
                tc.push(("TY", Axis::X, [0.0, 0.2, -1.0]));
            }
            _ => {}
        }
    }
    let pitch_tc = screw.map(|s| match s.drive {
        Drive::Y => ("TY", Axis::Y),
        _ => ("TX", Axis::X),
    });
    for (name, axis, fracs) in tc {
        let mut fixed = [0.0; 3];
        for other_axis in Axis::ALL {
            let i = other_axis.index();
            // −1: the ram's height, at the top or mid-stroke.
            let f = if fracs[i] < 0.0 {
                rng.pick(&[0.0, 0.5])
            } else {
                fracs[i]
            };
            fixed[i] = near(truth, other_axis, f);
        }
        let a = axis.index();
        let (targets_mm, fine) = match screw {
            Some(s) if has("pitch_fine") && pitch_tc == Some((name, axis)) => {
                (fine_window(rng, s), true)
            }
            _ => (grid(axis), false),
        };
        specs.push(RunSpec {
            component: name,
            axis,
            direction: rng.sign(),
            feed_mm_min: rng.pick(&truth.feeds_mm_min[a]),
            fixed_mm: fixed,
            targets_mm,
            fine,
        });
    }
    specs
}

/// The machine temperature during the real campaign: a first-order warm-up
/// `T_cal + δ₀ + ΔT·(1 − e^(−t/τ))`; the calibration is at `T_cal`.
struct Climate {
    logged: bool,
    cal_c: f64,
    start_offset_c: f64,
    rise_c: f64,
    tau_s: f64,
}

impl Climate {
    fn at(&self, real: bool, t_s: f64) -> Option<f64> {
        if !self.logged {
            None
        } else if real {
            Some(self.cal_c + self.start_offset_c + self.rise_c * (1.0 - (-t_s / self.tau_s).exp()))
        } else {
            Some(self.cal_c)
        }
    }
}

fn points(runs: &[Run], climate: &Climate, real: bool) -> Vec<Point> {
    let mut out = Vec::new();
    for r in runs {
        for (s, t) in r.travel_targets().into_iter().zip(&r.times_s) {
            let mut pos = r.spec.fixed_mm;
            pos[r.spec.axis.index()] = s;
            out.push(Point {
                run: r.id.clone(),
                component: r.spec.component,
                axis: r.spec.axis,
                direction: r.spec.direction,
                feed_mm_min: r.spec.feed_mm_min,
                time_s: *t,
                run_start_s: r.start_s,
                temp_c: climate.at(real, *t),
                pos,
                real,
                fine: r.spec.fine,
            });
        }
    }
    out
}

/// RMS of the effect over the points of the runs where it is not zero, µm.
fn shown_rms(effect: &Effect, truth: &Truth, pts: &[Point]) -> f64 {
    let vals: Vec<f64> = pts.iter().map(|p| effect.value(truth, p)).collect();
    let mut showing = std::collections::BTreeSet::new();
    for (p, v) in pts.iter().zip(&vals) {
        if v.abs() > 1e-12 {
            showing.insert(p.run.as_str());
        }
    }
    let (mut ss, mut n) = (0.0, 0usize);
    for (p, v) in pts.iter().zip(&vals) {
        if showing.contains(p.run.as_str()) {
            ss += v * v;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        (ss / n as f64).sqrt()
    }
}

/// RMS of the effect over all points, µm (its contribution to the gap).
fn all_rms(effect: &Effect, truth: &Truth, pts: &[Point]) -> f64 {
    if pts.is_empty() {
        return 0.0;
    }
    let ss: f64 = pts.iter().map(|p| effect.value(truth, p).powi(2)).sum();
    (ss / pts.len() as f64).sqrt()
}

/// Components whose effect RMS is at least 30 % of the largest, in contract order.
fn showing_components(effect: &Effect, truth: &Truth, pts: &[Point]) -> Vec<String> {
    let rms: Vec<(&str, f64)> = ORDER
        .iter()
        .map(|c| {
            let own: Vec<Point> = pts.iter().filter(|p| p.component == *c).cloned().collect();
            (*c, shown_rms(effect, truth, &own))
        })
        .collect();
    let max = rms.iter().map(|r| r.1).fold(0.0, f64::max);
    rms.into_iter()
        .filter(|r| r.1 > 0.0 && r.1 >= 0.3 * max)
        .map(|r| r.0.to_string())
        .collect()
}

/// Text of a number that round-trips, without a negative zero.
fn num(v: f64) -> String {
    format!("{}", v + 0.0)
}

fn to_csv(
    name: &str,
    what: &str,
    truth: &Truth,
    effects: &[Effect],
    pts: &[Point],
    rng: &mut Rng,
    opts: Options,
) -> String {
    let mut s = format!(
        "# gantrycomp-truth case {name}: {what} campaign (simulated).\n# Units: positions mm, linear errors um, angles urad, feeds mm/min, time s, temperature C.\nrun,component,axis,direction,feed_mm_min,time_s,temp_c,x_mm,y_mm,z_mm,value\n"
    );
    for p in pts {
        let sigma = if is_angular(p.component) {
            truth.noise_urad
        } else {
            truth.noise_um
        };
        let z_value = rng.normal();
        let z_temp = rng.normal();
        let noise = if opts.noise { 1.0 } else { 0.0 };
        let effect: f64 = effects.iter().map(|e| e.value(truth, p)).sum();
        let value = truth.value(p.component, p.pos) + effect + noise * sigma * z_value;
        let temp = match p.temp_c {
            Some(t) => format!("{:.2}", t + noise * 0.02 * z_temp),
            None => String::new(),
        };
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{:.3}\n",
            p.run,
            p.component,
            p.axis.name(),
            if p.direction > 0.0 { "+" } else { "-" },
            num(p.feed_mm_min),
            num(p.time_s),
            temp,
            num(p.pos[0]),
            num(p.pos[1]),
            num(p.pos[2]),
            value + 0.0
        ));
    }
    s
}
