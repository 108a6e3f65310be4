//! The truth machine: the machine as it really is, the fitted geometric
//! model plus effects of [`crate::effects`], and the servo lag of the
//! paper's experiments.

use crate::core::components::Component;
use crate::core::machine::Machine;
use crate::effects::{Effect, ServoLag, State};
use crate::model::{exact_tool_error_um, ErrorModel, Errors};

/// The machine as it really is: the fitted model plus effects.
#[derive(Debug, Clone)]
pub struct Truth<'a> {
    /// The geometric model.
    pub model: &'a ErrorModel,
    /// Extra effects.
    pub effects: Vec<Effect>,
}

impl Truth<'_> {
    /// Positioning error of each drive (µm) with its carriage at `pos` and
    /// its motor at `motor[d]`.
    pub fn drive_errors_um(&self, motor: [f64; 4], s: &State) -> [f64; 4] {
        use Component::*;
        let own = |c: Component, x: f64| {
            self.model
                .components
                .get(&c)
                .map_or(0.0, |m| m.curve.eval_extended(x))
        };
        let mut e = [
            own(EXX1, motor[0]),
            own(EXX2, motor[1]),
            own(EYY, motor[2]),
            own(EZZ, motor[3]),
        ];
        for eff in &self.effects {
            for (a, b) in e.iter_mut().zip(eff.drive_error_um(s)) {
                *a += b;
            }
        }
        e
    }

    /// Tool-centre error (µm) relative to `q` with the motors at `motor`.
    pub fn tool_error_um(
        &self,
        machine: &Machine,
        q: [f64; 3],
        motor: [f64; 4],
        s: &State,
    ) -> [f64; 3] {
        use Component::*;
        let de = self.drive_errors_um(motor, s);
        let act = [
            motor[0] + de[0] * 1e-3,
            motor[1] + de[1] * 1e-3,
            motor[2] + de[2] * 1e-3,
            motor[3] + de[3] * 1e-3,
        ];
        let xm = 0.5 * (act[0] + act[1]);
        let pos = [xm, act[2], act[3]];
        let mut e = Errors::default();
        for &c in self.model.components.keys() {
            if !matches!(c, EXX1 | EXX2 | EYY | EZZ) {
                e.set(c, self.model.value(c, pos));
            }
        }
        e.set(EXX1, (act[0] - xm) * 1e3);
        e.set(EXX2, (act[1] - xm) * 1e3);
        let mut t = exact_tool_error_um(&e, pos, &machine.gantry, machine.tool.offset_mm);
        for eff in &self.effects {
            for (a, b) in t.iter_mut().zip(eff.tool_error_um(s)) {
                *a += b;
            }
        }
        [
            t[0] + (xm - q[0]) * 1e3,
            t[1] + (pos[1] - q[1]) * 1e3,
            t[2] + (pos[2] - q[2]) * 1e3,
        ]
    }
}

