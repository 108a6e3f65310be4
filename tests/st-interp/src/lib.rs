//! An interpreter for exactly the subset of IEC 61131-3 Structured Text that
//! the generator emits for the cyclic compensation (`FB_…Comp`, its GVLs,
//! types and fill functions), so that tests can run the generated code cycle
//! by cycle. Anything outside the subset is refused with an error rather
//! than guessed: unknown statements, functions, types, mixed REAL/integer
//! arithmetic, implicit conversions, out-of-range array indices.
//!
//! A crate of its own with no dependencies: it is the independent executor
//! of the generated code, reading the ST text the generator wrote and
//! nothing of the generator itself (used by `tests/tests/st_equivalence.rs`
//! and `tests/tests/st_camming.rs`).
//!
//! Numbers: LREAL is f64 with IEEE arithmetic in evaluation order (as
//! TwinCAT on x64 without contraction); integer types are i64 with the
//! declared type's range checked on assignment; WORD/UDINT AND/OR are
//! bitwise, on BOOL logical (no short circuit, as IEC).
//!
//! TwinCAT on x86/x64 raises an FPU exception, which stops the PLC, on an
//! operation on NaN or INF (Tc2_Utilities, pages `LrealIsNaN` and
//! `IsFinite`). [`Program::load_twincat`] models that trap: any arithmetic,
//! comparison, negation or conversion with a non-finite LREAL operand is an
//! error, so the tests fail where the PLC would stop. An operation on finite
//! operands that overflows gives INF, as documented; copying a non-finite
//! value is no operation. `Tc2_Utilities.LrealIsFinite(x)` takes a variable
//! (its input is `REFERENCE TO LREAL`) and tests it without arithmetic.
//!
//! The IEC dialect ([`Program::load_iec`]) is the code for other IEC
//! 61131-3 compilers. Its numbers are IEEE without traps, and it refuses
//! what the TwinCAT dialect may use but other compilers do not take or take
//! differently: pragmas (`{attribute …}`), qualified access to a global
//! variable list (`GVL.name`: its lists have no name space), a name that is
//! both a global and a variable of a block, calls into TwinCAT libraries
//! (`Tc2_…`), untyped real literals (their type is the compiler's choice),
//! `TRUNC` whose result is not converted explicitly (DINT in TwinCAT, LINT
//! elsewhere), an enumeration's base type after its list, and the library
//! types (`AXIS_REF`, `MC_…`).

use std::cell::RefCell;
use std::collections::BTreeMap;

/// The dialect of the loaded text.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Dialect {
    /// TwinCAT 3.
    #[default]
    TwinCat,
    /// IEC 61131-3 for other compilers.
    Iec,
}

/// A type of the subset.
#[derive(Debug, Clone, PartialEq)]
pub enum Ty {
    /// LREAL.
    Real,
    /// An integer type with its range.
    Int(i64, i64),
    /// BOOL.
    Bool,
    /// ARRAY[lo..hi, …] OF elem.
    Array(Vec<(i64, i64)>, Box<Ty>),
    /// A STRUCT type by name.
    Struct(String),
    /// An enumeration by name (values are integers).
    Enum(String),
}

/// A value.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    /// LREAL.
    Real(f64),
    /// Integer.
    Int(i64),
    /// BOOL.
    Bool(bool),
    /// Array, row-major.
    Arr(Vec<Val>),
    /// Struct fields.
    Struct(BTreeMap<String, Val>),
}

type R<T> = Result<T, String>;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Id(String),
    Real(f64),
    Int(i64),
    Sym(&'static str),
}

const SYMS: &[&str] = &[
    ":=", "<=", ">=", "<>", "..", "(", ")", "[", "]", ",", ";", ":", ".", "+", "-", "*", "/", "=",
    "<", ">",
];

/// The end of the fraction and exponent of a real literal whose integer
/// digits end at `i`, or `None` if no fraction follows.
fn fraction_end(b: &[u8], mut i: usize) -> Option<usize> {
    if !(i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit()) {
        return None;
    }
    i += 1;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    if i < b.len() && (b[i] == b'E' || b[i] == b'e') {
        i += 1;
        if i < b.len() && (b[i] == b'-' || b[i] == b'+') {
            i += 1;
        }
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
    }
    Some(i)
}

fn lex(src: &str, dialect: Dialect) -> R<Vec<Tok>> {
    let b = src.as_bytes();
    let line = |i: usize| src[..i].matches('\n').count() + 1;
    let mut i = 0;
    let mut out = Vec::new();
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
        } else if src[i..].starts_with("(*") {
            let end = src[i..].find("*)").ok_or("unterminated comment")?;
            i += end + 2;
        } else if c == b'{' {
            if dialect == Dialect::Iec {
                return Err(format!(
                    "line {}: a pragma `{{…}}` is TwinCAT's (attribute), not IEC 61131-3",
                    line(i)
                ));
            }
            let end = src[i..].find('}').ok_or("unterminated pragma")?;
            i += end + 1;
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
            let id = &src[s..i];
            if i < b.len() && b[i] == b'#' {
                // A typed literal: LREAL#[-]d.d[E[-]d] only.
                let start = i + 1;
                let mut j = start;
                if j < b.len() && (b[j] == b'-' || b[j] == b'+') {
                    j += 1;
                }
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                let end = fraction_end(b, j).filter(|_| id.eq_ignore_ascii_case("LREAL"));
                let Some(end) = end else {
                    return Err(format!(
                        "line {}: the typed literal `{id}#…` is outside the subset (LREAL#d.d only)",
                        line(s)
                    ));
                };
                let t = &src[start..end];
                out.push(Tok::Real(t.parse().map_err(|_| {
                    format!("line {}: bad LREAL literal `{t}`", line(s))
                })?));
                i = end;
            } else {
                out.push(Tok::Id(id.to_string()));
            }
        } else if c.is_ascii_digit() {
            let s = i;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'#' || b[i] == b'_') {
                i += 1;
            }
            let real = match fraction_end(b, i) {
                Some(end) => {
                    i = end;
                    true
                }
                None => false,
            };
            let t = &src[s..i];
            if real {
                if dialect == Dialect::Iec {
                    return Err(format!(
                        "line {}: untyped real literal `{t}`: IEC 61131-3 leaves its type \
                         (REAL or LREAL) to the compiler; write LREAL#{t}",
                        line(s)
                    ));
                }
                out.push(Tok::Real(
                    t.parse().map_err(|_| format!("bad REAL literal `{t}`"))?,
                ));
            } else if let Some(h) = t.strip_prefix("16#") {
                out.push(Tok::Int(
                    i64::from_str_radix(h, 16).map_err(|_| format!("bad literal `{t}`"))?,
                ));
            } else {
                out.push(Tok::Int(
                    t.parse()
                        .map_err(|_| format!("bad integer literal `{t}`"))?,
                ));
            }
        } else {
            let sym = SYMS
                .iter()
                .find(|s| src[i..].starts_with(**s))
                .ok_or_else(|| format!("character `{}` is outside the subset", c as char))?;
            out.push(Tok::Sym(sym));
            i += sym.len();
        }
    }
    Ok(out)
}

/// An expression.
#[derive(Debug, Clone)]
enum Expr {
    Real(f64),
    Int(i64),
    Bool(bool),
    /// A name path `a.b.c` with indices on any part.
    Path(Vec<(String, Vec<Expr>)>),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    Bin(&'static str, Box<Expr>, Box<Expr>),
    Call(String, Vec<Expr>),
}

/// Integer label ranges of a CASE arm and its statements.
type CaseArm = (Vec<(i64, i64)>, Vec<Stmt>);

#[derive(Debug, Clone)]
enum Stmt {
    Assign(Vec<(String, Vec<Expr>)>, Expr),
    If(Vec<(Expr, Vec<Stmt>)>, Vec<Stmt>),
    For(String, Expr, Expr, Vec<Stmt>),
    /// `CASE e OF` arms, ELSE statements.
    Case(Expr, Vec<CaseArm>, Vec<Stmt>),
    /// `f();`, `fb(a := x, …);` or `fb.Method();`: a function, a function
    /// block instance or a method of one, by name path, with named arguments.
    Invoke(Vec<(String, Vec<Expr>)>, Vec<(String, Expr)>),
}

/// A declared variable.
#[derive(Debug, Clone)]
struct Decl {
    name: String,
    ty: Ty,
    init: Option<Expr>,
}

#[derive(Debug, Clone)]
struct Pou {
    vars: Vec<Decl>,
    /// The names of the inputs, in order (positional arguments).
    inputs: Vec<String>,
    /// The names of the VAR_IN_OUT parameters (passed by reference).
    in_outs: Vec<String>,
    body: Vec<Stmt>,
    ret: Option<Ty>,
    /// A function block's methods (no parameters; their VAR are locals).
    methods: BTreeMap<String, Pou>,
}

/// The variables of one global list: name → (type, value).
type Vars = BTreeMap<String, (Ty, Val)>;

/// A loaded program: types, global variable lists, function blocks and functions.
#[derive(Debug, Default)]
pub struct Program {
    structs: BTreeMap<String, Vec<Decl>>,
    enums: BTreeMap<String, BTreeMap<String, i64>>,
    /// GVL name → variables (values, types); written by running code.
    globals: RefCell<BTreeMap<String, Vars>>,
    pous: BTreeMap<String, Pou>,
    /// Unqualified constants of the libraries the generated code uses.
    lib_consts: BTreeMap<String, Val>,
    /// Model TwinCAT's FPU trap on NaN / INF operands.
    trap: bool,
    /// The dialect of the text.
    dialect: Dialect,
}

/// The error of an operation the TwinCAT runtime traps on.
fn trapped(what: &str, v: f64) -> String {
    format!("TwinCAT FPU exception (PLC stop): {what} on the non-finite value {v}")
}

struct P<'t> {
    t: &'t [Tok],
    i: usize,
    dialect: Dialect,
}

