//! The binary plan image: how a plan reaches a card at run time (over a
//! field bus, from flash). Little-endian, numbers as f64, CRC-32 (IEEE) at
//! the end. Every length and index is checked before it is used; a
//! truncated, corrupted or oversized image is rejected with a specific error.
//! This runtime writes format 2 and reads formats 1 and 2.
//!
//! ```text
//! off  size  field
//!   0     4  magic "GCPL"
//!   4     2  format version (2; 1 for an image without the format-2 parts)
//!   6     2  slaves        8  2  tables      10  2  terms
//!  12     4  values       16  4  total length in bytes, CRC included
//!  20    24  limits: max_offset_um, max_step_um, hysteresis_mm_min (f64)
//!  44    96  3 grids: start_mm f64, inv_spacing f64, spacing_mm f64,
//!            len u32, positions u32 (`EQUIDISTANT`, u32::MAX: none)
//! format 2 only:
//! 140     8  periodic u16, tables_2d u16, time_tables u16, temperatures u16
//! then
//!            tables × 12: master u8, interp u8, 2 × 0, forward u32, reverse u32
//! format 2 only:
//!            periodic × 40: master u8, interp u8, 2 × 0, len u32, values u32, 0 u32,
//!                           origin_mm f64, inv_h f64, h_mm f64
//!            tables_2d × 72: masters 2 × u8, 2 × 0, values u32,
//!                            2 × (start_mm f64, inv_spacing f64, spacing_mm f64, len u32, 0 u32)
//!            time_tables × 32: len u32, values u32, start_s f64, inv_spacing f64, spacing_s f64
//!            temperatures × 24: min_c f64, max_c f64, initial_c f64
//! then
//!            slaves × 8:  master u8, 0, first_term u16, terms u16, 0 u16
//!            terms × 32 (format 1): kind u8 (0 table, 1 constant), axis u8, table u16,
//!                         0 u32, value f64, a f64, b f64
//!            terms × 48 (format 2): kind u8 (0 table, 1 constant, 2 periodic, 3 2-D,
//!                         4 time table), axis u8, table u16, input u8 (0 none,
//!                         1 velocity, 2 temperature, 3 direction), input index u8 (axis or
//!                         sensor), 0 u16, value f64, a f64, b f64, reference_c f64,
//!                         0 u64
//!            values × 8:  f64
//! len−4   4  CRC-32 of bytes [0, len − 4)
//! ```

use crate::plan::{
    Grid, Input, Interp, Limits, PeriodicDef, PlanDef, PlanError, PlanExt, PlanView, SlaveDef,
    Source, Table2dDef, TableDef, TemperatureDef, Term, TimeTableDef, AXES, EQUIDISTANT,
    MAX_PERIODIC, MAX_SLAVES, MAX_TABLES_2D, MAX_TEMPERATURES, MAX_TIME_TABLES,
};
use crate::Real;

/// Most tables of a plan that an axis card loads from an image: the size of
/// the C API's buffers (`GC_MAX_TABLES` in `include/gantrycomp.h`).
/// `gantrycomp generate` refuses a plan over any of these limits, and
/// `gantrycomp eval --path f32` loads images into buffers of these sizes.
pub const CARD_MAX_TABLES: usize = 32;
/// Most terms of a plan an axis card loads (`GC_MAX_TERMS`).
pub const CARD_MAX_TERMS: usize = 64;
/// Most table values (values, slopes, curvatures, reverse arrays and grid
/// positions together) of a plan an axis card loads (`GC_MAX_VALUES`):
/// 16 KiB of f32 per buffer, two buffers for the plan swap.
pub const CARD_MAX_VALUES: usize = 4096;
/// The plan storage of an axis card: [`PlanBuf`] at the card limits.
pub type CardPlanBuf<T> = PlanBuf<T, CARD_MAX_TABLES, CARD_MAX_TERMS, CARD_MAX_VALUES>;

/// The magic at the start of every image.
pub const MAGIC: [u8; 4] = *b"GCPL";
/// The format version this runtime writes (it reads it and [`VERSION_1`]).
pub const VERSION: u16 = 2;
/// The first format: position tables and constants only.
pub const VERSION_1: u16 = 1;
const HEADER: usize = 140;
const HEADER_EXT: usize = 8;
const TABLE: usize = 12;
const PERIODIC: usize = 40;
const TABLE_2D: usize = 72;
const TIME_TABLE: usize = 32;
const TEMPERATURE: usize = 24;
const SLAVE: usize = 8;
const TERM_V1: usize = 32;
const TERM: usize = 48;

