//! Building the plan: which terms each slave drive needs (the first-order
//! model with the sign reversed), which tables they read, and the bound of
//! each slave's interpolation error.

use super::ir::*;
use super::table::{build_table, table_name};
use crate::core::components::{Axis, Component};
use crate::core::error::{PlanError, Result};
use crate::core::machine::Machine;
use crate::effects::file::Compensation;
use crate::model::{ComponentModel, Directions, ErrorModel};
use std::collections::BTreeMap;

/// A term before the table it needs is built.
struct Want {
    component: Component,
    gain: f64,
    lever: Option<Lever>,
}

fn lever(axis: Option<Axis>, offset_mm: f64) -> Option<Lever> {
    Some(Lever { axis, offset_mm })
}

/// The tool-centre terms (sign reversed) that every drive of a direction
/// needs in addition to its own positioning error. First-order model of
/// [`crate::model::htm`] with tool offset `t`.
fn wants(direction: Axis, t: [f64; 3]) -> Vec<Want> {
    use Component::*;
    let w = |component, gain, lever| Want {
        component,
        gain,
        lever,
    };
    let [tx, ty, tz] = t;
    match direction {
        // TX = EXY + EXZ − (y+ty)·ECX + (z+tz)·(EBX + EBY) + tz·EBZ − ty·(ECY + ECZ)
        //      − y·EC0Y − z·EB0Z
        Axis::X => vec![
            w(EXY, -1.0, None),
            w(EXZ, -1.0, None),
            w(ECX, 1.0, lever(Some(Axis::Y), ty)),
            w(EBX, -1.0, lever(Some(Axis::Z), tz)),
            w(EBY, -1.0, lever(Some(Axis::Z), tz)),
            w(EBZ, -1.0, lever(None, tz)),
            w(ECY, 1.0, lever(None, ty)),
            w(ECZ, 1.0, lever(None, ty)),
            w(EC0Y, 1.0, lever(Some(Axis::Y), 0.0)),
            w(EB0Z, 1.0, lever(Some(Axis::Z), 0.0)),
        ],
        // TY = EYX + EYZ − (z+tz)·(EAX + EAY) − tz·EAZ + tx·(ECX + ECY + ECZ) − z·EA0Z
        Axis::Y => vec![
            w(EYX, -1.0, None),
            w(EYZ, -1.0, None),
            w(EAX, 1.0, lever(Some(Axis::Z), tz)),
            w(EAY, 1.0, lever(Some(Axis::Z), tz)),
            w(EAZ, 1.0, lever(None, tz)),
            w(ECX, -1.0, lever(None, tx)),
            w(ECY, -1.0, lever(None, tx)),
            w(ECZ, -1.0, lever(None, tx)),
            w(EA0Z, 1.0, lever(Some(Axis::Z), 0.0)),
        ],
        // TZ = EZX + EZY + (y+ty)·EAX + ty·(EAY + EAZ) − tx·(EBX + EBY + EBZ)
        Axis::Z => vec![
            w(EZX, -1.0, None),
            w(EZY, -1.0, None),
            w(EAX, -1.0, lever(Some(Axis::Y), ty)),
            w(EAY, -1.0, lever(None, ty)),
            w(EAZ, -1.0, lever(None, ty)),
            w(EBX, 1.0, lever(None, tx)),
            w(EBY, 1.0, lever(None, tx)),
            w(EBZ, 1.0, lever(None, tx)),
        ],
    }
}

/// The effects of an effects file that a plan adds to the fitted model.
#[derive(Debug, Clone, Copy)]
pub struct EffectSet<'a> {
    /// The effects (each the error beyond the calibrated model).
    pub effects: &'a [Compensation],
    /// Valid range of the temperature inputs, °C.
    pub temperature_range_c: [f64; 2],
}

impl EffectSet<'_> {
    /// No effects.
    pub const NONE: EffectSet<'static> = EffectSet {
        effects: &[],
        temperature_range_c: crate::effects::file::DEFAULT_TEMPERATURE_RANGE_C,
    };
}

/// Build the plan of `model` for `machine`. Pure: same inputs, same plan.
pub fn build_plan(model: &ErrorModel, machine: &Machine) -> Result<CompensationPlan> {
    build_plan_with(model, machine, &EffectSet::NONE)
}