fn kw(t: Option<&Tok>, k: &str) -> bool {
    matches!(t, Some(Tok::Id(s)) if s.eq_ignore_ascii_case(k))
}

impl P<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.t.get(self.i)
    }
    fn next(&mut self) -> R<Tok> {
        let t = self
            .t
            .get(self.i)
            .cloned()
            .ok_or("unexpected end of file")?;
        self.i += 1;
        Ok(t)
    }
    fn sym(&mut self, s: &str) -> R<()> {
        match self.next()? {
            Tok::Sym(x) if x == s => Ok(()),
            t => Err(format!("expected `{s}`, found {t:?}")),
        }
    }
    fn is_sym(&self, s: &str) -> bool {
        matches!(self.peek(), Some(Tok::Sym(x)) if *x == s)
    }
    fn id(&mut self) -> R<String> {
        match self.next()? {
            Tok::Id(s) => Ok(s),
            t => Err(format!("expected a name, found {t:?}")),
        }
    }
    fn kw(&mut self, k: &str) -> R<()> {
        if kw(self.peek(), k) {
            self.i += 1;
            Ok(())
        } else {
            Err(format!("expected {k}, found {:?}", self.peek()))
        }
    }
    fn at_kw(&self, k: &str) -> bool {
        kw(self.peek(), k)
    }

    fn ty(&mut self, prog: &Program, consts: &dyn Fn(&Expr) -> R<i64>) -> R<Ty> {
        let name = self.id()?;
        Ok(match name.to_ascii_uppercase().as_str() {
            "LREAL" => Ty::Real,
            "BOOL" => Ty::Bool,
            "INT" => Ty::Int(-32768, 32767),
            "DINT" => Ty::Int(i32::MIN as i64, i32::MAX as i64),
            "UDINT" => Ty::Int(0, u32::MAX as i64),
            "WORD" => Ty::Int(0, 0xffff),
            "ARRAY" => {
                self.sym("[")?;
                let mut dims = Vec::new();
                loop {
                    let lo = consts(&self.expr()?)?;
                    self.sym("..")?;
                    let hi = consts(&self.expr()?)?;
                    if hi < lo {
                        return Err(format!("empty array range {lo}..{hi}"));
                    }
                    dims.push((lo, hi));
                    if self.is_sym(",") {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                self.sym("]")?;
                self.kw("OF")?;
                Ty::Array(dims, Box::new(self.ty(prog, consts)?))
            }
            _ if prog.structs.contains_key(&name) => Ty::Struct(name),
            _ if prog.enums.contains_key(&name) => Ty::Enum(name),
            _ => return Err(format!("type `{name}` is outside the subset")),
        })
    }

    fn decls(
        &mut self,
        prog: &Program,
        consts: &dyn Fn(&Expr) -> R<i64>,
        end: &str,
    ) -> R<Vec<Decl>> {
        let mut out = Vec::new();
        while !self.at_kw(end) {
            let name = self.id()?;
            self.sym(":")?;
            let ty = self.ty(prog, consts)?;
            let init = if self.is_sym(":=") {
                self.i += 1;
                Some(self.expr()?)
            } else {
                None
            };
            self.sym(";")?;
            out.push(Decl { name, ty, init });
        }
        self.kw(end)?;
        Ok(out)
    }

    fn path(&mut self, first: String) -> R<Vec<(String, Vec<Expr>)>> {
        let mut parts = Vec::new();
        let mut name = first;
        loop {
            let mut idx = Vec::new();
            if self.is_sym("[") {
                self.i += 1;
                loop {
                    idx.push(self.expr()?);
                    if self.is_sym(",") {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                self.sym("]")?;
            }
            parts.push((name, idx));
            if self.is_sym(".") {
                self.i += 1;
                name = self.id()?;
            } else {
                return Ok(parts);
            }
        }
    }

    fn expr(&mut self) -> R<Expr> {
        let mut l = self.and()?;
        while self.at_kw("OR") {
            self.i += 1;
            l = Expr::Bin("OR", Box::new(l), Box::new(self.and()?));
        }
        Ok(l)
    }
    fn and(&mut self) -> R<Expr> {
        let mut l = self.cmp()?;
        while self.at_kw("AND") {
            self.i += 1;
            l = Expr::Bin("AND", Box::new(l), Box::new(self.cmp()?));
        }
        Ok(l)
    }
    fn cmp(&mut self) -> R<Expr> {
        let l = self.add()?;
        for op in ["=", "<>", "<=", ">=", "<", ">"] {
            if self.is_sym(op) {
                self.i += 1;
                return Ok(Expr::Bin(op, Box::new(l), Box::new(self.add()?)));
            }
        }
        Ok(l)
    }
    fn add(&mut self) -> R<Expr> {
        let mut l = self.mul()?;
        loop {
            let op = if self.is_sym("+") {
                "+"
            } else if self.is_sym("-") {
                "-"
            } else {
                return Ok(l);
            };
            self.i += 1;
            l = Expr::Bin(op, Box::new(l), Box::new(self.mul()?));
        }
    }
    fn mul(&mut self) -> R<Expr> {
        let mut l = self.unary()?;
        loop {
            let op = if self.is_sym("*") {
                "*"
            } else if self.is_sym("/") {
                "/"
            } else {
                return Ok(l);
            };
            self.i += 1;
            l = Expr::Bin(op, Box::new(l), Box::new(self.unary()?));
        }
    }
    fn unary(&mut self) -> R<Expr> {
        if self.is_sym("-") {
            self.i += 1;
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        if self.at_kw("NOT") {
            self.i += 1;
            return Ok(Expr::Not(Box::new(self.unary()?)));
        }
        match self.next()? {
            Tok::Real(v) => Ok(Expr::Real(v)),
            Tok::Int(v) => Ok(Expr::Int(v)),
            Tok::Sym("(") => {
                let e = self.expr()?;
                self.sym(")")?;
                Ok(e)
            }
            Tok::Id(s) if s.eq_ignore_ascii_case("TRUE") => Ok(Expr::Bool(true)),
            Tok::Id(s) if s.eq_ignore_ascii_case("FALSE") => Ok(Expr::Bool(false)),
            Tok::Id(s) if self.dialect == Dialect::Iec && s.starts_with("Tc2_") => Err(format!(
                "`{s}` is a TwinCAT library: not in the IEC dialect"
            )),
            Tok::Id(s) => {
                // A library-qualified call `Tc2_Utilities.F(…)`.
                let s = if s == "Tc2_Utilities"
                    && self.is_sym(".")
                    && matches!(self.t.get(self.i + 2), Some(Tok::Sym("(")))
                {
                    self.i += 1;
                    format!("Tc2_Utilities.{}", self.id()?)
                } else {
                    s
                };
                if self.is_sym("(") {
                    self.i += 1;
                    let mut args = Vec::new();
                    while !self.is_sym(")") {
                        args.push(self.expr()?);
                        if self.is_sym(",") {
                            self.i += 1;
                        }
                    }
                    self.sym(")")?;
                    Ok(Expr::Call(s, args))
                } else {
                    Ok(Expr::Path(self.path(s)?))
                }
            }
            t => Err(format!("unexpected {t:?} in an expression")),
        }
    }

    /// A CASE label: an integer literal.
    fn label(&mut self) -> R<i64> {
        let neg = self.is_sym("-");
        if neg {
            self.i += 1;
        }
        match self.next()? {
            Tok::Int(v) => Ok(if neg { -v } else { v }),
            t => Err(format!(
                "CASE label {t:?} is outside the subset (integers only)"
            )),
        }
    }

    fn stmts(&mut self, ends: &[&str]) -> R<Vec<Stmt>> {
        let mut out = Vec::new();
        while !ends.iter().any(|e| self.at_kw(e)) {
            out.push(self.stmt()?);
        }
        Ok(out)
    }

    fn stmt(&mut self) -> R<Stmt> {
        if self.at_kw("IF") {
            self.i += 1;
            let mut arms = Vec::new();
            let c = self.expr()?;
            self.kw("THEN")?;
            arms.push((c, self.stmts(&["ELSIF", "ELSE", "END_IF"])?));
            let mut other = Vec::new();
            loop {
                if self.at_kw("ELSIF") {
                    self.i += 1;
                    let c = self.expr()?;
                    self.kw("THEN")?;
                    arms.push((c, self.stmts(&["ELSIF", "ELSE", "END_IF"])?));
                } else if self.at_kw("ELSE") {
                    self.i += 1;
                    other = self.stmts(&["END_IF"])?;
                } else {
                    self.kw("END_IF")?;
                    break;
                }
            }
            if self.is_sym(";") {
                self.i += 1;
            }
            return Ok(Stmt::If(arms, other));
        }
        if self.at_kw("FOR") {
            self.i += 1;
            let v = self.id()?;
            self.sym(":=")?;
            let a = self.expr()?;
            self.kw("TO")?;
            let b = self.expr()?;
            self.kw("DO")?;
            let body = self.stmts(&["END_FOR"])?;
            self.kw("END_FOR")?;
            if self.is_sym(";") {
                self.i += 1;
            }
            return Ok(Stmt::For(v, a, b, body));
        }
        if self.at_kw("CASE") {
            self.i += 1;
            let sel = self.expr()?;
            self.kw("OF")?;
            let mut arms = Vec::new();
            let mut other = Vec::new();
            loop {
                if self.at_kw("END_CASE") {
                    self.i += 1;
                    break;
                }
                if self.at_kw("ELSE") {
                    self.i += 1;
                    other = self.stmts(&["END_CASE"])?;
                    continue;
                }
                let mut labels = Vec::new();
                loop {
                    let lo = self.label()?;
                    let hi = if self.is_sym("..") {
                        self.i += 1;
                        self.label()?
                    } else {
                        lo
                    };
                    labels.push((lo, hi));
                    if self.is_sym(",") {
                        self.i += 1;
                    } else {
                        break;
                    }
                }
                self.sym(":")?;
                // An arm ends where the next label (an integer) starts.
                let mut body = Vec::new();
                while !(self.at_kw("ELSE")
                    || self.at_kw("END_CASE")
                    || matches!(self.peek(), Some(Tok::Int(_)) | Some(Tok::Sym("-"))))
                {
                    body.push(self.stmt()?);
                }
                arms.push((labels, body));
            }
            if self.is_sym(";") {
                self.i += 1;
            }
            return Ok(Stmt::Case(sel, arms, other));
        }
        let first = self.id()?;
        let path = self.path(first)?;
        if self.is_sym("(") {
            self.i += 1;
            let mut args = Vec::new();
            while !self.is_sym(")") {
                let name = self.id()?;
                self.sym(":=")?;
                args.push((name, self.expr()?));
                if self.is_sym(",") {
                    self.i += 1;
                }
            }
            self.sym(")")?;
            self.sym(";")?;
            return Ok(Stmt::Invoke(path, args));
        }
        self.sym(":=")?;
        let e = self.expr()?;
        self.sym(";")?;
        Ok(Stmt::Assign(path, e))
    }
}

/// `a` and `b` have the same arrays, fields and scalar kinds.
fn same_shape(a: &Val, b: &Val) -> bool {
    match (a, b) {
        (Val::Arr(x), Val::Arr(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_shape(p, q))
        }
        (Val::Struct(x), Val::Struct(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, p)| y.get(k).is_some_and(|q| same_shape(p, q)))
        }
        (Val::Real(_), Val::Real(_))
        | (Val::Int(_), Val::Int(_))
        | (Val::Bool(_), Val::Bool(_)) => true,
        _ => false,
    }
}

fn default_of(prog: &Program, ty: &Ty) -> R<Val> {
    Ok(match ty {
        Ty::Real => Val::Real(0.0),
        Ty::Int(..) | Ty::Enum(_) => Val::Int(0),
        Ty::Bool => Val::Bool(false),
        Ty::Array(dims, elem) => {
            let n: i64 = dims.iter().map(|(lo, hi)| hi - lo + 1).product();
            if n > 10_000_000 {
                return Err("array too large".into());
            }
            Val::Arr(vec![default_of(prog, elem)?; n as usize])
        }
        Ty::Struct(name) => {
            let fields = prog
                .structs
                .get(name)
                .ok_or_else(|| format!("unknown struct {name}"))?;
            let mut m = BTreeMap::new();
            // A field's (or a nested block instance variable's) declared
            // initial value, as TwinCAT initialises nested instances.
            for f in fields {
                let v = match &f.init {
                    Some(init) => coerce(&f.ty, prog.eval(&Frame::new(), init)?)?,
                    None => default_of(prog, &f.ty)?,
                };
                m.insert(f.name.clone(), v);
            }
            Val::Struct(m)
        }
    })
}

/// The variables of one running POU instance.
pub type Frame = BTreeMap<String, (Ty, Val)>;

impl Program {
    /// [`Program::load`] for TwinCAT-dialect code: an operation on NaN or
    /// INF is an error, as it stops a TwinCAT PLC.
    pub fn load_twincat(files: &[(String, String)]) -> R<Program> {
        Program::load_with(files, Dialect::TwinCat, true)
    }

    /// Load IEC-dialect code: IEEE arithmetic without traps, and an error
    /// for every construct that is TwinCAT's (see the crate documentation).
    pub fn load_iec(files: &[(String, String)]) -> R<Program> {
        Program::load_with(files, Dialect::Iec, false)
    }

    /// Load generated `.st` files of the TwinCAT dialect, `(object name,
    /// text)`, in dependency order: types, parameter lists, other GVLs,
    /// POUs. Without the trap model (see [`Program::load_twincat`]).
    pub fn load(files: &[(String, String)]) -> R<Program> {
        Program::load_with(files, Dialect::TwinCat, false)
    }

    fn load_with(files: &[(String, String)], dialect: Dialect, trap: bool) -> R<Program> {
        let mut prog = Program {
            dialect,
            trap,
            ..Program::default()
        };
        if dialect == Dialect::TwinCat {
            prog.add_camming_library();
        }
        let mut ordered: Vec<&(String, String)> = files.iter().collect();
        let rank = |(n, t): &&(String, String)| {
            if t.contains("TYPE ") && t.contains("END_TYPE") {
                0
            } else if n.contains("Param") {
                1
            } else if t.contains("VAR_GLOBAL") && !t.contains("FUNCTION") {
                2
            } else {
                3
            }
        };
        ordered.sort_by_key(rank);
        for (name, text) in ordered {
            prog.load_one(name, text)
                .map_err(|e| format!("{name}: {e}"))?;
        }
        Ok(prog)
    }

    /// The part of Tc2_MC2_Camming the generated code uses by value: the
    /// motion function point, its function and point types, the table types
    /// and start modes (values from the library). Its function blocks and
    /// `AXIS_REF` are not modelled: tests load mocks of them as ST text.
    fn add_camming_library(&mut self) {
        let u = Ty::Int(0, u32::MAX as i64);
        let field = |n: &str, ty: Ty| Decl {
            name: n.into(),
            ty,
            init: None,
        };
        self.structs.insert(
            "MC_MotionFunctionPoint".into(),
            vec![
                field("PointIndex", u.clone()),
                field("FunctionType", Ty::Int(0, 0xffff)),
                field("PointType", Ty::Int(0, 0xffff)),
                field("RelIndexNextPoint", u),
                field("MasterPos", Ty::Real),
                field("SlavePos", Ty::Real),
                field("SlaveVelo", Ty::Real),
                field("SlaveAcc", Ty::Real),
                field("SlaveJerk", Ty::Real),
            ],
        );
        for (n, v) in [
            ("MOTIONFUNCTYPE_POLYNOM1", 1),
            ("MOTIONFUNCTYPE_POLYNOM3", 3),
            ("MOTIONFUNCTYPE_POLYNOM5", 5),
            ("MOTIONFUNCTYPE_POLYNOM5_MM", 15),
            ("MOTIONPOINTTYPE_IGNORE", 0),
            ("MOTIONPOINTTYPE_MOTION", 8),
            // MC_TableType and MC_StartMode (TF5050 pages of the same names).
            ("MC_TABLETYPE_EQUIDISTANT", 10),
            ("MC_TABLETYPE_NONEQUIDISTANT", 11),
            ("MC_TABLETYPE_MOTIONFUNCTION", 22),
            ("MC_STARTMODE_ABSOLUTE", 1),
            ("MC_STARTMODE_RELATIVE", 2),
            ("MC_STARTMODE_MASTERABS_SLAVEREL", 3),
            ("MC_STARTMODE_MASTERREL_SLAVEABS", 4),
            // E_PositionType of Tc2_MC2 (values assumed: the generated
            // code only passes the name).
            ("POSITIONTYPE_ABSOLUTE", 1),
            ("POSITIONTYPE_RELATIVE", 2),
        ] {
            self.lib_consts.insert(n.into(), Val::Int(v));
        }
    }

    fn const_int(&self, e: &Expr) -> R<i64> {
        match self.eval(&Frame::new(), e)? {
            Val::Int(v) => Ok(v),
            v => Err(format!(
                "array bound must be an integer constant, got {v:?}"
            )),
        }
    }

    /// The list holding global variable `var` (IEC: the lists share one
    /// name space).
    fn list_of(&self, var: &str) -> Option<String> {
        self.globals
            .borrow()
            .iter()
            .find(|(_, vars)| vars.contains_key(var))
            .map(|(g, _)| g.clone())
    }

    fn load_one(&mut self, name: &str, text: &str) -> R<()> {
        let toks = lex(text, self.dialect)?;
        let mut p = P {
            t: &toks,
            i: 0,
            dialect: self.dialect,
        };
        while p.peek().is_some() {
            if p.at_kw("TYPE") {
                p.i += 1;
                let tname = p.id()?;
                p.sym(":")?;
                if p.at_kw("STRUCT") {
                    p.i += 1;
                    let this = &*self;
                    let fields = p.decls(this, &|e| this.const_int(e), "END_STRUCT")?;
                    self.structs.insert(tname, fields);
                } else {
                    p.sym("(")?;
                    let mut vals = BTreeMap::new();
                    while !p.is_sym(")") {
                        let n = p.id()?;
                        p.sym(":=")?;
                        let v = match p.next()? {
                            Tok::Int(v) => v,
                            t => return Err(format!("enum value {t:?}")),
                        };
                        vals.insert(n, v);
                        if p.is_sym(",") {
                            p.i += 1;
                        }
                    }
                    p.sym(")")?;
                    if !p.is_sym(";") {
                        // `(…) UDINT;`: CODESYS and TwinCAT; IEC 61131-3
                        // puts a base type before the list.
                        if self.dialect == Dialect::Iec {
                            return Err(format!(
                                "{tname}: a base type after the values is TwinCAT / CODESYS syntax"
                            ));
                        }
                        p.id()?;
                    }
                    p.sym(";")?;
                    self.enums.insert(tname, vals);
                }
                p.kw("END_TYPE")?;
            } else if p.at_kw("VAR_GLOBAL") {
                p.i += 1;
                if p.at_kw("CONSTANT") {
                    p.i += 1;
                }
                let this = &*self;
                let decls = p.decls(this, &|e| this.const_int(e), "END_VAR")?;
                let mut vars = BTreeMap::new();
                for d in decls {
                    if self.dialect == Dialect::Iec {
                        if let Some(g) = self.list_of(&d.name) {
                            return Err(format!("global `{}` is declared in {g} too", d.name));
                        }
                    }
                    let mut v = default_of(self, &d.ty)?;
                    if let Some(init) = &d.init {
                        let iv = self.eval(&Frame::new(), init)?;
                        v = coerce(&d.ty, iv)?;
                    }
                    vars.insert(d.name, (d.ty, v));
                }
                self.globals
                    .get_mut()
                    .entry(name.to_string())
                    .or_default()
                    .extend(vars);
            } else if p.at_kw("FUNCTION_BLOCK") || p.at_kw("FUNCTION") || p.at_kw("PROGRAM") {
                // A program is run like a function block with one instance
                // (the test's frame); its VAR are its state.
                let is_program = p.at_kw("PROGRAM");
                let is_fb = is_program || p.at_kw("FUNCTION_BLOCK");
                p.i += 1;
                let pname = p.id()?;
                let ret = if !is_fb {
                    p.sym(":")?;
                    let this = &*self;
                    Some(p.ty(this, &|e| this.const_int(e))?)
                } else {
                    None
                };
                let mut vars = Vec::new();
                let mut inputs = Vec::new();
                let mut in_outs = Vec::new();
                for sec in ["VAR_IN_OUT", "VAR_INPUT", "VAR_OUTPUT", "VAR"] {
                    if p.at_kw(sec) {
                        p.i += 1;
                        let this = &*self;
                        let d = p.decls(this, &|e| this.const_int(e), "END_VAR")?;
                        if sec == "VAR_INPUT" {
                            inputs.extend(d.iter().map(|d| d.name.clone()));
                        }
                        if sec == "VAR_IN_OUT" {
                            in_outs.extend(d.iter().map(|d| d.name.clone()));
                        }
                        vars.extend(d);
                    }
                }
                if is_fb {
                    // An instance is a value with the block's variables
                    // as fields (`fb.Done`), declared before its body so
                    // that its methods and later blocks can use it.
                    self.structs.insert(pname.clone(), vars.clone());
                }
                if self.dialect == Dialect::Iec {
                    // One name space: a variable named like a global hides
                    // it (or, initialised from it, initialises itself).
                    if let Some(d) = vars.iter().find(|d| self.list_of(&d.name).is_some()) {
                        return Err(format!(
                            "`{}` of {pname} has the name of a global variable",
                            d.name
                        ));
                    }
                }
                let end = if is_program {
                    "END_PROGRAM"
                } else if is_fb {
                    "END_FUNCTION_BLOCK"
                } else {
                    "END_FUNCTION"
                };
                let body = p.stmts(&[end, "METHOD"])?;
                let mut methods = BTreeMap::new();
                while is_fb && p.at_kw("METHOD") {
                    p.i += 1;
                    let mname = p.id()?;
                    let mut mvars = Vec::new();
                    if p.at_kw("VAR") {
                        p.i += 1;
                        let this = &*self;
                        mvars = p.decls(this, &|e| this.const_int(e), "END_VAR")?;
                    }
                    let mbody = p.stmts(&["END_METHOD"])?;
                    p.kw("END_METHOD")?;
                    let method = Pou {
                        vars: mvars,
                        inputs: Vec::new(),
                        in_outs: Vec::new(),
                        body: mbody,
                        ret: None,
                        methods: BTreeMap::new(),
                    };
                    methods.insert(mname, method);
                }
                p.kw(end)?;
                self.pous.insert(
                    pname,
                    Pou {
                        vars,
                        inputs,
                        in_outs,
                        body,
                        ret,
                        methods,
                    },
                );
            } else {
                return Err(format!(
                    "{:?} is outside the subset at the top level",
                    p.peek()
                ));
            }
        }
        Ok(())
    }

    /// A fresh instance of function block `fb` (declared initial values).
    pub fn instance(&self, fb: &str) -> R<Frame> {
        let pou = self.pous.get(fb).ok_or_else(|| format!("no POU {fb}"))?;
        let mut f = Frame::new();
        for d in &pou.vars {
            let mut v = default_of(self, &d.ty)?;
            if let Some(init) = &d.init {
                v = coerce(&d.ty, self.eval(&Frame::new(), init)?)?;
            }
            f.insert(d.name.clone(), (d.ty.clone(), v));
        }
        Ok(f)
    }

    /// Run a function without arguments (its return value), e.g. the table
    /// fill.
    pub fn run_function(&mut self, name: &str) -> R<Val> {
        self.call_function(name, Vec::new())
    }

    /// A variable of a global variable list (a copy).
    pub fn global(&self, gvl: &str, name: &str) -> R<Val> {
        self.globals
            .borrow()
            .get(gvl)
            .and_then(|g| g.get(name))
            .map(|(_, v)| v.clone())
            .ok_or_else(|| format!("no {gvl}.{name}"))
    }

    /// Set a variable of a global variable list (type-checked): a test's
    /// stand-in for what the runtime system writes (e.g. `_TaskInfo`).
    pub fn set_global(&self, gvl: &str, name: &str, v: Val) -> R<()> {
        let mut g = self.globals.borrow_mut();
        let (ty, slot) = g
            .get_mut(gvl)
            .and_then(|m| m.get_mut(name))
            .ok_or_else(|| format!("no {gvl}.{name}"))?;
        *slot = match (&v, &*slot) {
            // An array or struct: written whole, same shape and scalars.
            (Val::Arr(_) | Val::Struct(_), old) if same_shape(old, &v) => v,
            _ => coerce(ty, v)?,
        };
        Ok(())
    }

    /// Set element `index` (declared bounds) of a one-dimensional array
    /// variable of an instance, type-checked.
    pub fn set_element(&self, f: &mut Frame, name: &str, index: i64, v: Val) -> R<()> {
        let (ty, slot) = f
            .get_mut(name)
            .ok_or_else(|| format!("no variable {name}"))?;
        let (elem, flat) = flat_index(ty, &[index])?;
        let Val::Arr(a) = slot else {
            return Err(format!("{name} is not an array"));
        };
        a[flat] = coerce(&elem, v)?;
        Ok(())
    }

    /// Set an input of an instance, type-checked.
    pub fn set(&self, f: &mut Frame, name: &str, v: Val) -> R<()> {
        let (ty, slot) = f
            .get_mut(name)
            .ok_or_else(|| format!("no variable {name}"))?;
        *slot = coerce(ty, v)?;
        Ok(())
    }

    /// Run the body of function block `fb` once on instance `f` (one PLC cycle).
    pub fn call(&mut self, fb: &str, f: &mut Frame) -> R<()> {
        let pou = self.pous.get(fb).ok_or_else(|| format!("no POU {fb}"))?;
        self.exec(f, &pou.body)
    }

    fn exec(&self, f: &mut Frame, body: &[Stmt]) -> R<()> {
        for s in body {
            match s {
                Stmt::Assign(path, e) => {
                    let v = self.eval(f, e)?;
                    let idx = self.indices(f, path)?;
                    self.assign(f, path, &idx, v)?;
                }
                Stmt::If(arms, other) => {
                    let mut done = false;
                    for (c, b) in arms {
                        if self.eval_bool(f, c)? {
                            self.exec(f, b)?;
                            done = true;
                            break;
                        }
                    }
                    if !done {
                        self.exec(f, other)?;
                    }
                }
                Stmt::For(v, a, b, body) => {
                    let (lo, hi) = (self.eval_int(f, a)?, self.eval_int(f, b)?);
                    let mut i = lo;
                    while i <= hi {
                        let (ty, slot) = f
                            .get_mut(v)
                            .ok_or_else(|| format!("no loop variable {v}"))?;
                        *slot = coerce(ty, Val::Int(i))?;
                        self.exec(f, body)?;
                        i += 1;
                    }
                }
                Stmt::Case(sel, arms, other) => {
                    let v = self.eval_int(f, sel)?;
                    match arms
                        .iter()
                        .find(|(labels, _)| labels.iter().any(|(lo, hi)| (*lo..=*hi).contains(&v)))
                    {
                        Some((_, b)) => self.exec(f, b)?,
                        None => self.exec(f, other)?,
                    }
                }
                Stmt::Invoke(path, args) => self.invoke(f, path, args)?,
            }
        }
        Ok(())
    }

    /// The type of the variable `path` names (local or global).
    fn path_type(&self, f: &Frame, path: &[(String, Vec<Expr>)]) -> R<Ty> {
        let (mut ty, rest) = match self.global_of(f, path)? {
            Some((gvl, var, at)) => {
                let g = self.globals.borrow();
                let ty = g
                    .get(&gvl)
                    .and_then(|m| m.get(&var))
                    .map(|(t, _)| t.clone())
                    .ok_or_else(|| format!("no {gvl}.{var}"))?;
                (ty, &path[at..])
            }
            None => {
                let ty = f
                    .get(&path[0].0)
                    .map(|(t, _)| t.clone())
                    .ok_or_else(|| format!("no variable {}", path[0].0))?;
                (ty, path)
            }
        };
        for (k, (field, ix)) in rest.iter().enumerate() {
            if k > 0 {
                ty = field_type(&self.structs, &ty, field)?;
            }
            if !ix.is_empty() {
                let Ty::Array(_, elem) = ty else {
                    return Err(format!("indexing the non-array {field}"));
                };
                ty = *elem;
            }
        }
        Ok(ty)
    }

    /// `f();` (a function), `fb(a := x, …);` (one cycle of a function
    /// block instance: inputs copied in, VAR_IN_OUT copied in and back, so
    /// a reference as long as the arguments do not alias) or
    /// `fb.Method();`.
    fn invoke(
        &self,
        f: &mut Frame,
        path: &[(String, Vec<Expr>)],
        args: &[(String, Expr)],
    ) -> R<()> {
        let fb_of = |ty: &Ty| match ty {
            Ty::Struct(n) => self
                .pous
                .get(n)
                .filter(|p| p.ret.is_none())
                .map(|p| (n.clone(), p)),
            _ => None,
        };
        let is_var = f.contains_key(&path[0].0) || path.len() > 1;
        if !is_var {
            if args.is_empty() {
                self.call_function(&path[0].0, Vec::new())?;
            } else {
                self.call_function_named(f, &path[0].0, args)?;
            }
            return Ok(());
        }
        let whole = self.path_type(f, path).ok();
        let (inst, fb, pou, method) = match whole.as_ref().and_then(fb_of) {
            Some((n, p)) => (path, n, p, None),
            None => {
                let (last, inst) = path.split_last().ok_or("empty call")?;
                let ty = self.path_type(f, inst)?;
                let (n, p) = fb_of(&ty).ok_or_else(|| format!("{} is not callable", last.0))?;
                let m = p
                    .methods
                    .get(&last.0)
                    .ok_or_else(|| format!("{n} has no method {}", last.0))?;
                if !args.is_empty() {
                    return Err(format!("method {n}.{} takes no arguments", last.0));
                }
                (inst, n, p, Some(m))
            }
        };
        let Val::Struct(mut fields) = self.read(f, inst)? else {
            return Err(format!("{fb} instance is not a struct value"));
        };
        let mut frame = Frame::new();
        for d in &pou.vars {
            let v = fields.remove(&d.name).ok_or("missing field")?;
            frame.insert(d.name.clone(), (d.ty.clone(), v));
        }
        let mut refs = Vec::new();
        for (name, e) in args {
            let v = if pou.in_outs.contains(name) {
                let Expr::Path(p) = e else {
                    return Err(format!("{fb}.{name} is VAR_IN_OUT: pass a variable"));
                };
                refs.push((name, p));
                self.read(f, p)?
            } else if pou.inputs.contains(name) {
                self.eval(f, e)?
            } else {
                return Err(format!("{name} is not an input of {fb}"));
            };
            self.set(&mut frame, name, v)
                .map_err(|e| format!("{fb}.{name}: {e}"))?;
        }
        match method {
            Some(m) => {
                for d in &m.vars {
                    frame.insert(d.name.clone(), (d.ty.clone(), default_of(self, &d.ty)?));
                }
                self.exec(&mut frame, &m.body)?;
            }
            None => self.exec(&mut frame, &pou.body)?,
        }
        let mut out = BTreeMap::new();
        for d in &pou.vars {
            let (_, v) = frame.remove(&d.name).ok_or("missing field")?;
            out.insert(d.name.clone(), v);
        }
        let back: Vec<Val> = refs
            .iter()
            .map(|(name, _)| out.get(*name).cloned().ok_or("missing field"))
            .collect::<Result<_, _>>()?;
        let idx = self.indices(f, inst)?;
        self.assign(f, inst, &idx, Val::Struct(out))?;
        for ((_, p), v) in refs.iter().zip(back) {
            let idx = self.indices(f, p)?;
            self.assign(f, p, &idx, v)?;
        }
        Ok(())
    }

    /// The size in bytes of a value of type `ty` and its alignment, with
    /// TwinCAT's x64 layout (natural alignment up to 8).
    fn size_of(&self, ty: &Ty) -> R<(i64, i64)> {
        Ok(match ty {
            Ty::Real => (8, 8),
            Ty::Bool => (1, 1),
            Ty::Int(lo, hi) if *lo >= -32768 && *hi <= 0xffff => (2, 2),
            Ty::Int(lo, hi) if *lo >= i32::MIN as i64 && *hi <= u32::MAX as i64 => (4, 4),
            Ty::Int(..) => (8, 8),
            Ty::Array(dims, elem) => {
                let n: i64 = dims.iter().map(|(lo, hi)| hi - lo + 1).product();
                let (s, a) = self.size_of(elem)?;
                (n * s, a)
            }
            Ty::Struct(name) => {
                let fields = self
                    .structs
                    .get(name)
                    .ok_or_else(|| format!("unknown struct {name}"))?;
                let (mut size, mut align) = (0i64, 1i64);
                for d in fields {
                    let (s, a) = self.size_of(&d.ty)?;
                    size = (size + a - 1) / a * a + s;
                    align = align.max(a);
                }
                ((size + align - 1) / align * align, align)
            }
            Ty::Enum(name) => {
                return Err(format!(
                    "SIZEOF of the enumeration {name} (its base type) is outside the subset"
                ))
            }
        })
    }

    /// Call function `name` with its inputs `args` (positional).
    fn call_function(&self, name: &str, args: Vec<Val>) -> R<Val> {
        let pou = self
            .pous
            .get(name)
            .ok_or_else(|| format!("function {name} is outside the subset"))?;
        let ret = pou
            .ret
            .clone()
            .ok_or_else(|| format!("{name} is not a function"))?;
        if args.len() != pou.inputs.len() {
            return Err(format!(
                "{name} takes {} arguments, got {}",
                pou.inputs.len(),
                args.len()
            ));
        }
        let mut frame = self.instance(name)?;
        for (input, v) in pou.inputs.iter().zip(args) {
            self.set(&mut frame, input, v)?;
        }
        frame.insert(name.to_string(), (ret.clone(), default_of(self, &ret)?));
        self.exec(&mut frame, &pou.body)?;
        Ok(frame
            .remove(name)
            .map(|(_, v)| v)
            .unwrap_or(Val::Bool(false)))
    }

    /// A function called as a statement with named arguments,
    /// `F(a := x, Axis := ax);` (its result is dropped): every input must be
    /// given, VAR_IN_OUT by variable, copied in and back.
    fn call_function_named(&self, f: &mut Frame, name: &str, args: &[(String, Expr)]) -> R<()> {
        let pou = self
            .pous
            .get(name)
            .ok_or_else(|| format!("function {name} is outside the subset"))?;
        let ret = pou
            .ret
            .clone()
            .ok_or_else(|| format!("{name} is not a function"))?;
        let mut frame = self.instance(name)?;
        let mut refs = Vec::new();
        for (arg, e) in args {
            let v = if pou.in_outs.contains(arg) {
                let Expr::Path(p) = e else {
                    return Err(format!("{name}.{arg} is VAR_IN_OUT: pass a variable"));
                };
                refs.push((arg, p));
                self.read(f, p)?
            } else if pou.inputs.contains(arg) {
                self.eval(f, e)?
            } else {
                return Err(format!("{arg} is not an input of {name}"));
            };
            self.set(&mut frame, arg, v)
                .map_err(|e| format!("{name}.{arg}: {e}"))?;
        }
        for input in pou.inputs.iter().chain(&pou.in_outs) {
            if !args.iter().any(|(a, _)| a == input) {
                return Err(format!("{name}: the input {input} is not given"));
            }
        }
        frame.insert(name.to_string(), (ret.clone(), default_of(self, &ret)?));
        self.exec(&mut frame, &pou.body)?;
        for (arg, p) in refs {
            let (_, v) = frame.remove(arg).ok_or("missing in-out")?;
            let idx = self.indices(f, p)?;
            self.assign(f, p, &idx, v)?;
        }
        Ok(())
    }

    /// The indices of every part of `path`.
    fn indices(&self, f: &Frame, path: &[(String, Vec<Expr>)]) -> R<Vec<Vec<i64>>> {
        path.iter()
            .map(|(_, ix)| {
                ix.iter()
                    .map(|x| self.eval_int(f, x))
                    .collect::<R<Vec<_>>>()
            })
            .collect()
    }

    /// Where `path` names a global variable: its list, its name and the
    /// position of the name in the path. TwinCAT: `GVL.name` (the lists
    /// are name spaces, `qualified_only`). IEC: `name` (one name space);
    /// `GVL.name` is an error.
    fn global_of(
        &self,
        f: &Frame,
        path: &[(String, Vec<Expr>)],
    ) -> R<Option<(String, String, usize)>> {
        let first = &path[0].0;
        if f.contains_key(first) {
            return Ok(None);
        }
        let is_list = self.globals.borrow().contains_key(first);
        match self.dialect {
            Dialect::TwinCat if is_list && path.len() > 1 => {
                Ok(Some((first.clone(), path[1].0.clone(), 1)))
            }
            Dialect::TwinCat => Ok(None),
            Dialect::Iec if is_list => Err(format!(
                "`{first}.…`: qualified access to a global variable list is TwinCAT's \
                 (IEC lists have no name space)"
            )),
            Dialect::Iec => Ok(self.list_of(first).map(|g| (g, first.clone(), 0))),
        }
    }

    /// Assign `v` to the slot `path` names (indices `idx`), refusing
    /// implicit conversions.
    fn assign(
        &self,
        f: &mut Frame,
        path: &[(String, Vec<Expr>)],
        idx: &[Vec<i64>],
        v: Val,
    ) -> R<()> {
        match self.global_of(f, path)? {
            Some((gvl, var, at)) => {
                let mut g = self.globals.borrow_mut();
                let (ty, slot) = g
                    .get_mut(&gvl)
                    .and_then(|m| m.get_mut(&var))
                    .ok_or_else(|| format!("no {gvl}.{var}"))?;
                store(
                    &self.structs,
                    ty,
                    slot,
                    &idx[at],
                    &path[at + 1..],
                    &idx[at + 1..],
                    v,
                )
            }
            None => {
                let (ty, slot) = f
                    .get_mut(&path[0].0)
                    .ok_or_else(|| format!("no variable {}", path[0].0))?;
                store(&self.structs, ty, slot, &idx[0], &path[1..], &idx[1..], v)
            }
        }
    }

    fn eval_int(&self, f: &Frame, e: &Expr) -> R<i64> {
        match self.eval(f, e)? {
            Val::Int(v) => Ok(v),
            v => Err(format!("an index must be an integer, got {v:?}")),
        }
    }

    fn eval_bool(&self, f: &Frame, e: &Expr) -> R<bool> {
        match self.eval(f, e)? {
            Val::Bool(b) => Ok(b),
            v => Err(format!("a condition must be BOOL, got {v:?}")),
        }
    }

    fn read(&self, f: &Frame, path: &[(String, Vec<Expr>)]) -> R<Val> {
        // Enumeration value `E.Name`.
        if path.len() == 2 && path[0].1.is_empty() {
            if let Some(vals) = self.enums.get(&path[0].0) {
                return vals
                    .get(&path[1].0)
                    .map(|v| Val::Int(*v))
                    .ok_or_else(|| format!("no value {} in {}", path[0].0, path[1].0));
            }
        }
        let idx = self.indices(f, path)?;
        match self.global_of(f, path)? {
            Some((gvl, var, at)) => {
                let g = self.globals.borrow();
                let (ty, v) = g
                    .get(&gvl)
                    .and_then(|m| m.get(&var))
                    .ok_or_else(|| format!("no {gvl}.{var}"))?;
                let (ty, v) = index_ref(ty, v, &idx[at])?;
                self.fields(ty, v, &path[at + 1..], &idx[at + 1..])
            }
            None => {
                let (ty, v) = f
                    .get(&path[0].0)
                    .ok_or_else(|| format!("no variable {}", path[0].0))?;
                let (ty, v) = index_ref(ty, v, &idx[0])?;
                self.fields(ty, v, &path[1..], &idx[1..])
            }
        }
    }

    /// The value of the fields `rest` (with their indices) of `v`.
    fn fields(
        &self,
        mut ty: Ty,
        mut v: &Val,
        rest: &[(String, Vec<Expr>)],
        rest_idx: &[Vec<i64>],
    ) -> R<Val> {
        for ((field, _), ix) in rest.iter().zip(rest_idx) {
            let fty = field_type(&self.structs, &ty, field)?;
            let Val::Struct(m) = v else {
                return Err("not a struct value".into());
            };
            let fv = m.get(field).ok_or("missing field")?;
            (ty, v) = index_ref(&fty, fv, ix)?;
        }
        Ok(v.clone())
    }

    /// `LINT_TO_DINT(TRUNC(x))`, `TRUNC(x)` (TwinCAT: DINT) and the other
    /// standard functions of the subset, on evaluated arguments.
    fn builtin(&self, name: &str, a: &[Val]) -> R<Val> {
        let dint = |x: i64, what: &str| {
            if (i32::MIN as i64..=i32::MAX as i64).contains(&x) {
                Ok(Val::Int(x))
            } else {
                Err(format!("{what}: {x} out of DINT range"))
            }
        };
        Ok(match (name.to_ascii_uppercase().as_str(), a) {
            ("MIN", [Val::Int(x), Val::Int(y)]) => Val::Int(*x.min(y)),
            ("TRUNC", [Val::Real(x)]) if self.dialect == Dialect::TwinCat => {
                if x.is_nan() || x.abs() >= 2147483648.0 {
                    return Err(format!("TRUNC({x}) out of DINT range"));
                }
                Val::Int(x.trunc() as i64)
            }
            ("TRUNC", _) => {
                return Err(
                    "TRUNC's result type is the compiler's (DINT in TwinCAT, LINT in \
                            others): convert it explicitly, LINT_TO_DINT(TRUNC(x))"
                        .into(),
                )
            }
            ("LINT_TO_DINT", [Val::Int(x)]) => dint(*x, "LINT_TO_DINT")?,
            ("DINT_TO_UDINT", [Val::Int(x)]) if (0..=u32::MAX as i64).contains(x) => Val::Int(*x),
            ("DINT_TO_LREAL", [Val::Int(x)]) => Val::Real(*x as f64),
            ("UDINT_TO_LREAL", [Val::Int(x)]) if (0..=u32::MAX as i64).contains(x) => {
                Val::Real(*x as f64)
            }
            ("ABS", [Val::Real(x)]) => Val::Real(x.abs()),
            _ => return Err(format!("function {name}({a:?}) is outside the subset")),
        })
    }

    fn eval(&self, f: &Frame, e: &Expr) -> R<Val> {
        Ok(match e {
            Expr::Real(v) => Val::Real(*v),
            Expr::Int(v) => Val::Int(*v),
            Expr::Bool(b) => Val::Bool(*b),
            Expr::Path(p) => {
                if p.len() == 1 && p[0].1.is_empty() && !f.contains_key(&p[0].0) {
                    if let Some(c) = self.lib_consts.get(&p[0].0) {
                        return Ok(c.clone());
                    }
                }
                self.read(f, p)?
            }
            Expr::Neg(x) => match self.eval(f, x)? {
                Val::Real(v) if self.trap && !v.is_finite() => return Err(trapped("negation", v)),
                Val::Real(v) => Val::Real(-v),
                Val::Int(v) => Val::Int(-v),
                v => return Err(format!("negating {v:?}")),
            },
            Expr::Not(x) => match self.eval(f, x)? {
                Val::Bool(b) => Val::Bool(!b),
                v => return Err(format!("NOT of {v:?} is outside the subset")),
            },
            Expr::Call(name, args) if name == "Tc2_Utilities.LrealIsFinite" => {
                match args.as_slice() {
                    [x @ Expr::Path(_)] => match self.eval(f, x)? {
                        Val::Real(v) => Val::Bool(v.is_finite()),
                        v => return Err(format!("LrealIsFinite of {v:?}")),
                    },
                    _ => return Err("LrealIsFinite takes one variable (REFERENCE TO LREAL)".into()),
                }
            }
            // An address is opaque in the interpreter: a fixed number per
            // variable name (FNV-1a), never dereferenced.
            Expr::Call(name, args) if name.eq_ignore_ascii_case("ADR") => match args.as_slice() {
                [Expr::Path(p)] => {
                    self.read(f, p)?;
                    let text: Vec<&str> = p.iter().map(|(n, _)| n.as_str()).collect();
                    let h = text.join(".").bytes().fold(0x811c_9dc5u32, |h, b| {
                        (h ^ u32::from(b)).wrapping_mul(0x0100_0193)
                    });
                    Val::Int(i64::from(h | 1))
                }
                _ => return Err("ADR takes one variable".into()),
            },
            Expr::Call(name, args) if name.eq_ignore_ascii_case("SIZEOF") => {
                match args.as_slice() {
                    [Expr::Path(p)] if p.len() == 1 && self.structs.contains_key(&p[0].0) => {
                        Val::Int(self.size_of(&Ty::Struct(p[0].0.clone()))?.0)
                    }
                    [Expr::Path(p)] => Val::Int(self.size_of(&self.path_type(f, p)?)?.0),
                    _ => return Err("SIZEOF takes one variable or type".into()),
                }
            }
            // A generated function: its arguments are copied, not operated on.
            Expr::Call(name, args) if self.pous.get(name).is_some_and(|p| p.ret.is_some()) => {
                let a: Vec<Val> = args.iter().map(|x| self.eval(f, x)).collect::<R<_>>()?;
                self.call_function(name, a)?
            }
            Expr::Call(name, args) => {
                // The explicitly converted truncation, LINT on the way.
                let a: Vec<Val> = match (name.to_ascii_uppercase().as_str(), args.as_slice()) {
                    ("LINT_TO_DINT", [Expr::Call(inner, x)])
                        if inner.eq_ignore_ascii_case("TRUNC") =>
                    {
                        match x.as_slice() {
                            [x] => match self.eval(f, x)? {
                                Val::Real(v) if self.trap && !v.is_finite() => {
                                    return Err(trapped("TRUNC", v))
                                }
                                Val::Real(v)
                                    if v.is_nan() || v.abs() >= 9_223_372_036_854_775_808.0 =>
                                {
                                    return Err(format!("TRUNC({v}) out of LINT range"))
                                }
                                Val::Real(v) => vec![Val::Int(v.trunc() as i64)],
                                v => return Err(format!("TRUNC of {v:?}")),
                            },
                            _ => return Err("TRUNC takes one argument".into()),
                        }
                    }
                    _ => args.iter().map(|x| self.eval(f, x)).collect::<R<_>>()?,
                };
                if self.trap {
                    if let Some(v) = a.iter().find_map(|v| match v {
                        Val::Real(x) if !x.is_finite() => Some(*x),
                        _ => None,
                    }) {
                        return Err(trapped(name, v));
                    }
                }
                self.builtin(name, &a)?
            }
            Expr::Bin(op, l, r) => {
                let (l, r) = (self.eval(f, l)?, self.eval(f, r)?);
                match (l, r) {
                    (Val::Real(a), Val::Real(b))
                        if self.trap && !(a.is_finite() && b.is_finite()) =>
                    {
                        return Err(trapped(op, if a.is_finite() { b } else { a }))
                    }
                    (Val::Real(a), Val::Real(b)) => match *op {
                        "+" => Val::Real(a + b),
                        "-" => Val::Real(a - b),
                        "*" => Val::Real(a * b),
                        "/" => Val::Real(a / b),
                        "=" => Val::Bool(a == b),
                        "<>" => Val::Bool(a != b),
                        "<" => Val::Bool(a < b),
                        "<=" => Val::Bool(a <= b),
                        ">" => Val::Bool(a > b),
                        ">=" => Val::Bool(a >= b),
                        _ => return Err(format!("{op} on LREAL is outside the subset")),
                    },
                    (Val::Int(a), Val::Int(b)) => match *op {
                        "+" => Val::Int(a + b),
                        "-" => Val::Int(a - b),
                        "*" => Val::Int(a * b),
                        "/" if b != 0 => Val::Int(a / b),
                        "=" => Val::Bool(a == b),
                        "<>" => Val::Bool(a != b),
                        "<" => Val::Bool(a < b),
                        "<=" => Val::Bool(a <= b),
                        ">" => Val::Bool(a > b),
                        ">=" => Val::Bool(a >= b),
                        "AND" => Val::Int(a & b),
                        "OR" => Val::Int(a | b),
                        _ => return Err(format!("{op} on integers is outside the subset")),
                    },
                    (Val::Bool(a), Val::Bool(b)) => match *op {
                        "AND" => Val::Bool(a && b),
                        "OR" => Val::Bool(a || b),
                        "=" => Val::Bool(a == b),
                        "<>" => Val::Bool(a != b),
                        _ => return Err(format!("{op} on BOOL is outside the subset")),
                    },
                    (a, b) => {
                        return Err(format!("{op} mixes {a:?} and {b:?}: outside the subset"))
                    }
                }
            }
        })
    }

    /// Read a variable of an instance.
    pub fn get<'f>(&self, f: &'f Frame, name: &str) -> R<&'f Val> {
        f.get(name)
            .map(|(_, v)| v)
            .ok_or_else(|| format!("no variable {name}"))
    }
}

/// The type of field `field` of a struct of type `ty`.
fn field_type(structs: &BTreeMap<String, Vec<Decl>>, ty: &Ty, field: &str) -> R<Ty> {
    let Ty::Struct(sname) = ty else {
        return Err(format!("field {field} of a non-struct"));
    };
    structs
        .get(sname)
        .and_then(|fs| fs.iter().find(|d| d.name == field))
        .map(|d| d.ty.clone())
        .ok_or_else(|| format!("no field {field} in {sname}"))
}

/// Store `v` in the element `ix` of `slot` (type `ty`), then in its fields
/// `rest` (with their indices), refusing implicit conversions.
fn store(
    structs: &BTreeMap<String, Vec<Decl>>,
    ty: &Ty,
    slot: &mut Val,
    ix: &[i64],
    rest: &[(String, Vec<Expr>)],
    rest_idx: &[Vec<i64>],
    v: Val,
) -> R<()> {
    let (mut ty, mut slot) = index_mut(ty, slot, ix)?;
    for ((field, _), ix) in rest.iter().zip(rest_idx) {
        let fty = field_type(structs, &ty, field)?;
        let Val::Struct(m) = slot else {
            return Err("not a struct value".into());
        };
        let fv = m.get_mut(field).ok_or("missing field")?;
        (ty, slot) = index_mut(&fty, fv, ix)?;
    }
    *slot = coerce(&ty, v)?;
    Ok(())
}

/// [`index_ref`], mutable.
fn index_mut<'v>(ty: &Ty, v: &'v mut Val, ix: &[i64]) -> R<(Ty, &'v mut Val)> {
    if ix.is_empty() {
        return Ok((ty.clone(), v));
    }
    let (elem, flat) = flat_index(ty, ix)?;
    let Val::Arr(a) = v else {
        return Err("not an array value".into());
    };
    Ok((elem, &mut a[flat]))
}

