//! The truth machine: geometry and error curves of one simulated gantry.
//!
//! The curves are deliberately not polynomials: positioning errors are a scale
//! error plus a pitch-error table (random knots through a natural cubic
//! spline), straightness errors are long waves plus a misalignment slope,
//! angular errors a table plus a wave, squareness constants. Units: positions
//! mm, linear errors µm, angular errors and squareness µrad.

use crate::rng::Rng;
use crate::spline::Spline;
use std::f64::consts::TAU;

/// A linear axis of the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Axis {
    /// Gantry (the two X drives).
    X,
    /// Saddle along the crossbeam.
    Y,
    /// Ram.
    Z,
}

impl Axis {
    /// All three, in index order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// 0, 1, 2 for X, Y, Z (index into position triples).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The contract's `axis` column text.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// Error components with a curve along their moving axis (contract names).
/// Angular components (µrad) are those whose name starts with `EA`, `EB`, `EC`.
pub const CURVE_COMPONENTS: [(&str, Axis); 19] = [
    ("EXX1", Axis::X),
    ("EXX2", Axis::X),
    ("EYY", Axis::Y),
    ("EZZ", Axis::Z),
    ("EYX", Axis::X),
    ("EZX", Axis::X),
    ("EXY", Axis::Y),
    ("EZY", Axis::Y),
    ("EXZ", Axis::Z),
    ("EYZ", Axis::Z),
    ("EAX", Axis::X),
    ("EBX", Axis::X),
    ("ECX", Axis::X),
    ("EAY", Axis::Y),
    ("EBY", Axis::Y),
    ("ECY", Axis::Y),
    ("EAZ", Axis::Z),
    ("EBZ", Axis::Z),
    ("ECZ", Axis::Z),
];

/// Squareness components (µrad) and the axis the contract names for their row.
pub const SQUARENESS: [(&str, Axis); 3] = [("EC0Y", Axis::Y), ("EB0Z", Axis::Z), ("EA0Z", Axis::Z)];

/// True for components measured in µrad.
pub fn is_angular(component: &str) -> bool {
    component.starts_with("EA") || component.starts_with("EB") || component.starts_with("EC")
}

/// One error curve along its axis: `slope·s + table(s) + Σ a·sin(2π s/λ + φ)`.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Linear part, error unit per mm (µm/mm or µrad/mm).
    pub slope_per_mm: f64,
    /// Tabulated part (spline through random knots), if any.
    pub table: Option<Spline>,
    /// Waves: (amplitude, wavelength mm, phase rad).
    pub waves: Vec<(f64, f64, f64)>,
    /// Overall factor (used to size the Abbe effect through the angular curves).
    pub gain: f64,
}

impl Curve {
    /// Value at axis position `s_mm`.
    pub fn eval(&self, s_mm: f64) -> f64 {
        let mut v = self.slope_per_mm * s_mm;
        if let Some(t) = &self.table {
            v += t.eval(s_mm);
        }
        for (a, l, p) in &self.waves {
            v += a * (TAU * s_mm / l + p).sin();
        }
        self.gain * v
    }
}

/// Knots at random spacings of `lo..hi` times `step_mm` from 0 to the stroke,
/// values a random walk with increments of standard deviation `walk`.
fn random_table(
    rng: &mut Rng,
    stroke_mm: f64,
    step_mm: f64,
    lo: f64,
    hi: f64,
    walk: f64,
) -> Spline {
    let mut xs = vec![0.0];
    let mut ys = vec![0.0];
    loop {
        let next = xs[xs.len() - 1] + rng.range(lo, hi) * step_mm;
        if next >= stroke_mm - 0.5 * lo * step_mm {
            break;
        }
        xs.push(next);
        let prev = ys[ys.len() - 1];
        ys.push(prev + walk * rng.normal());
    }
    xs.push(stroke_mm);
    let prev = ys[ys.len() - 1];
    ys.push(prev + walk * rng.normal());
    Spline::new(xs, ys)
}

