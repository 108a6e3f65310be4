//! Pitch: a sinusoid with the ball screw's lead in a drive's positioning.

use super::{
    Columns, Context, Definition, Design, Drive, EffectKind, Forward, Param, Rows, State, Texts,
};
use crate::core::components::Kind;
use std::f64::consts::TAU;

/// A periodic positioning error of one drive with the screw's lead:
/// `amplitude·sin(2π·x/lead + phase)` µm.
#[derive(Debug, Clone, PartialEq)]
pub struct PitchPeriodic {
    /// The drive.
    pub drive: Drive,
    /// Amplitude, µm.
    pub amplitude_um: f64,
    /// Screw lead, mm.
    pub lead_mm: f64,
    /// Phase, rad.
    pub phase: f64,
}

impl Forward for PitchPeriodic {
    fn drive_error_um(&self, s: &State) -> [f64; 4] {
        let mut e = [0.0; 4];
        let x = s.pos_mm[self.drive.axis()];
        e[self.drive.index()] = self.amplitude_um * (TAU * x / self.lead_mm + self.phase).sin();
        e
    }
}

/// The definition of `pitch_periodic`.
pub struct Def;

/// Leads searched, mm.
const LEAD_RANGE_MM: [f64; 2] = [2.0, 100.0];
/// A run resolves a lead when its largest step is at most lead / this
/// (a little above the Nyquist limit of 2).
pub const STEPS_PER_LEAD: f64 = 2.2;
/// Length of the run windows of the coarse search, mm.
const WINDOW_MM: f64 = 300.0;

/// One point that can show a drive's pitch: a point of a run of a
/// component holding a drive's positioning along the axis that moved,
/// with what the search needs precomputed.
struct Seen {
    /// Index of the point.
    i: usize,
    /// Its run.
    run: usize,
    /// Its position along the moving axis, mm.
    pos: f64,
    /// Per drive: (column pair, weight, drive position, table weights of
    /// what the calibration absorbed there: (calibrated position index in
    /// the drive's table, weight)).
    drives: Vec<SeenDrive>,
}

/// (column pair, weight, drive position mm, table weights: (calibrated
/// position index, weight)).
type SeenDrive = (usize, f64, f64, Vec<(usize, f64)>);

/// The points that can show a pitch, the drives' column labels, and per
/// column pair the calibrated positions of its drive's table.
fn seen(ctx: &Context<'_>) -> (Vec<Seen>, Vec<String>, Vec<Vec<f64>>) {
    let mut nodes: Vec<Vec<f64>> = Vec::new();
    let mut cols = Columns::default();
    let mut out = Vec::new();
    let mut w = Vec::new();
    for (i, o) in ctx.obs.iter().enumerate() {
        let mut drives = Vec::new();
        for (c, wt) in ctx.sources(i, &[Kind::Positioning], true) {
            let x = c.moving_axis().map_or(0.0, |a| o.pos_mm[a.index()]);
            let pair = cols.col(&format!("{} sin", c.name()));
            cols.col(&format!("{} cos", c.name()));
            if nodes.len() <= pair / 2 {
                nodes.push(ctx.tables.get(&c).cloned().unwrap_or_default());
            }
            let absorbed = match ctx.tables.get(&c) {
                Some(xs) => {
                    crate::analysis::fit::table_weights(xs, x, &mut w);
                    w.clone()
                }
                None => Vec::new(),
            };
            drives.push((pair, wt, x, absorbed));
        }
        if !drives.is_empty() {
            out.push(Seen {
                i,
                run: o.run,
                pos: o.own_pos_mm(),
                drives,
            });
        }
    }
    (out, cols.into_labels(), nodes)
}

