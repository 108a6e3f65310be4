//! Host tests of the runtime on small hand-made plans whose outputs are
//! worked out by hand.

use crate::image::{crc32, encode, image_len, ImageError, PlanBuf};
use crate::plan::{bilinear, direction, periodic_value, time_value};
use crate::plan::{EQUIDISTANT, NO_AXIS, NO_REVERSE};
use crate::*;
extern crate std;
use std::vec::Vec;

const VALUES: [f64; 7] = [
    // table 0 on X: 0, 10, 20, 30 mm
    0.0, -2.0, -6.0, -12.0, //
    // table 1 on Y: 0, 50, 100 mm (forward), and its reverse copy
    1.0, 3.0, 2.0,
];
const VALUES_REV: [f64; 10] = [0.0, -2.0, -6.0, -12.0, 1.0, 3.0, 2.0, 5.0, 5.0, 5.0];

const TABLES: [TableDef; 2] = [
    TableDef {
        master: 0,
        forward: 0,
        reverse: NO_REVERSE,
        interp: Interp::Linear,
    },
    TableDef {
        master: 1,
        forward: 4,
        reverse: NO_REVERSE,
        interp: Interp::Linear,
    },
];
const TABLES_REV: [TableDef; 2] = [
    TableDef {
        master: 0,
        forward: 0,
        reverse: NO_REVERSE,
        interp: Interp::Linear,
    },
    TableDef {
        master: 1,
        forward: 4,
        reverse: 7,
        interp: Interp::Linear,
    },
];
const TERMS: [Term<f64>; 4] = [
    // slave 0 (X): table 0, plus a constant 82.5 µrad times y (gain +1 → b = 1e-3)
    Term {
        source: Source::Table(0),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    Term {
        source: Source::Constant(82.5),
        a: 0.0,
        b: 1e-3,
        axis: 1,
    },
    // slave 1 (Y): −table 1, and table 0 (µrad) times (z + 100)·1e-3
    Term {
        source: Source::Table(1),
        a: -1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    Term {
        source: Source::Table(0),
        a: 0.1,
        b: 1e-3,
        axis: 2,
    },
];
const SLAVES: [SlaveDef; 2] = [
    SlaveDef {
        master: 0,
        first_term: 0,
        terms: 2,
    },
    SlaveDef {
        master: 1,
        first_term: 2,
        terms: 2,
    },
];

fn grids() -> [Grid<f64>; 3] {
    [
        Grid {
            start_mm: 0.0,
            inv_spacing: 0.1,
            len: 4,
            spacing_mm: 10.0,
            positions: EQUIDISTANT,
        },
        Grid {
            start_mm: 0.0,
            inv_spacing: 0.02,
            len: 3,
            spacing_mm: 50.0,
            positions: EQUIDISTANT,
        },
        Grid {
            start_mm: 0.0,
            inv_spacing: 0.0,
            len: 0,
            spacing_mm: 0.0,
            positions: EQUIDISTANT,
        },
    ]
}

fn limits() -> Limits<f64> {
    Limits {
        max_offset_um: 100.0,
        max_step_um: 1000.0,
        hysteresis_mm_min: 10.0,
    }
}

fn def() -> PlanDef<'static, f64> {
    PlanDef {
        grids: grids(),
        values: &VALUES,
        tables: &TABLES,
        terms: &TERMS,
        slaves: &SLAVES,
        limits: limits(),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn offsets_are_the_sum_of_terms() {
    let mut e = Engine::new(PlanView::new(def()).unwrap());
    let o = e.cycle([15.0, 200.0, 20.0], [0.0; 3]);
    // X: table 0 at 15 mm = −4; 82.5 µrad × 200 mm = 16.5 µm → 12.5
    assert!(close(o.offsets_um[0], 12.5), "{:?}", o);
    // Y: −table 1 at 200 mm (held at 2.0, out of range) + (−4)(0.1 + 0.02) = −2.48
    assert!(close(o.offsets_um[1], -2.48), "{:?}", o);
    assert!(o.status.has(Status::OUT_OF_RANGE));
    assert_eq!(o.error, None);
    assert!(close(e.command_mm(0, 15.0), 15.0125));
}

#[test]
fn tables_hold_their_ends_and_hit_nodes_exactly() {
    let v = PlanView::new(def()).unwrap();
    assert_eq!(v.table_value(0, -5.0, false), (0.0, true));
    assert_eq!(v.table_value(0, 0.0, false), (0.0, false));
    assert_eq!(v.table_value(0, 30.0, false), (-12.0, false));
    assert_eq!(v.table_value(0, 31.0, false), (-12.0, true));
    assert_eq!(v.table_value(0, 20.0, false), (-6.0, false));
    assert_eq!(v.table_value(0, 25.0, false), (-9.0, false));
    assert!(v.table_value(0, f64::NAN, false).1);
    assert_eq!(v.table_value(5, 1.0, false), (0.0, true));
}

#[test]
fn clamp_and_slew_limit_every_cycle() {
    let mut d = def();
    d.limits.max_step_um = 0.5;
    d.limits.max_offset_um = 10.0;
    let mut e = Engine::new(PlanView::new(d).unwrap());
    let mut prev = 0.0;
    for k in 0..40 {
        let o = e.cycle([15.0, 200.0, 0.0], [0.0; 3]);
        let x = o.offsets_um[0];
        assert!((x - prev).abs() <= 0.5 + 1e-12);
        assert!(x.abs() <= 10.0);
        if k < 19 {
            assert!(o.status.has(Status::SLEW_LIMITED));
        }
        prev = x;
    }
    // Target 12.5 clamped to 10, reached after 20 steps of 0.5.
    let o = e.cycle([15.0, 200.0, 0.0], [0.0; 3]);
    assert_eq!(o.offsets_um[0], 10.0);
    assert!(o.status.has(Status::CLAMPED));
    assert!(!o.status.has(Status::SLEW_LIMITED));
}

#[test]
fn non_finite_input_holds_and_recovers() {
    let mut e = Engine::new(PlanView::new(def()).unwrap());
    let good = e.cycle([15.0, 200.0, 20.0], [0.0; 3]);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let o = e.cycle([bad, 200.0, 20.0], [0.0; 3]);
        assert_eq!(o.error, Some(RuntimeError::NonFiniteInput));
        assert!(o.status.has(Status::FAULT | Status::FAULT_LATCHED));
        assert_eq!(o.offsets_um, good.offsets_um);
        let o = e.cycle([15.0, 200.0, 20.0], [bad, 0.0, 0.0]);
        assert_eq!(o.error, Some(RuntimeError::NonFiniteInput));
    }
    let o = e.cycle([0.0, 0.0, 0.0], [0.0; 3]);
    assert_eq!(o.error, None);
    assert!(!o.status.has(Status::FAULT));
    assert!(o.status.has(Status::FAULT_LATCHED));
    e.acknowledge();
    let o = e.cycle([0.0, 0.0, 0.0], [0.0; 3]);
    assert!(!o.status.has(Status::FAULT_LATCHED));
    // A lever that overflows: the offset is not finite, the output holds.
    let huge = [Term {
        source: Source::Constant(1e300),
        a: 0.0,
        b: 1e-3,
        axis: 1,
    }];
    let one = [SlaveDef {
        master: 0,
        first_term: 0,
        terms: 1,
    }];
    let mut e = Engine::new(
        PlanView::new(PlanDef {
            terms: &huge,
            slaves: &one,
            ..def()
        })
        .unwrap(),
    );
    let fine = e.cycle([0.0, 1e-300, 0.0], [0.0; 3]);
    let o = e.cycle([0.0, 1e300, 0.0], [0.0; 3]);
    assert_eq!(o.error, Some(RuntimeError::NonFiniteOffset));
    assert_eq!(o.offsets_um, fine.offsets_um);
}

#[test]
fn direction_tables_switch_with_hysteresis() {
    let d = PlanDef {
        values: &VALUES_REV,
        tables: &TABLES_REV,
        ..def()
    };
    let mut e = Engine::new(PlanView::new(d).unwrap());
    let y_offset = |e: &mut Engine<f64, PlanView<'_, f64>>, v: f64| {
        e.cycle([0.0, 50.0, 0.0], [0.0, v, 0.0]).offsets_um[1]
    };
    assert!(close(y_offset(&mut e, 0.0), -3.0)); // forward at rest
    assert!(close(y_offset(&mut e, -5.0), -3.0)); // inside the band: keeps forward
    assert!(close(y_offset(&mut e, -11.0), -5.0)); // reverse table: 5
    assert!(close(y_offset(&mut e, 5.0), -5.0)); // inside the band: keeps reverse
    let o = e.cycle([0.0, 50.0, 0.0], [0.0, 11.0, 0.0]);
    assert!(close(o.offsets_um[1], -3.0));
    assert!(!o.status.has(Status::reverse(1)));
    // Decided at load: a plan without reverse copies never sets a direction bit.
    assert!(e.plan().direction_dependent());
    let mut plain = Engine::new(PlanView::new(def()).unwrap());
    assert!(!plain.plan().direction_dependent());
    let o = plain.cycle([0.0, 50.0, 0.0], [-600.0; 3]);
    assert!(!(0..3).any(|k| o.status.has(Status::reverse(k))));
}

#[test]
fn sentinels_read_as_options() {
    let g = grids()[0];
    assert_eq!(g.explicit_positions(), None);
    assert_eq!(Grid { positions: 7, ..g }.explicit_positions(), Some(7));
    assert_eq!(TABLES_REV[0].reverse_values(), None);
    assert_eq!(TABLES_REV[1].reverse_values(), Some(7));
    assert_eq!(TERMS[0].lever_axis(), None);
    assert_eq!(TERMS[3].lever_axis(), Some(2));
}

#[test]
fn errors_say_what_is_wrong() {
    fn is_error<E: core::error::Error>(e: &E) -> std::string::String {
        use std::string::ToString;
        e.to_string()
    }
    let plan = is_error(&PlanError::Lever);
    assert!(plan.contains("lever"), "{plan}");
    let rt = is_error(&RuntimeError::NonFiniteInput);
    assert!(rt.contains("NaN"), "{rt}");
    let img = is_error(&ImageError::UnsupportedVersion(9));
    assert!(img.contains('9') && img.contains('1'), "{img}");
    let nested = ImageError::Plan(PlanError::Grid);
    assert!(is_error(&nested).contains("grid"));
    assert!(core::error::Error::source(&nested).is_some());
}

#[test]
fn swap_is_bumpless_under_the_slew_limit() {
    static OTHER: [f64; 7] = [50.0, 50.0, 50.0, 50.0, 0.0, 0.0, 0.0];
    let mut d = def();
    d.limits.max_step_um = 0.25;
    let d2 = PlanDef {
        values: &OTHER,
        ..d
    };
    let mut e = Engine::new(PlanView::new(d).unwrap());
    for _ in 0..200 {
        e.cycle([15.0, 0.0, 0.0], [0.0; 3]);
    }
    assert!(close(e.offsets_um()[0], -4.0));
    e.load_standby(PlanView::new(d2).unwrap()).unwrap();
    let o = e.cycle([15.0, 0.0, 0.0], [0.0; 3]);
    assert!(o.status.has(Status::STANDBY) && !o.status.has(Status::SWAPPED));
    e.request_swap();
    let mut prev = e.offsets_um()[0];
    let o = e.cycle([15.0, 0.0, 0.0], [0.0; 3]);
    assert!(o.status.has(Status::SWAPPED));
    assert!((o.offsets_um[0] - prev).abs() <= 0.25 + 1e-12);
    prev = o.offsets_um[0];
    for _ in 0..300 {
        let o = e.cycle([15.0, 0.0, 0.0], [0.0; 3]);
        assert!((o.offsets_um[0] - prev).abs() <= 0.25 + 1e-12);
        prev = o.offsets_um[0];
    }
    assert!(close(prev, 50.0));
    // A plan with other slaves is refused.
    let one = PlanDef {
        slaves: &SLAVES[..1],
        ..d
    };
    assert_eq!(
        e.load_standby(PlanView::new(one).unwrap()),
        Err(RuntimeError::PlanMismatch)
    );
}

#[test]
fn invalid_plans_are_rejected() {
    let bad_table = [Term {
        source: Source::Table(9),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    }];
    let one = [SlaveDef {
        master: 0,
        first_term: 0,
        terms: 1,
    }];
    let check = |d: PlanDef<'_, f64>, e: PlanError| assert_eq!(PlanView::new(d).err(), Some(e));
    check(
        PlanDef {
            terms: &bad_table,
            slaves: &one,
            ..def()
        },
        PlanError::TableIndex,
    );
    check(
        PlanDef {
            slaves: &[],
            ..def()
        },
        PlanError::SlaveCount,
    );
    let past = [SlaveDef {
        master: 0,
        first_term: 3,
        terms: 2,
    }];
    check(
        PlanDef {
            slaves: &past,
            ..def()
        },
        PlanError::TermRange,
    );
    let mut g = def();
    g.grids[0].len = 9;
    check(g, PlanError::Grid);
    let mut l = def();
    l.limits.max_step_um = 0.0;
    check(l, PlanError::Limits);
    let nan = [f64::NAN; 7];
    check(
        PlanDef {
            values: &nan,
            ..def()
        },
        PlanError::NonFinite,
    );
    let axis = [Term {
        source: Source::Constant(1.0),
        a: 1.0,
        b: 1.0,
        axis: 7,
    }];
    check(
        PlanDef {
            terms: &axis,
            slaves: &one,
            ..def()
        },
        PlanError::AxisIndex,
    );
    let lever = [Term {
        source: Source::Constant(1.0),
        a: 1.0,
        b: 1.0,
        axis: NO_AXIS,
    }];
    check(
        PlanDef {
            terms: &lever,
            slaves: &one,
            ..def()
        },
        PlanError::Lever,
    );
}

#[test]
fn crc32_check_value() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

type Buf = PlanBuf<f64, 4, 8, 16>;

fn encoded() -> ([u8; 512], usize) {
    let mut out = [0u8; 512];
    let n = encode(&def(), &mut out).unwrap();
    assert_eq!(n, image_len(2, 2, 4, 7));
    (out, n)
}

#[test]
fn image_round_trip_gives_the_same_outputs() {
    let (img, n) = encoded();
    let mut buf = Buf::new();
    let view = buf.load(&img[..n]).unwrap();
    let mut a = Engine::new(view);
    let mut b = Engine::new(PlanView::new(def()).unwrap());
    for k in 0..50 {
        let q = [k as f64 * 0.7, k as f64 * 4.1, 3.0];
        assert_eq!(a.cycle(q, [0.0; 3]), b.cycle(q, [0.0; 3]));
    }
    // The f32 path reads the same image.
    let mut buf32 = PlanBuf::<f32, 4, 8, 16>::new();
    let mut c = Engine::new(buf32.load(&img[..n]).unwrap());
    let o = c.cycle([15.0, 200.0, 20.0], [0.0; 3]);
    assert!((o.offsets_um[0] - 12.5).abs() < 1e-5);
}

#[test]
fn every_truncation_and_every_bit_flip_is_rejected() {
    let (img, n) = encoded();
    let mut buf = Buf::new();
    for len in 0..n {
        let e = buf.load(&img[..len]).err();
        assert!(
            matches!(e, Some(ImageError::Truncated | ImageError::Length)),
            "len {len}: {e:?}"
        );
    }
    for i in 0..n {
        for bit in 0..8 {
            let mut c = img;
            c[i] ^= 1 << bit;
            assert!(
                buf.load(&c[..n]).is_err(),
                "flip at byte {i} bit {bit} accepted"
            );
        }
    }
    let mut c = img;
    c[0] = b'X';
    assert_eq!(buf.load(&c[..n]).err(), Some(ImageError::BadMagic));
    let mut small = PlanBuf::<f64, 1, 8, 16>::new();
    assert_eq!(small.load(&img[..n]).err(), Some(ImageError::TooLarge));
    let mut tiny = [0u8; 40];
    assert_eq!(encode(&def(), &mut tiny), Err(ImageError::BufferTooSmall));
}

/// f(x) = 2 − 0.3x + 0.02x² − 0.001x³ and its derivatives.
fn cubic(x: f64) -> [f64; 3] {
    [
        2.0 - 0.3 * x + 0.02 * x * x - 0.001 * x * x * x,
        -0.3 + 0.04 * x - 0.003 * x * x,
        0.04 - 0.006 * x,
    ]
}

/// A quintic and its derivatives.
fn quintic(x: f64) -> [f64; 3] {
    let p = [1.0, -0.5, 0.03, 0.002, -1e-4, 2e-6];
    let f = p.iter().rev().fold(0.0, |a, c| a * x + c);
    let d = (1..6).rev().fold(0.0, |a, k| a * x + k as f64 * p[k]);
    let dd = (2..6)
        .rev()
        .fold(0.0, |a, k| a * x + (k * (k - 1)) as f64 * p[k]);
    [f, d, dd]
}

fn hermite_plan(
    positions: Option<&[f64]>,
    interp: Interp,
    f: fn(f64) -> [f64; 3],
) -> (Vec<f64>, [Grid<f64>; 3]) {
    let xs: Vec<f64> = match positions {
        Some(p) => p.to_vec(),
        None => (0..6).map(|i| 4.0 * i as f64).collect(),
    };
    let n = xs.len();
    let mut values = Vec::new();
    for k in 0..interp.arrays() {
        values.extend(xs.iter().map(|&x| f(x)[k]));
    }
    let pos = values.len() as u32;
    if positions.is_some() {
        values.extend_from_slice(&xs);
    }
    let g = Grid {
        start_mm: 0.0,
        inv_spacing: 0.25,
        spacing_mm: 4.0,
        len: n as u32,
        positions: if positions.is_some() {
            pos
        } else {
            EQUIDISTANT
        },
    };
    let none = Grid {
        start_mm: 0.0,
        inv_spacing: 0.0,
        spacing_mm: 0.0,
        len: 0,
        positions: EQUIDISTANT,
    };
    (values, [g, none, none])
}

#[test]
fn hermite_tables_reproduce_polynomials_of_their_degree() {
    let irregular = [0.0, 1.0, 2.5, 7.0, 11.0, 20.0];
    for positions in [None, Some(&irregular[..])] {
        for (interp, f) in [
            (Interp::Cubic, cubic as fn(f64) -> [f64; 3]),
            (Interp::Quintic, quintic),
        ] {
            let (values, grids) = hermite_plan(positions, interp, f);
            let tables = [TableDef {
                master: 0,
                forward: 0,
                reverse: NO_REVERSE,
                interp,
            }];
            let terms = [Term {
                source: Source::Table(0),
                a: 1.0,
                b: 0.0,
                axis: NO_AXIS,
            }];
            let slaves = [SlaveDef {
                master: 0,
                first_term: 0,
                terms: 1,
            }];
            let d = PlanDef {
                grids,
                values: &values,
                tables: &tables,
                terms: &terms,
                slaves: &slaves,
                limits: limits(),
            };
            let v = PlanView::new(d).unwrap();
            let end = positions.map_or(20.0, |p| p[p.len() - 1]);
            for k in 0..=400 {
                let x = end * k as f64 / 400.0;
                let (got, out) = v.table_value(0, x, false);
                assert!(!out);
                assert!(
                    (got - f(x)[0]).abs() < 1e-12,
                    "{interp:?} {positions:?} at {x}: {got} vs {}",
                    f(x)[0]
                );
            }
            // Nodes exactly, ends held.
            if let Some(p) = positions {
                for &x in p {
                    assert_eq!(v.table_value(0, x, false).0, f(x)[0]);
                }
            }
            assert_eq!(v.table_value(0, end + 5.0, false), (f(end)[0], true));
            assert_eq!(v.table_value(0, -1.0, false), (f(0.0)[0], true));
        }
    }
}

#[test]
fn binary_search_finds_the_segment_of_every_position() {
    let xs = [0.0, 0.5, 0.75, 3.0, 3.1, 9.0, 12.0];
    let g = Grid {
        start_mm: 0.0,
        inv_spacing: 0.0,
        spacing_mm: 0.0,
        len: 7,
        positions: 0,
    };
    for k in 0..=1300 {
        let q = k as f64 / 100.0 - 0.5;
        let s = crate::plan::segment(&g, &xs, q);
        if q > 0.0 && q < 12.0 {
            let want = xs.iter().rposition(|&x| x <= q).unwrap();
            assert_eq!(s.i, want, "q = {q}");
            assert!(s.f >= 0.0 && s.f < 1.0);
        } else {
            assert_eq!(s.out, q != 0.0 && q != 12.0);
        }
    }
}

#[test]
fn non_ascending_grids_are_rejected() {
    let (mut values, grids) =
        hermite_plan(Some(&[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]), Interp::Linear, cubic);
    let n = values.len();
    values[n - 2] = values[n - 3]; // two equal positions
    let tables = [TableDef {
        master: 0,
        forward: 0,
        reverse: NO_REVERSE,
        interp: Interp::Linear,
    }];
    let terms = [Term {
        source: Source::Table(0),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    }];
    let slaves = [SlaveDef {
        master: 0,
        first_term: 0,
        terms: 1,
    }];
    let d = PlanDef {
        grids,
        values: &values,
        tables: &tables,
        terms: &terms,
        slaves: &slaves,
        limits: limits(),
    };
    assert_eq!(PlanView::new(d).err(), Some(PlanError::Grid));
}

// ---- format 2: periodic, 2-D and time tables, velocity and temperature inputs ----

/// Values of the format-2 plan below:
/// table 0 on X (0, 100 mm): 0, 10;
/// periodic on X (origin 0, 4 points per 8 mm): 0, 1, 0, −1, closed by 0;
/// 2-D over (X: 0, 100 mm; Y: 0, 50, 100 mm): v(i, j) = 2i + 4j;
/// time table (0, 10, 20 s): 0, 0.5, 1.
const EXT_VALUES: [f64; 16] = [
    0.0, 10.0, //
    0.0, 1.0, 0.0, -1.0, 0.0, //
    0.0, 2.0, 4.0, 6.0, 8.0, 10.0, //
    0.0, 0.5, 1.0,
];
const EXT_TABLES: [TableDef; 1] = [TableDef {
    master: 0,
    forward: 0,
    reverse: NO_REVERSE,
    interp: Interp::Linear,
}];
const EXT_TERMS: [Term<f64>; 7] = [
    Term {
        source: Source::Table(0),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    Term {
        source: Source::Periodic(0),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    Term {
        source: Source::Table2d(0),
        a: 1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    Term {
        source: Source::TimeTable(0),
        a: 2.0,
        b: 0.0,
        axis: NO_AXIS,
    },
    // 5 µm per m/min of X: 5 · 10⁻³ · v_x.
    Term {
        source: Source::Constant(5.0),
        a: 1e-3,
        b: 0.0,
        axis: NO_AXIS,
    },
    // 0.5 µm/m/K · x · 10⁻³ · (T − 20).
    Term {
        source: Source::Constant(0.5),
        a: 0.0,
        b: 1e-3,
        axis: 0,
    },
    // −3 µm · d(v_x): a servo lag's direction-signed part.
    Term {
        source: Source::Constant(3.0),
        a: -1.0,
        b: 0.0,
        axis: NO_AXIS,
    },
];
const EXT_INPUTS: [Option<Input<f64>>; 7] = [
    None,
    None,
    None,
    None,
    Some(Input::Velocity(0)),
    Some(Input::Temperature {
        sensor: 0,
        reference_c: 20.0,
    }),
    Some(Input::Direction(0)),
];
const EXT_SLAVES: [SlaveDef; 1] = [SlaveDef {
    master: 0,
    first_term: 0,
    terms: 7,
}];

fn eq_grid(start: f64, spacing: f64, len: u32) -> Grid<f64> {
    Grid {
        start_mm: start,
        inv_spacing: 1.0 / spacing,
        spacing_mm: spacing,
        len,
        positions: EQUIDISTANT,
    }
}

const EXT_PERIODIC: [PeriodicDef<f64>; 1] = [PeriodicDef {
    master: 0,
    interp: Interp::Linear,
    origin_mm: 0.0,
    inv_h: 0.5,
    h_mm: 2.0,
    len: 4,
    values: 2,
}];
const EXT_TEMPS: [TemperatureDef<f64>; 1] = [TemperatureDef {
    min_c: 0.0,
    max_c: 60.0,
    initial_c: 20.0,
}];

fn ext_2d() -> [Table2dDef<f64>; 1] {
    [Table2dDef {
        masters: [0, 1],
        grids: [eq_grid(0.0, 100.0, 2), eq_grid(0.0, 50.0, 3)],
        values: 7,
    }]
}

fn ext_time() -> [TimeTableDef<f64>; 1] {
    [TimeTableDef {
        grid: eq_grid(0.0, 10.0, 3),
        values: 13,
    }]
}

fn ext_def() -> PlanDef<'static, f64> {
    PlanDef {
        grids: [
            eq_grid(0.0, 100.0, 2),
            Grid {
                len: 0,
                ..eq_grid(0.0, 1.0, 0)
            },
            Grid {
                len: 0,
                ..eq_grid(0.0, 1.0, 0)
            },
        ],
        values: &EXT_VALUES,
        tables: &EXT_TABLES,
        terms: &EXT_TERMS,
        slaves: &EXT_SLAVES,
        limits: Limits {
            max_offset_um: 1000.0,
            max_step_um: 1000.0,
            hysteresis_mm_min: 10.0,
        },
    }
}

fn with_ext<R>(f: impl FnOnce(PlanDef<'static, f64>, PlanExt<'_, f64>) -> R) -> R {
    let t2 = ext_2d();
    let tt = ext_time();
    f(
        ext_def(),
        PlanExt {
            periodic: &EXT_PERIODIC,
            tables_2d: &t2,
            time_tables: &tt,
            temperatures: &EXT_TEMPS,
            inputs: &EXT_INPUTS,
        },
    )
}

/// The hand-worked state: x = 30, y = 75 mm, v_x = 2000 mm/min, T = 30 °C,
/// t_on = 15 s.
fn state(temp: f64, t_on: f64) -> Inputs<f64> {
    Inputs::new([30.0, 75.0, 0.0], [2000.0, 0.0, 0.0])
        .with_temperatures([temp, f64::NAN, f64::NAN, f64::NAN])
        .with_time_on(t_on)
}

#[test]
fn format_2_terms_are_the_hand_worked_sum() {
    with_ext(|def, ext| {
        let mut e = Engine::new(PlanView::with_ext(def, ext).unwrap());
        let o = e.cycle_with(&state(30.0, 15.0));
        // table 3; periodic at 30 mm: phase 15 segments = point 3 → −1;
        // 2-D 2·0.3 + 4·1.5 = 6.6; time 2 · 0.75 = 1.5; velocity 5·2 = 10;
        // temperature 0.5 · 0.03 · 10 = 0.15; direction −3 · (+1).
        assert!(close(o.offsets_um[0], 17.25), "{:?}", o);
        assert_eq!(o.status.0 & Status::INPUT_HELD, 0);
        assert_eq!(o.error, None);
    });
}

#[test]
fn invalid_temperatures_and_times_hold_the_last_valid_one() {
    with_ext(|def, ext| {
        let mut e = Engine::new(PlanView::with_ext(def, ext).unwrap());
        // No reading yet: the initial 20 °C (term 0) and the time 0 (term 0).
        let o = e.cycle_with(&state(f64::NAN, f64::NAN));
        assert!(close(o.offsets_um[0], 17.25 - 0.15 - 1.5), "{o:?}");
        assert!(o.status.has(Status::INPUT_HELD));
        assert_eq!(o.error, None, "a held input is not a fault");
        let o = e.cycle_with(&state(30.0, 15.0));
        assert!(close(o.offsets_um[0], 17.25));
        assert!(!o.status.has(Status::INPUT_HELD));
        for (temp, t_on) in [
            (f64::NAN, 15.0),
            (60.5, 15.0),
            (-0.5, 15.0),
            (f64::INFINITY, 15.0),
            (30.0, -1.0),
            (30.0, f64::NAN),
            (30.0, f64::INFINITY),
        ] {
            let o = e.cycle_with(&state(temp, t_on));
            assert!(close(o.offsets_um[0], 17.25), "{temp} {t_on}: {o:?}");
            assert!(o.status.has(Status::INPUT_HELD), "{temp} {t_on}");
        }
        // Edges of the range are valid readings.
        let o = e.cycle_with(&state(60.0, 15.0));
        assert!(close(o.offsets_um[0], 17.25 + 0.5 * 0.03 * 30.0));
        assert!(!o.status.has(Status::INPUT_HELD));
        // cycle() has no readings: the plan holds them (and says so).
        let o = e.cycle([30.0, 75.0, 0.0], [2000.0, 0.0, 0.0]);
        assert!(close(o.offsets_um[0], 17.25 + 0.5 * 0.03 * 30.0));
        assert!(o.status.has(Status::INPUT_HELD));
        // A NaN velocity is a fault, as a NaN position.
        let o = e.cycle_with(&Inputs::new([30.0, 75.0, 0.0], [f64::NAN, 0.0, 0.0]));
        assert_eq!(o.error, Some(RuntimeError::NonFiniteInput));
    });
}

#[test]
fn direction_inputs_are_zero_at_rest_and_inside_the_band() {
    with_ext(|def, ext| {
        let mut e = Engine::new(PlanView::with_ext(def, ext).unwrap());
        let at = |v: f64| {
            Inputs::new([30.0, 75.0, 0.0], [v, 0.0, 0.0])
                .with_temperatures([30.0, f64::NAN, f64::NAN, f64::NAN])
                .with_time_on(15.0)
        };
        // At rest the sum above without its velocity (10) and direction (−3)
        // terms: 17.25 − 10 + 3.
        let base = 10.25;
        for (v, want) in [
            (0.0, base),
            (10.0, base + 0.05),
            (-10.0, base - 0.05),
            (10.5, base + 0.0525 - 3.0),
            (-10.5, base - 0.0525 + 3.0),
            (-2000.0, base - 10.0 + 3.0),
            (0.0, base),
        ] {
            let o = e.cycle_with(&at(v));
            assert!(close(o.offsets_um[0], want), "v = {v}: {o:?} vs {want}");
        }
    });
    assert_eq!(direction(10.0 + 1e-9, 10.0), 1.0);
    assert_eq!(direction(-10.0 - 1e-9, 10.0), -1.0);
    assert_eq!(direction(-0.0, 0.0), 0.0);
    assert_eq!(direction(1e-300, 0.0), 1.0);
}

#[test]
fn a_format_1_plan_ignores_missing_readings() {
    let mut e = Engine::new(PlanView::new(def()).unwrap());
    let o = e.cycle_with(&Inputs::new([15.0, 200.0, 20.0], [0.0; 3]));
    assert!(close(o.offsets_um[0], 12.5));
    assert!(!o.status.has(Status::INPUT_HELD));
}

#[test]
fn periodic_tables_wrap_in_both_directions() {
    let p = EXT_PERIODIC[0];
    let vals = &EXT_VALUES[2..7];
    // Linear over 0, 1, 0, −1 per 2 mm, period 8 mm.
    let exact = |q: f64| {
        let u = (q / 2.0).rem_euclid(4.0);
        let (i, f) = (u.floor() as usize, u - u.floor());
        vals[i] + f * (vals[i + 1] - vals[i])
    };
    for k in -400..=400 {
        let q = k as f64 * 0.37;
        let (v, out) = periodic_value(&p, vals, q);
        assert!(!out);
        assert!((v - exact(q)).abs() < 1e-12, "at {q}: {v} vs {}", exact(q));
    }
    // On the points, also below the origin.
    for (q, want) in [
        (-2.0, -1.0),
        (-4.0, 0.0),
        (-6.0, 1.0),
        (-8.0, 0.0),
        (6.0, -1.0),
    ] {
        assert_eq!(periodic_value(&p, vals, q).0, want, "at {q}");
    }
    assert_eq!(periodic_value(&p, vals, f64::NAN), (0.0, true));
    assert_eq!(periodic_value(&p, vals, 1e30), (0.0, true));
    // f32: the same within the argument rounding (3ε·|w| segments · h · slope).
    let p32 = PeriodicDef {
        master: 0,
        interp: Interp::Linear,
        origin_mm: 0.0f32,
        inv_h: 0.5,
        h_mm: 2.0,
        len: 4,
        values: 2,
    };
    let v32: std::vec::Vec<f32> = vals.iter().map(|&v| v as f32).collect();
    for k in 0..2000 {
        let q = k as f64 * 1.53;
        let w = q / 2.0;
        let bound = 3.0 * f32::EPSILON as f64 * w * 0.5 + 1e-6;
        let got = periodic_value(&p32, &v32, q as f32).0 as f64;
        assert!((got - exact(q)).abs() <= bound, "at {q}: {got}");
    }
}

#[test]
fn two_d_tables_are_bilinear_and_held_at_their_edges() {
    let t = ext_2d()[0];
    let vals = &EXT_VALUES[7..13];
    // v = 2·x/100 + 4·y/50 inside, clamped to the grid outside.
    let exact =
        |x: f64, y: f64| 2.0 * x.clamp(0.0, 100.0) / 100.0 + 4.0 * y.clamp(0.0, 100.0) / 50.0;
    for i in -3..14 {
        for j in -3..14 {
            let (x, y) = (i as f64 * 9.5, j as f64 * 9.5);
            let (v, out) = bilinear(&t, vals, x, y);
            assert!((v - exact(x, y)).abs() < 1e-12, "at {x}, {y}");
            assert_eq!(
                out,
                !(0.0..=100.0).contains(&x) || !(0.0..=100.0).contains(&y)
            );
        }
    }
}

#[test]
fn time_tables_hold_before_and_after() {
    let t = ext_time()[0];
    let vals = &EXT_VALUES[13..16];
    for (s, want) in [
        (-5.0, 0.0),
        (0.0, 0.0),
        (5.0, 0.25),
        (15.0, 0.75),
        (20.0, 1.0),
        (1e9, 1.0),
    ] {
        assert!(close(time_value(&t, vals, s), want), "at {s}");
    }
}

#[test]
fn invalid_format_2_parts_are_rejected() {
    let t2 = ext_2d();
    let tt = ext_time();
    let ok = PlanExt {
        periodic: &EXT_PERIODIC,
        tables_2d: &t2,
        time_tables: &tt,
        temperatures: &EXT_TEMPS,
        inputs: &EXT_INPUTS,
    };
    assert!(PlanView::with_ext(ext_def(), ok).is_ok());
    let reject = |ext: PlanExt<'_, f64>, want: PlanError| {
        assert_eq!(PlanView::with_ext(ext_def(), ext).err(), Some(want));
    };
    // Without the ext parts the terms name tables that do not exist.
    assert_eq!(PlanView::new(ext_def()).err(), Some(PlanError::TableIndex));
    let open = [PeriodicDef {
        values: 3,
        ..EXT_PERIODIC[0]
    }];
    reject(
        PlanExt {
            periodic: &open,
            ..ok
        },
        PlanError::Periodic,
    );
    let quintic = [PeriodicDef {
        interp: Interp::Quintic,
        ..EXT_PERIODIC[0]
    }];
    reject(
        PlanExt {
            periodic: &quintic,
            ..ok
        },
        PlanError::Periodic,
    );
    let flat = [PeriodicDef {
        inv_h: 0.0,
        ..EXT_PERIODIC[0]
    }];
    reject(
        PlanExt {
            periodic: &flat,
            ..ok
        },
        PlanError::Periodic,
    );
    let same_axes = [Table2dDef {
        masters: [1, 1],
        ..t2[0]
    }];
    reject(
        PlanExt {
            tables_2d: &same_axes,
            ..ok
        },
        PlanError::Table2d,
    );
    let long = [Table2dDef {
        values: 12,
        ..t2[0]
    }];
    reject(
        PlanExt {
            tables_2d: &long,
            ..ok
        },
        PlanError::Table2d,
    );
    let long_time = [TimeTableDef {
        values: 14,
        ..tt[0]
    }];
    reject(
        PlanExt {
            time_tables: &long_time,
            ..ok
        },
        PlanError::TimeTable,
    );
    let outside = [TemperatureDef {
        initial_c: 70.0,
        ..EXT_TEMPS[0]
    }];
    reject(
        PlanExt {
            temperatures: &outside,
            ..ok
        },
        PlanError::Temperature,
    );
    reject(
        PlanExt {
            temperatures: &[],
            ..ok
        },
        PlanError::Input,
    );
    reject(
        PlanExt {
            inputs: &EXT_INPUTS[..5],
            ..ok
        },
        PlanError::Input,
    );
    let mut bad_axis = EXT_INPUTS;
    bad_axis[4] = Some(Input::Velocity(3));
    reject(
        PlanExt {
            inputs: &bad_axis,
            ..ok
        },
        PlanError::Input,
    );
    let mut bad_dir = EXT_INPUTS;
    bad_dir[6] = Some(Input::Direction(3));
    reject(
        PlanExt {
            inputs: &bad_dir,
            ..ok
        },
        PlanError::Input,
    );
    let mut nan_ref = EXT_INPUTS;
    nan_ref[5] = Some(Input::Temperature {
        sensor: 0,
        reference_c: f64::NAN,
    });
    reject(
        PlanExt {
            inputs: &nan_ref,
            ..ok
        },
        PlanError::Input,
    );
}

type ExtBuf = PlanBuf<f64, 4, 8, 32>;

#[test]
fn format_2_image_round_trips_and_rejects_every_corruption() {
    with_ext(|def, ext| {
        let mut img = [0u8; 1024];
        let n = crate::image::encode_ext(&def, &ext, &mut img).unwrap();
        assert_eq!(n, crate::image::image_len_ext(&def, &ext));
        assert_eq!(&img[4..6], &2u16.to_le_bytes());
        let mut buf = ExtBuf::new();
        let mut a = Engine::new(buf.load(&img[..n]).unwrap());
        let mut b = Engine::new(PlanView::with_ext(def, ext).unwrap());
        for k in 0..60 {
            let x = Inputs::new(
                [k as f64 * 2.1 - 10.0, k as f64 * 2.3, 0.0],
                [k as f64 * 97.0, 0.0, 0.0],
            )
            .with_temperatures([15.0 + k as f64 * 0.4, 0.0, 0.0, 0.0])
            .with_time_on(k as f64);
            assert_eq!(a.cycle_with(&x), b.cycle_with(&x), "cycle {k}");
        }
        let mut buf32 = PlanBuf::<f32, 4, 8, 32>::new();
        let mut c = Engine::new(buf32.load(&img[..n]).unwrap());
        let o = c.cycle_with(
            &Inputs::new([30.0, 75.0, 0.0], [2000.0, 0.0, 0.0])
                .with_temperatures([30.0, 0.0, 0.0, 0.0])
                .with_time_on(15.0),
        );
        assert!((o.offsets_um[0] - 17.25).abs() < 1e-5, "{o:?}");
        let mut buf = ExtBuf::new();
        for len in 0..n {
            assert!(buf.load(&img[..len]).is_err(), "truncated to {len}");
        }
        for i in 0..n {
            for bit in 0..8 {
                let mut c = img;
                c[i] ^= 1 << bit;
                assert!(
                    buf.load(&c[..n]).is_err(),
                    "flip at byte {i} bit {bit} accepted"
                );
            }
        }
    });
}

/// The format-1 layout, written as the first runtime wrote it (32-byte
/// terms, no format-2 counts).
fn encode_v1(def: &PlanDef<'_, f64>) -> Vec<u8> {
    let mut w = Vec::new();
    w.extend_from_slice(b"GCPL");
    w.extend_from_slice(&1u16.to_le_bytes());
    for n in [def.slaves.len(), def.tables.len(), def.terms.len()] {
        w.extend_from_slice(&(n as u16).to_le_bytes());
    }
    w.extend_from_slice(&(def.values.len() as u32).to_le_bytes());
    let len = 140
        + 12 * def.tables.len()
        + 8 * def.slaves.len()
        + 32 * def.terms.len()
        + 8 * def.values.len()
        + 4;
    w.extend_from_slice(&(len as u32).to_le_bytes());
    let l = def.limits;
    for v in [l.max_offset_um, l.max_step_um, l.hysteresis_mm_min] {
        w.extend_from_slice(&v.to_le_bytes());
    }
    for g in &def.grids {
        for v in [g.start_mm, g.inv_spacing, g.spacing_mm] {
            w.extend_from_slice(&v.to_le_bytes());
        }
        w.extend_from_slice(&g.len.to_le_bytes());
        w.extend_from_slice(&g.positions.to_le_bytes());
    }
    for t in def.tables {
        w.extend_from_slice(&[t.master, t.interp as u8, 0, 0]);
        w.extend_from_slice(&t.forward.to_le_bytes());
        w.extend_from_slice(&t.reverse.to_le_bytes());
    }
    for s in def.slaves {
        w.extend_from_slice(&[s.master, 0]);
        w.extend_from_slice(&s.first_term.to_le_bytes());
        w.extend_from_slice(&s.terms.to_le_bytes());
        w.extend_from_slice(&[0, 0]);
    }
    for t in def.terms {
        let (kind, table, value) = match t.source {
            Source::Table(i) => (0u8, i, 0.0),
            Source::Constant(v) => (1u8, 0, v),
            _ => panic!("not in format 1"),
        };
        w.extend_from_slice(&[kind, t.axis]);
        w.extend_from_slice(&table.to_le_bytes());
        w.extend_from_slice(&[0; 4]);
        for v in [value, t.a, t.b] {
            w.extend_from_slice(&v.to_le_bytes());
        }
    }
    for v in def.values {
        w.extend_from_slice(&v.to_le_bytes());
    }
    let crc = crc32(&w);
    w.extend_from_slice(&crc.to_le_bytes());
    assert_eq!(w.len(), len);
    w
}

#[test]
fn format_1_images_stay_readable() {
    let img = encode_v1(&def());
    let mut buf = Buf::new();
    let mut a = Engine::new(buf.load(&img).unwrap());
    let mut b = Engine::new(PlanView::new(def()).unwrap());
    for k in 0..50 {
        let q = [k as f64 * 0.7, k as f64 * 4.1, 3.0];
        assert_eq!(a.cycle(q, [0.0; 3]), b.cycle(q, [0.0; 3]));
    }
    // A format-1 term may not name a format-2 source.
    let mut bad = img.clone();
    let term0 = 140 + 12 * 2 + 8 * 2;
    bad[term0] = 2;
    let n = bad.len();
    let crc = crc32(&bad[..n - 4]);
    bad[n - 4..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(buf.load(&bad).err(), Some(ImageError::TermKind));
    let mut v3 = img;
    v3[4] = 3;
    assert_eq!(buf.load(&v3).err(), Some(ImageError::UnsupportedVersion(3)));
}
