//! The paper's experiments: single-axis moves of X and Y at every feed of
//! the machine, and the space move, each with every strategy; the table of
//! end-point errors.

use super::{simulate_move, Move, MoveResult, SimSettings, Strategy, Truth};
use crate::core::machine::Machine;
use crate::plan::CompensationPlan;
use crate::Result;
use serde::Serialize;

/// One row of the results table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// `space` (X0 Y0 Z0 → X2000 Y1000 Z30) or `x-move` / `y-move`.
    pub experiment: &'static str,
    /// Feed, mm/min.
    pub feed_mm_min: f64,
    /// `tx`, `ty`, `tz` (tool-centre errors) or `skew` (x1 − x2 of the beam).
    pub drive: &'static str,
    /// End-point errors, µm: none, delayed, non-delay.
    pub none_um: f64,
    /// Delayed (traditional) compensation.
    pub delayed_um: f64,
    /// Non-delay compensation.
    pub non_delay_um: f64,
    /// `(|e_delayed| − |e_non-delay|) / |e_delayed|`, %; none when the
    /// delayed error is below the scale resolution (the ratio is noise).
    pub improvement_pct: Option<f64>,
    /// Non-delay compensation by the plan with the effect terms of an
    /// effects file, µm (none: no effects file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub non_delay_effects_um: Option<f64>,
    /// [`Row::improvement_pct`] of [`Row::non_delay_effects_um`], %.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub improvement_effects_pct: Option<f64>,
}

/// `(|e_delayed| − |e_non-delay|) / |e_delayed|` in %, none when the
/// delayed error is below the scale resolution `resolution_um`.
pub fn improvement_pct(delayed_um: f64, non_delay_um: f64, resolution_um: f64) -> Option<f64> {
    (delayed_um.abs() >= resolution_um)
        .then(|| 100.0 * (delayed_um.abs() - non_delay_um.abs()) / delayed_um.abs())
}

impl Row {
    /// Adds the non-delay error of the plan with effect terms (`nd_um`).
    pub fn with_effects(&mut self, nd_um: f64, resolution_um: f64) {
        self.non_delay_effects_um = Some(nd_um);
        self.improvement_effects_pct = improvement_pct(self.delayed_um, nd_um, resolution_um);
    }
}

/// All runs of one experiment: results per strategy.
pub type Runs = Vec<(Move, Vec<MoveResult>)>;

/// Runs of every experiment, by experiment name.
pub type Experiments = Vec<(&'static str, Runs)>;

/// An experiment: name, moves, and the (end-error index, row name) it reports.
type Plan = (&'static str, Vec<Move>, Vec<(usize, &'static str)>);