/// [`build_plan`] with the terms of `effects` (see [`super::effects`]).
pub fn build_plan_with(
    model: &ErrorModel,
    machine: &Machine,
    effects: &EffectSet<'_>,
) -> Result<CompensationPlan> {
    use Component::*;
    let abbe = super::effects::abbe_lever_mm(effects.effects);
    let mut b = Builder {
        model,
        machine,
        tables: Vec::new(),
        shifts: super::effects::own_shifts(effects.effects),
        tool_offset_mm: std::array::from_fn(|k| machine.tool.offset_mm[k] + abbe[k]),
    };
    let drives = [
        ("X1", Axis::X, EXX1),
        ("X2", Axis::X, EXX2),
        ("Y", Axis::Y, EYY),
        ("Z", Axis::Z, EZZ),
    ];
    let mut slaves = Vec::new();
    for (name, axis, own) in drives {
        if let Some(s) = b.slave(name, axis, own)? {
            slaves.push(s);
        }
    }
    let mut direct = BTreeMap::new();
    for (entry, c) in super::effects::direct_tables(effects.effects) {
        let Some(i) = b.table_index(c, TableKind::Direct)? else {
            return Err(PlanError::Effect {
                entry,
                message: format!(
                    "racking as a multiple of the drive difference needs the calibrated curve \
                     of {c}, which the data do not hold"
                ),
            }
            .into());
        };
        direct.insert(c, i);
    }
    let masters = Axis::ALL
        .iter()
        .map(|&axis| Master {
            axis,
            stroke_mm: machine.axes.get(axis).stroke_mm,
        })
        .collect();
    let mut plan = CompensationPlan {
        format_version: PLAN_FORMAT_VERSION,
        machine: machine.name.clone(),
        cycle_time_s: machine.plc.cycle_time_s,
        limits: PlanLimits {
            max_offset_um: machine.compensation.max_offset_um,
            max_step_um: machine.compensation.max_step_um,
            direction_hysteresis_mm_min: machine.compensation.direction_hysteresis_mm_min,
        },
        drive_spacing_mm: machine.gantry.drive_spacing_mm,
        drive_centre_y_mm: machine.gantry.drive_centre_y_mm,
        tool_offset_mm: machine.tool.offset_mm,
        masters,
        tables: Vec::new(),
        slaves,
        unmodelled: model.unmodelled.clone(),
        temperatures: Vec::new(),
        periodic_tables: Vec::new(),
        tables_2d: Vec::new(),
        time_tables: Vec::new(),
    };
    super::effects::add_terms(
        &mut plan,
        effects.effects,
        machine,
        effects.temperature_range_c,
        &direct,
    )?;
    plan.tables = sort_tables(b.tables, &mut plan.slaves);
    for i in 0..plan.slaves.len() {
        let bound = interp_bound_um(&plan.slaves[i], &plan, machine);
        plan.slaves[i].interp_bound_um = bound;
    }
    Ok(plan)
}

/// The tables built so far while the slaves' terms are collected.
struct Builder<'a> {
    model: &'a ErrorModel,
    machine: &'a Machine,
    tables: Vec<Table>,
    /// Extra error per direction `[+, −]` (µm) of positioning components,
    /// from the effects, added before their inverse tables are built.
    shifts: BTreeMap<Component, [f64; 2]>,
    /// The tool offset of the angle × lever terms, mm (the machine's plus
    /// the effects' missing levers).
    tool_offset_mm: [f64; 3],
}