/// The element of `v` (of type `ty`) at indices `ix` (none: `v` itself).
fn index_ref<'v>(ty: &Ty, v: &'v Val, ix: &[i64]) -> R<(Ty, &'v Val)> {
    if ix.is_empty() {
        return Ok((ty.clone(), v));
    }
    let (elem, flat) = flat_index(ty, ix)?;
    let Val::Arr(a) = v else {
        return Err("not an array value".into());
    };
    Ok((elem, &a[flat]))
}

/// The element type and row-major position of indices `ix` in an array of
/// type `ty`; an index outside the declared bounds is an error.
fn flat_index(ty: &Ty, ix: &[i64]) -> R<(Ty, usize)> {
    let Ty::Array(dims, elem) = ty else {
        return Err("indexing a non-array".into());
    };
    if dims.len() != ix.len() {
        return Err("wrong number of indices".into());
    }
    let mut flat = 0i64;
    for ((lo, hi), &i) in dims.iter().zip(ix) {
        if i < *lo || i > *hi {
            return Err(format!("index {i} out of bounds {lo}..{hi}"));
        }
        flat = flat * (hi - lo + 1) + (i - lo);
    }
    Ok(((**elem).clone(), flat as usize))
}

/// Assign `v` to a slot of type `ty`, refusing implicit conversions.
fn coerce(ty: &Ty, v: Val) -> R<Val> {
    match (ty, v) {
        (Ty::Real, Val::Real(x)) => Ok(Val::Real(x)),
        (Ty::Int(lo, hi), Val::Int(x)) if x >= *lo && x <= *hi => Ok(Val::Int(x)),
        (Ty::Enum(_), Val::Int(x)) => Ok(Val::Int(x)),
        (Ty::Bool, Val::Bool(b)) => Ok(Val::Bool(b)),
        // A whole instance or struct copied back (function block calls).
        (Ty::Struct(_), Val::Struct(m)) => Ok(Val::Struct(m)),
        (t, v) => Err(format!("cannot assign {v:?} to {t:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prog(src: &str) -> R<Program> {
        Program::load(&[("X".into(), src.into())])
    }

    #[test]
    fn runs_a_small_block() {
        let mut p = prog(
            "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT o : LREAL; n : DINT; END_VAR\nVAR k : INT; arr : ARRAY[0..3] OF LREAL; END_VAR\n\
             FOR k := 0 TO 3 DO arr[k] := a * 2.0; END_FOR\nIF a > 1.0 THEN o := arr[3] + 1.0E-1; ELSIF a < 0.0 THEN o := -a; ELSE o := 0.0; END_IF\n\
             n := MIN(TRUNC(a * 10.0), 7);\nEND_FUNCTION_BLOCK\n",
        )
        .unwrap();
        let mut f = p.instance("FB").unwrap();
        p.set(&mut f, "a", Val::Real(1.5)).unwrap();
        p.call("FB", &mut f).unwrap();
        assert_eq!(p.get(&f, "o").unwrap(), &Val::Real(3.1));
        assert_eq!(p.get(&f, "n").unwrap(), &Val::Int(7));
    }

    /// The trap model: the finiteness test by `x - x` that the generator
    /// once emitted stops a TwinCAT PLC on NaN; `LrealIsFinite` does not.
    #[test]
    fn twincat_traps_on_operations_with_nan_and_inf() {
        let old =
            "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT ok : BOOL; END_VAR\n\
                   ok := (a - a) = 0.0;\nEND_FUNCTION_BLOCK\n";
        let new = "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT ok : BOOL; b : LREAL; END_VAR\n\
                   ok := Tc2_Utilities.LrealIsFinite(a);\nIF ok THEN b := a * 2.0; ELSE b := a; END_IF\nEND_FUNCTION_BLOCK\n";
        let run = |src: &str, x: f64, trap: bool| -> R<Frame> {
            let files = [("X".to_string(), src.to_string())];
            let mut p = if trap {
                Program::load_twincat(&files)?
            } else {
                Program::load(&files)?
            };
            let mut f = p.instance("FB")?;
            p.set(&mut f, "a", Val::Real(x))?;
            p.call("FB", &mut f)?;
            Ok(f)
        };
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = run(old, bad, true).unwrap_err();
            assert!(e.contains("FPU exception"), "{e}");
            // Without the model the same code runs and answers FALSE.
            let f = run(old, bad, false).unwrap();
            assert_eq!(f.get("ok").unwrap().1, Val::Bool(false));
            let f = run(new, bad, true).unwrap();
            assert_eq!(f.get("ok").unwrap().1, Val::Bool(false));
        }
        let f = run(new, 1.5, true).unwrap();
        assert_eq!(f.get("b").unwrap().1, Val::Real(3.0));
        // Overflow of finite operands gives INF (documented), the next
        // operation on it traps.
        let ovf = "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT b : LREAL; c : LREAL; END_VAR\n\
                   b := a * a;\nc := b + 1.0;\nEND_FUNCTION_BLOCK\n";
        assert!(run(ovf, 1e200, true).unwrap_err().contains("FPU exception"));
        // Conversions and comparisons trap too; LrealIsFinite wants a variable.
        for src in [
            "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR n : DINT; END_VAR\nn := TRUNC(a);\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR x : BOOL; END_VAR\nx := a > 0.0;\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR x : LREAL; END_VAR\nx := -a;\nEND_FUNCTION_BLOCK\n",
        ] {
            assert!(run(src, f64::NAN, true).unwrap_err().contains("FPU exception"), "{src}");
        }
        let expr = "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR x : BOOL; END_VAR\nx := Tc2_Utilities.LrealIsFinite(a * 1.0);\nEND_FUNCTION_BLOCK\n";
        assert!(run(expr, 1.0, true).unwrap_err().contains("REFERENCE"));
    }

    #[test]
    fn refuses_what_is_outside_the_subset() {
        let bad = [
            "FUNCTION_BLOCK FB\nVAR x : LREAL; END_VAR\nx := 1;\nEND_FUNCTION_BLOCK\n", // int to LREAL
            "FUNCTION_BLOCK FB\nVAR x : LREAL; END_VAR\nx := SIN(1.0);\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR x : STRING; END_VAR\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR a : ARRAY[0..2] OF LREAL; END_VAR\na[3] := 1.0;\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR n : INT; END_VAR\nn := 40000;\nEND_FUNCTION_BLOCK\n",
            "FUNCTION_BLOCK FB\nVAR x : LREAL; END_VAR\nWHILE TRUE DO x := 1.0; END_WHILE\nEND_FUNCTION_BLOCK\n",
        ];
        for src in bad {
            let r = prog(src).and_then(|mut p| {
                let mut f = p.instance("FB")?;
                p.call("FB", &mut f)
            });
            assert!(r.is_err(), "accepted: {src}");
        }
    }

    fn iec(files: &[(&str, &str)]) -> R<Program> {
        let files: Vec<(String, String)> = files
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        Program::load_iec(&files)
    }

    const IEC_GVL: &str = "VAR_GLOBAL CONSTANT\n    GVL_P_nLast : DINT := 3;\n    GVL_P_fScale : LREAL := LREAL#2.0;\nEND_VAR\n";

    /// The IEC dialect: one name space for globals, typed literals, a
    /// user function with an argument, the converted truncation, IEEE
    /// values without traps.
    #[test]
    fn runs_the_iec_dialect() {
        let fb = "FUNCTION F_IsFinite : BOOL\nVAR_INPUT fValue : LREAL; END_VAR\n\
                  F_IsFinite := (fValue - fValue) = LREAL#0.0;\nEND_FUNCTION\n\
                  FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT n : DINT; ok : BOOL; o : LREAL; END_VAR\n\
                  ok := F_IsFinite(a);\nIF ok THEN n := MIN(LINT_TO_DINT(TRUNC(a)), GVL_P_nLast - 1); o := a * GVL_P_fScale + LREAL#-0.5; END_IF\n\
                  END_FUNCTION_BLOCK\n";
        let mut p = iec(&[("GVL_P", IEC_GVL), ("FB", fb)]).unwrap();
        for (a, n, ok, o) in [
            (1.75, 1, true, 3.0),
            (9.5, 2, true, 18.5),
            (f64::NAN, 0, false, 0.0),
        ] {
            let mut f = p.instance("FB").unwrap();
            p.set(&mut f, "a", Val::Real(a)).unwrap();
            p.call("FB", &mut f).unwrap();
            assert_eq!(p.get(&f, "n").unwrap(), &Val::Int(n), "{a}");
            assert_eq!(p.get(&f, "ok").unwrap(), &Val::Bool(ok), "{a}");
            assert_eq!(p.get(&f, "o").unwrap(), &Val::Real(o), "{a}");
        }
        // A truncation out of DINT range is an error.
        let fb2 = "FUNCTION_BLOCK FB2\nVAR_INPUT a : LREAL; END_VAR\nVAR n : DINT; END_VAR\nn := LINT_TO_DINT(TRUNC(a));\nEND_FUNCTION_BLOCK\n";
        let mut p2 = iec(&[("FB2", fb2)]).unwrap();
        let mut h = p2.instance("FB2").unwrap();
        p2.set(&mut h, "a", Val::Real(3e9)).unwrap();
        assert!(p2.call("FB2", &mut h).unwrap_err().contains("DINT range"));
    }

    /// Every TwinCAT-only construct in IEC text is an error naming it.
    #[test]
    fn the_iec_dialect_refuses_twincat_constructs() {
        let block = |body: &str| {
            format!(
                "FUNCTION_BLOCK FB\nVAR_INPUT a : LREAL; END_VAR\nVAR x : LREAL; b : BOOL; n : DINT; END_VAR\n{body}\nEND_FUNCTION_BLOCK\n"
            )
        };
        let run = |files: &[(&str, &str)]| -> R<()> {
            let mut p = iec(files)?;
            let mut f = p.instance("FB")?;
            p.call("FB", &mut f)
        };
        let cases: Vec<(String, &str)> = vec![
            (block("x := a * 2.0;"), "untyped real literal"),
            (block("b := Tc2_Utilities.LrealIsFinite(a);"), "TwinCAT library"),
            (block("n := TRUNC(a);"), "TRUNC's result type"),
            (block("n := MIN(TRUNC(a), 3);"), "TRUNC's result type"),
            (block("x := REAL#1.5;"), "typed literal"),
            (block("n := GVL_P.nLast;"), "qualified access"),
            (format!("{{attribute 'qualified_only'}}\n{}", block("x := a;")), "pragma"),
            (
                "FUNCTION_BLOCK FB\nVAR_IN_OUT ax : AXIS_REF; END_VAR\nEND_FUNCTION_BLOCK\n".into(),
                "outside the subset",
            ),
            (
                "FUNCTION_BLOCK FB\nVAR_INPUT GVL_P_fScale : LREAL := GVL_P_fScale; END_VAR\nEND_FUNCTION_BLOCK\n".into(),
                "name of a global",
            ),
        ];
        for (src, what) in &cases {
            let e = run(&[("GVL_P", IEC_GVL), ("FB", src)]).unwrap_err();
            assert!(e.contains(what), "{src}: {e}");
        }
        let e = run(&[("E", "TYPE E_X :\n(\n    A := 0\n) UDINT;\nEND_TYPE\n")]).unwrap_err();
        assert!(e.contains("base type"), "{e}");
        let e = run(&[("GVL_P", IEC_GVL), ("GVL_Q", IEC_GVL)]).unwrap_err();
        assert!(e.contains("declared in GVL_P too"), "{e}");
        // The same constructs are TwinCAT's own: accepted there.
        let tc = |body: &str| {
            let files = [
                (
                    "GVL_P".to_string(),
                    "{attribute 'qualified_only'}\nVAR_GLOBAL CONSTANT\n    nLast : DINT := 3;\nEND_VAR\n".to_string(),
                ),
                ("FB".to_string(), block(body)),
            ];
            let mut p = Program::load_twincat(&files)?;
            let mut f = p.instance("FB")?;
            p.call("FB", &mut f)
        };
        for body in [
            "x := a * 2.0;",
            "b := Tc2_Utilities.LrealIsFinite(a);",
            "n := MIN(TRUNC(a), GVL_P.nLast);",
            "x := LREAL#1.5;",
        ] {
            tc(body).unwrap();
        }
        // TwinCAT lists are qualified only.
        assert!(tc("n := nLast;").is_err());
    }
}