/// A positioning error: scale error 8–40 µm/m plus a pitch-error table with
/// knots every 2.5–4 calibration steps.
fn positioning(rng: &mut Rng, stroke_mm: f64, step_mm: f64) -> Curve {
    let slope_per_mm = rng.sign() * rng.range(8.0, 40.0) / 1000.0;
    let walk = rng.range(1.5, 4.0);
    Curve {
        slope_per_mm,
        table: Some(random_table(rng, stroke_mm, step_mm, 2.5, 4.0, walk)),
        waves: vec![],
        gain: 1.0,
    }
}

/// A straightness error: misalignment 1–8 µm/m plus one or two long waves
/// (wavelength 0.7–2.5 strokes, amplitude 1.5–6 µm).
fn straightness(rng: &mut Rng, stroke_mm: f64) -> Curve {
    let n = rng.int(1, 2);
    let waves = (0..n)
        .map(|_| {
            (
                rng.range(1.5, 6.0),
                stroke_mm * rng.range(0.7, 2.5),
                rng.range(0.0, TAU),
            )
        })
        .collect();
    Curve {
        slope_per_mm: rng.sign() * rng.range(1.0, 8.0) / 1000.0,
        table: None,
        waves,
        gain: 1.0,
    }
}

/// An angular error: a table with knots every 3–5 steps (walk 2–6 µrad), a
/// wave (1–5 µrad, 1–3 strokes) and a slope of 2–10 µrad/m.
fn angular(rng: &mut Rng, stroke_mm: f64, step_mm: f64) -> Curve {
    let slope_per_mm = rng.sign() * rng.range(2.0, 10.0) / 1000.0;
    let walk = rng.range(2.0, 6.0);
    Curve {
        slope_per_mm,
        table: Some(random_table(rng, stroke_mm, step_mm, 3.0, 5.0, walk)),
        waves: vec![(
            rng.range(1.0, 5.0),
            stroke_mm * rng.range(1.0, 3.0),
            rng.range(0.0, TAU),
        )],
        gain: 1.0,
    }
}

/// Strokes of the [`Geometry::Wide`] machine (X, Y, Z), mm.
pub const WIDE_STROKE_MM: [f64; 3] = [3000.0, 1600.0, 400.0];
/// Drive spacing `L` of the [`Geometry::Wide`] machine, mm.
pub const WIDE_DRIVE_SPACING_MM: f64 = 2000.0;
/// Drive centre `y_c` of the [`Geometry::Wide`] machine, mm.
pub const WIDE_DRIVE_CENTRE_Y_MM: f64 = 800.0;

/// The machine family of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Geometry {
    /// Strokes, steps and drive spacing drawn per case (X 1000–3200 mm,
    /// Y 500–1400 mm, Z 160–600 mm).
    Varied,
    /// One fixed gantry: 3000 × 1600 × 400 mm, drives 2000 mm apart
    /// (`y_c` = 800 mm), steps drawn per case.
    Wide,
}

impl Geometry {
    /// Both, in suite order.
    pub const ALL: [Geometry; 2] = [Geometry::Varied, Geometry::Wide];

    /// `varied` or `wide` (the `geometry` of `expect.json`).
    pub fn name(self) -> &'static str {
        match self {
            Geometry::Varied => "varied",
            Geometry::Wide => "wide",
        }
    }

    /// The geometry of a name from [`Geometry::name`].
    pub fn from_name(s: &str) -> Option<Geometry> {
        Geometry::ALL.into_iter().find(|g| g.name() == s)
    }
}

/// Calibration steps of an axis of the wide machine: divisors of the stroke
/// (8–32 intervals), multiples of the screw lead when the axis has one.
/// Callers pick leads that leave at least one.
pub fn wide_steps(axis: Axis, lead_mm: Option<f64>) -> Vec<f64> {
    let opts: &[f64] = match axis {
        Axis::X => &[100.0, 120.0, 125.0, 150.0, 200.0, 250.0],
        Axis::Y => &[50.0, 64.0, 80.0, 100.0, 160.0],
        Axis::Z => &[20.0, 25.0, 40.0, 50.0],
    };
    let whole = |v: f64| (v - v.round()).abs() < 1e-9;
    opts.iter()
        .copied()
        .filter(|s| whole(WIDE_STROKE_MM[axis.index()] / s))
        .filter(|s| lead_mm.is_none_or(|p| whole(s / p)))
        .collect()
}