impl Builder<'_> {
    /// The curves per direction, when the plan tabulates them apart.
    fn directional<'m>(&self, m: &'m ComponentModel) -> Option<&'m Directions> {
        let enabled = self.machine.compensation.direction_tables;
        m.directions.as_ref().filter(|d| d.significant && enabled)
    }

    /// Whether a component's model is one number in both directions.
    fn constant(&self, c: Component, m: &ComponentModel) -> bool {
        m.curve.coeffs.len() == 1 && self.directional(m).is_none() && !self.shifts.contains_key(&c)
    }

    /// The index of the table of `c` (built on first use), or `None` if `c`
    /// has no model or no axis.
    fn table_index(&mut self, c: Component, kind: TableKind) -> Result<Option<usize>> {
        let name = table_name(c, kind);
        if let Some(i) = self.tables.iter().position(|t| t.name == name) {
            return Ok(Some(i));
        }
        let (Some(m), Some(axis)) = (self.model.components.get(&c), c.moving_axis()) else {
            return Ok(None);
        };
        let machine = self.machine;
        let shift = match kind {
            TableKind::Inverse => self.shifts.get(&c).copied(),
            TableKind::Direct => None,
        };
        let curves = match (self.directional(m), shift) {
            (Some(d), s) => Some((d.forward.clone(), d.reverse.clone(), s.unwrap_or([0.0; 2]))),
            (None, Some(s)) => Some((m.curve.clone(), m.curve.clone(), s)),
            (None, None) => None,
        };
        let table = match curves {
            Some((mut fwd, mut rev, [sf, sr])) => {
                fwd.coeffs[0] += sf;
                rev.coeffs[0] += sr;
                let mut f = build_table(c, kind, &fwd, axis, machine)?;
                let r = build_table(c, kind, &rev, axis, machine)?;
                f.interp_bound = f.interp_bound.max(r.interp_bound);
                f.reverse = Some(ReverseValues {
                    values: r.values,
                    slopes: r.slopes,
                    curvatures: r.curvatures,
                });
                f.effect_shift_um = shift;
                f
            }
            None => build_table(c, kind, &m.curve, axis, machine)?,
        };
        self.tables.push(table);
        Ok(Some(self.tables.len() - 1))
    }

    /// The slave drive `name` on `axis`: its own positioning error `own`
    /// (inverse table or constant) and the tool-centre terms of its axis.
    fn slave(&mut self, name: &str, axis: Axis, own: Component) -> Result<Option<Slave>> {
        let mut terms = Vec::new();
        if let Some(m) = self.model.components.get(&own) {
            let source = if self.constant(own, m) {
                // A constant error e: c + e·10⁻³ = q exactly at c = q − e·10⁻³.
                Source::Constant {
                    value: -m.curve.coeffs[0],
                }
            } else {
                match self.table_index(own, TableKind::Inverse)? {
                    Some(table) => Source::Table { table },
                    None => return Ok(None),
                }
            };
            terms.push(Term {
                component: own,
                source,
                gain: 1.0,
                lever: None,
                input: None,
                effect: None,
            });
        }
        for w in wants(axis, self.tool_offset_mm) {
            if w.lever
                .as_ref()
                .is_some_and(|l| l.axis.is_none() && l.offset_mm == 0.0)
            {
                continue;
            }
            let Some(m) = self.model.components.get(&w.component) else {
                continue;
            };
            let source = if self.constant(w.component, m) || w.component.moving_axis().is_none() {
                Source::Constant {
                    value: m.curve.eval(0.0),
                }
            } else {
                match self.table_index(w.component, TableKind::Direct)? {
                    Some(table) => Source::Table { table },
                    None => continue,
                }
            };
            terms.push(Term {
                component: w.component,
                source,
                gain: w.gain,
                lever: w.lever,
                input: None,
                effect: None,
            });
        }
        Ok(Some(Slave {
            name: name.to_string(),
            master: axis,
            terms,
            interp_bound_um: 0.0,
        }))
    }
}

/// The tables sorted by name, with the slaves' references renumbered.
fn sort_tables(tables: Vec<Table>, slaves: &mut [Slave]) -> Vec<Table> {
    let mut order: Vec<usize> = (0..tables.len()).collect();
    order.sort_by(|&a, &b| tables[a].name.cmp(&tables[b].name));
    let mut new_index = vec![0; tables.len()];
    for (new, &old) in order.iter().enumerate() {
        new_index[old] = new;
    }
    for t in slaves.iter_mut().flat_map(|s| s.terms.iter_mut()) {
        if let Source::Table { table } = &mut t.source {
            *table = new_index[*table];
        }
    }
    let mut sorted: Vec<Option<Table>> = tables.into_iter().map(Some).collect();
    order.iter().filter_map(|&i| sorted[i].take()).collect()
}