/// Why an image is rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ImageError {
    /// Shorter than its header or than its declared length.
    Truncated,
    /// Does not start with [`MAGIC`].
    BadMagic,
    /// A format version this runtime does not read.
    UnsupportedVersion(u16),
    /// Declared length disagrees with the counts or the byte count.
    Length,
    /// More slaves, tables, terms or values than the buffer holds.
    TooLarge,
    /// The CRC does not match: the image is corrupted.
    Crc,
    /// An unknown term kind, input kind or interpolation.
    TermKind,
    /// The output buffer of [`encode`] is too small.
    BufferTooSmall,
    /// The content is not a valid plan.
    Plan(PlanError),
}

impl core::fmt::Display for ImageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ImageError::Truncated => {
                f.write_str("the image is shorter than its header or its declared length")
            }
            ImageError::BadMagic => f.write_str("not a plan image (no \"GCPL\" at the start)"),
            ImageError::UnsupportedVersion(v) => {
                write!(
                    f,
                    "image format version {v}, this runtime reads versions {VERSION_1} and {VERSION}"
                )
            }
            ImageError::Length => {
                f.write_str("the declared length disagrees with the counts or the byte count")
            }
            ImageError::TooLarge => {
                f.write_str("more slaves, tables, terms or values than the buffer holds")
            }
            ImageError::Crc => f.write_str("CRC mismatch: the image is corrupted"),
            ImageError::TermKind => {
                f.write_str("an unknown term kind, input kind or interpolation")
            }
            ImageError::BufferTooSmall => {
                f.write_str("the output buffer is too small for the image")
            }
            ImageError::Plan(e) => write!(f, "not a valid plan: {e}"),
        }
    }
}

impl core::error::Error for ImageError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            ImageError::Plan(e) => Some(e),
            _ => None,
        }
    }
}

// Evaluated at compile time: an out-of-range index would be a build error,
// not a run-time panic, and `i < 256` bounds it anyway.
#[allow(clippy::indexing_slicing)]
const fn crc_table() -> [u32; 256] {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
}
static CRC_TABLE: [u32; 256] = crc_table();

/// CRC-32 (IEEE 802.3, reflected, as zlib and Ethernet).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        let idx = ((c ^ b as u32) & 0xff) as usize;
        c = CRC_TABLE.get(idx).copied().unwrap_or(0) ^ (c >> 8);
    }
    !c
}

/// Size in bytes of the (format-2) image of a plan with these counts and
/// no format-2 parts.
pub fn image_len(slaves: usize, tables: usize, terms: usize, values: usize) -> usize {
    HEADER + HEADER_EXT + tables * TABLE + slaves * SLAVE + terms * TERM + values * 8 + 4
}

/// Size in bytes of the image of `def` with its format-2 parts `ext`.
pub fn image_len_ext<T>(def: &PlanDef<'_, T>, ext: &PlanExt<'_, T>) -> usize {
    image_len(
        def.slaves.len(),
        def.tables.len(),
        def.terms.len(),
        def.values.len(),
    ) + ext.periodic.len() * PERIODIC
        + ext.tables_2d.len() * TABLE_2D
        + ext.time_tables.len() * TIME_TABLE
        + ext.temperatures.len() * TEMPERATURE
}

/// Size in bytes of a format-1 image with these counts.
fn image_len_v1(slaves: usize, tables: usize, terms: usize, values: usize) -> usize {
    HEADER + tables * TABLE + slaves * SLAVE + terms * TERM_V1 + values * 8 + 4
}

struct Reader<'b> {
    bytes: &'b [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], ImageError> {
        let s = self
            .bytes
            .get(self.pos..self.pos + N)
            .ok_or(ImageError::Truncated)?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, ImageError> {
        Ok(self.take::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, ImageError> {
        Ok(u16::from_le_bytes(self.take()?))
    }
    fn u32(&mut self) -> Result<u32, ImageError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn f64(&mut self) -> Result<f64, ImageError> {
        Ok(f64::from_le_bytes(self.take()?))
    }
}

struct Writer<'b> {
    out: &'b mut [u8],
    pos: usize,
}