/// Feeds per axis: 4–6 equally spaced up to the fastest the engineer tries;
/// the calibration at one of the slower half.
fn draw_feeds(rng: &mut Rng) -> ([Vec<f64>; 3], [f64; 3]) {
    let feeds = |rng: &mut Rng, max: f64| {
        let n = rng.int(4, 6);
        let f: Vec<f64> = (1..=n)
            .map(|k| (max * k as f64 / n as f64 / 100.0).round() * 100.0)
            .collect();
        let cal = f[rng.int(0, n / 2 - 1)];
        (f, cal)
    };
    let max = [
        rng.pick(&[6000.0, 8000.0, 10000.0, 12000.0]),
        rng.pick(&[6000.0, 8000.0, 10000.0]),
        rng.pick(&[2000.0, 3000.0, 4000.0]),
    ];
    let (x_feeds, x_cal) = feeds(rng, max[0]);
    let (y_feeds, y_cal) = feeds(rng, max[1]);
    let (z_feeds, z_cal) = feeds(rng, max[2]);
    ([x_feeds, y_feeds, z_feeds], [x_cal, y_cal, z_cal])
}

/// Positions of the other axes in calibration runs: 0 or a grid point near
/// mid-travel for X and Y, the top (0) for Z.
fn draw_reference(rng: &mut Rng, stroke_mm: [f64; 3], step_mm: [f64; 3]) -> [f64; 3] {
    let mid = |a: usize| step_mm[a] * (stroke_mm[a] / step_mm[a] / 2.0).round();
    [
        if rng.chance(0.5) { 0.0 } else { mid(0) },
        if rng.chance(0.5) { 0.0 } else { mid(1) },
        0.0,
    ]
}

/// The curves of [`CURVE_COMPONENTS`]; angular tables have their knots in
/// units of `angular_step_mm`.
fn draw_curves(
    rng: &mut Rng,
    stroke_mm: [f64; 3],
    step_mm: [f64; 3],
    angular_step_mm: [f64; 3],
) -> Vec<Curve> {
    CURVE_COMPONENTS
        .iter()
        .map(|(name, axis)| {
            let a = axis.index();
            if is_angular(name) {
                angular(rng, stroke_mm[a], angular_step_mm[a])
            } else if name.len() == 3 && name.as_bytes()[1] != name.as_bytes()[2] {
                straightness(rng, stroke_mm[a])
            } else {
                positioning(rng, stroke_mm[a], step_mm[a])
            }
        })
        .collect()
}

/// Geometry, conditions and error curves of one simulated machine.
#[derive(Debug, Clone)]
pub struct Truth {
    /// Stroke per axis X, Y, Z, mm (a whole number of calibration steps).
    pub stroke_mm: [f64; 3],
    /// Calibration target spacing per axis, mm.
    pub step_mm: [f64; 3],
    /// Calibration target spacing of the angular components per axis, mm
    /// (a whole multiple of `step_mm`; coarser in the field style).
    pub angular_step_mm: [f64; 3],
    /// `L`: spacing of the two X drives along Y, mm.
    pub drive_spacing_mm: f64,
    /// `y_c`: Y midway between the drives, mm.
    pub drive_centre_y_mm: f64,
    /// Feeds used per axis, mm/min (ascending, contains `cal_feed_mm_min`).
    pub feeds_mm_min: [Vec<f64>; 3],
    /// Feed of the calibration runs per axis, mm/min.
    pub cal_feed_mm_min: [f64; 3],
    /// Positions of the other axes during calibration runs, mm (per position
    /// index; the moving axis's entry is ignored).
    pub reference_mm: [f64; 3],
    /// Measurement noise (standard deviation) of linear components, µm.
    pub noise_um: f64,
    /// Measurement noise of angular components, µrad.
    pub noise_urad: f64,
    /// Machine temperature during the calibration, °C.
    pub cal_temp_c: f64,
    /// Curves in the order of [`CURVE_COMPONENTS`].
    pub curves: Vec<Curve>,
    /// EC0Y, EB0Z, EA0Z in µrad.
    pub squareness_urad: [f64; 3],
}

