//! The feed profile of a straight move: the trapezoid (or triangle) of the
//! path feed, its duration, and what each axis sees along it (position,
//! direction, feed).

use crate::effects::State;
use crate::Result;
use serde::Serialize;

/// A straight move of the tool centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Move {
    /// Start, mm.
    pub from: [f64; 3],
    /// End, mm.
    pub to: [f64; 3],
    /// Path feed, mm/min.
    pub feed_mm_min: f64,
}

/// Trapezoidal path position at time `t` (s): distance along the path, mm.
pub(super) fn trapezoid(len: f64, v: f64, a: f64, t: f64) -> f64 {
    if len <= 0.0 {
        return 0.0;
    }
    let t_acc = v / a;
    let d_acc = 0.5 * a * t_acc * t_acc;
    if 2.0 * d_acc >= len {
        // Triangle.
        let t_half = (len / a).sqrt();
        if t <= t_half {
            0.5 * a * t * t
        } else if t <= 2.0 * t_half {
            let r = 2.0 * t_half - t;
            len - 0.5 * a * r * r
        } else {
            len
        }
    } else {
        let t_flat = (len - 2.0 * d_acc) / v;
        if t <= t_acc {
            0.5 * a * t * t
        } else if t <= t_acc + t_flat {
            d_acc + v * (t - t_acc)
        } else if t <= 2.0 * t_acc + t_flat {
            let r = 2.0 * t_acc + t_flat - t;
            len - 0.5 * a * r * r
        } else {
            len
        }
    }
}

/// Duration of the trapezoidal profile of a `len` mm path at feed `v`
/// (mm/s) and acceleration `a` (mm/s²), s (a triangle where the feed is
/// not reached).
pub(super) fn move_duration(len: f64, v: f64, a: f64) -> f64 {
    let t_acc = v / a;
    if a * t_acc * t_acc >= len {
        2.0 * (len / a).sqrt()
    } else {
        2.0 * t_acc + (len - a * t_acc * t_acc) / v
    }
}

/// The geometry of a straight move that every servo step of
/// [`super::simulate_move_with`] reads.
pub(super) struct MovePath {
    /// Start, mm.
    pub(super) from: [f64; 3],
    /// Displacement of each axis, mm.
    pub(super) d: [f64; 3],
    /// Path length, mm.
    pub(super) len: f64,
    /// Path feed, mm/s.
    pub(super) v: f64,
    /// Direction of motion of each axis, ±1 (+1 for an axis that stays).
    pub(super) dir: [f64; 3],
    /// Feed of each axis, mm/min.
    pub(super) feeds: [f64; 3],
}