/// The design at `lead` on the points of the runs whose step resolves it;
/// with `window`, a trial design on only the first `WINDOW_MM` of each run.
#[allow(clippy::too_many_arguments)]
fn build(
    ctx: &Context<'_>,
    seen: &[Seen],
    labels: &[String],
    nodes: &[Vec<f64>],
    lead: f64,
    max_step: f64,
    window: Option<&[usize]>,
) -> Design {
    let w = TAU / lead;
    let mut rows = Rows::default();
    let mut subset = Vec::new();
    let mut next = 0;
    let resolves = |run: usize| {
        ctx.runs[run]
            .step_mm
            .is_some_and(|h| h <= max_step * (1.0 + 1e-9))
    };
    // The calibration saw the screw too: at its positions the simulation
    // holds the sinusoid already.
    let at_nodes: Vec<Vec<(f64, f64)>> = nodes
        .iter()
        .map(|xs| xs.iter().map(|u| (w * u).sin_cos()).collect())
        .collect();
    let push = |rows: &mut Rows, s: &Seen| {
        for (pair, wt, x, absorbed) in &s.drives {
            let (mut sn, mut cs) = (w * x).sin_cos();
            let table = &at_nodes[pair / 2];
            for (k, v) in absorbed {
                let (a, b) = table[*k];
                sn -= v * a;
                cs -= v * b;
            }
            rows.push(*pair, wt * sn);
            rows.push(pair + 1, wt * cs);
        }
    };
    match window {
        Some(members) => {
            for &m in members {
                let s = &seen[m];
                push(&mut rows, s);
                rows.end_row();
                subset.push(s.i);
            }
        }
        None => {
            for i in 0..ctx.obs.len() {
                if next < seen.len() && seen[next].i == i {
                    let s = &seen[next];
                    next += 1;
                    if resolves(s.run) {
                        push(&mut rows, s);
                    }
                }
                rows.end_row();
            }
        }
    }
    Design {
        kind: EffectKind::PitchPeriodic,
        labels: labels.to_vec(),
        rows,
        chosen: vec![Param {
            name: "lead",
            of: None,
            value: lead,
            unit: "mm",
        }],
        form: String::new(),
        nonlinear: 1,
        subset: window.map(|_| subset),
        detrend: true,
        not_a_shape: false,
    }
}

/// Upper quantile of χ²(n) at z standard deviations (Wilson–Hilferty).
fn chi2_quantile(n: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * n);
    n * (1.0 - a + z * a.sqrt()).powi(3)
}

/// The texts of the report, the plot and `diagnose --help`.
const TEXTS: Texts = Texts {
    name: "pitch_periodic",
    what: "a sinusoid with the ball screw's lead",
    shows: "the periodogram of the runs whose step resolves the lead",
    parameters: "the lead, mm (searched over 2–100 mm), and the amplitude of each drive, µm",
    remedy: "measure with a step that resolves the lead (≤ lead/8) and use a cam spacing of the same order",
};