impl Truth {
    /// A random machine. `x_step_mm` / `y_step_mm` force the calibration step of
    /// an axis (pitch cases align it with the screw lead).
    pub fn random(rng: &mut Rng, x_step_mm: Option<f64>, y_step_mm: Option<f64>) -> Truth {
        let sx = x_step_mm.unwrap_or_else(|| rng.pick(&[100.0, 125.0, 150.0, 200.0]));
        let sy = y_step_mm.unwrap_or_else(|| rng.pick(&[50.0, 60.0, 75.0, 100.0]));
        let sz = rng.pick(&[20.0, 25.0, 40.0, 50.0]);
        let step_mm = [sx, sy, sz];
        let stroke_mm = [
            sx * rng.int(10, 16) as f64,
            sy * rng.int(10, 14) as f64,
            sz * rng.int(8, 12) as f64,
        ];
        let drive_spacing_mm = (stroke_mm[1] + rng.range(100.0, 400.0)).round();
        let drive_centre_y_mm = (0.5 * stroke_mm[1] + rng.range(-50.0, 50.0)).round();
        let (feeds_mm_min, cal_feed_mm_min) = draw_feeds(rng);
        let reference_mm = draw_reference(rng, stroke_mm, step_mm);
        let noise_um = rng.range(0.1, 0.5);
        let noise_urad = noise_um * rng.range(1.5, 3.0);
        let cal_temp_c = (rng.range(19.5, 21.0) * 10.0).round() / 10.0;
        let curves = draw_curves(rng, stroke_mm, step_mm, step_mm);
        let squareness_urad = [0; 3].map(|_| rng.sign() * rng.range(5.0, 30.0));
        Truth {
            stroke_mm,
            step_mm,
            angular_step_mm: step_mm,
            drive_spacing_mm,
            drive_centre_y_mm,
            feeds_mm_min,
            cal_feed_mm_min,
            reference_mm,
            noise_um,
            noise_urad,
            cal_temp_c,
            curves,
            squareness_urad,
        }
    }

