//! Thermal drift: growth of the drives' positioning errors proportional to
//! position and to the machine's temperature rise (or, without a measured
//! temperature, to a warm-up in time).

use super::{
    Columns, Context, Definition, Design, Drive, EffectKind, Forward, Param, Rows, State, Texts,
};
use crate::core::components::{Component, Kind};

/// Growth proportional to position and to time (a temperature rising at a
/// constant rate): `rate·(x/1000)·(t/3600)` µm.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalDrift {
    /// The drive.
    pub drive: Drive,
    /// µm per metre of position per hour.
    pub um_per_m_per_h: f64,
}

/// Growth of a warming machine, proportional to position and approaching
/// its final value exponentially: `um_per_m·(x/1000)·(1 − e^(−t/τ))`.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalWarmup {
    /// The drive.
    pub drive: Drive,
    /// Final growth, µm per metre of position.
    pub um_per_m: f64,
    /// Time constant τ, s (> 0).
    pub tau_s: f64,
}

/// Expansion driven by the measured temperature:
/// `α·(x/1000)·(T − T_ref)` µm.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalExpansion {
    /// The drive.
    pub drive: Drive,
    /// Expansion coefficient α, µm per metre per kelvin.
    pub um_per_m_per_k: f64,
    /// Temperature with no extra error (the calibration's), °C.
    pub reference_c: f64,
}

impl Forward for ThermalDrift {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        e[self.drive.index()] =
            self.um_per_m_per_h * s.pos_mm[self.drive.axis()] / 1000.0 * s.time_s / 3600.0;
        e
    }
}

impl Forward for ThermalWarmup {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        e[self.drive.index()] = self.um_per_m * s.pos_mm[self.drive.axis()] / 1000.0
            * (1.0 - (-s.time_s / self.tau_s.max(1e-9)).exp());
        e
    }
}

impl Forward for ThermalExpansion {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        if let Some(t) = s.temp_c {
            e[self.drive.index()] =
                self.um_per_m_per_k * s.pos_mm[self.drive.axis()] / 1000.0 * (t - self.reference_c);
        }
        e
    }
}

/// The definition of `thermal_drift`.
pub struct Def;

/// The time law of a form.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Law {
    /// Temperature rise over the calibration's, K.
    Temperature(f64),
    /// `1 − e^(−t/τ)`, τ in s.
    Warmup(f64),
    /// `t` in hours.
    Linear,
    /// 1: a static change of scale (for comparison only).
    Static,
}

/// How much better (in units of the noise variance) the time or
/// temperature law must fit than a static change of scale: the χ²(1)
/// quantile at 0.1 %.
const STATIC_MARGIN: f64 = 10.83;

impl Law {
    fn of(design: &Design) -> Law {
        match design.chosen.first() {
            Some(p) if p.name == "T_cal" => Law::Temperature(p.value),
            Some(p) if p.name == "τ" => Law::Warmup(p.value * 3600.0),
            _ => Law::Linear,
        }
    }
    fn at(self, o: &super::Obs) -> f64 {
        match self {
            Law::Temperature(t_cal) => o.temp_c.map_or(0.0, |t| t - t_cal),
            Law::Warmup(tau) => 1.0 - (-o.time_s / tau).exp(),
            Law::Linear => o.time_s / 3600.0,
            Law::Static => 1.0,
        }
    }
}

/// Position of the axis of component `c` at point `o`, m.
fn pos_m(o: &super::Obs, c: Component) -> f64 {
    c.moving_axis().map_or(0.0, |a| o.pos_mm[a.index()]) / 1000.0
}

/// Every point's positioning sources (component, weight, position m):
/// what each trial law multiplies, the same for all of them.
struct Sources {
    /// Row `i`'s sources are `items[start[i]..start[i + 1]]`.
    start: Vec<usize>,
    items: Vec<(Component, f64, f64)>,
}

impl Sources {
    fn of(ctx: &Context<'_>) -> Sources {
        let mut start = Vec::with_capacity(ctx.obs.len() + 1);
        let mut items = Vec::new();
        start.push(0);
        for (i, o) in ctx.obs.iter().enumerate() {
            // Static growth: every point whose value holds a drive's
            // positioning error, whichever axis moved.
            items.extend(
                ctx.sources(i, &[Kind::Positioning], false)
                    .map(|(c, w)| (c, w, pos_m(o, c))),
            );
            start.push(items.len());
        }
        Sources { start, items }
    }
}