impl MovePath {
    /// The path of `mv`.
    pub(super) fn new(mv: &Move) -> MovePath {
        let d = [
            mv.to[0] - mv.from[0],
            mv.to[1] - mv.from[1],
            mv.to[2] - mv.from[2],
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let v = mv.feed_mm_min / 60.0;
        let dir =
            [d[0].signum(), d[1].signum(), d[2].signum()].map(|x| if x == 0.0 { 1.0 } else { x });
        let feeds = [0, 1, 2].map(|k| {
            if len > 0.0 {
                mv.feed_mm_min * (d[k] / len).abs()
            } else {
                0.0
            }
        });
        MovePath {
            from: mv.from,
            d,
            len,
            v,
            dir,
            feeds,
        }
    }

    /// Commanded tool position `along` mm down the path.
    pub(super) fn point(&self, along: f64) -> [f64; 3] {
        if self.len > 0.0 {
            [0, 1, 2].map(|i| self.from[i] + self.d[i] * along / self.len)
        } else {
            self.from
        }
    }

    /// The machine state at `pos_mm` at campaign time `time_s` (s), moving
    /// along this path.
    pub(super) fn state(&self, pos_mm: [f64; 3], time_s: f64) -> State {
        State {
            pos_mm,
            dir: self.dir,
            feed_mm_min: self.feeds,
            time_s,
            temp_c: None,
        }
    }
}

/// Rejects a move that would last longer than the simulator runs (or whose
/// duration `t_move` (s) is not a number), naming the stroke of the axis
/// that moves farthest (`d`: displacement of each axis, mm), so that no
/// configuration runs for minutes.
pub(super) fn check_move_duration(mv: &Move, d: &[f64; 3], t_move: f64) -> Result<()> {
    if t_move.is_nan() || t_move > crate::core::machine::MAX_SIMULATED_MOVE_S {
        let a = (0..3).fold(0, |b, i| if d[i].abs() > d[b].abs() { i } else { b });
        return Err(crate::Error::Setting {
            key: format!("axes.{}.stroke_mm", ["x", "y", "z"][a]),
            message: format!(
                "the simulated move from {:?} to {:?} mm at {} mm/min would last {t_move:.0} s; \
                 the simulator runs moves of at most {} s",
                mv.from,
                mv.to,
                mv.feed_mm_min,
                crate::core::machine::MAX_SIMULATED_MOVE_S
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_the_end_with_the_right_duration() {
        let (len, v, a) = (2000.0, 50.0, 500.0);
        let t = move_duration(len, v, a);
        assert!((t - (2.0 * 0.1 + (2000.0 - 5.0) / 50.0)).abs() < 1e-12);
        assert_eq!(trapezoid(len, v, a, t + 1.0), len);
        assert!((trapezoid(len, v, a, 0.1) - 2.5).abs() < 1e-12);
        // Triangle profile for a short move.
        let t2 = move_duration(1.0, v, a);
        assert!((t2 - 2.0 * (1.0f64 / 500.0).sqrt()).abs() < 1e-12);
        assert!((trapezoid(1.0, v, a, t2) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_profile_never_exceeds_the_feed_and_never_goes_back() {
        // 300 mm at 6000 mm/min (100 mm/s), 500 mm/s²: 0.2 s up, 2.8 s flat,
        // 0.2 s down (10 mm each ramp), 3.2 s in all.
        let (len, v, a) = (300.0, 100.0, 500.0);
        let t_end = move_duration(len, v, a);
        assert!((t_end - 3.2).abs() < 1e-12, "{t_end}");
        let dt = 1e-4;
        let mut prev = 0.0;
        for k in 1..=((t_end + 0.5) / dt) as usize {
            let p = trapezoid(len, v, a, k as f64 * dt);
            assert!(
                p >= prev && p - prev <= v * dt + 1e-12,
                "t {}",
                k as f64 * dt
            );
            prev = p;
        }
        assert_eq!(prev, len);
        // The middle of the flat part: 10 mm of ramp + 100 mm/s × 1.4 s.
        assert!((trapezoid(len, v, a, 1.6) - 150.0).abs() < 1e-9);
    }

    #[test]
    fn a_path_splits_its_feed_into_the_axes() {
        // X0 Y0 Z0 → X2000 Y−1000 Z0 at 3000 mm/min: length √5·1000 mm, the
        // X feed 3000·2/√5, the Y feed 3000/√5, Y moving −, Z standing (+).
        let mv = Move {
            from: [0.0; 3],
            to: [2000.0, -1000.0, 0.0],
            feed_mm_min: 3000.0,
        };
        let p = MovePath::new(&mv);
        let r5 = 5.0f64.sqrt();
        assert!((p.len - 1000.0 * r5).abs() < 1e-9);
        assert!((p.v - 50.0).abs() < 1e-12);
        assert!((p.feeds[0] - 6000.0 / r5).abs() < 1e-9);
        assert!((p.feeds[1] - 3000.0 / r5).abs() < 1e-9);
        assert_eq!(p.feeds[2], 0.0);
        assert_eq!(p.dir, [1.0, -1.0, 1.0]);
        assert_eq!(p.point(0.0), mv.from);
        let end = p.point(p.len);
        assert!((0..3).all(|i| (end[i] - mv.to[i]).abs() < 1e-9), "{end:?}");
        let mid = p.point(0.5 * p.len);
        assert!((mid[0] - 1000.0).abs() < 1e-9 && (mid[1] + 500.0).abs() < 1e-9);
        let st = p.state(mid, 7.0);
        assert_eq!((st.pos_mm, st.dir, st.feed_mm_min), (mid, p.dir, p.feeds));
        assert_eq!((st.time_s, st.temp_c), (7.0, None));
        // A move that stays has no feed on any axis.
        let still = MovePath::new(&Move {
            from: [1.0, 2.0, 3.0],
            to: [1.0, 2.0, 3.0],
            feed_mm_min: 3000.0,
        });
        assert_eq!((still.len, still.feeds), (0.0, [0.0; 3]));
        assert_eq!(still.point(0.0), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn a_move_too_long_to_simulate_names_the_stroke_that_makes_it() {
        let mv = Move {
            from: [0.0; 3],
            to: [10.0, 2000.0, 0.0],
            feed_mm_min: 1.0,
        };
        let p = MovePath::new(&mv);
        let t = move_duration(p.len, p.v, 500.0);
        let e = check_move_duration(&mv, &p.d, t).unwrap_err().to_string();
        assert!(e.contains("axes.y.stroke_mm"), "{e}");
        assert!(check_move_duration(&mv, &p.d, f64::NAN).is_err());
        assert!(check_move_duration(&mv, &p.d, 10.0).is_ok());
    }
}