/// Bound on |offset − first-order model offset| of slave `s` from table
/// interpolation over the strokes, µm.
fn interp_bound_um(s: &Slave, plan: &CompensationPlan, machine: &Machine) -> f64 {
    let mut bound = 0.0;
    for t in &s.terms {
        if let Source::Table { table } = &t.source {
            let lever_max = t.lever.as_ref().map_or(1.0, |l| {
                1e-3 * (l.offset_mm.abs() + l.axis.map_or(0.0, |a| machine.axes.get(a).stroke_mm))
            });
            bound += t.gain.abs() * plan.tables[*table].interp_bound * lever_max;
        } else {
            bound += super::effects::bound_um(plan, t, machine);
        }
    }
    bound
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::machine::CamInterpolation;
    use crate::input::Measurements;
    use crate::model::exact_tool_error_um;
    use proptest::prelude::*;
    use std::path::Path;

    const BUNDLED: &str = include_str!("../../data/paper-machine/measurements.csv");

    fn bundled(machine: &Machine) -> (ErrorModel, CompensationPlan) {
        let m =
            Measurements::from_bytes(BUNDLED.as_bytes(), Path::new("measurements.csv")).unwrap();
        let model = ErrorModel::fit(&m, machine).unwrap();
        let plan = build_plan(&model, machine).unwrap();
        (model, plan)
    }

    /// Actual tool position error (µm) when the drives run the plan's commands
    /// for master positions `q`: the exact model evaluated at what the drives do.
    fn residual_um(
        model: &ErrorModel,
        plan: &CompensationPlan,
        machine: &Machine,
        q: [f64; 3],
    ) -> [f64; 3] {
        let cmd = plan.commands_mm(q);
        let (x1, x2, y, z) = (cmd[0], cmd[1], cmd[2], cmd[3]);
        // Each X drive moves to its command; its own positioning error is a
        // function of its own command. The beam's other errors follow the mean.
        let xm = 0.5 * (x1 + x2);
        let mut e = model.errors_at([xm, y, z]);
        e.set(
            Component::EXX1,
            model.value(Component::EXX1, [x1, y, z]) + (x1 - xm) * 1e3,
        );
        e.set(
            Component::EXX2,
            model.value(Component::EXX2, [x2, y, z]) + (x2 - xm) * 1e3,
        );
        let err = exact_tool_error_um(&e, [xm, y, z], &machine.gantry, machine.tool.offset_mm);
        // Where the tool is, relative to where the masters wanted it.
        [
            err[0] + (xm - q[0]) * 1e3,
            err[1] + (y - q[1]) * 1e3,
            err[2] + (z - q[2]) * 1e3,
        ]
    }

    #[test]
    fn bundled_plan_has_the_expected_structure() {
        let machine = Machine::builtin();
        let (model, plan) = bundled(&machine);
        assert_eq!(model.unmodelled, vec![Component::EZZ]);
        let names: Vec<&str> = plan.tables.iter().map(|t| t.name.as_str()).collect();
        let mut sorted = names.clone();
        sorted.sort();
        assert_eq!(names, sorted);
        assert!(
            names.contains(&"EXX1_INV")
                && names.contains(&"EXX2_INV")
                && names.contains(&"EYY_INV")
        );
        let x = &plan.tables[names.iter().position(|n| *n == "EXX1_INV").unwrap()];
        assert_eq!(x.values.len(), 101);
        assert_eq!(x.spacing_mm, 20.0);
        let slaves: Vec<&str> = plan.slaves.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(slaves, ["X1", "X2", "Y", "Z"]);
        // EZZ unmodelled: the Z drive only carries cross terms.
        assert!(plan
            .slave("Z")
            .unwrap()
            .terms
            .iter()
            .all(|t| t.component != Component::EZZ));
    }

    #[test]
    fn inverse_table_solves_the_drive_equation() {
        let machine = Machine::builtin();
        let (model, plan) = bundled(&machine);
        let t = plan.tables.iter().find(|t| t.name == "EXX1_INV").unwrap();
        for (i, d) in t.values.iter().enumerate() {
            let q = t.start_mm + t.spacing_mm * i as f64;
            let c = q + d * 1e-3;
            let curve = &model.components[&Component::EXX1].curve;
            let actual = c + curve.eval_extended(c) * 1e-3;
            assert!((actual - q).abs() < 1e-12, "node {i}: {actual} vs {q}");
        }
    }

    #[test]
    fn interpolation_bound_holds_between_nodes() {
        // Linear at the built-in spacing; cubic and quintic at 5× the
        // spacing; a non-equidistant grid. (interpolation, spacing factor,
        // explicit x positions, how tight the bound must be)
        let irregular: Vec<f64> = (0..=40)
            .map(|i| 2000.0 * (i as f64 / 40.0).powf(1.3))
            .collect();
        let cases = [
            (CamInterpolation::Linear, 1.0, None, 4.0),
            (CamInterpolation::Cubic, 5.0, None, 1e3),
            (CamInterpolation::Quintic, 5.0, None, f64::INFINITY),
            (CamInterpolation::Linear, 1.0, Some(irregular.clone()), 20.0),
            (CamInterpolation::Cubic, 1.0, Some(irregular), 1e3),
        ];
        for (interp, factor, positions, tightness) in cases {
            let mut machine = Machine::builtin();
            for a in Axis::ALL {
                let cfg = match a {
                    Axis::X => &mut machine.axes.x,
                    Axis::Y => &mut machine.axes.y,
                    Axis::Z => &mut machine.axes.z,
                };
                cfg.cam_interpolation = interp;
                cfg.cam_spacing_mm *= factor;
            }
            machine.axes.x.cam_positions_mm = positions.clone();
            let (model, plan) = bundled(&machine);
            for t in &plan.tables {
                let curve = &model.components[&t.component].curve;
                let mut worst = 0.0f64;
                let mut worst_at = 0.0;
                for k in 0..=20000 {
                    let q = t.end_mm() * k as f64 / 20000.0;
                    let exact = match t.kind {
                        TableKind::Direct => curve.eval(q),
                        TableKind::Inverse => {
                            let mut c = q;
                            for _ in 0..60 {
                                c = q - curve.eval_extended(c) * 1e-3;
                            }
                            (c - q) * 1e3
                        }
                    };
                    let e = (t.interpolate(q) - exact).abs();
                    if e > worst {
                        worst = e;
                        worst_at = q;
                    }
                }
                assert!(
                    worst <= t.interp_bound,
                    "{interp:?} ×{factor} {}: {worst} at {worst_at} > {}",
                    t.name,
                    t.interp_bound
                );
                // The bound is not vacuous (quintic Hermite is exact on the
                // fitted quartics: only rounding is left, bound ≈ 0).
                assert!(
                    t.interp_bound < tightness * worst + 1e-9,
                    "{interp:?} {}: bound {} vs worst {worst}",
                    t.name,
                    t.interp_bound
                );
            }
        }
    }

    #[test]
    fn interpolation_holds_ends_and_is_exact_at_nodes() {
        let t = Table {
            name: "T".into(),
            component: Component::EYX,
            kind: TableKind::Direct,
            master: Axis::X,
            start_mm: 0.0,
            spacing_mm: 10.0,
            positions_mm: None,
            interpolation: CamInterpolation::Linear,
            values: vec![1.0, 3.0, -2.0],
            slopes: vec![],
            curvatures: vec![],
            interp_bound: 0.0,
            reverse: None,
            measured_mm: None,
            effect_shift_um: None,
        };
        assert_eq!(t.interpolate(-5.0), 1.0);
        assert_eq!(t.interpolate(25.0), -2.0);
        assert_eq!(t.interpolate(f64::NAN), 1.0);
        assert_eq!(t.interpolate(10.0), 3.0);
        assert_eq!(t.interpolate(15.0), 0.5);
        assert_eq!(t.interpolate(20.0), -2.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn compensated_tool_centre_error_is_small(
            x in 0.0f64..2000.0, y in 0.0f64..1000.0, z in 0.0f64..30.0,
            tool in proptest::array::uniform3(-200.0f64..200.0),
        ) {
            let mut machine = Machine::builtin();
            machine.tool.offset_mm = tool;
            let (model, plan) = bundled(&machine);
            let q = [x, y, z];
            let before = {
                let e = model.errors_at(q);
                exact_tool_error_um(&e, q, &machine.gantry, tool)
            };
            let after = residual_um(&model, &plan, &machine, q);
            let bound = plan.slaves.iter().map(|s| s.interp_bound_um).fold(0.0, f64::max);
            // What is left: table interpolation, evaluating cross terms at the
            // master instead of the compensated position (≤ 0.25 mm × slope
            // ≤ 0.2 µm/mm ≈ 0.05 µm), and second-order terms (< 0.01 µm).
            for k in 0..3 {
                prop_assert!(after[k].abs() <= bound + 0.06,
                    "axis {k}: after {} (before {}), bound {bound}", after[k], before[k]);
            }
        }
    }
}
