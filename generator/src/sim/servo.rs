//! The servo model of a drive: a position loop (Kv, no feedforward) over a
//! PI velocity loop (Kp, Tn) on the inertia of motor, screw and carriage,
//! with a current limit; the four drives of the gantry and the crossbeam
//! that couples the two X drives.

use super::{Move, SimSettings};
use crate::core::machine::{Machine, ServoGains};

/// One drive: position loop, PI velocity loop, inertia.
#[derive(Debug, Clone, Copy)]
pub struct DriveSim {
    kv: f64,
    kp: f64,
    tn: f64,
    /// Motor position, mm.
    pub pos_mm: f64,
    /// Motor velocity, mm/s.
    pub vel_mm_s: f64,
    integral: f64,
    rad_per_mm: f64,
    j: f64,
    kt: f64,
    i_max: f64,
}

impl DriveSim {
    /// A drive at rest at `pos_mm`.
    pub fn new(g: &ServoGains, s: &SimSettings, pos_mm: f64) -> DriveSim {
        DriveSim {
            kv: g.kv_per_s(),
            kp: g.kp_a_s_per_rad,
            tn: g.tn_s,
            pos_mm,
            vel_mm_s: 0.0,
            integral: 0.0,
            rad_per_mm: std::f64::consts::TAU / s.lead_mm,
            j: s.inertia_kg_m2,
            kt: s.kt_nm_per_a,
            i_max: s.i_max_a,
        }
    }

    /// Velocity command of the position loop, mm/s (no feedforward).
    pub fn velocity_command(&self, ref_mm: f64) -> f64 {
        self.kv * (ref_mm - self.pos_mm)
    }

    /// One step of `dt` s with velocity command `v_ref` (mm/s) and load
    /// torque `load_nm` (N·m), semi-implicit Euler.
    pub fn step_velocity(&mut self, v_ref: f64, load_nm: f64, dt: f64) {
        let e = (v_ref - self.vel_mm_s) * self.rad_per_mm;
        self.integral += e * dt;
        let i = (self.kp * (e + self.integral / self.tn)).clamp(-self.i_max, self.i_max);
        let acc_rad = (self.kt * i - load_nm) / self.j;
        self.vel_mm_s += acc_rad / self.rad_per_mm * dt;
        self.pos_mm += self.vel_mm_s * dt;
    }
}

/// The four drives (x1, x2, y, z) at rest where `mv` starts, with their
/// servo gains from `machine`.
pub(super) fn drives_at_start(machine: &Machine, mv: &Move, s: &SimSettings) -> Vec<DriveSim> {
    let gains = [
        &machine.servo.x1,
        &machine.servo.x2,
        &machine.servo.y,
        &machine.servo.z,
    ];
    let start = [mv.from[0], mv.from[0], mv.from[1], mv.from[2]];
    gains
        .iter()
        .zip(start)
        .map(|(g, p)| DriveSim::new(g, s, p))
        .collect()
}

/// Motor positions of the drives x1, x2, y, z, mm.
pub(super) fn motor_positions(drives: &[DriveSim]) -> [f64; 4] {
    [0, 1, 2, 3].map(|i| drives[i].pos_mm)
}

/// One servo step of `dt` s: each drive follows the command `q` (mm) plus
/// its offset (µm), the two X drives loaded through the crossbeam
/// (`lever`: m of travel per rad of motor).
pub(super) fn step_drives(
    drives: &mut [DriveSim],
    q: [f64; 3],
    offsets: [f64; 4],
    s: &SimSettings,
    lever: f64,
    dt: f64,
) {
    let refs = [q[0], q[0], q[1], q[2]];
    let force_n = s.beam_n_per_mm * (drives[0].pos_mm - drives[1].pos_mm);
    let loads = [force_n * lever, -force_n * lever, 0.0, 0.0];
    for i in 0..4 {
        let r = refs[i] + offsets[i] * 1e-3;
        let vc = drives[i].velocity_command(r);
        drives[i].step_velocity(vc, loads[i], dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gains(kv: f64) -> ServoGains {
        let mut g = Machine::builtin().servo.x1;
        g.kv_m_min_per_mm = kv;
        g
    }

    #[test]
    fn following_error_at_constant_velocity_is_v_over_kv() {
        let s = SimSettings::default();
        let g = gains(1.0);
        let mut d = DriveSim::new(&g, &s, 0.0);
        let dt = 1.0 / s.servo_hz;
        let v = 2000.0 / 60.0; // mm/s
        let mut r = 0.0;
        for _ in 0..(4.0 * s.servo_hz) as usize {
            r += v * dt;
            let vc = d.velocity_command(r);
            d.step_velocity(vc, 0.0, dt);
        }
        // Kv = 1 (m/min)/mm = 1000/60 1/s: e = v/Kv = 2 mm at 2000 mm/min,
        // less the travel of one servo sample (the reference leads by one step).
        let want = v / g.kv_per_s() - v * dt;
        assert!(
            ((r - d.pos_mm) - want).abs() < 1e-6,
            "{} vs {want}",
            r - d.pos_mm
        );
        // Kv of x2 is 10 % higher: 10 % less following error, the racking source.
        let g2 = gains(1.1);
        let mut d2 = DriveSim::new(&g2, &s, 0.0);
        let mut r2 = 0.0;
        for _ in 0..(4.0 * s.servo_hz) as usize {
            r2 += v * dt;
            let vc = d2.velocity_command(r2);
            d2.step_velocity(vc, 0.0, dt);
        }
        assert!(((r2 - d2.pos_mm) - (v / g2.kv_per_s() - v * dt)).abs() < 1e-6);
    }

    #[test]
    fn pi_velocity_step_matches_the_closed_form() {
        // J dω/dt = Kt·Kp(e + ∫e/Tn): ω/ω_ref = a(s + 1/Tn)/(s² + a s + a/Tn), a = Kt·Kp/J.
        let s = SimSettings {
            servo_hz: 1e6,
            ..SimSettings::default()
        };
        let g = gains(1.0);
        let mut d = DriveSim::new(&g, &s, 0.0);
        let a = s.kt_nm_per_a * g.kp_a_s_per_rad / s.inertia_kg_m2;
        let w = 1.0 / g.tn_s;
        let disc = (a * a - 4.0 * a * w).sqrt();
        let (s1, s2) = ((-a + disc) / 2.0, (-a - disc) / 2.0);
        // Step response: 1 + A e^{s1 t} + B e^{s2 t} with residues of
        // a(s + w)/(s (s − s1)(s − s2)).
        let ra = a * (s1 + w) / (s1 * (s1 - s2));
        let rb = a * (s2 + w) / (s2 * (s2 - s1));
        let step = 10.0; // mm/s
        let dt = 1.0 / s.servo_hz;
        let mut t = 0.0;
        for k in 1..=20_000 {
            d.step_velocity(step, 0.0, dt);
            t += dt;
            if k % 2000 == 0 {
                let want = step * (1.0 + ra * (s1 * t).exp() + rb * (s2 * t).exp());
                assert!(
                    (d.vel_mm_s - want).abs() < 2e-3 * step,
                    "t {t}: {} vs {want}",
                    d.vel_mm_s
                );
            }
        }
    }
}