impl Writer<'_> {
    fn put(&mut self, b: &[u8]) -> Result<(), ImageError> {
        let d = self
            .out
            .get_mut(self.pos..self.pos + b.len())
            .ok_or(ImageError::BufferTooSmall)?;
        d.copy_from_slice(b);
        self.pos += b.len();
        Ok(())
    }
}

/// Write the (format-2) image of the format-1 plan `def` into `out`;
/// returns the number of bytes used.
pub fn encode(def: &PlanDef<'_, f64>, out: &mut [u8]) -> Result<usize, ImageError> {
    encode_ext(def, &PlanExt::none(), out)
}

impl Writer<'_> {
    fn f64s(&mut self, vs: &[f64]) -> Result<(), ImageError> {
        for v in vs {
            self.put(&v.to_le_bytes())?;
        }
        Ok(())
    }
    fn grid(&mut self, g: &Grid<f64>) -> Result<(), ImageError> {
        self.f64s(&[g.start_mm, g.inv_spacing, g.spacing_mm])?;
        self.put(&g.len.to_le_bytes())
    }
}

/// Write the format-2 image of `def` with its format-2 parts `ext` into
/// `out`; returns the number of bytes used.
pub fn encode_ext(
    def: &PlanDef<'_, f64>,
    ext: &PlanExt<'_, f64>,
    out: &mut [u8],
) -> Result<usize, ImageError> {
    let len = image_len_ext(def, ext);
    let count16 = |n: usize| u16::try_from(n).map_err(|_| ImageError::TooLarge);
    if !ext.inputs.is_empty() && ext.inputs.len() != def.terms.len() {
        return Err(ImageError::Plan(PlanError::Input));
    }
    let mut w = Writer { out, pos: 0 };
    w.put(&MAGIC)?;
    w.put(&VERSION.to_le_bytes())?;
    w.put(&count16(def.slaves.len())?.to_le_bytes())?;
    w.put(&count16(def.tables.len())?.to_le_bytes())?;
    w.put(&count16(def.terms.len())?.to_le_bytes())?;
    let count32 = |n: usize| u32::try_from(n).map_err(|_| ImageError::TooLarge);
    w.put(&count32(def.values.len())?.to_le_bytes())?;
    w.put(&count32(len)?.to_le_bytes())?;
    let l = def.limits;
    w.f64s(&[l.max_offset_um, l.max_step_um, l.hysteresis_mm_min])?;
    for g in &def.grids {
        w.grid(g)?;
        w.put(&g.positions.to_le_bytes())?;
    }
    for n in [
        ext.periodic.len(),
        ext.tables_2d.len(),
        ext.time_tables.len(),
        ext.temperatures.len(),
    ] {
        w.put(&count16(n)?.to_le_bytes())?;
    }
    for t in def.tables {
        w.put(&[t.master, t.interp as u8, 0, 0])?;
        w.put(&t.forward.to_le_bytes())?;
        w.put(&t.reverse.to_le_bytes())?;
    }
    for p in ext.periodic {
        w.put(&[p.master, p.interp as u8, 0, 0])?;
        w.put(&p.len.to_le_bytes())?;
        w.put(&p.values.to_le_bytes())?;
        w.put(&[0; 4])?;
        w.f64s(&[p.origin_mm, p.inv_h, p.h_mm])?;
    }
    for t in ext.tables_2d {
        w.put(&[t.masters[0], t.masters[1], 0, 0])?;
        w.put(&t.values.to_le_bytes())?;
        for g in &t.grids {
            w.grid(g)?;
            w.put(&[0; 4])?;
        }
    }
    for t in ext.time_tables {
        w.put(&t.grid.len.to_le_bytes())?;
        w.put(&t.values.to_le_bytes())?;
        w.f64s(&[t.grid.start_mm, t.grid.inv_spacing, t.grid.spacing_mm])?;
    }
    for t in ext.temperatures {
        w.f64s(&[t.min_c, t.max_c, t.initial_c])?;
    }
    for s in def.slaves {
        w.put(&[s.master, 0])?;
        w.put(&s.first_term.to_le_bytes())?;
        w.put(&s.terms.to_le_bytes())?;
        w.put(&[0, 0])?;
    }
    for (k, t) in def.terms.iter().enumerate() {
        let (kind, table, value) = match t.source {
            Source::Table(i) => (0u8, i, 0.0),
            Source::Constant(v) => (1u8, 0, v),
            Source::Periodic(i) => (2u8, i, 0.0),
            Source::Table2d(i) => (3u8, i, 0.0),
            Source::TimeTable(i) => (4u8, i, 0.0),
        };
        let (input, index, reference) = match ext.inputs.get(k).copied().flatten() {
            None => (0u8, 0u8, 0.0),
            Some(Input::Velocity(a)) => (1, a, 0.0),
            Some(Input::Temperature {
                sensor,
                reference_c,
            }) => (2, sensor, reference_c),
            Some(Input::Direction(a)) => (3, a, 0.0),
        };
        w.put(&[kind, t.axis])?;
        w.put(&table.to_le_bytes())?;
        w.put(&[input, index, 0, 0])?;
        w.f64s(&[value, t.a, t.b, reference])?;
        w.put(&[0; 8])?;
    }
    w.f64s(def.values)?;
    let crc = crc32(w.out.get(..w.pos).ok_or(ImageError::BufferTooSmall)?);
    w.put(&crc.to_le_bytes())?;
    Ok(w.pos)
}