    /// A machine of the field style: the geometry's strokes, linear noise
    /// 0.08–0.25 µm, angular calibration noise 0.2–0.3 µrad, the angular
    /// components calibrated at 2–4 × the linear step where that leaves at
    /// least 5 intervals (their tables' knots 3–5 of those coarse steps
    /// apart). `screw`: the axis and lead the step of that axis must
    /// be a multiple of.
    pub fn field(rng: &mut Rng, geometry: Geometry, screw: Option<(Axis, f64)>) -> Truth {
        let lead = |a: Axis| screw.filter(|s| s.0 == a).map(|s| s.1);
        let (stroke_mm, step_mm, drive_spacing_mm, drive_centre_y_mm) = match geometry {
            Geometry::Varied => {
                let step = |rng: &mut Rng, a: Axis, lo: f64, hi: f64, opts: &[f64]| match lead(a) {
                    Some(p) => p * (rng.range(lo, hi) / p).round().max(1.0),
                    None => rng.pick(opts),
                };
                let sx = step(rng, Axis::X, 100.0, 200.0, &[100.0, 125.0, 150.0, 200.0]);
                let sy = step(rng, Axis::Y, 50.0, 100.0, &[50.0, 60.0, 75.0, 100.0]);
                let sz = rng.pick(&[20.0, 25.0, 40.0, 50.0]);
                let stroke = [
                    sx * rng.int(10, 16) as f64,
                    sy * rng.int(10, 14) as f64,
                    sz * rng.int(8, 12) as f64,
                ];
                let l = (stroke[1] + rng.range(100.0, 400.0)).round();
                let yc = (0.5 * stroke[1] + rng.range(-50.0, 50.0)).round();
                (stroke, [sx, sy, sz], l, yc)
            }
            Geometry::Wide => {
                let stroke = WIDE_STROKE_MM;
                let mut step = [0.0; 3];
                for a in Axis::ALL {
                    let i = a.index();
                    let ok = wide_steps(a, lead(a));
                    step[i] = rng.pick(&ok);
                }
                (stroke, step, WIDE_DRIVE_SPACING_MM, WIDE_DRIVE_CENTRE_Y_MM)
            }
        };
        let (feeds_mm_min, cal_feed_mm_min) = draw_feeds(rng);
        let reference_mm = draw_reference(rng, stroke_mm, step_mm);
        let noise_um = rng.range(0.08, 0.25);
        let noise_urad = rng.range(0.2, 0.3);
        let cal_temp_c = (rng.range(19.5, 21.0) * 10.0).round() / 10.0;
        let mut angular_step_mm = step_mm;
        for a in 0..3 {
            let n = (stroke_mm[a] / step_mm[a]).round() as usize;
            let k: Vec<usize> = [2, 3, 4]
                .into_iter()
                .filter(|k| n.is_multiple_of(*k) && n / k >= 5)
                .collect();
            if !k.is_empty() {
                angular_step_mm[a] = step_mm[a] * rng.pick(&k) as f64;
            }
        }
        let curves = draw_curves(rng, stroke_mm, step_mm, angular_step_mm);
        let squareness_urad = [0; 3].map(|_| rng.sign() * rng.range(5.0, 30.0));
        Truth {
            stroke_mm,
            step_mm,
            angular_step_mm,
            drive_spacing_mm,
            drive_centre_y_mm,
            feeds_mm_min,
            cal_feed_mm_min,
            reference_mm,
            noise_um,
            noise_urad,
            cal_temp_c,
            curves,
            squareness_urad,
        }
    }

    /// The same machine without any error: every curve and squareness 0
    /// (the geometry, feeds and noise stay).
    pub fn without_errors(&self) -> Truth {
        let mut t = self.clone();
        for c in &mut t.curves {
            c.gain = 0.0;
        }
        t.squareness_urad = [0.0; 3];
        t
    }

    /// `η = (y − y_c)/L`.
    pub fn eta(&self, y_mm: f64) -> f64 {
        (y_mm - self.drive_centre_y_mm) / self.drive_spacing_mm
    }

    /// Y of drive x1, mm.
    pub fn x1_y_mm(&self) -> f64 {
        self.drive_centre_y_mm - 0.5 * self.drive_spacing_mm
    }

    /// The curve of a component, by contract name.
    pub fn curve(&self, component: &str) -> Option<&Curve> {
        CURVE_COMPONENTS
            .iter()
            .position(|(n, _)| *n == component)
            .map(|i| &self.curves[i])
    }

    /// Multiply every angular curve by `k`.
    pub fn scale_angular(&mut self, k: f64) {
        for (i, (name, _)) in CURVE_COMPONENTS.iter().enumerate() {
            if is_angular(name) {
                self.curves[i].gain *= k;
            }
        }
    }

    /// A component's value at the machine position `p` (mm), evaluated at its
    /// own moving axis; squareness is a constant; tool-centre components
    /// follow the contract's first-order relations.
    pub fn value(&self, component: &str, p: [f64; 3]) -> f64 {
        if let Some(i) = CURVE_COMPONENTS.iter().position(|(n, _)| *n == component) {
            return self.curves[i].eval(p[CURVE_COMPONENTS[i].1.index()]);
        }
        match component {
            "EC0Y" => self.squareness_urad[0],
            "EB0Z" => self.squareness_urad[1],
            "EA0Z" => self.squareness_urad[2],
            "TX" | "TY" | "TZ" => self.tool_centre(component, p),
            _ => panic!("truth has no component {component}"),
        }
    }

