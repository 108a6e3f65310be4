//! Held-out machine states: positions, feeds, directions, temperatures and
//! times since power-on that no calibration or campaign run had, the
//! truth machine's tool-centre error there, and the error it makes when a
//! compensation plan commands its drives (`gantrycomp eval` output).

use crate::machine::{State, TruthMachine};
use crate::rng::Rng;
use crate::truth::Truth;

/// Header of `held_out.csv`: the columns `gantrycomp eval --positions`
/// reads (velocities mm/min, signed; `temp_c` °C; `t_on_s` s).
pub const STATES_HEADER: &str = "x_mm,y_mm,z_mm,vx,vy,vz,temp_c,t_on_s";

/// Header of `held_out_truth.csv`: the state, the uncompensated tool-centre
/// error (drives commanded to the masters) and each drive's positioning
/// error there, µm.
pub const TRUTH_HEADER: &str =
    "x_mm,y_mm,z_mm,vx,vy,vz,temp_c,t_on_s,tx_um,ty_um,tz_um,x1_um,x2_um,y_um,z_um";

/// Drive names as a compensation plan names its slaves, in command order.
pub const SLAVES: [&str; 4] = ["X1", "X2", "Y", "Z"];

/// `n` states of a machine: every axis anywhere in its travel (0.001 mm),
/// moving at 10–125 % of its fastest campaign feed (10 mm/min steps) in
/// either direction, a machine temperature from 1 K below to 6 K above the
/// calibration's (0.01 °C), 0 to 1.5 × `campaign_s` since power-on (0.1 s).
pub fn draw_states(truth: &Truth, campaign_s: f64, rng: &mut Rng, n: usize) -> Vec<State> {
    // Rounded to `per` steps per unit (dividing by a power of ten leaves the
    // double nearest the decimal, which prints short).
    let r = |v: f64, per: f64| (v * per).round() / per;
    (0..n)
        .map(|_| {
            let pos_mm = [0, 1, 2].map(|a| r(rng.range(0.0, truth.stroke_mm[a]), 1000.0));
            let vel_mm_min = [0, 1, 2].map(|a| {
                let max = truth.feeds_mm_min[a].iter().copied().fold(0.0, f64::max);
                rng.sign() * 10.0 * r(rng.range(0.1, 1.25) * max / 10.0, 1.0)
            });
            State {
                pos_mm,
                vel_mm_min,
                temp_c: r(truth.cal_temp_c + rng.range(-1.0, 6.0), 100.0),
                t_on_s: r(rng.range(0.0, 1.5 * campaign_s), 10.0),
            }
        })
        .collect()
}

/// Text of a number that round-trips, without a negative zero.
fn num(v: f64) -> String {
    format!("{}", v + 0.0)
}

fn state_fields(s: &State) -> String {
    let mut f: Vec<String> = s.pos_mm.iter().map(|v| num(*v)).collect();
    f.extend(s.vel_mm_min.iter().map(|v| num(*v)));
    f.push(num(s.temp_c));
    f.push(num(s.t_on_s));
    f.join(",")
}

/// `held_out.csv`: the states, one row each, in the columns of
/// [`STATES_HEADER`].
pub fn states_csv(name: &str, states: &[State]) -> String {
    let mut s = format!(
        "# gantrycomp-truth case {name}: held-out machine states (positions mm, velocities mm/min signed, temperature C, time since power-on s).\n{STATES_HEADER}\n"
    );
    for st in states {
        s.push_str(&state_fields(st));
        s.push('\n');
    }
    s
}

/// `held_out_truth.csv`: each state with the uncompensated tool-centre
/// error and the drive errors, in the columns of [`TRUTH_HEADER`] (values
/// round-trip).
pub fn truth_csv(name: &str, machine: &TruthMachine, states: &[State]) -> String {
    let mut s = format!(
        "# gantrycomp-truth case {name}: tool-centre error (um) of the uncompensated machine at the held-out states, and each drive's positioning error (um) at its master position.\n{TRUTH_HEADER}\n"
    );
    for st in states {
        let t = machine.uncompensated_um(st);
        let c = st.master_commands();
        let d: Vec<String> = crate::effect::Drive::ALL
            .iter()
            .zip(c)
            .map(|(d, c)| num(machine.drive_error_um(*d, c, st)))
            .collect();
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            state_fields(st),
            num(t[0]),
            num(t[1]),
            num(t[2]),
            d.join(",")
        ));
    }
    s
}