/// Caller-provided storage for a plan parsed from an image: at most
/// `NTAB` tables, `NTERM` terms and `NVAL` values, in type `T`.
#[derive(Debug, Clone)]
pub struct PlanBuf<T, const NTAB: usize, const NTERM: usize, const NVAL: usize> {
    tables: [TableDef; NTAB],
    slaves: [SlaveDef; MAX_SLAVES],
    terms: [Term<T>; NTERM],
    values: [T; NVAL],
    inputs: [Option<Input<T>>; NTERM],
    periodic: [PeriodicDef<T>; MAX_PERIODIC],
    tables_2d: [Table2dDef<T>; MAX_TABLES_2D],
    time_tables: [TimeTableDef<T>; MAX_TIME_TABLES],
    temperatures: [TemperatureDef<T>; MAX_TEMPERATURES],
}

impl<T: Real, const NTAB: usize, const NTERM: usize, const NVAL: usize> Default
    for PlanBuf<T, NTAB, NTERM, NVAL>
{
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real, const NTAB: usize, const NTERM: usize, const NVAL: usize>
    PlanBuf<T, NTAB, NTERM, NVAL>
{
    /// Empty storage.
    pub fn new() -> Self {
        let table = TableDef {
            master: 0,
            forward: 0,
            reverse: crate::plan::NO_REVERSE,
            interp: crate::plan::Interp::Linear,
        };
        let slave = SlaveDef {
            master: 0,
            first_term: 0,
            terms: 0,
        };
        let term = Term {
            source: Source::Constant(T::ZERO),
            a: T::ZERO,
            b: T::ZERO,
            axis: crate::plan::NO_AXIS,
        };
        let grid = Grid {
            start_mm: T::ZERO,
            inv_spacing: T::ZERO,
            spacing_mm: T::ZERO,
            len: 0,
            positions: EQUIDISTANT,
        };
        PlanBuf {
            tables: [table; NTAB],
            slaves: [slave; MAX_SLAVES],
            terms: [term; NTERM],
            values: [T::ZERO; NVAL],
            inputs: [None; NTERM],
            periodic: [PeriodicDef {
                master: 0,
                interp: Interp::Linear,
                origin_mm: T::ZERO,
                inv_h: T::ZERO,
                h_mm: T::ZERO,
                len: 0,
                values: 0,
            }; MAX_PERIODIC],
            tables_2d: [Table2dDef {
                masters: [0, 1],
                grids: [grid; 2],
                values: 0,
            }; MAX_TABLES_2D],
            time_tables: [TimeTableDef { grid, values: 0 }; MAX_TIME_TABLES],
            temperatures: [TemperatureDef {
                min_c: T::ZERO,
                max_c: T::ZERO,
                initial_c: T::ZERO,
            }; MAX_TEMPERATURES],
        }
    }

    /// Parse and validate `bytes` (format 1 or 2) into this storage. On
    /// error the storage holds no usable plan (the previous view, if any,
    /// has ended with its borrow).
    pub fn load(&mut self, bytes: &[u8]) -> Result<PlanView<'_, T>, ImageError> {
        if bytes.len() < HEADER + 4 {
            return Err(ImageError::Truncated);
        }
        let mut r = Reader { bytes, pos: 0 };
        if r.take::<4>()? != MAGIC {
            return Err(ImageError::BadMagic);
        }
        let version = r.u16()?;
        if version != VERSION && version != VERSION_1 {
            return Err(ImageError::UnsupportedVersion(version));
        }
        let v2 = version == VERSION;
        let n_slaves = r.u16()? as usize;
        let n_tables = r.u16()? as usize;
        let n_terms = r.u16()? as usize;
        let n_values = r.u32()? as usize;
        let declared = r.u32()? as usize;
        if declared > bytes.len() {
            return Err(ImageError::Truncated);
        }
        // The format-2 counts sit right after the fixed header; read them
        // out of order (without moving the reader) to know the length.
        let mut ext_counts = [0usize; 4];
        if v2 {
            let mut h = Reader { bytes, pos: HEADER };
            for c in &mut ext_counts {
                *c = h.u16()? as usize;
            }
        }
        let [n_periodic, n_2d, n_time, n_temps] = ext_counts;
        let expected = if v2 {
            image_len(n_slaves, n_tables, n_terms, n_values)
                + n_periodic * PERIODIC
                + n_2d * TABLE_2D
                + n_time * TIME_TABLE
                + n_temps * TEMPERATURE
        } else {
            image_len_v1(n_slaves, n_tables, n_terms, n_values)
        };
        if declared != bytes.len() || declared != expected {
            return Err(ImageError::Length);
        }
        if n_slaves > MAX_SLAVES
            || n_tables > NTAB
            || n_terms > NTERM
            || n_values > NVAL
            || n_periodic > MAX_PERIODIC
            || n_2d > MAX_TABLES_2D
            || n_time > MAX_TIME_TABLES
            || n_temps > MAX_TEMPERATURES
        {
            return Err(ImageError::TooLarge);
        }
        let (body, crc) = bytes.split_at(declared - 4);
        let mut c = [0u8; 4];
        c.copy_from_slice(crc);
        if crc32(body) != u32::from_le_bytes(c) {
            return Err(ImageError::Crc);
        }
        let limits = Limits {
            max_offset_um: T::from_f64(r.f64()?),
            max_step_um: T::from_f64(r.f64()?),
            hysteresis_mm_min: T::from_f64(r.f64()?),
        };
        let mut grids = [Grid {
            start_mm: T::ZERO,
            inv_spacing: T::ZERO,
            spacing_mm: T::ZERO,
            len: 0,
            positions: EQUIDISTANT,
        }; AXES];
        for g in &mut grids {
            *g = r.grid()?;
            g.positions = r.u32()?;
        }
        if v2 {
            r.take::<HEADER_EXT>()?;
        }
        for t in self.tables.iter_mut().take(n_tables) {
            let master = r.u8()?;
            let interp = Interp::from_u8(r.u8()?).ok_or(ImageError::TermKind)?;
            r.take::<2>()?;
            *t = TableDef {
                master,
                forward: r.u32()?,
                reverse: r.u32()?,
                interp,
            };
        }
        for p in self.periodic.iter_mut().take(n_periodic) {
            let master = r.u8()?;
            let interp = Interp::from_u8(r.u8()?).ok_or(ImageError::TermKind)?;
            r.take::<2>()?;
            let len = r.u32()?;
            let values = r.u32()?;
            r.u32()?;
            *p = PeriodicDef {
                master,
                interp,
                origin_mm: T::from_f64(r.f64()?),
                inv_h: T::from_f64(r.f64()?),
                h_mm: T::from_f64(r.f64()?),
                len,
                values,
            };
        }
        for t in self.tables_2d.iter_mut().take(n_2d) {
            let masters = [r.u8()?, r.u8()?];
            r.take::<2>()?;
            let values = r.u32()?;
            let g0 = r.grid()?;
            r.u32()?;
            let g1 = r.grid()?;
            r.u32()?;
            *t = Table2dDef {
                masters,
                grids: [g0, g1],
                values,
            };
        }
        for t in self.time_tables.iter_mut().take(n_time) {
            let len = r.u32()?;
            let values = r.u32()?;
            *t = TimeTableDef {
                grid: Grid {
                    start_mm: T::from_f64(r.f64()?),
                    inv_spacing: T::from_f64(r.f64()?),
                    spacing_mm: T::from_f64(r.f64()?),
                    len,
                    positions: EQUIDISTANT,
                },
                values,
            };
        }
        for t in self.temperatures.iter_mut().take(n_temps) {
            *t = TemperatureDef {
                min_c: T::from_f64(r.f64()?),
                max_c: T::from_f64(r.f64()?),
                initial_c: T::from_f64(r.f64()?),
            };
        }
        for s in self.slaves.iter_mut().take(n_slaves) {
            let master = r.u8()?;
            r.u8()?;
            let first_term = r.u16()?;
            let terms = r.u16()?;
            r.u16()?;
            *s = SlaveDef {
                master,
                first_term,
                terms,
            };
        }
        let mut any_input = false;
        for (t, inp) in self
            .terms
            .iter_mut()
            .zip(self.inputs.iter_mut())
            .take(n_terms)
        {
            let kind = r.u8()?;
            let axis = r.u8()?;
            let table = r.u16()?;
            let (input, index) = if v2 {
                let k = (r.u8()?, r.u8()?);
                r.u16()?;
                k
            } else {
                r.u32()?;
                (0, 0)
            };
            let value = r.f64()?;
            let a = T::from_f64(r.f64()?);
            let b = T::from_f64(r.f64()?);
            let reference = if v2 {
                let v = r.f64()?;
                r.take::<8>()?;
                v
            } else {
                0.0
            };
            let source = match (kind, v2) {
                (0, _) => Source::Table(table),
                (1, _) => Source::Constant(T::from_f64(value)),
                (2, true) => Source::Periodic(table),
                (3, true) => Source::Table2d(table),
                (4, true) => Source::TimeTable(table),
                _ => return Err(ImageError::TermKind),
            };
            *inp = match input {
                0 => None,
                1 => Some(Input::Velocity(index)),
                2 => Some(Input::Temperature {
                    sensor: index,
                    reference_c: T::from_f64(reference),
                }),
                3 => Some(Input::Direction(index)),
                _ => return Err(ImageError::TermKind),
            };
            any_input |= inp.is_some();
            *t = Term { source, a, b, axis };
        }
        for v in self.values.iter_mut().take(n_values) {
            *v = T::from_f64(r.f64()?);
        }
        let def = PlanDef {
            grids,
            values: self.values.get(..n_values).ok_or(ImageError::TooLarge)?,
            tables: self.tables.get(..n_tables).ok_or(ImageError::TooLarge)?,
            terms: self.terms.get(..n_terms).ok_or(ImageError::TooLarge)?,
            slaves: self.slaves.get(..n_slaves).ok_or(ImageError::TooLarge)?,
            limits,
        };
        let ext = PlanExt {
            periodic: self
                .periodic
                .get(..n_periodic)
                .ok_or(ImageError::TooLarge)?,
            tables_2d: self.tables_2d.get(..n_2d).ok_or(ImageError::TooLarge)?,
            time_tables: self.time_tables.get(..n_time).ok_or(ImageError::TooLarge)?,
            temperatures: self
                .temperatures
                .get(..n_temps)
                .ok_or(ImageError::TooLarge)?,
            inputs: if any_input {
                self.inputs.get(..n_terms).ok_or(ImageError::TooLarge)?
            } else {
                &[]
            },
        };
        PlanView::with_ext(def, ext).map_err(ImageError::Plan)
    }
}

impl Reader<'_> {
    /// An equidistant grid without its `positions` word.
    fn grid<T: Real>(&mut self) -> Result<Grid<T>, ImageError> {
        Ok(Grid {
            start_mm: T::from_f64(self.f64()?),
            inv_spacing: T::from_f64(self.f64()?),
            spacing_mm: T::from_f64(self.f64()?),
            len: self.u32()?,
            positions: EQUIDISTANT,
        })
    }
}