impl Definition for Def {
    fn kind(&self) -> EffectKind {
        EffectKind::PitchPeriodic
    }
    fn texts(&self) -> &'static Texts {
        &TEXTS
    }
    fn design(&self, ctx: &Context<'_>, score: &mut super::Score<'_>) -> Option<Design> {
        // The runs' steps, finest first. A run resolves only leads longer
        // than about twice its step; a coarser run sees a short lead as an
        // alias, so the lead is searched on the finest runs first, and
        // coarser ones are added only if the finer show nothing.
        let (seen, labels, nodes) = seen(ctx);
        let mut starts = vec![f64::INFINITY; ctx.runs.len()];
        for s in &seen {
            starts[s.run] = starts[s.run].min(s.pos);
        }
        let mut steps: Vec<f64> = ctx
            .runs
            .iter()
            .zip(&starts)
            .filter(|(_, s)| s.is_finite())
            .filter_map(|(r, _)| r.step_mm)
            .filter(|&h| h > 0.0 && STEPS_PER_LEAD * h <= LEAD_RANGE_MM[1])
            .collect();
        steps.sort_by(f64::total_cmp);
        steps.dedup_by(|a, b| *a <= *b * 1.01);
        let mut found: Option<(f64, f64)> = None; // (lead, score)
        for &h in &steps {
            let lo = LEAD_RANGE_MM[0].max(STEPS_PER_LEAD * h);
            let hi = LEAD_RANGE_MM[1];
            // Steps of 0.5 % in the lead: finer than the width of a peak
            // over a window of WINDOW_MM at the shortest lead.
            let n = ((hi / lo).ln() / 0.005).ceil().max(1.0) as usize;
            let mut best: Option<(f64, f64)> = None;
            let mut sources = 1;
            let members: Vec<usize> = (0..seen.len())
                .filter(|&m| {
                    let s = &seen[m];
                    ctx.runs[s.run]
                        .step_mm
                        .is_some_and(|st| st <= h * (1.0 + 1e-9))
                        && s.pos <= starts[s.run] + WINDOW_MM
                })
                .collect();
            for k in 0..=n {
                let lead = lo * (hi / lo).powf(k as f64 / n as f64);
                let d = build(ctx, &seen, &labels, &nodes, lead, h, Some(&members));
                if d.rows.is_empty() {
                    continue;
                }
                sources = sources.max(d.labels.len() / 2);
                let s = score(&d);
                if best.is_none_or(|(_, b)| s > b) {
                    best = Some((lead, s));
                }
            }
            let Some((lead, s)) = best else { continue };
            // A peak among n + 1 trial leads: the largest of about n
            // independent χ²(2·sources) values.
            let threshold = chi2_quantile(2.0 * sources as f64, 3.09) + 2.0 * (n as f64).ln();
            if s > threshold {
                found = Some((lead, s));
                break;
            }
        }
        // A periodogram peak no larger than noise gives among that many
        // trial leads is no evidence of a screw.
        let (lead0, _) = found?;
        // Refine on the whole of every run that resolves the lead: long
        // runs pin it to a part in 10⁴ or better.
        let mut lead = lead0;
        let mut half = 0.01;
        for _ in 0..4 {
            let mut best = (lead, f64::NEG_INFINITY);
            for k in 0..=20 {
                let l = lead * (1.0 + half * (k as f64 / 10.0 - 1.0));
                let d = build(ctx, &seen, &labels, &nodes, l, l / STEPS_PER_LEAD, None);
                let s = score(&d);
                if s > best.1 {
                    best = (l, s);
                }
            }
            lead = best.0;
            half /= 5.0;
        }
        let mut d = build(
            ctx,
            &seen,
            &labels,
            &nodes,
            lead,
            lead / STEPS_PER_LEAD,
            None,
        )
        .compact();
        let runs: std::collections::BTreeSet<usize> = (0..ctx.obs.len())
            .filter(|&i| !d.rows.row(i).is_empty())
            .map(|i| ctx.obs[i].run)
            .collect();
        let max_step = runs
            .iter()
            .filter_map(|&r| ctx.runs[r].step_mm)
            .fold(0.0, f64::max);
        d.form = format!(
            "found on the {} run(s) whose step (≤ {max_step:.3} mm) resolves the lead",
            runs.len()
        );
        Some(d)
    }
    fn fitted(&self, design: &Design, coef: &[f64]) -> Vec<Param> {
        let mut out: Vec<Param> = design.chosen.clone();
        for (pair, c) in design.labels.chunks(2).zip(coef.chunks(2)) {
            if let ([l, _], [s, co]) = (pair, c) {
                out.push(Param {
                    name: "amplitude",
                    of: Some(l.trim_end_matches(" sin").to_string()),
                    value: s.hypot(*co),
                    unit: "µm",
                });
            }
        }
        out
    }
    fn compensation(
        &self,
        _ctx: &Context<'_>,
        design: &Design,
        coef: &[f64],
    ) -> Vec<super::file::Compensation> {
        // s·sin(wx) + c·cos(wx) = A·sin(wx + φ): A cos φ = s, A sin φ = c.
        let Some(lead_mm) = design.chosen.first().map(|p| p.value) else {
            return Vec::new();
        };
        design
            .labels
            .chunks(2)
            .zip(coef.chunks(2))
            .filter_map(|(pair, c)| {
                let ([l, _], [s, co]) = (pair, c) else {
                    return None;
                };
                let comp: crate::core::components::Component =
                    l.trim_end_matches(" sin").parse().ok()?;
                Some(super::file::Compensation::Pitch {
                    drive: Drive::of_component(comp)?,
                    amplitude_um: s.hypot(*co),
                    lead_mm,
                    phase_rad: co.atan2(*s),
                    points_per_lead: super::file::DEFAULT_POINTS_PER_LEAD,
                })
            })
            .collect()
    }
    fn factor_label(&self, design: &Design) -> String {
        let lead = design.chosen.first().map_or(1.0, |p| p.value);
        format!("phase along the lead (x mod {lead:.3} mm) / lead")
    }
    fn factor(&self, ctx: &Context<'_>, design: &Design, i: usize) -> f64 {
        let lead = design.chosen.first().map_or(1.0, |p| p.value);
        (ctx.obs[i].own_pos_mm() / lead).rem_euclid(1.0)
    }
}