    /// TX, TY, TZ (µm) at `p` from the component curves, the contract's
    /// first-order relations with zero tool offset (µrad·mm·10⁻³ = µm).
    pub fn tool_centre(&self, component: &str, p: [f64; 3]) -> f64 {
        let [_, y, z] = p;
        let c = |n: &str| self.value(n, p);
        let eta = self.eta(y);
        match component {
            "TX" => {
                c("EXX1") * (0.5 - eta)
                    + c("EXX2") * (0.5 + eta)
                    + c("EXY")
                    + c("EXZ")
                    + 1e-3
                        * (-y * c("ECX") + z * (c("EBX") + c("EBY"))
                            - y * c("EC0Y")
                            - z * c("EB0Z"))
            }
            "TY" => c("EYX") + c("EYY") + c("EYZ") - 1e-3 * z * (c("EAX") + c("EAY") + c("EA0Z")),
            "TZ" => c("EZX") + c("EZY") + c("EZZ") + 1e-3 * y * c("EAX"),
            _ => panic!("{component} is not a tool-centre component"),
        }
    }

    /// Calibration targets along an axis: 0, step, …, stroke.
    pub fn grid(&self, axis: Axis) -> Vec<f64> {
        let a = axis.index();
        let n = (self.stroke_mm[a] / self.step_mm[a]).round() as usize;
        (0..=n).map(|i| i as f64 * self.step_mm[a]).collect()
    }

    /// Calibration targets of the angular components along an axis: 0,
    /// angular step, …, stroke.
    pub fn angular_grid(&self, axis: Axis) -> Vec<f64> {
        let a = axis.index();
        let n = (self.stroke_mm[a] / self.angular_step_mm[a]).round() as usize;
        (0..=n)
            .map(|i| i as f64 * self.angular_step_mm[a])
            .collect()
    }

    /// The machine configuration in the project's TOML keys.
    pub fn machine_toml(&self, name: &str) -> String {
        let mut s = String::new();
        s.push_str("# Simulated truth machine (gantrycomp-truth). Units in the key names.\n");
        s.push_str(&format!("name = \"{name}\"\n"));
        for a in Axis::ALL {
            let i = a.index();
            let feeds: Vec<String> = self.feeds_mm_min[i]
                .iter()
                .map(|f| format!("{f:.1}"))
                .collect();
            let max_feed = self.feeds_mm_min[i].iter().cloned().fold(0.0, f64::max) * 1.5;
            s.push_str(&format!(
                "\n[axes.{}]\nstroke_mm = {:.1}\nmax_feed_mm_min = {:.1}\nmeasurement_interval_mm = {:.1}\ncam_spacing_mm = {}\nfeeds_mm_min = [{}]\n",
                a.name(),
                self.stroke_mm[i],
                max_feed,
                self.step_mm[i],
                fmt_f(self.step_mm[i] / 10.0),
                feeds.join(", ")
            ));
        }
        s.push_str(&format!(
            "\n[gantry]\ndrive_spacing_mm = {:.1}\ndrive_centre_y_mm = {:.1}\n",
            self.drive_spacing_mm, self.drive_centre_y_mm
        ));
        s.push_str("\n[tool]\noffset_mm = [0.0, 0.0, 0.0]\n\n[plc]\ncycle_time_s = 0.001\n");
        for d in ["x1", "x2", "y", "z"] {
            s.push_str(&format!(
                "\n[servo.{d}]\nkv_m_min_per_mm = 1.0\nkp_a_s_per_rad = 1.41\ntn_s = 0.008\n"
            ));
        }
        s.push_str("\n[compensation]\nmax_offset_um = 500.0\nmax_step_um = 0.5\n");
        s.push_str("\n[fit]\nmax_order = 5\nalpha = 0.05\n");
        s
    }
}

/// Shortest text that round-trips, always with a decimal point (TOML floats).
pub fn fmt_f(v: f64) -> String {
    let s = format!("{v}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}