/// The design of `law` (with a slope column per drive if `slope`) from the
/// points' [`Sources`].
fn build_with(ctx: &Context<'_>, src: &Sources, law: Law, slope: bool) -> Design {
    let mut cols = Columns::default();
    let mut rows = Rows::default();
    // Each component's columns, looked up once (not per point).
    let mut col_of: Vec<(Component, usize, Option<usize>)> = Vec::new();
    // A run's points share its time: the law's factor is computed once per
    // change of time, not per point.
    let mut last: Option<(f64, Option<f64>, f64)> = None;
    for (i, o) in ctx.obs.iter().enumerate() {
        let g = match last {
            Some((t, temp, g)) if t.to_bits() == o.time_s.to_bits() && temp == o.temp_c => g,
            _ => {
                let g = law.at(o);
                last = Some((o.time_s, o.temp_c, g));
                g
            }
        };
        let items = src.items.get(src.start[i]..src.start[i + 1]).unwrap_or(&[]);
        for &(c, w, x) in items {
            let (j, js) = match col_of.iter().find(|e| e.0 == c) {
                Some(&(_, j, js)) => (j, js),
                None => {
                    let j = cols.col(c.name());
                    let js = slope.then(|| cols.col(&format!("{} slope", c.name())));
                    col_of.push((c, j, js));
                    (j, js)
                }
            };
            rows.push(j, w * x * g);
            if let Some(js) = js {
                rows.push(js, w * x);
            }
        }
        rows.end_row();
    }
    let (chosen, form) = match law {
        Law::Temperature(t) => (
            vec![Param {
                name: "T_cal",
                of: None,
                value: t,
                unit: "°C",
                se: None,
            }],
            if slope {
                "driven by the measured temperature (temp_c); the calibration's temperature is not known, so a slope per drive takes its part".to_string()
            } else {
                "driven by the measured temperature (temp_c)".to_string()
            },
        ),
        Law::Warmup(tau) => (
            vec![Param {
                name: "τ",
                of: None,
                value: tau / 3600.0,
                unit: "h",
                se: None,
            }],
            "a saturating warm-up in time (temp_c not measured or constant)".to_string(),
        ),
        Law::Linear => (
            Vec::new(),
            "growing linearly in time (temp_c not measured or constant)".to_string(),
        ),
        Law::Static => (Vec::new(), "a static change of scale".to_string()),
    };
    Design {
        kind: EffectKind::ThermalDrift,
        labels: cols.into_labels(),
        rows,
        chosen,
        form,
        nonlinear: usize::from(matches!(law, Law::Warmup(_))),
        subset: None,
        detrend: false,
        not_a_shape: matches!(law, Law::Temperature(_)),
    }
}

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "thermal_drift",
    what: "growth proportional to position and to the temperature rise (or a warm-up in time)",
    shows: "later or warmer runs, longer positions",
    parameters: "with temp_c: α of each drive, µm/m/K; without: the final growth, µm/m, and the time constant τ, h (or a rate, µm/m/h)",
    remedy: "re-measure at intervals and rebuild the tables from predicted drift (see the drift campaign of `gantrycomp simulate`), or add a thermal model driven by the machine temperature",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::ThermalDrift
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        let src = Sources::of(ctx);
        let build = |ctx: &Context<'_>, law: Law, slope: bool| build_with(ctx, &src, law, slope);
        let mut best: Option<(f64, Design)> = None;
        let mut consider = |d: Design, best: &mut Option<(f64, Design)>| {
            if !super::any_entry(&d.rows) {
                return;
            }
            let s = score.score(&d);
            if best.as_ref().is_none_or(|(b, _)| s > *b) {
                *best = Some((s, d));
            }
        };
        if ctx.temperature_varies() {
            let d = match ctx.calibration_temp_c {
                Some(t) => build(ctx, Law::Temperature(t), false),
                None => {
                    // Any reference: the slope columns take the rest.
                    let t0 = ctx
                        .obs
                        .iter()
                        .filter_map(|o| o.temp_c)
                        .fold(f64::INFINITY, f64::min);
                    build(ctx, Law::Temperature(t0), true)
                }
            };
            consider(d, &mut best);
        } else {
            // τ from 1/32 to 8 times the campaign's length, and the linear
            // limit. A warm-up must happen within the runs: one that is
            // over before the first run is a static change of scale, which
            // no data tell from any other.
            let (t0, t1) = ctx.obs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), o| {
                (a.min(o.time_s), b.max(o.time_s))
            });
            if t1 > 0.0 {
                let rises = |tau: f64| (-t0 / tau).exp() - (-t1 / tau).exp() >= 0.5;
                // The grid's designs are built on parallel threads (each
                // alone) and scored in order.
                let taus: Vec<f64> = (-10..=6)
                    .map(|k| t1 * 2f64.powf(k as f64 / 2.0))
                    .filter(|&tau| rises(tau))
                    .collect();
                for d in
                    crate::core::par::tasks(taus.len(), |i| build(ctx, Law::Warmup(taus[i]), false))
                {
                    consider(d, &mut best);
                }
                // Refine τ around the best by halving steps in ln τ.
                if let Some(Law::Warmup(tau0)) = best.as_ref().map(|(_, d)| Law::of(d)) {
                    let (mut tau, mut step) = (tau0, 2f64.sqrt());
                    for _ in 0..6 {
                        step = step.sqrt();
                        let pair: Vec<f64> = [tau / step, tau * step]
                            .into_iter()
                            .filter(|&t| rises(t))
                            .collect();
                        for d in crate::core::par::tasks(pair.len(), |i| {
                            build(ctx, Law::Warmup(pair[i]), false)
                        }) {
                            consider(d, &mut best);
                        }
                        if let Some(Law::Warmup(t)) = best.as_ref().map(|(_, d)| Law::of(d)) {
                            tau = t;
                        }
                    }
                }
                consider(build(ctx, Law::Linear, false), &mut best);
            }
        }
        // Without a measured temperature, thermal growth shows only as a
        // change in time: where a static change of scale since the
        // calibration fits as well (a step, a loose scale, a warm-up over
        // before the runs), nothing here shows a thermal drift. (A measured
        // temperature away from the calibration's explains a static
        // expansion by itself.)
        let (s, mut d) = best?;
        if matches!(Law::of(&d), Law::Temperature(_)) {
            return Some(d);
        }
        if let Law::Warmup(tau) = Law::of(&d) {
            // τ's standard error from the curvature of the score (the drop
            // of the objective, σ²) at its peak, as for a screw's lead: the
            // objective rises by 1 σ² at ±√(2/−s″).
            let h = tau * 1e-3;
            let sp = score.score(&build(ctx, Law::Warmup(tau + h), false));
            let sm = score.score(&build(ctx, Law::Warmup(tau - h), false));
            let curv = (sp - 2.0 * s + sm) / (h * h);
            if let (true, Some(p)) = (curv < 0.0 && curv.is_finite(), d.chosen.first_mut()) {
                p.se = Some((2.0 / -curv).sqrt() / 3600.0);
            }
        }
        let static_score = score.score(&build(ctx, Law::Static, false));
        (s - static_score > STATIC_MARGIN).then_some(d)
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        let law = Law::of(design);
        let mut out: Vec<Param> = design
            .labels
            .iter()
            .zip(coef)
            .map(|(l, v)| {
                let slope = l.ends_with(" slope");
                let (name, unit) = match (law, slope) {
                    (_, true) => ("slope", "µm/m"),
                    (Law::Temperature(_), _) => ("α", "µm/m/K"),
                    (Law::Warmup(_), _) => ("growth", "µm/m"),
                    (Law::Linear, _) => ("rate", "µm/m/h"),
                    (Law::Static, _) => ("scale", "µm/m"),
                };
                Param {
                    name,
                    of: Some(l.trim_end_matches(" slope").to_string()),
                    value: *v,
                    unit,
                    se: None,
                }
            })
            .collect();
        out.extend(design.chosen.iter().cloned());
        out
    }
    fn compensation(
        &self,
        ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        use super::file::{Compensation, Sensor};
        let law = Law::of(design);
        // The rate is known only as far as the data went: the plan holds it
        // there (a warm-up levels off, so holding errs less than going on).
        let seen_s = ctx.obs.iter().map(|o| o.time_s).fold(0.0, f64::max);
        let coef_of = |label: &str| design.coef_of(coef, label);
        let mut out = Vec::new();
        for l in design.labels.iter().filter(|l| !l.ends_with(" slope")) {
            let Ok(c) = l.parse::<Component>() else {
                continue;
            };
            let (Some(drive), Some(v)) = (Drive::of_component(c), coef_of(l)) else {
                continue;
            };
            match law {
                Law::Temperature(t0) => {
                    // α·x·(T − t0) + s·x = α·x·(T − (t0 − s/α)).
                    let slope = coef_of(&format!("{l} slope")).unwrap_or(0.0);
                    if v == 0.0 {
                        continue;
                    }
                    out.push(Compensation::ThermalTemperature {
                        drive,
                        um_per_m_per_k: v,
                        reference_c: t0 - slope / v,
                        position_ref_mm: 0.0,
                        sensor: Sensor::Machine,
                    });
                }
                Law::Warmup(tau_s) => out.push(Compensation::ThermalWarmup {
                    drive,
                    um_per_m: v,
                    tau_s,
                    position_ref_mm: 0.0,
                }),
                Law::Linear => out.push(Compensation::ThermalRate {
                    drive,
                    um_per_m_per_h: v,
                    until_s: (seen_s >= 1.0).then_some(seen_s),
                }),
                Law::Static => {}
            }
        }
        out
    }
    fn factor_label(&self, design: &Design) -> String {
        match Law::of(design) {
            Law::Temperature(_) => "position × temperature rise, m·K".into(),
            Law::Warmup(tau) => format!(
                "position × warm-up (1 − e^(−t/τ)), τ = {:.2} h, m",
                tau / 3600.0
            ),
            Law::Linear => "position × time, m·h".into(),
            Law::Static => "position, m".into(),
        }
    }
    fn factor(&self, ctx: &Context<'_>, design: &Design, i: usize) -> f64 {
        let o = &ctx.obs[i];
        o.own_pos_mm() / 1000.0 * Law::of(design).at(o)
    }
}