/// The default truth effects of the built-in machine: the feed-dependent
/// positioning error of the two X drives (relative to the 2000 mm/min of the
/// calibration data), sized to the slopes of the paper's Table 9 "no
/// compensation" column over 1000–3000 mm/min (X1 −4.9, X2 −6.0 µm per
/// 1000 mm/min; the text's −95.3 / −118.9 µm at 1000 / 6000 mm/min give X1
/// −4.7).
///
/// Y and Z have none: the same column's Y (19.9, 25.4, 23.4 µm) and Z
/// (−12.3, −14.6, −14.2 µm) are not monotonic in feed, and their
/// least-squares slopes (+1.75 ± 2.2 and −0.95 ± 0.78 µm per 1000 mm/min,
/// one degree of freedom) do not differ from zero; `diagnose` on those rows
/// finds k = −1.75 ± 3.9 µm per m/min on EYY and writes nothing. A truth
/// given an effect that no data show would test only that the loop cannot
/// compensate what nobody measured.
pub fn paper_truth_effects() -> Vec<Effect> {
    use crate::effects::Drive;
    [(Drive::X1, 4.9), (Drive::X2, 6.0)]
        .into_iter()
        .map(|(drive, k)| {
            Effect::from(ServoLag {
                drive,
                um_per_m_min: k,
                reference_feed_mm_min: 2000.0,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::machine::Machine;

    /// A model without components: the truth is its effects alone.
    fn empty_model() -> ErrorModel {
        ErrorModel {
            format_version: crate::model::MODEL_FORMAT_VERSION,
            machine: "empty".into(),
            components: Default::default(),
            unmodelled: Vec::new(),
        }
    }

    fn x_move_state(feed: f64, dir: f64) -> State {
        State {
            pos_mm: [1200.0, 500.0, 0.0],
            dir: [dir, 1.0, 1.0],
            feed_mm_min: [feed, 0.0, 0.0],
            time_s: 0.0,
            temp_c: None,
        }
    }

    #[test]
    fn the_paper_servo_lag_by_hand() {
        let model = empty_model();
        let truth = Truth {
            model: &model,
            effects: paper_truth_effects(),
        };
        // An x-move at 3000 mm/min: X1 −4.9·(3000 − 2000)/1000, X2 −6.0·1;
        // Y and Z, standing, have no lag.
        let e = truth.drive_errors_um([1200.0; 4], &x_move_state(3000.0, 1.0));
        let want = [-4.9, -6.0, 0.0, 0.0];
        for d in 0..4 {
            assert!((e[d] - want[d]).abs() < 1e-12, "drive {d}: {e:?}");
        }
        // Backwards at 1000 mm/min: −4.9·(1000 − 2000)/1000·(−1) = −4.9.
        let e = truth.drive_errors_um([1200.0; 4], &x_move_state(1000.0, -1.0));
        assert!((e[0] + 4.9).abs() < 1e-12 && (e[1] + 6.0).abs() < 1e-12);
    }

    #[test]
    fn drive_errors_are_the_model_curves_at_the_motors_plus_the_effects() {
        let (_, model, _) = crate::sim::bundled();
        let with = Truth {
            model: &model,
            effects: paper_truth_effects(),
        };
        let without = Truth {
            model: &model,
            effects: Vec::new(),
        };
        let motor = [1200.0, 1200.4, 300.0, 12.0];
        let st = x_move_state(3000.0, 1.0);
        let (a, b) = (
            with.drive_errors_um(motor, &st),
            without.drive_errors_um(motor, &st),
        );
        let want = [-4.9, -6.0, 0.0, 0.0];
        for d in 0..4 {
            assert!((a[d] - b[d] - want[d]).abs() < 1e-12, "drive {d}");
        }
        // Each drive reads its own curve at its own motor position.
        for (d, c) in [
            Component::EXX1,
            Component::EXX2,
            Component::EYY,
            Component::EZZ,
        ]
        .into_iter()
        .enumerate()
        {
            // A component the bundled data do not calibrate reads 0.
            let want = model
                .components
                .get(&c)
                .map_or(0.0, |m| m.curve.eval_extended(motor[d]));
            assert_eq!(b[d], want, "{c}");
        }
    }

    #[test]
    fn the_tool_centre_is_where_the_drives_put_the_carriages() {
        // Effects alone, the saddle midway between the X drives (η = 0), no
        // tool offset: TX is the mean of the X drives' errors (−5.45 µm), TY
        // and TZ the Y and Z drives' (0); the beam's yaw
        // (1.1 µm over the drive spacing) moves nothing at η = 0 to 10⁻³ µm.
        let machine = Machine::builtin();
        let model = empty_model();
        let truth = Truth {
            model: &model,
            effects: paper_truth_effects(),
        };
        let yc = machine.gantry.drive_centre_y_mm;
        let q = [1200.0, yc, 0.0];
        let mut st = x_move_state(3000.0, 1.0);
        st.pos_mm = q;
        let t = truth.tool_error_um(&machine, q, [q[0], q[0], q[1], q[2]], &st);
        let want = [-5.45, 0.0, 0.0];
        for a in 0..3 {
            assert!((t[a] - want[a]).abs() < 1e-3, "axis {a}: {t:?}");
        }
        // A motor 2 µm past the command on both X drives adds 2 µm to TX.
        let t2 = truth.tool_error_um(&machine, q, [q[0] + 2e-3, q[0] + 2e-3, q[1], q[2]], &st);
        assert!((t2[0] - t[0] - 2.0).abs() < 1e-6, "{t2:?}");
    }
}