/// The paper's two experiments: single-axis moves of X (at y = y_c) and Y
/// at 1000 … 6000 mm/min, and the space move X0 Y0 Z0 → X2000 Y1000 Z30 at
/// 1000, 2000, 3000 mm/min; every strategy. Returns the table and the runs.
pub fn paper_experiments(
    machine: &Machine,
    truth: &Truth<'_>,
    plan: &CompensationPlan,
    s: &SimSettings,
) -> Result<(Vec<Row>, Experiments)> {
    let (sx, sy, sz) = (
        machine.axes.x.stroke_mm,
        machine.axes.y.stroke_mm,
        machine.axes.z.stroke_mm,
    );
    let yc = machine.gantry.drive_centre_y_mm.clamp(0.0, sy);
    let feeds_xy: Vec<f64> = machine.axes.x.feeds_mm_min.clone();
    let experiments: Vec<Plan> = vec![
        (
            "x-move",
            feeds_xy
                .iter()
                .map(|&f| Move {
                    from: [0.0, yc, 0.0],
                    to: [sx, yc, 0.0],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(0, "tx"), (3, "skew")],
        ),
        (
            "y-move",
            machine
                .axes
                .y
                .feeds_mm_min
                .iter()
                .map(|&f| Move {
                    from: [0.0, 0.0, 0.0],
                    to: [0.0, sy, 0.0],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(1, "ty")],
        ),
        (
            "space",
            [1000.0, 2000.0, 3000.0]
                .into_iter()
                .map(|f| Move {
                    from: [0.0; 3],
                    to: [sx, sy, sz],
                    feed_mm_min: f,
                })
                .collect(),
            vec![(0, "tx"), (1, "ty"), (2, "tz"), (3, "skew")],
        ),
    ];
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (name, moves, drives) in experiments {
        let mut runs = Vec::new();
        for mv in moves {
            let results: Vec<MoveResult> = Strategy::ALL
                .iter()
                .map(|&st| simulate_move(machine, truth, plan, st, &mv, s))
                .collect::<Result<_>>()?;
            for &(i, dname) in &drives {
                let (n, d, nd) = (
                    results[0].end_error_um[i],
                    results[1].end_error_um[i],
                    results[2].end_error_um[i],
                );
                rows.push(Row {
                    experiment: name,
                    feed_mm_min: mv.feed_mm_min,
                    drive: dname,
                    none_um: n,
                    delayed_um: d,
                    non_delay_um: nd,
                    improvement_pct: improvement_pct(d, nd, s.scale_resolution_um),
                    non_delay_effects_um: None,
                    improvement_effects_pct: None,
                });
            }
            runs.push((mv, results));
        }
        all.push((name, runs));
    }
    Ok((rows, all))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::bundled;

    #[test]
    fn the_table_holds_each_runs_end_errors() {
        // A small machine (strokes 100 / 50 / 3 mm, two feeds) on the
        // bundled model: the shape of the table and its numbers. y_c (500 mm)
        // is clamped to the Y stroke, so the x-move runs at Y 50.
        let (mut machine, model, plan) = bundled();
        machine.axes.x.stroke_mm = 100.0;
        machine.axes.y.stroke_mm = 50.0;
        machine.axes.z.stroke_mm = 3.0;
        machine.axes.x.feeds_mm_min = vec![1000.0, 6000.0];
        machine.axes.y.feeds_mm_min = vec![2000.0];
        let truth = Truth {
            model: &model,
            effects: crate::sim::paper_truth_effects(),
        };
        let s = SimSettings::default();
        let (rows, runs) = paper_experiments(&machine, &truth, &plan, &s).unwrap();
        // x-move: tx and skew per feed; y-move: ty; space: 3 feeds × 4.
        assert_eq!(rows.len(), 2 * 2 + 1 + 3 * 4);
        let names: Vec<_> = runs.iter().map(|r| r.0).collect();
        assert_eq!(names, ["x-move", "y-move", "space"]);
        let (mv, res) = &runs[0].1[1];
        assert_eq!((mv.from, mv.to), ([0.0, 50.0, 0.0], [100.0, 50.0, 0.0]));
        assert_eq!(mv.feed_mm_min, 6000.0);
        let strategies: Vec<_> = res.iter().map(|r| r.strategy).collect();
        assert_eq!(strategies, Strategy::ALL);
        let skew = rows
            .iter()
            .find(|r| r.experiment == "x-move" && r.feed_mm_min == 6000.0 && r.drive == "skew")
            .unwrap();
        assert_eq!(
            [skew.none_um, skew.delayed_um, skew.non_delay_um],
            [0, 1, 2].map(|k| res[k].end_error_um[3])
        );
        let space = &runs[2].1;
        assert_eq!(space[2].0.to, [100.0, 50.0, 3.0]);
        for r in &rows {
            let (d, nd) = (r.delayed_um.abs(), r.non_delay_um.abs());
            match r.improvement_pct {
                Some(p) => assert!((p - 100.0 * (d - nd) / d).abs() < 1e-9),
                None => assert!(d < s.scale_resolution_um),
            }
        }
        // The y-move at the calibration feed, where the truth's servo lag
        // is 0 on Y: no compensation leaves the model's own TY at the end
        // point (X stands at 0, where the X lag at feed 0 adds nothing to TY).
        let ty = rows.iter().find(|r| r.drive == "ty").unwrap();
        let want = crate::model::exact_tool_error_um(
            &model.errors_at([0.0, 50.0, 0.0]),
            [0.0, 50.0, 0.0],
            &machine.gantry,
            machine.tool.offset_mm,
        )[1];
        assert!((ty.none_um - want).abs() < 0.05, "{} vs {want}", ty.none_um);
    }
}
