//! What a case should be diagnosed as, and the truth of its effects, as
//! `expect.json`.
//!
//! The keys of the first suite (`case`, `kind`, `effect`, `components`,
//! `period_mm`, `notes`) keep their meaning; every other key is an addition
//! (schema in the README, "expect.json").

use crate::effect::Param;
use crate::truth::fmt_f;
use crate::{Campaign, Expect};

/// The truth of one effect of a case.
#[derive(Debug, Clone, PartialEq)]
pub struct EffectTruth {
    /// Contract effect name (`reversal`, …, `abbe`), or `unexplained` for a
    /// foreign change.
    pub effect: &'static str,
    /// Which form of it (`backlash`, `feed`, `temperature`, `warm-up`,
    /// `sine`, `linear`, `drive-difference`, `symmetric`, `skewed`, `lever`,
    /// `step`, `datum`).
    pub form: &'static str,
    /// Components where it shows (RMS ≥ 30 % of its largest), contract order.
    pub components: Vec<String>,
    /// The true parameters.
    pub parameters: Vec<Param>,
    /// RMS over the real runs where it is not zero, µm.
    pub shown_rms_um: f64,
    /// RMS over every real point, µm (its contribution; effects are listed
    /// by it, largest first).
    pub rms_um: f64,
    /// Its share of the effects' summed squares over the real points.
    pub share: f64,
    /// `shown_rms_um` / noise σ.
    pub ratio_to_noise: f64,
    /// Sag only: the Z change (µm) at the Y calibration targets (mm),
    /// relative to the calibration's saddle position.
    pub sag_profile: Vec<(f64, f64)>,
}

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// A JSON number (finite values only reach here), round-tripping.
fn jnum(v: f64) -> String {
    assert!(v.is_finite(), "a non-finite number in expect.json");
    fmt_f(v + 0.0)
}

fn param_json(p: &Param) -> String {
    format!(
        "{{\"name\": \"{}\", \"of\": \"{}\", \"value\": {}, \"unit\": \"{}\"}}",
        p.name,
        esc(&p.of),
        jnum(p.value),
        p.unit
    )
}

fn effect_json(e: &EffectTruth) -> String {
    let comps: Vec<String> = e.components.iter().map(|c| format!("\"{c}\"")).collect();
    let params: Vec<String> = e
        .parameters
        .iter()
        .map(|p| format!("        {}", param_json(p)))
        .collect();
    let mut s = format!(
        "    {{\n      \"effect\": \"{}\",\n      \"form\": \"{}\",\n      \"components\": [{}],\n      \"rms_um\": {},\n      \"shown_rms_um\": {},\n      \"share\": {},\n      \"ratio_to_noise\": {},\n      \"parameters\": [\n{}\n      ]",
        e.effect,
        e.form,
        comps.join(", "),
        jnum(e.rms_um),
        jnum(e.shown_rms_um),
        jnum(e.share),
        jnum(e.ratio_to_noise),
        params.join(",\n")
    );
    if !e.sag_profile.is_empty() {
        let ys: Vec<String> = e.sag_profile.iter().map(|p| jnum(p.0)).collect();
        let vs: Vec<String> = e.sag_profile.iter().map(|p| jnum(p.1)).collect();
        s.push_str(&format!(
            ",\n      \"profile\": {{\"y_mm\": [{}], \"dz_um\": [{}]}}",
            ys.join(", "),
            vs.join(", ")
        ));
    }
    s.push_str("\n    }");
    s
}

/// The expected diagnosis and the truth as JSON (`expect.json` of a
/// written case).
pub fn expect_json(c: &Campaign) -> String {
    let mut s = format!(
        "{{\n  \"case\": \"{}\",\n  \"kind\": \"{}\",\n  \"effect\": \"{}\"",
        esc(&c.name),
        c.kind,
        c.expect.effect_name()
    );
    if let Expect::Effect {
        components,
        period_mm,
        ..
    } = &c.expect
    {
        let comps: Vec<String> = components.iter().map(|c| format!("\"{c}\"")).collect();
        s.push_str(&format!(",\n  \"components\": [{}]", comps.join(", ")));
        if let Some(p) = period_mm {
            s.push_str(&format!(",\n  \"period_mm\": {}", fmt_f(*p)));
        }
    }
    s.push_str(&format!(",\n  \"notes\": \"{}\"", esc(&c.notes)));
    // Optional: only a case built with other options says so.
    if c.effect_scale != 1.0 {
        s.push_str(&format!(",\n  \"effect_scale\": {}", jnum(c.effect_scale)));
    }
    if !c.effect_applied {
        s.push_str(",\n  \"effect_applied\": false");
    }
    let t = &c.machine.truth;
    s.push_str(&format!(
        ",\n  \"geometry\": \"{}\",\n  \"index\": {},\n  \"seed\": {},\n  \"noise_um\": {},\n  \"noise_urad\": {},\n  \"calibration\": {{\"passes\": {}, \"temp_c\": {}, \"feed_mm_min\": [{}], \"reference_mm\": [{}], \"step_mm\": [{}], \"angular_step_mm\": [{}]}}",
        c.geometry.name(),
        c.index,
        c.seed,
        jnum(c.noise_um),
        jnum(c.noise_urad),
        c.calibration_passes,
        jnum(t.cal_temp_c),
        t.cal_feed_mm_min.map(jnum).join(", "),
        t.reference_mm.map(jnum).join(", "),
        t.step_mm.map(jnum).join(", "),
        t.angular_step_mm.map(jnum).join(", "),
    ));
    let effects: Vec<String> = c.effects.iter().map(effect_json).collect();
    if effects.is_empty() {
        s.push_str(",\n  \"effects\": []");
    } else {
        s.push_str(&format!(
            ",\n  \"effects\": [\n{}\n  ]",
            effects.join(",\n")
        ));
    }
    s.push_str(&format!(
        ",\n  \"held_out\": {{\"states\": {}, \"file\": \"held_out.csv\", \"truth\": \"held_out_truth.csv\"}}\n}}\n",
        c.held_out.len()
    ));
    s
}