/// The drive commands (X1, X2, Y, Z, mm) of each state from the CSV that
/// `gantrycomp eval` prints for `held_out.csv`: columns `x_mm,y_mm,z_mm`
/// and `<slave>_command_mm` per slave (`X1`, `X2`, `Y`, `Z`; a slave the plan
/// lacks is commanded to its master position). One row per state in the
/// same order; each row's positions must be the state's (1 nm). Errors name
/// the line.
pub fn eval_commands(eval_csv: &str, states: &[State]) -> Result<Vec<[f64; 4]>, String> {
    let mut lines = eval_csv
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
    let (hl, header) = lines.next().ok_or("eval output: no header line")?;
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| cols.iter().position(|c| *c == name);
    let pos_cols: Vec<usize> = ["x_mm", "y_mm", "z_mm"]
        .iter()
        .map(|n| col(n).ok_or(format!("eval output line {}: no column {n}", hl + 1)))
        .collect::<Result<_, _>>()?;
    let cmd_cols: Vec<Option<usize>> = SLAVES
        .iter()
        .map(|s| col(&format!("{s}_command_mm")))
        .collect();
    if cmd_cols.iter().all(Option::is_none) {
        return Err(format!(
            "eval output line {}: no <slave>_command_mm column (X1, X2, Y, Z)",
            hl + 1
        ));
    }
    let mut out = Vec::with_capacity(states.len());
    for (i, l) in lines {
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        let get = |c: usize, what: &str| -> Result<f64, String> {
            let s = f.get(c).copied().unwrap_or("");
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(format!(
                    "eval output line {}: {what}: `{s}` is not a finite number",
                    i + 1
                )),
            }
        };
        let st = states.get(out.len()).ok_or(format!(
            "eval output line {}: more rows than the {} held-out states",
            i + 1,
            states.len()
        ))?;
        for (a, c) in pos_cols.iter().enumerate() {
            let v = get(*c, ["x_mm", "y_mm", "z_mm"][a])?;
            if (v - st.pos_mm[a]).abs() > 1e-6 {
                return Err(format!(
                    "eval output line {}: {} = {v} is not the held-out state's {} (rows out of order, or another case's eval?)",
                    i + 1,
                    ["x_mm", "y_mm", "z_mm"][a],
                    st.pos_mm[a]
                ));
            }
        }
        let master = st.master_commands();
        let mut cmd = master;
        for (k, c) in cmd_cols.iter().enumerate() {
            if let Some(c) = c {
                cmd[k] = get(*c, &format!("{}_command_mm", SLAVES[k]))?;
            }
        }
        out.push(cmd);
    }
    if out.len() != states.len() {
        return Err(format!(
            "eval output: {} rows for {} held-out states",
            out.len(),
            states.len()
        ));
    }
    Ok(out)
}

/// Tool-centre errors (TX, TY, TZ, µm) of the truth machine at every state
/// when its drives get the commands of `eval_csv` (see [`eval_commands`]).
pub fn compensated_um(
    machine: &TruthMachine,
    states: &[State],
    eval_csv: &str,
) -> Result<Vec<[f64; 3]>, String> {
    let cmds = eval_commands(eval_csv, states)?;
    Ok(states
        .iter()
        .zip(cmds)
        .map(|(s, c)| machine.tool_centre_error_um(s, c))
        .collect())
}

/// RMS over states and components, and the largest absolute value, µm.
pub fn rms_max_um(errors: &[[f64; 3]]) -> (f64, f64) {
    let n = errors.len() * 3;
    if n == 0 {
        return (0.0, 0.0);
    }
    let ss: f64 = errors.iter().flatten().map(|v| v * v).sum();
    let max = errors.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    ((ss / n as f64).sqrt(), max)
}
