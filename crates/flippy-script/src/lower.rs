//! Lowering a user energy function's Rhai AST into a native evaluator, so the
//! Monte Carlo hot loop does not call the interpreter.
//!
//! # Why
//!
//! A user energy `fn f(node, mesh, params)` is evaluated once or twice per
//! attempted update (more with `node_energy`, once per touched node). Through
//! the Rhai interpreter every call costs about 3 µs (building a node view,
//! cloning the parameter map, scope set-up, dynamic dispatch of every
//! operator), which makes a script energy ~10× slower than the native terms.
//! The function is therefore compiled once, when the updater is created:
//! its AST is type-checked into a typed expression tree over `f64` / `i64` /
//! `bool` (constants from `params` folded in), which is then flattened into a
//! register program — one instruction per operation, with locals, constants
//! and temporaries in fixed slots of three preallocated register files. An
//! evaluation runs that program against the `&Membrane` directly: about
//! 15 instructions and 25–50 ns for the paper's energy, with no allocation.
//!
//! # What is supported
//!
//! * literals (float, integer, boolean), `let` / `const` locals, reassignment
//!   and op-assignment (`x = …`, `x += …`, …) of locals, shadowing, blocks;
//! * arithmetic `+ - * / %`, unary `-` / `+`, power `**`, comparisons
//!   `== != < <= > >=`, `&& || !` and `& | ^`;
//! * `if` / `else` as a statement and as an expression, `return`, the last
//!   expression of the body as its value;
//! * math functions, as free calls or methods (`sqrt(x)` or `x.sqrt()`):
//!   `sqrt exp ln log` (base 10, or `log(x, base)`), `sin cos tan asin acos
//!   atan` (and `atan(y, x)`), `sinh cosh tanh asinh acosh atanh`, `hypot`,
//!   `abs sign min max floor ceiling round int fraction to_radians
//!   to_degrees to_float to_int is_nan is_finite is_infinite is_zero is_odd
//!   is_even`, flippy's `sqr`, and the constants `PI()` and `E()`; Rhai has no
//!   `pow` function, powers are written `x ** y`;
//! * reads of the three arguments: `mesh.{area, volume, unit_bending_energy,
//!   helfrich_sum, reduced_volume, nodes}`, `node.{area, volume,
//!   unit_bending_energy, mean_curvature, c0, energy, x, y, z, valence, id,
//!   frame}` and `node.pos[k]`, `node.normal[k]`, `node.curvature[k]` with a
//!   constant `k`, and `params.key` / `params["key"]` (also nested maps),
//!   which are resolved to constants now. A key missing from `params` is an
//!   error that names it (the interpreter would fail there too).
//!
//! Anything else — loops, `switch`, strings, arrays, maps, calls to other
//! script functions, `mesh.node(j)`, variables from outside the function,
//! `print`, closures, `try`/`throw` — makes [`lower_user_energy`] return an
//! error naming the construct and its line; the caller then keeps the
//! interpreter.
//!
//! # Exactness
//!
//! The evaluator gives bit-identical results to the interpreter, so lowered
//! and interpreted runs follow the same trajectory:
//!
//! * every operation is done in the same order, with the same Rust functions
//!   Rhai's built-ins use (`powf` for `**` with a float operand, the integer
//!   operand converted with `as f64`, the same `min`/`max` definitions);
//! * integers stay `i64` with Rhai's checked semantics (integer division
//!   truncates; overflow, division by zero or a negative integer power is a
//!   run-time error, as in the interpreter);
//! * float comparisons reproduce Rhai's relative-epsilon comparisons (in a
//!   checked build `a == b` means `|a − b| / max(|a|, |b|) ≤ ε`);
//! * types are inferred statically; code whose types Rhai decides only at run
//!   time (a variable that changes from int to float, `if` branches of
//!   different types) is rejected instead of guessed;
//! * node quantities are computed exactly as
//!   [`NodeView::of`](super::handles::NodeView::of) computes them.

use super::handles::UserSpec;
use crate::geometry::Membrane;
use crate::mc::{UserEnergy, UserEnergyForm};
use rhai::{
    ASTFlags, ASTNode, Dynamic, Expr, FnCallExpr, Map, Module, NativeCallContext, Position, Stmt,
    AST, INT,
};
use std::collections::HashSet;

/// Try to lower `spec`'s function; the error says why it cannot be lowered.
///
/// Looks up the script-defined function named `spec.fnptr.fn_name()` with
/// three parameters in the call context's namespaces and compiles its body
/// once into a [`LoweredEnergy`].
pub fn lower_user_energy(
    ctx: &NativeCallContext,
    spec: &UserSpec,
) -> Result<Box<dyn UserEnergy>, String> {
    Ok(Box::new(LoweredEnergy::compile(ctx, spec)?))
}

/// Why a user energy was not lowered: either the native evaluator does not
/// support a construct (the interpreter then runs the function), or the
/// function is wrong in a way the interpreter would also fail on, which the
/// caller reports as an error at once instead of later, mid-run.
#[derive(Debug, Clone, PartialEq)]
pub enum LowerFailure {
    /// A construct the native evaluator does not support (message says which, and its line).
    Unsupported(String),
    /// The function reads a `params` key the energy was not given (message
    /// names the key, the valid keys and the line).
    Invalid(String),
}

/// Like [`lower_user_energy`], but tells a function that cannot run at all
/// (a `params` key typo) from one that only needs the interpreter.
pub fn lower_or_reject(
    ctx: &NativeCallContext,
    spec: &UserSpec,
) -> Result<Box<dyn UserEnergy>, LowerFailure> {
    match LoweredEnergy::compile_checked(ctx, spec) {
        Ok(e) => Ok(Box::new(e)),
        Err((why, None)) => Err(LowerFailure::Unsupported(why)),
        Err((_, Some(invalid))) => Err(LowerFailure::Invalid(invalid)),
    }
}

// ---------------------------------------------------------------------------
// The evaluator's program
// ---------------------------------------------------------------------------

/// Float-valued mesh quantities.
#[derive(Debug, Clone, Copy)]
enum MeshF {
    Area,
    Volume,
    UnitBending,
    Helfrich,
    ReducedVolume,
}

/// Float-valued node quantities (as [`NodeView::of`](super::handles::NodeView::of)).
#[derive(Debug, Clone, Copy)]
enum NodeF {
    Area,
    Volume,
    UnitBending,
    MeanCurvature,
    C0,
    Energy,
    Pos(u8),
    Curvature(u8),
    Normal(u8),
}

/// Node arrays readable with a constant index.
#[derive(Debug, Clone, Copy)]
enum Arr {
    Pos,
    Curvature,
    Normal,
}

/// One-argument float functions.
#[derive(Debug, Clone, Copy)]
enum F1 {
    Sqrt,
    Exp,
    Ln,
    Log10,
    Sin,
    Cos,
    Tan,
    Sinh,
    Cosh,
    Tanh,
    Asin,
    Acos,
    Atan,
    Asinh,
    Acosh,
    Atanh,
    Abs,
    Floor,
    Ceiling,
    Round,
    Trunc,
    Fract,
    ToRadians,
    ToDegrees,
    Sqr,
}

impl F1 {
    #[inline]
    fn apply(self, x: f64) -> f64 {
        match self {
            F1::Sqrt => x.sqrt(),
            F1::Exp => x.exp(),
            F1::Ln => x.ln(),
            F1::Log10 => x.log10(),
            F1::Sin => x.sin(),
            F1::Cos => x.cos(),
            F1::Tan => x.tan(),
            F1::Sinh => x.sinh(),
            F1::Cosh => x.cosh(),
            F1::Tanh => x.tanh(),
            F1::Asin => x.asin(),
            F1::Acos => x.acos(),
            F1::Atan => x.atan(),
            F1::Asinh => x.asinh(),
            F1::Acosh => x.acosh(),
            F1::Atanh => x.atanh(),
            F1::Abs => x.abs(),
            F1::Floor => x.floor(),
            F1::Ceiling => x.ceil(),
            F1::Round => x.round(),
            F1::Trunc => x.trunc(),
            F1::Fract => x.fract(),
            F1::ToRadians => x.to_radians(),
            F1::ToDegrees => x.to_degrees(),
            F1::Sqr => x * x,
        }
    }
}

/// Two-argument float operations.
#[derive(Debug, Clone, Copy)]
enum F2 {
    Rem,
    Pow,
    Log,
    Atan2,
    Hypot,
    Min,
    Max,
}

impl F2 {
    #[inline]
    fn apply(self, x: f64, y: f64) -> f64 {
        match self {
            F2::Rem => x % y,
            F2::Pow => x.powf(y),
            F2::Log => x.log(y),
            F2::Atan2 => x.atan2(y),
            F2::Hypot => x.hypot(y),
            // Rhai's definitions (not f64::min/max: they differ for NaN).
            F2::Min => {
                if x <= y {
                    x
                } else {
                    y
                }
            }
            F2::Max => {
                if x >= y {
                    x
                } else {
                    y
                }
            }
        }
    }
}

/// Comparison operators.
#[derive(Debug, Clone, Copy)]
enum Cmp {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

impl Cmp {
    fn of(op: &str) -> Option<Cmp> {
        Some(match op {
            "==" => Cmp::Eq,
            "!=" => Cmp::Ne,
            "<" => Cmp::Lt,
            "<=" => Cmp::Le,
            ">" => Cmp::Gt,
            ">=" => Cmp::Ge,
            _ => return None,
        })
    }

    /// Rhai's float comparison (checked build): relative to the larger magnitude.
    #[inline]
    #[allow(clippy::float_cmp)]
    fn floats(self, x: f64, y: f64) -> bool {
        let max = if x * y == 0.0 {
            1.0
        } else {
            x.abs().max(y.abs())
        };
        if max == 0.0 {
            return matches!(self, Cmp::Eq | Cmp::Ge | Cmp::Le);
        }
        match self {
            Cmp::Eq => (x - y).abs() / max <= f64::EPSILON,
            Cmp::Ne => (x - y).abs() / max > f64::EPSILON,
            Cmp::Gt => (x - y) / max > f64::EPSILON,
            Cmp::Ge => (x - y) / max > -f64::EPSILON,
            Cmp::Lt => (y - x) / max > f64::EPSILON,
            Cmp::Le => (y - x) / max > -f64::EPSILON,
        }
    }

    #[inline]
    fn exact<T: PartialOrd>(self, x: T, y: T) -> bool {
        match self {
            Cmp::Eq => x == y,
            Cmp::Ne => x != y,
            Cmp::Lt => x < y,
            Cmp::Le => x <= y,
            Cmp::Gt => x > y,
            Cmp::Ge => x >= y,
        }
    }
}

/// Integer binary operations (Rhai's checked semantics).
#[derive(Debug, Clone, Copy)]
enum IOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    And,
    Or,
    Xor,
    Min,
    Max,
}

impl IOp {
    /// The result, or the message of the error Rhai raises.
    #[inline]
    fn apply(self, x: INT, y: INT) -> Result<INT, &'static str> {
        match self {
            IOp::Add => x.checked_add(y).ok_or("addition overflow"),
            IOp::Sub => x.checked_sub(y).ok_or("subtraction overflow"),
            IOp::Mul => x.checked_mul(y).ok_or("multiplication overflow"),
            IOp::Div => {
                if y == 0 {
                    Err("division by zero")
                } else {
                    x.checked_div(y).ok_or("division overflow")
                }
            }
            IOp::Rem => x
                .checked_rem(y)
                .ok_or("modulo division by zero or overflow"),
            IOp::Pow => {
                if y > u32::MAX as INT {
                    Err("exponential overflow")
                } else if y < 0 {
                    Err("integer raised to a negative power")
                } else {
                    x.checked_pow(y as u32).ok_or("exponential overflow")
                }
            }
            IOp::And => Ok(x & y),
            IOp::Or => Ok(x | y),
            IOp::Xor => Ok(x ^ y),
            IOp::Min => Ok(if x <= y { x } else { y }),
            IOp::Max => Ok(if x >= y { x } else { y }),
        }
    }
}

/// Integer unary operations.
#[derive(Debug, Clone, Copy)]
enum I1 {
    Neg,
    Abs,
    Sign,
}

impl I1 {
    #[inline]
    fn apply(self, x: INT) -> Result<INT, &'static str> {
        match self {
            I1::Neg => x.checked_neg().ok_or("integer overflow"),
            I1::Abs => x.checked_abs().ok_or("negation overflow"),
            I1::Sign => Ok(x.signum()),
        }
    }
}

/// Float → integer conversions.
#[derive(Debug, Clone, Copy)]
enum FToI {
    ToInt,
    Sign,
}

impl FToI {
    #[inline]
    fn apply(self, x: f64) -> Result<INT, &'static str> {
        match self {
            FToI::ToInt => {
                if x > INT::MAX as f64 || x < INT::MIN as f64 {
                    Err("integer overflow in to_int")
                } else {
                    Ok(x.trunc() as INT)
                }
            }
            FToI::Sign => {
                if x == 0.0 {
                    Ok(0)
                } else if x.is_nan() {
                    Err("sign of NaN is undefined")
                } else {
                    Ok(x.signum() as INT)
                }
            }
        }
    }
}

/// Float predicates.
#[derive(Debug, Clone, Copy)]
enum FPred {
    Nan,
    Finite,
    Infinite,
    Zero,
}

/// Integer predicates.
#[derive(Debug, Clone, Copy)]
enum IPred {
    Zero,
    Odd,
    Even,
}

/// Non-short-circuit boolean operators (`&`, `|`, `^`).
#[derive(Debug, Clone, Copy)]
enum BOp {
    And,
    Or,
    Xor,
}

/// A float-valued expression.
#[derive(Debug)]
enum FE {
    Const(f64),
    Local(u32),
    Mesh(MeshF),
    Node(NodeF),
    Int(Box<IE>),
    Add(Box<(FE, FE)>),
    Sub(Box<(FE, FE)>),
    Mul(Box<(FE, FE)>),
    Div(Box<(FE, FE)>),
    Neg(Box<FE>),
    F1(F1, Box<FE>),
    F2(F2, Box<(FE, FE)>),
    If(Box<(BE, FE, FE)>),
    Block(Box<(Box<[St]>, FE)>),
}

/// An integer-valued expression; `u32` fields are source lines for errors.
#[derive(Debug)]
enum IE {
    Const(INT),
    Local(u32),
    MeshNodes,
    NodeId,
    NodeValence,
    Bin(IOp, Box<(IE, IE)>, u32),
    Un(I1, Box<IE>, u32),
    FromF(FToI, Box<FE>, u32),
    If(Box<(BE, IE, IE)>),
    Block(Box<(Box<[St]>, IE)>),
}

/// A boolean-valued expression.
#[derive(Debug)]
enum BE {
    Const(bool),
    Local(u32),
    NodeFrame,
    Not(Box<BE>),
    And(Box<[BE]>),
    Or(Box<[BE]>),
    Bit(BOp, Box<(BE, BE)>),
    CmpF(Cmp, Box<(FE, FE)>),
    CmpI(Cmp, Box<(IE, IE)>),
    CmpB(Cmp, Box<(BE, BE)>),
    FPred(FPred, Box<FE>),
    IPred(IPred, Box<IE>),
    If(Box<(BE, BE, BE)>),
    Block(Box<(Box<[St]>, BE)>),
}

/// A list of statements.
type Stmts = Box<[St]>;

/// A statement.
#[derive(Debug)]
enum St {
    SetF(u32, FE),
    SetI(u32, IE),
    SetB(u32, BE),
    EvalF(FE),
    EvalI(IE),
    EvalB(BE),
    If(Box<(BE, Stmts, Stmts)>),
    Return(FE),
}

/// A run-time error (only integer arithmetic can fail).
#[derive(Debug, Clone, Copy)]
struct RtErr {
    what: &'static str,
    line: u32,
}

// Not inlined: the optimiser would otherwise hoist every quantity (a `powf`
// for the reduced volume, square roots for node normals) out of the
// interpreter loop and compute all of them on every evaluation.
#[inline(never)]
fn mesh_f(m: &Membrane, q: MeshF) -> f64 {
    match q {
        MeshF::Area => m.area(),
        MeshF::Volume => m.volume(),
        MeshF::UnitBending => m.unit_bending_energy(),
        MeshF::Helfrich => m.totals().helfrich,
        MeshF::ReducedVolume => m.reduced_volume(),
    }
}

#[inline(never)]
fn node_f(m: &Membrane, i: usize, q: NodeF) -> f64 {
    let g = m.node(i);
    match q {
        NodeF::Area => g.area,
        NodeF::Volume => g.volume,
        NodeF::UnitBending => g.unit_bending,
        NodeF::MeanCurvature => 0.5 * g.mean_curvature2(),
        NodeF::C0 => m.c0(i),
        NodeF::Energy => m.node_helfrich(i),
        NodeF::Pos(k) => m.mesh().position(i)[k as usize],
        NodeF::Curvature(k) => g.curvature[k as usize],
        NodeF::Normal(k) => g.unit_normal()[k as usize],
    }
}

/// A register: an index into the float, int or bool register file (locals,
/// then constants, then temporaries). Register files have [`NREG`] entries,
/// so an index can never be out of bounds (and needs no check).
type R = u8;

/// Registers per file.
const NREG: usize = 256;

/// A register file.
type Regs<T> = Box<[T; NREG]>;

/// One instruction of the flat program the typed tree is translated to
/// (destination first; `u32` fields are jump targets or source lines).
#[derive(Debug, Clone, Copy)]
enum Op {
    FArea(R),
    FVolume(R),
    FUnitBending(R),
    FMesh(R, MeshF),
    FNode(R, NodeF),
    FMov(R, R),
    FOfI(R, R),
    FAdd(R, R, R),
    FSub(R, R, R),
    FMul(R, R, R),
    FDiv(R, R, R),
    FNeg(R, R),
    F1(F1, R, R),
    F2(F2, R, R, R),
    INodes(R),
    INodeId(R),
    IValence(R),
    IMov(R, R),
    IBin(IOp, R, R, R, u32),
    IUn(I1, R, R, u32),
    IOfF(FToI, R, R, u32),
    BFrame(R),
    BMov(R, R),
    BNot(R, R),
    BBit(BOp, R, R, R),
    BCmpF(Cmp, R, R, R),
    BCmpI(Cmp, R, R, R),
    BCmpB(Cmp, R, R, R),
    BFPred(FPred, R, R),
    BIPred(IPred, R, R),
    Jump(u32),
    JumpIf(R, u32),
    JumpIfNot(R, u32),
    Ret(R),
}

/// Execute a program for node `node` of `m`.
fn run(
    ops: &[Op],
    f: &mut [f64; NREG],
    i: &mut [INT; NREG],
    b: &mut [bool; NREG],
    m: &Membrane,
    node: usize,
) -> Result<f64, RtErr> {
    let mut pc = 0;
    while let Some(&op) = ops.get(pc) {
        pc += 1;
        match op {
            Op::FArea(d) => f[d as usize] = m.area(),
            Op::FVolume(d) => f[d as usize] = m.volume(),
            Op::FUnitBending(d) => f[d as usize] = m.unit_bending_energy(),
            Op::FMesh(d, q) => f[d as usize] = mesh_f(m, q),
            Op::FNode(d, q) => f[d as usize] = node_f(m, node, q),
            Op::FMov(d, x) => f[d as usize] = f[x as usize],
            Op::FOfI(d, x) => f[d as usize] = i[x as usize] as f64,
            Op::FAdd(d, x, y) => f[d as usize] = f[x as usize] + f[y as usize],
            Op::FSub(d, x, y) => f[d as usize] = f[x as usize] - f[y as usize],
            Op::FMul(d, x, y) => f[d as usize] = f[x as usize] * f[y as usize],
            Op::FDiv(d, x, y) => f[d as usize] = f[x as usize] / f[y as usize],
            Op::FNeg(d, x) => f[d as usize] = -f[x as usize],
            Op::F1(g, d, x) => f[d as usize] = g.apply(f[x as usize]),
            Op::F2(g, d, x, y) => f[d as usize] = g.apply(f[x as usize], f[y as usize]),
            Op::INodes(d) => i[d as usize] = m.n_nodes() as INT,
            Op::INodeId(d) => i[d as usize] = node as INT,
            Op::IValence(d) => i[d as usize] = m.mesh().ring(node).len() as INT,
            Op::IMov(d, x) => i[d as usize] = i[x as usize],
            Op::IBin(g, d, x, y, line) => {
                i[d as usize] = g
                    .apply(i[x as usize], i[y as usize])
                    .map_err(|what| RtErr { what, line })?
            }
            Op::IUn(g, d, x, line) => {
                i[d as usize] = g
                    .apply(i[x as usize])
                    .map_err(|what| RtErr { what, line })?
            }
            Op::IOfF(g, d, x, line) => {
                i[d as usize] = g
                    .apply(f[x as usize])
                    .map_err(|what| RtErr { what, line })?
            }
            Op::BFrame(d) => b[d as usize] = m.mesh().is_frame(node),
            Op::BMov(d, x) => b[d as usize] = b[x as usize],
            Op::BNot(d, x) => b[d as usize] = !b[x as usize],
            Op::BBit(g, d, x, y) => {
                let (x, y) = (b[x as usize], b[y as usize]);
                b[d as usize] = match g {
                    BOp::And => x & y,
                    BOp::Or => x | y,
                    BOp::Xor => x ^ y,
                }
            }
            Op::BCmpF(c, d, x, y) => b[d as usize] = c.floats(f[x as usize], f[y as usize]),
            Op::BCmpI(c, d, x, y) => b[d as usize] = c.exact(i[x as usize], i[y as usize]),
            Op::BCmpB(c, d, x, y) => b[d as usize] = c.exact(b[x as usize], b[y as usize]),
            Op::BFPred(p, d, x) => {
                let x = f[x as usize];
                b[d as usize] = match p {
                    FPred::Nan => x.is_nan(),
                    FPred::Finite => x.is_finite(),
                    FPred::Infinite => x.is_infinite(),
                    FPred::Zero => x == 0.0,
                }
            }
            Op::BIPred(p, d, x) => {
                let x = i[x as usize];
                b[d as usize] = match p {
                    IPred::Zero => x == 0,
                    IPred::Odd => x % 2 != 0,
                    IPred::Even => x % 2 == 0,
                }
            }
            Op::Jump(t) => pc = t as usize,
            Op::JumpIf(c, t) => {
                if b[c as usize] {
                    pc = t as usize
                }
            }
            Op::JumpIfNot(c, t) => {
                if !b[c as usize] {
                    pc = t as usize
                }
            }
            Op::Ret(r) => return Ok(f[r as usize]),
        }
    }
    Err(RtErr {
        what: "the function ended without a value",
        line: 0,
    })
}

/// Translates the typed tree into [`Op`]s with stack-allocated temporaries.
///
/// Run twice: the first pass only collects the constants (whose registers
/// sit between the locals and the temporaries), the second emits the program.
struct Gen {
    ops: Vec<Op>,
    /// Number of locals per register file (float, int, bool).
    locals: [usize; 3],
    /// Constants per register file, with their register.
    kf: Vec<(u64, R)>,
    ki: Vec<(INT, R)>,
    kb: Vec<(bool, R)>,
    /// Number of constants per file known when this pass started.
    nk: [usize; 3],
    /// Current top of the temporaries, and its high-water mark.
    top: [usize; 3],
    max: [usize; 3],
}

impl Gen {
    fn new(locals: [usize; 3], prev: Option<Gen>) -> Gen {
        let (kf, ki, kb) = match prev {
            Some(g) => (g.kf, g.ki, g.kb),
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        let nk = [kf.len(), ki.len(), kb.len()];
        let top = [locals[0] + nk[0], locals[1] + nk[1], locals[2] + nk[2]];
        Gen {
            ops: Vec::new(),
            locals,
            kf,
            ki,
            kb,
            nk,
            top,
            max: top,
        }
    }

    fn emit(&mut self, op: Op) -> usize {
        self.ops.push(op);
        self.ops.len() - 1
    }

    fn here(&self) -> u32 {
        self.ops.len() as u32
    }

    fn patch(&mut self, at: usize) {
        let to = self.here();
        match &mut self.ops[at] {
            Op::Jump(t) | Op::JumpIf(_, t) | Op::JumpIfNot(_, t) => *t = to,
            _ => unreachable!("only jumps are patched"),
        }
    }

    fn mark(&self) -> [usize; 3] {
        self.top
    }

    fn reset(&mut self, mark: [usize; 3]) {
        self.top = mark;
    }

    // Register numbers are narrowed with `as R`; a number that does not fit
    // also raises `max` above [`NREG`], and such a program is rejected.
    fn tmp(&mut self, file: usize) -> R {
        let r = self.top[file];
        self.top[file] += 1;
        self.max[file] = self.max[file].max(self.top[file]);
        r as R
    }

    fn dst(&mut self, dst: Option<R>, file: usize) -> R {
        match dst {
            Some(d) => d,
            None => self.tmp(file),
        }
    }

    fn kreg<T: PartialEq + Copy>(list: &mut Vec<(T, R)>, locals: usize, v: T) -> R {
        if let Some((_, r)) = list.iter().find(|(k, _)| *k == v) {
            return *r;
        }
        let r = (locals + list.len()) as R;
        list.push((v, r));
        r
    }

    /// A value already in register `r`, moved to `dst` if one is asked for.
    fn place_f(&mut self, r: R, dst: Option<R>) -> R {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::FMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn place_i(&mut self, r: R, dst: Option<R>) -> R {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::IMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn place_b(&mut self, r: R, dst: Option<R>) -> R {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::BMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn stmts(&mut self, stmts: &[St]) {
        for s in stmts {
            self.stmt(s);
        }
    }

    fn stmt(&mut self, s: &St) {
        let mark = self.mark();
        match s {
            St::SetF(k, x) => {
                self.fe(x, Some(*k as R));
            }
            St::SetI(k, x) => {
                self.ie(x, Some(*k as R));
            }
            St::SetB(k, x) => {
                self.be(x, Some(*k as R));
            }
            St::EvalF(x) => {
                self.fe(x, None);
            }
            St::EvalI(x) => {
                self.ie(x, None);
            }
            St::EvalB(x) => {
                self.be(x, None);
            }
            St::If(x) => {
                let c = self.be(&x.0, None);
                self.reset(mark);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.stmts(&x.1);
                if x.2.is_empty() {
                    self.patch(j_else);
                } else {
                    let j_end = self.emit(Op::Jump(0));
                    self.patch(j_else);
                    self.stmts(&x.2);
                    self.patch(j_end);
                }
            }
            St::Return(x) => {
                let r = self.fe(x, None);
                self.emit(Op::Ret(r));
            }
        }
        self.reset(mark);
    }

    /// Code for a float expression; the result is in the returned register
    /// (`dst` if given). The destination is written last, so `dst` may be a
    /// local the expression reads.
    fn fe(&mut self, e: &FE, dst: Option<R>) -> R {
        let mark = self.mark();
        match e {
            FE::Const(x) => {
                let r = Self::kreg(&mut self.kf, self.locals[0], x.to_bits());
                self.place_f(r, dst)
            }
            FE::Local(k) => self.place_f(*k as R, dst),
            FE::Mesh(q) => {
                let d = self.dst(dst, 0);
                self.emit(match q {
                    MeshF::Area => Op::FArea(d),
                    MeshF::Volume => Op::FVolume(d),
                    MeshF::UnitBending => Op::FUnitBending(d),
                    q => Op::FMesh(d, *q),
                });
                d
            }
            FE::Node(q) => {
                let d = self.dst(dst, 0);
                self.emit(Op::FNode(d, *q));
                d
            }
            FE::Int(a) => {
                let x = self.ie(a, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(Op::FOfI(d, x));
                d
            }
            FE::Add(ab) | FE::Sub(ab) | FE::Mul(ab) | FE::Div(ab) | FE::F2(_, ab) => {
                let x = self.fe(&ab.0, None);
                let y = self.fe(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(match e {
                    FE::Add(_) => Op::FAdd(d, x, y),
                    FE::Sub(_) => Op::FSub(d, x, y),
                    FE::Mul(_) => Op::FMul(d, x, y),
                    FE::Div(_) => Op::FDiv(d, x, y),
                    FE::F2(g, _) => Op::F2(*g, d, x, y),
                    _ => unreachable!(),
                });
                d
            }
            FE::Neg(a) | FE::F1(_, a) => {
                let x = self.fe(a, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(match e {
                    FE::F1(g, _) => Op::F1(*g, d, x),
                    _ => Op::FNeg(d, x),
                });
                d
            }
            FE::If(x) => {
                let d = self.dst(dst, 0);
                let inner = self.mark();
                let c = self.be(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.fe(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.fe(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            FE::Block(x) => {
                self.stmts(&x.0);
                self.fe(&x.1, dst)
            }
        }
    }

    fn ie(&mut self, e: &IE, dst: Option<R>) -> R {
        let mark = self.mark();
        match e {
            IE::Const(x) => {
                let r = Self::kreg(&mut self.ki, self.locals[1], *x);
                self.place_i(r, dst)
            }
            IE::Local(k) => self.place_i(*k as R, dst),
            IE::MeshNodes | IE::NodeId | IE::NodeValence => {
                let d = self.dst(dst, 1);
                self.emit(match e {
                    IE::MeshNodes => Op::INodes(d),
                    IE::NodeId => Op::INodeId(d),
                    _ => Op::IValence(d),
                });
                d
            }
            IE::Bin(g, ab, line) => {
                let x = self.ie(&ab.0, None);
                let y = self.ie(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IBin(*g, d, x, y, *line));
                d
            }
            IE::Un(g, a, line) => {
                let x = self.ie(a, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IUn(*g, d, x, *line));
                d
            }
            IE::FromF(g, a, line) => {
                let x = self.fe(a, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IOfF(*g, d, x, *line));
                d
            }
            IE::If(x) => {
                let d = self.dst(dst, 1);
                let inner = self.mark();
                let c = self.be(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.ie(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.ie(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            IE::Block(x) => {
                self.stmts(&x.0);
                self.ie(&x.1, dst)
            }
        }
    }

    fn be(&mut self, e: &BE, dst: Option<R>) -> R {
        let mark = self.mark();
        match e {
            BE::Const(x) => {
                let r = Self::kreg(&mut self.kb, self.locals[2], *x);
                self.place_b(r, dst)
            }
            BE::Local(k) => self.place_b(*k as R, dst),
            BE::NodeFrame => {
                let d = self.dst(dst, 2);
                self.emit(Op::BFrame(d));
                d
            }
            BE::Not(a) => {
                let x = self.be(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BNot(d, x));
                d
            }
            BE::And(xs) | BE::Or(xs) => {
                // Short-circuit through a fresh temporary: `dst` may be a
                // local that a later operand reads.
                let t = self.tmp(2);
                let inner = self.mark();
                let mut exits = Vec::new();
                for (k, x) in xs.iter().enumerate() {
                    self.be(x, Some(t));
                    self.reset(inner);
                    if k + 1 < xs.len() {
                        exits.push(self.emit(if matches!(e, BE::And(_)) {
                            Op::JumpIfNot(t, 0)
                        } else {
                            Op::JumpIf(t, 0)
                        }));
                    }
                }
                for j in exits {
                    self.patch(j);
                }
                self.place_b(t, dst)
            }
            BE::Bit(g, ab) => {
                let x = self.be(&ab.0, None);
                let y = self.be(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BBit(*g, d, x, y));
                d
            }
            BE::CmpF(c, ab) => {
                let x = self.fe(&ab.0, None);
                let y = self.fe(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpF(*c, d, x, y));
                d
            }
            BE::CmpI(c, ab) => {
                let x = self.ie(&ab.0, None);
                let y = self.ie(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpI(*c, d, x, y));
                d
            }
            BE::CmpB(c, ab) => {
                let x = self.be(&ab.0, None);
                let y = self.be(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpB(*c, d, x, y));
                d
            }
            BE::FPred(p, a) => {
                let x = self.fe(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BFPred(*p, d, x));
                d
            }
            BE::IPred(p, a) => {
                let x = self.ie(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BIPred(*p, d, x));
                d
            }
            BE::If(x) => {
                let d = self.dst(dst, 2);
                let inner = self.mark();
                let c = self.be(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.be(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.be(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            BE::Block(x) => {
                self.stmts(&x.0);
                self.be(&x.1, dst)
            }
        }
    }
}

/// A user energy compiled to the native evaluator (see the module docs).
pub struct LoweredEnergy {
    name: String,
    ops: Box<[Op]>,
    form: UserEnergyForm,
    f: Regs<f64>,
    i: Regs<INT>,
    b: Regs<bool>,
}

impl LoweredEnergy {
    /// Compile `spec`'s function (see [`lower_user_energy`]).
    pub fn compile(ctx: &NativeCallContext, spec: &UserSpec) -> Result<LoweredEnergy, String> {
        Self::compile_checked(ctx, spec).map_err(|(why, _)| why)
    }

    /// [`compile`](Self::compile); the error also carries, when the function
    /// reads a `params` key that does not exist, that message.
    fn compile_checked(
        ctx: &NativeCallContext,
        spec: &UserSpec,
    ) -> Result<LoweredEnergy, (String, Option<String>)> {
        let name = spec.fnptr.fn_name();
        if spec.fnptr.is_curried() {
            return Err((
                format!("`{name}` is a closure or curried function pointer"),
                None,
            ));
        }
        let mut script_fns = HashSet::new();
        let mut found = None;
        for m in ctx.iter_namespaces() {
            for (_, _, n, arity, def) in m.iter_script_fn_info() {
                if n == name && arity == 3 && found.is_none() {
                    found = Some(def.clone());
                }
                script_fns.insert((n.to_string(), arity));
            }
        }
        let def = found.ok_or_else(|| {
            (
                format!("no script function `{name}` with 3 parameters (node, mesh, params)"),
                None,
            )
        })?;
        let body = body_statements(&def);
        let params = spec.params.flatten_clone();
        let mut c = Compiler {
            scope: Vec::new(),
            n: [0; 3],
            in_expr: 0,
            script_fns,
            params,
            missing_key: std::cell::RefCell::new(None),
        };
        c.scope.push((def.params[0].to_string(), Binding::Node));
        c.scope.push((def.params[1].to_string(), Binding::Mesh));
        c.scope.push((def.params[2].to_string(), Binding::Params));
        let end = def.body.end_position();
        let mut tree = Vec::new();
        if let Err(why) = c.tail_block(&body, end, &mut tree) {
            return Err((why, c.missing_key.take()));
        }

        let locals = [c.n[0] as usize, c.n[1] as usize, c.n[2] as usize];
        let mut g = Gen::new(locals, None);
        g.stmts(&tree);
        let mut g = Gen::new(locals, Some(g));
        g.stmts(&tree);
        if g.max.iter().any(|&n| n > NREG) || g.ops.len() > u32::MAX as usize {
            return Err((
                format!(
                    "`{name}` is too large for the native evaluator (more than {NREG} values of one type)"
                ),
                None,
            ));
        }
        let mut f = Box::new([0.0; NREG]);
        for &(bits, r) in &g.kf {
            f[r as usize] = f64::from_bits(bits);
        }
        let mut i = Box::new([0; NREG]);
        for &(v, r) in &g.ki {
            i[r as usize] = v;
        }
        let mut b = Box::new([false; NREG]);
        for &(v, r) in &g.kb {
            b[r as usize] = v;
        }
        debug_assert_eq!(g.nk, [g.kf.len(), g.ki.len(), g.kb.len()]);
        Ok(LoweredEnergy {
            name: name.to_string(),
            ops: g.ops.into_boxed_slice(),
            form: spec.form,
            f,
            i,
            b,
        })
    }

    /// Evaluate the function for `node` of `m`.
    pub fn eval(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        run(&self.ops, &mut self.f, &mut self.i, &mut self.b, m, node).map_err(
            |RtErr { what, line }| {
                format!("in energy function `{}`: line {line}: {what}", self.name)
            },
        )
    }

    /// Number of instructions of the compiled program (for tests and tuning).
    pub fn program_len(&self) -> usize {
        self.ops.len()
    }
}

impl UserEnergy for LoweredEnergy {
    fn node_energy(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        self.eval(node, m)
    }

    fn form(&self) -> UserEnergyForm {
        self.form
    }
}

/// The top-level statements of a script function's body.
///
/// The body's type is not exported by Rhai, so the function is put alone in a
/// module and the statements are collected by walking that module's AST.
fn body_statements(def: &rhai::Shared<rhai::ScriptFuncDef>) -> Vec<Stmt> {
    let mut module = Module::new();
    module.set_script_fn(def.clone());
    let ast = AST::new_from_module(module);
    let mut out = Vec::new();
    ast.walk(&mut |path: &[ASTNode]| {
        if let [ASTNode::Stmt(s)] = path {
            out.push((*s).clone());
        }
        true
    });
    out
}

// ---------------------------------------------------------------------------
// The compiler
// ---------------------------------------------------------------------------

/// Value types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    Float,
    Int,
    Bool,
}

impl Ty {
    fn name(self) -> &'static str {
        match self {
            Ty::Float => "float",
            Ty::Int => "int",
            Ty::Bool => "bool",
        }
    }
}

/// What a name refers to.
#[derive(Debug, Clone, Copy)]
enum Binding {
    Node,
    Mesh,
    Params,
    Local { ty: Ty, slot: u32, constant: bool },
}

/// A compile-time value: a typed expression or one of the arguments.
enum V {
    F(FE),
    I(IE),
    B(BE),
    Node,
    Mesh,
    Map(Map, String),
    Arr(Arr),
}

impl V {
    fn describe(&self) -> String {
        match self {
            V::F(_) => "a float".into(),
            V::I(_) => "an int".into(),
            V::B(_) => "a bool".into(),
            V::Node => "the node argument".into(),
            V::Mesh => "the mesh argument".into(),
            V::Map(_, what) => format!("the map `{what}`"),
            V::Arr(_) => "an array".into(),
        }
    }

    fn ty(&self) -> Option<Ty> {
        match self {
            V::F(_) => Some(Ty::Float),
            V::I(_) => Some(Ty::Int),
            V::B(_) => Some(Ty::Bool),
            _ => None,
        }
    }
}

/// Numeric value.
enum Num {
    F(FE),
    I(IE),
}

fn loc(pos: Position) -> String {
    match pos.line() {
        Some(l) => format!("line {l}: "),
        None => String::new(),
    }
}

fn line_no(pos: Position) -> u32 {
    pos.line().unwrap_or(0) as u32
}

/// "line N: `what` … not supported by the native evaluator".
fn unsupported<T>(pos: Position, what: impl std::fmt::Display) -> Result<T, String> {
    Err(format!(
        "{}{what} not supported by the native evaluator",
        loc(pos)
    ))
}

fn fail<T>(pos: Position, msg: impl std::fmt::Display) -> Result<T, String> {
    Err(format!("{}{msg}", loc(pos)))
}

// Constant-folding constructors: a subtree of constants is evaluated now with
// the same functions the evaluator uses, so the result is the same.

fn f_bin(op: &str, a: FE, b: FE) -> FE {
    if let (FE::Const(x), FE::Const(y)) = (&a, &b) {
        let (x, y) = (*x, *y);
        let v = match op {
            "+" => x + y,
            "-" => x - y,
            "*" => x * y,
            "/" => x / y,
            "%" => x % y,
            _ => x.powf(y),
        };
        return FE::Const(v);
    }
    let ab = Box::new((a, b));
    match op {
        "+" => FE::Add(ab),
        "-" => FE::Sub(ab),
        "*" => FE::Mul(ab),
        "/" => FE::Div(ab),
        "%" => FE::F2(F2::Rem, ab),
        _ => FE::F2(F2::Pow, ab),
    }
}

fn f_1(f: F1, a: FE) -> FE {
    match a {
        FE::Const(x) => FE::Const(f.apply(x)),
        a => FE::F1(f, Box::new(a)),
    }
}

fn f_2(f: F2, a: FE, b: FE) -> FE {
    match (a, b) {
        (FE::Const(x), FE::Const(y)) => FE::Const(f.apply(x, y)),
        (a, b) => FE::F2(f, Box::new((a, b))),
    }
}

fn i_bin(op: IOp, a: IE, b: IE, line: u32) -> IE {
    if let (IE::Const(x), IE::Const(y)) = (&a, &b) {
        if let Ok(v) = op.apply(*x, *y) {
            return IE::Const(v);
        }
    }
    IE::Bin(op, Box::new((a, b)), line)
}

fn i_1(op: I1, a: IE, line: u32) -> IE {
    if let IE::Const(x) = a {
        if let Ok(v) = op.apply(x) {
            return IE::Const(v);
        }
    }
    IE::Un(op, Box::new(a), line)
}

fn f_of_i(a: IE) -> FE {
    match a {
        IE::Const(x) => FE::Const(x as f64),
        a => FE::Int(Box::new(a)),
    }
}

fn i_of_f(op: FToI, a: FE, line: u32) -> IE {
    if let FE::Const(x) = a {
        if let Ok(v) = op.apply(x) {
            return IE::Const(v);
        }
    }
    IE::FromF(op, Box::new(a), line)
}

/// Compiles a function body.
struct Compiler {
    /// Names in scope, innermost last.
    scope: Vec<(String, Binding)>,
    /// Slots used so far: float, int, bool.
    n: [u32; 3],
    /// Nesting depth of expression blocks (where `return` is not allowed).
    in_expr: u32,
    /// (name, arity) of every script function (they shadow built-ins).
    script_fns: HashSet<(String, usize)>,
    /// The `params` argument.
    params: Dynamic,
    /// Set when the function reads a `params` key that does not exist: an
    /// error in the script, not a limit of the evaluator.
    missing_key: std::cell::RefCell<Option<String>>,
}

impl Compiler {
    // ----- scopes -----

    fn lookup(&self, name: &str) -> Option<Binding> {
        self.scope
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, b)| *b)
    }

    fn declare(&mut self, name: &str, ty: Ty, constant: bool) -> u32 {
        let k = match ty {
            Ty::Float => 0,
            Ty::Int => 1,
            Ty::Bool => 2,
        };
        let slot = self.n[k];
        self.n[k] += 1;
        self.scope
            .push((name.to_string(), Binding::Local { ty, slot, constant }));
        slot
    }

    fn set(slot: u32, v: V) -> St {
        match v {
            V::F(x) => St::SetF(slot, x),
            V::I(x) => St::SetI(slot, x),
            V::B(x) => St::SetB(slot, x),
            _ => unreachable!("only typed values are stored"),
        }
    }

    // ----- statements -----

    /// A block whose value is the function's result: every path must end in
    /// a number.
    fn tail_block(
        &mut self,
        stmts: &[Stmt],
        end: Position,
        out: &mut Vec<St>,
    ) -> Result<(), String> {
        let mark = self.scope.len();
        let r = self.tail_block_inner(stmts, end, out);
        self.scope.truncate(mark);
        r
    }

    fn tail_block_inner(
        &mut self,
        stmts: &[Stmt],
        end: Position,
        out: &mut Vec<St>,
    ) -> Result<(), String> {
        let Some((last, init)) = stmts.split_last() else {
            return fail(
                end,
                "the function must end with a number, but this block is empty (it returns ())",
            );
        };
        for s in init {
            if self.stmt(s, out)? {
                return Ok(());
            }
        }
        self.tail_stmt(last, end, out)
    }

    fn tail_stmt(&mut self, s: &Stmt, end: Position, out: &mut Vec<St>) -> Result<(), String> {
        match s {
            Stmt::Expr(e) => match &**e {
                Expr::Stmt(block) => self.tail_block(block.statements(), block.end_position(), out),
                e => {
                    let v = self.value(e)?;
                    out.push(St::Return(self.result(v, e.start_position())?));
                    Ok(())
                }
            },
            Stmt::FnCall(fc, pos) => {
                let v = self.fn_call(fc, *pos)?;
                out.push(St::Return(self.result(v, *pos)?));
                Ok(())
            }
            Stmt::If(flow, pos) => {
                let cond = self.cond(&flow.expr)?;
                if flow.branch.statements().is_empty() {
                    return fail(
                        *pos,
                        "the function ends with an `if` without `else`; it would return () when the condition is false",
                    );
                }
                let mut a = Vec::new();
                self.tail_block(flow.body.statements(), flow.body.end_position(), &mut a)?;
                let mut b = Vec::new();
                self.tail_block(flow.branch.statements(), flow.branch.end_position(), &mut b)?;
                out.push(St::If(Box::new((
                    cond,
                    a.into_boxed_slice(),
                    b.into_boxed_slice(),
                ))));
                Ok(())
            }
            Stmt::Block(block) => self.tail_block(block.statements(), block.end_position(), out),
            Stmt::Return(..) => {
                self.stmt(s, out)?;
                Ok(())
            }
            Stmt::Var(_, _, pos) | Stmt::Noop(pos) => {
                self.stmt(s, out)?;
                fail(*pos, "the function must end with a number, but it ends with a statement (it returns ())")
            }
            Stmt::Assignment(x) => {
                self.stmt(s, out)?;
                fail(x.0.position(), "the function must end with a number, but it ends with an assignment (it returns ())")
            }
            _ => {
                self.stmt(s, out)?;
                fail(end, "the function must end with a number")
            }
        }
    }

    /// The function's return value as a float (integers convert as the
    /// interpreter's caller converts them).
    fn result(&self, v: V, pos: Position) -> Result<FE, String> {
        match v {
            V::F(x) => Ok(x),
            V::I(x) => Ok(f_of_i(x)),
            other => fail(
                pos,
                format!(
                    "the energy function must return a number, not {}",
                    other.describe()
                ),
            ),
        }
    }

    /// A block of statements whose value is discarded; returns within it are
    /// allowed (unless inside an expression).
    fn stmt_block(&mut self, stmts: &[Stmt]) -> Result<Box<[St]>, String> {
        let mark = self.scope.len();
        let mut out = Vec::new();
        let r = (|| {
            for s in stmts {
                if self.stmt(s, &mut out)? {
                    break;
                }
            }
            Ok(())
        })();
        self.scope.truncate(mark);
        r.map(|_| out.into_boxed_slice())
    }

    /// Compile one statement; `true` when it always returns (what follows is
    /// unreachable).
    fn stmt(&mut self, s: &Stmt, out: &mut Vec<St>) -> Result<bool, String> {
        match s {
            Stmt::Noop(_) => {}
            Stmt::Var(x, flags, pos) => {
                if flags.contains(ASTFlags::EXPORTED) {
                    return unsupported(*pos, "`export` is");
                }
                let (ident, init, _) = &**x;
                if matches!(init, Expr::Unit(_)) {
                    return unsupported(*pos, format!("`let {}` without a value is", ident.name));
                }
                let v = self.value(init)?;
                let Some(ty) = v.ty() else {
                    return unsupported(
                        *pos,
                        format!(
                            "storing {} in the variable `{}` is",
                            v.describe(),
                            ident.name
                        ),
                    );
                };
                let slot = self.declare(&ident.name, ty, flags.contains(ASTFlags::CONSTANT));
                out.push(Self::set(slot, v));
            }
            Stmt::Assignment(x) => {
                let (op, bin) = &**x;
                let pos = op.position();
                let Expr::Variable(var, _, vpos) = &bin.lhs else {
                    return unsupported(pos, "assigning to anything but a local variable is");
                };
                if !var.2.is_empty() {
                    return unsupported(*vpos, "assigning to a module variable is");
                }
                let name = var.1.as_str();
                let (ty, slot) = match self.lookup(name) {
                    Some(Binding::Local { constant: true, .. }) => {
                        return fail(*vpos, format!("cannot assign to the constant `{name}`"));
                    }
                    Some(Binding::Local { ty, slot, .. }) => (ty, slot),
                    Some(_) => {
                        return unsupported(*vpos, format!("assigning to the argument `{name}` is"))
                    }
                    None => {
                        return fail(
                            *vpos,
                            format!("variable `{name}` is not defined in the function"),
                        )
                    }
                };
                let rhs = self.value(&bin.rhs)?;
                let v = match op.get_op_assignment_info() {
                    None => rhs,
                    Some((_, _, _, _, _, base)) => {
                        let cur = match ty {
                            Ty::Float => V::F(FE::Local(slot)),
                            Ty::Int => V::I(IE::Local(slot)),
                            Ty::Bool => V::B(BE::Local(slot)),
                        };
                        self.binary(base, cur, rhs, pos)?
                    }
                };
                match v.ty() {
                    Some(t) if t == ty => out.push(Self::set(slot, v)),
                    Some(t) => {
                        return unsupported(
                            pos,
                            format!(
                                "changing the type of `{name}` from {} to {} is (write float literals such as `0.0` for float variables)",
                                ty.name(),
                                t.name()
                            ),
                        )
                    }
                    None => return unsupported(pos, format!("storing {} in `{name}` is", v.describe())),
                }
            }
            Stmt::Expr(e) => match &**e {
                Expr::Stmt(block) => return self.inline_block(block.statements(), out),
                e => {
                    let v = self.value(e)?;
                    Self::discard(v, out);
                }
            },
            Stmt::FnCall(fc, pos) => {
                let v = self.fn_call(fc, *pos)?;
                Self::discard(v, out);
            }
            Stmt::Block(block) => return self.inline_block(block.statements(), out),
            Stmt::If(flow, _) => {
                let cond = self.cond(&flow.expr)?;
                let a = self.stmt_block(flow.body.statements())?;
                let b = self.stmt_block(flow.branch.statements())?;
                match cond {
                    BE::Const(true) => out.extend(a.into_vec()),
                    BE::Const(false) => out.extend(b.into_vec()),
                    cond => out.push(St::If(Box::new((cond, a, b)))),
                }
            }
            Stmt::Return(value, flags, pos) => {
                if flags.contains(ASTFlags::BREAK) {
                    return unsupported(*pos, "`throw` is");
                }
                if self.in_expr > 0 {
                    return unsupported(*pos, "`return` inside an expression is");
                }
                let Some(e) = value else {
                    return fail(*pos, "`return` without a value returns (), not a number");
                };
                let v = self.value(e)?;
                out.push(St::Return(self.result(v, *pos)?));
                return Ok(true);
            }
            Stmt::While(flow, pos) => {
                return unsupported(
                    *pos,
                    if matches!(flow.expr, Expr::Unit(_)) {
                        "`loop` loops are"
                    } else {
                        "`while` loops are"
                    },
                )
            }
            Stmt::Do(_, _, pos) => return unsupported(*pos, "`do` loops are"),
            Stmt::For(_, pos) => return unsupported(*pos, "`for` loops are"),
            Stmt::Switch(_, pos) => return unsupported(*pos, "`switch` is"),
            Stmt::TryCatch(_, pos) => return unsupported(*pos, "`try`/`catch` is"),
            Stmt::BreakLoop(_, _, pos) => return unsupported(*pos, "`break`/`continue` is"),
            Stmt::Share(x) => {
                let pos = x.first().map(|(i, _)| i.pos).unwrap_or(Position::NONE);
                return unsupported(pos, "closures (capturing variables) are");
            }
            other => return unsupported(other.position(), "this statement is"),
        }
        Ok(false)
    }

    /// A nested block in statement position: its own scope, returns allowed.
    fn inline_block(&mut self, stmts: &[Stmt], out: &mut Vec<St>) -> Result<bool, String> {
        let mark = self.scope.len();
        let r = (|| {
            for s in stmts {
                if self.stmt(s, out)? {
                    return Ok(true);
                }
            }
            Ok(false)
        })();
        self.scope.truncate(mark);
        r
    }

    /// An expression statement: its value is dropped, but it is still
    /// evaluated (integer arithmetic in it can fail, as in the interpreter).
    fn discard(v: V, out: &mut Vec<St>) {
        match v {
            V::F(FE::Const(_) | FE::Local(_))
            | V::I(IE::Const(_) | IE::Local(_))
            | V::B(BE::Const(_) | BE::Local(_)) => {}
            V::F(x) => out.push(St::EvalF(x)),
            V::I(x) => out.push(St::EvalI(x)),
            V::B(x) => out.push(St::EvalB(x)),
            _ => {}
        }
    }

    /// A condition (must be a bool).
    fn cond(&mut self, e: &Expr) -> Result<BE, String> {
        match self.value(e)? {
            V::B(b) => Ok(b),
            other => fail(
                e.start_position(),
                format!(
                    "a condition must be a bool, not {} (the interpreter fails here too)",
                    other.describe()
                ),
            ),
        }
    }

    // ----- expressions -----

    /// A block used as a value (`let x = if … { … } else { … };`, `{ …; v }`).
    fn value_block(&mut self, stmts: &[Stmt], end: Position) -> Result<V, String> {
        let mark = self.scope.len();
        self.in_expr += 1;
        let r = self.value_block_inner(stmts, end);
        self.in_expr -= 1;
        self.scope.truncate(mark);
        r
    }

    fn value_block_inner(&mut self, stmts: &[Stmt], end: Position) -> Result<V, String> {
        let Some((last, init)) = stmts.split_last() else {
            return unsupported(end, "an empty block (its value is ()) is");
        };
        let mut pre = Vec::new();
        for s in init {
            self.stmt(s, &mut pre)?;
        }
        let v = match last {
            Stmt::Expr(e) => match &**e {
                Expr::Stmt(block) => self.value_block(block.statements(), block.end_position())?,
                e => self.value(e)?,
            },
            Stmt::FnCall(fc, pos) => self.fn_call(fc, *pos)?,
            Stmt::Block(block) => self.value_block(block.statements(), block.end_position())?,
            Stmt::If(flow, pos) => {
                let cond = self.cond(&flow.expr)?;
                if flow.branch.statements().is_empty() {
                    return unsupported(
                        *pos,
                        "an `if` without `else` used as a value (it can be ()) is",
                    );
                }
                let a = self.value_block(flow.body.statements(), flow.body.end_position())?;
                let b = self.value_block(flow.branch.statements(), flow.branch.end_position())?;
                match cond {
                    BE::Const(true) => a,
                    BE::Const(false) => b,
                    cond => match (a, b) {
                        (V::F(a), V::F(b)) => V::F(FE::If(Box::new((cond, a, b)))),
                        (V::I(a), V::I(b)) => V::I(IE::If(Box::new((cond, a, b)))),
                        (V::B(a), V::B(b)) => V::B(BE::If(Box::new((cond, a, b)))),
                        (a, b) => {
                            return unsupported(
                                *pos,
                                format!(
                                    "an `if` whose branches have different types ({} and {}) is",
                                    a.describe(),
                                    b.describe()
                                ),
                            )
                        }
                    },
                }
            }
            other => {
                self.stmt(other, &mut pre)?;
                return unsupported(
                    other.position(),
                    "a block ending with a statement (its value is ()) used as a value is",
                );
            }
        };
        if pre.is_empty() {
            return Ok(v);
        }
        let pre = pre.into_boxed_slice();
        Ok(match v {
            V::F(x) => V::F(FE::Block(Box::new((pre, x)))),
            V::I(x) => V::I(IE::Block(Box::new((pre, x)))),
            V::B(x) => V::B(BE::Block(Box::new((pre, x)))),
            other => other,
        })
    }

    fn value(&mut self, e: &Expr) -> Result<V, String> {
        match e {
            Expr::FloatConstant(x, _) => Ok(V::F(FE::Const(**x))),
            Expr::IntegerConstant(x, _) => Ok(V::I(IE::Const(*x))),
            Expr::BoolConstant(x, _) => Ok(V::B(BE::Const(*x))),
            Expr::DynamicConstant(d, pos) => Self::constant(d, *pos, "this constant"),
            Expr::Variable(x, _, pos) => {
                if !x.2.is_empty() {
                    return unsupported(*pos, format!("the module variable `{}::{}` is", x.2, x.1));
                }
                let name = x.1.as_str();
                match self.lookup(name) {
                    Some(Binding::Node) => Ok(V::Node),
                    Some(Binding::Mesh) => Ok(V::Mesh),
                    Some(Binding::Params) => match self.params.read_lock::<Map>() {
                        Some(m) => Ok(V::Map(m.clone(), name.to_string())),
                        None => fail(
                            *pos,
                            format!("the params argument `{name}` is {}, not an object map", super::convert::type_name(&self.params)),
                        ),
                    },
                    Some(Binding::Local { ty: Ty::Float, slot, .. }) => Ok(V::F(FE::Local(slot))),
                    Some(Binding::Local { ty: Ty::Int, slot, .. }) => Ok(V::I(IE::Local(slot))),
                    Some(Binding::Local { ty: Ty::Bool, slot, .. }) => Ok(V::B(BE::Local(slot))),
                    None => fail(
                        *pos,
                        format!(
                            "variable `{name}` is not defined in the function (a function cannot see variables or constants defined outside it)"
                        ),
                    ),
                }
            }
            Expr::Stmt(block) => self.value_block(block.statements(), block.end_position()),
            Expr::FnCall(fc, pos) => self.fn_call(fc, *pos),
            Expr::Dot(x, flags, pos) => {
                let root = self.value(&x.lhs)?;
                self.chain(root, false, &x.rhs, *flags, *pos)
            }
            Expr::Index(x, flags, pos) => {
                let root = self.value(&x.lhs)?;
                self.chain(root, true, &x.rhs, *flags, *pos)
            }
            Expr::And(xs, pos) | Expr::Or(xs, pos) => {
                let mut v = Vec::with_capacity(xs.len());
                for x in xs.iter() {
                    match self.value(x)? {
                        V::B(b) => v.push(b),
                        other => {
                            return fail(
                                *pos,
                                format!(
                                    "`&&`/`||` need bools, not {} (the interpreter fails here too)",
                                    other.describe()
                                ),
                            )
                        }
                    }
                }
                let v = v.into_boxed_slice();
                Ok(V::B(if matches!(e, Expr::And(..)) {
                    BE::And(v)
                } else {
                    BE::Or(v)
                }))
            }
            Expr::Coalesce(_, pos) => unsupported(*pos, "`??` is"),
            Expr::StringConstant(_, pos)
            | Expr::InterpolatedString(_, pos)
            | Expr::CharConstant(_, pos) => unsupported(*pos, "strings are"),
            Expr::Array(_, pos) => unsupported(*pos, "arrays are"),
            Expr::Map(_, pos) => unsupported(*pos, "object maps are"),
            Expr::Unit(pos) => unsupported(*pos, "`()` is"),
            Expr::ThisPtr(pos) => unsupported(*pos, "`this` is"),
            other => unsupported(other.start_position(), "this expression is"),
        }
    }

    /// A constant (a folded literal, or a value from params).
    fn constant(d: &Dynamic, pos: Position, what: &str) -> Result<V, String> {
        let d = d.flatten_clone();
        if let Ok(x) = d.as_float() {
            Ok(V::F(FE::Const(x)))
        } else if let Ok(x) = d.as_int() {
            Ok(V::I(IE::Const(x)))
        } else if let Ok(x) = d.as_bool() {
            Ok(V::B(BE::Const(x)))
        } else {
            let kind = if d.is_array() {
                "an array"
            } else if d.is_map() {
                "an object map"
            } else if d.is_string() || d.is_char() {
                "a string"
            } else if d.is_unit() {
                "()"
            } else {
                super::convert::type_name(&d)
            };
            fail(pos, format!("{what} is {kind}; the native evaluator supports only numbers and bools (arrays, strings and maps are not supported)"))
        }
    }

    /// Follow a `.` / `[]` chain from `cur` (Rhai nests chains to the right:
    /// an index that is not the last link holds the rest of the chain with the
    /// index expression on its left).
    fn chain(
        &mut self,
        cur: V,
        index: bool,
        rhs: &Expr,
        flags: ASTFlags,
        pos: Position,
    ) -> Result<V, String> {
        if flags.contains(ASTFlags::NEGATED) {
            return unsupported(pos, "`?.` / `?[` are");
        }
        if index {
            if flags.contains(ASTFlags::BREAK) {
                return self.index(cur, rhs, pos);
            }
            match rhs {
                Expr::Dot(x, f2, p2) => {
                    let c = self.index(cur, &x.lhs, pos)?;
                    self.chain(c, false, &x.rhs, *f2, *p2)
                }
                Expr::Index(x, f2, p2) => {
                    let c = self.index(cur, &x.lhs, pos)?;
                    self.chain(c, true, &x.rhs, *f2, *p2)
                }
                other => self.index(cur, other, pos),
            }
        } else {
            match rhs {
                Expr::Dot(x, f2, p2) => {
                    let c = self.dot_step(cur, &x.lhs)?;
                    self.chain(c, false, &x.rhs, *f2, *p2)
                }
                Expr::Index(x, f2, p2) => {
                    let c = self.dot_step(cur, &x.lhs)?;
                    self.chain(c, true, &x.rhs, *f2, *p2)
                }
                other => self.dot_step(cur, other),
            }
        }
    }

    /// One `.property` or `.method(…)`.
    fn dot_step(&mut self, cur: V, e: &Expr) -> Result<V, String> {
        match e {
            Expr::Property(p, pos) => self.property(cur, p.2.as_str(), *pos),
            Expr::MethodCall(fc, pos) => {
                match cur {
                    V::Mesh if fc.name == "node" => {
                        return unsupported(*pos, "`mesh.node(j)` (reading other nodes) is");
                    }
                    V::Node | V::Mesh | V::Map(..) | V::Arr(_) => {
                        return unsupported(
                            *pos,
                            format!("calling `{}` on {} is", fc.name, cur.describe()),
                        );
                    }
                    _ => {}
                }
                let mut args = Vec::with_capacity(fc.args.len() + 1);
                args.push(cur);
                for a in fc.args.iter() {
                    args.push(self.value(a)?);
                }
                self.call(fc.name.as_str(), args, *pos)
            }
            other => unsupported(other.start_position(), "this `.` expression is"),
        }
    }

    fn property(&mut self, cur: V, name: &str, pos: Position) -> Result<V, String> {
        match cur {
            V::Node => Ok(match name {
                "area" => V::F(FE::Node(NodeF::Area)),
                "volume" => V::F(FE::Node(NodeF::Volume)),
                "unit_bending_energy" => V::F(FE::Node(NodeF::UnitBending)),
                "mean_curvature" => V::F(FE::Node(NodeF::MeanCurvature)),
                "c0" => V::F(FE::Node(NodeF::C0)),
                "energy" => V::F(FE::Node(NodeF::Energy)),
                "x" => V::F(FE::Node(NodeF::Pos(0))),
                "y" => V::F(FE::Node(NodeF::Pos(1))),
                "z" => V::F(FE::Node(NodeF::Pos(2))),
                "id" => V::I(IE::NodeId),
                "valence" => V::I(IE::NodeValence),
                "frame" => V::B(BE::NodeFrame),
                "pos" => V::Arr(Arr::Pos),
                "curvature" => V::Arr(Arr::Curvature),
                "normal" => V::Arr(Arr::Normal),
                "neighbours" => {
                    return unsupported(pos, "`node.neighbours` (an array of other nodes) is")
                }
                other => return fail(pos, format!("a node has no property `{other}`")),
            }),
            V::Mesh => Ok(match name {
                "area" => V::F(FE::Mesh(MeshF::Area)),
                "volume" => V::F(FE::Mesh(MeshF::Volume)),
                "unit_bending_energy" => V::F(FE::Mesh(MeshF::UnitBending)),
                "helfrich_sum" => V::F(FE::Mesh(MeshF::Helfrich)),
                "reduced_volume" => V::F(FE::Mesh(MeshF::ReducedVolume)),
                "nodes" => V::I(IE::MeshNodes),
                "edges" | "triangles" => return unsupported(pos, format!("`mesh.{name}` is")),
                other => return fail(pos, format!("the mesh has no property `{other}`")),
            }),
            V::Map(m, what) => self.map_key(&m, &what, name, pos),
            V::F(x) => {
                let f1 = match name {
                    "floor" => F1::Floor,
                    "ceiling" => F1::Ceiling,
                    "round" => F1::Round,
                    "int" => F1::Trunc,
                    "fraction" => F1::Fract,
                    "is_nan" | "is_finite" | "is_infinite" | "is_zero" => {
                        let p = match name {
                            "is_nan" => FPred::Nan,
                            "is_finite" => FPred::Finite,
                            "is_infinite" => FPred::Infinite,
                            _ => FPred::Zero,
                        };
                        return Ok(V::B(BE::FPred(p, Box::new(x))));
                    }
                    other => return unsupported(pos, format!("the float property `{other}` is")),
                };
                Ok(V::F(f_1(f1, x)))
            }
            V::I(x) => {
                let p = match name {
                    "is_zero" => IPred::Zero,
                    "is_odd" => IPred::Odd,
                    "is_even" => IPred::Even,
                    other => return unsupported(pos, format!("the int property `{other}` is")),
                };
                Ok(V::B(BE::IPred(p, Box::new(x))))
            }
            other => unsupported(pos, format!("reading `{name}` of {} is", other.describe())),
        }
    }

    fn map_key(&self, m: &Map, what: &str, key: &str, pos: Position) -> Result<V, String> {
        let Some(v) = m.get(key) else {
            let r = fail(
                pos,
                format!(
                    "`{what}.{key}`: the energy's params have no key `{key}`; valid keys: {}",
                    if m.is_empty() {
                        "none (the params map is empty)".to_string()
                    } else {
                        m.keys().map(|k| k.as_str()).collect::<Vec<_>>().join(", ")
                    }
                ),
            );
            if let Err(msg) = &r {
                self.missing_key
                    .borrow_mut()
                    .get_or_insert_with(|| msg.clone());
            }
            return r;
        };
        let v = v.flatten_clone();
        if let Some(inner) = v.read_lock::<Map>() {
            return Ok(V::Map(inner.clone(), format!("{what}.{key}")));
        }
        Self::constant(&v, pos, &format!("`{what}.{key}`"))
    }

    fn index(&mut self, cur: V, idx: &Expr, pos: Position) -> Result<V, String> {
        match cur {
            V::Map(m, what) => match idx {
                Expr::StringConstant(s, p) => self.map_key(&m, &what, s.as_str(), *p),
                _ => unsupported(pos, "indexing params with a computed key is"),
            },
            V::Arr(a) => {
                let k = match idx {
                    Expr::IntegerConstant(k, _) => *k,
                    _ => return unsupported(pos, "indexing a node array with a computed index is"),
                };
                // Rhai arrays: negative indices count from the end.
                let k = match k {
                    0..=2 => k as u8,
                    -3..=-1 => (k + 3) as u8,
                    _ => return fail(pos, format!("index {k} is out of bounds for a 3-vector")),
                };
                Ok(V::F(FE::Node(match a {
                    Arr::Pos => NodeF::Pos(k),
                    Arr::Curvature => NodeF::Curvature(k),
                    Arr::Normal => NodeF::Normal(k),
                })))
            }
            other => unsupported(pos, format!("indexing {} is", other.describe())),
        }
    }

    fn num(v: V, what: &str, pos: Position) -> Result<Num, String> {
        match v {
            V::F(x) => Ok(Num::F(x)),
            V::I(x) => Ok(Num::I(x)),
            other => unsupported(pos, format!("{what} on {} is", other.describe())),
        }
    }

    fn float(v: V, what: &str, pos: Position) -> Result<FE, String> {
        match v {
            V::F(x) => Ok(x),
            V::I(_) => fail(
                pos,
                format!("{what} needs a float, not an int (Rhai has no integer version: write e.g. `4.0`, or use `to_float`)"),
            ),
            other => unsupported(pos, format!("{what} on {} is", other.describe())),
        }
    }

    fn fn_call(&mut self, fc: &FnCallExpr, pos: Position) -> Result<V, String> {
        if fc.is_qualified() {
            return unsupported(
                pos,
                format!(
                    "the namespace-qualified call `{}::{}` is",
                    fc.namespace, fc.name
                ),
            );
        }
        let name = fc.name.as_str();
        let is_op = fc.is_operator_call();
        if is_op && fc.args.len() == 1 {
            let a = self.value(&fc.args[0])?;
            return self.unary(name, a, pos);
        }
        if is_op && fc.args.len() == 2 {
            let a = self.value(&fc.args[0])?;
            let b = self.value(&fc.args[1])?;
            return self.binary(name, a, b, pos);
        }
        let mut args = Vec::with_capacity(fc.args.len());
        for a in fc.args.iter() {
            args.push(self.value(a)?);
        }
        self.call(name, args, pos)
    }

    fn unary(&mut self, op: &str, a: V, pos: Position) -> Result<V, String> {
        match (op, a) {
            ("-", V::F(x)) => Ok(V::F(match x {
                FE::Const(c) => FE::Const(-c),
                x => FE::Neg(Box::new(x)),
            })),
            ("-", V::I(x)) => Ok(V::I(i_1(I1::Neg, x, line_no(pos)))),
            ("+", V::F(x)) => Ok(V::F(x)),
            ("+", V::I(x)) => Ok(V::I(x)),
            ("!", V::B(x)) => Ok(V::B(match x {
                BE::Const(c) => BE::Const(!c),
                x => BE::Not(Box::new(x)),
            })),
            (op, a) => unsupported(pos, format!("the operator `{op}` on {} is", a.describe())),
        }
    }

    fn binary(&mut self, op: &str, a: V, b: V, pos: Position) -> Result<V, String> {
        let line = line_no(pos);
        if let Some(c) = Cmp::of(op) {
            return Ok(V::B(match (a, b) {
                (V::I(x), V::I(y)) => match (&x, &y) {
                    (IE::Const(p), IE::Const(q)) => BE::Const(c.exact(*p, *q)),
                    _ => BE::CmpI(c, Box::new((x, y))),
                },
                (V::B(x), V::B(y)) => match (&x, &y) {
                    (BE::Const(p), BE::Const(q)) => BE::Const(c.exact(*p, *q)),
                    _ => BE::CmpB(c, Box::new((x, y))),
                },
                (a, b) => {
                    let x = Self::num(a, &format!("`{op}`"), pos)?;
                    let y = Self::num(b, &format!("`{op}`"), pos)?;
                    let (x, y) = (Self::as_f(x), Self::as_f(y));
                    match (&x, &y) {
                        (FE::Const(p), FE::Const(q)) => BE::Const(c.floats(*p, *q)),
                        _ => BE::CmpF(c, Box::new((x, y))),
                    }
                }
            }));
        }
        match op {
            "+" | "-" | "*" | "/" | "%" | "**" => {
                let x = Self::num(a, &format!("`{op}`"), pos)?;
                let y = Self::num(b, &format!("`{op}`"), pos)?;
                Ok(match (x, y) {
                    (Num::I(x), Num::I(y)) => {
                        let iop = match op {
                            "+" => IOp::Add,
                            "-" => IOp::Sub,
                            "*" => IOp::Mul,
                            "/" => IOp::Div,
                            "%" => IOp::Rem,
                            _ => IOp::Pow,
                        };
                        V::I(i_bin(iop, x, y, line))
                    }
                    (x, y) => V::F(f_bin(op, Self::as_f(x), Self::as_f(y))),
                })
            }
            "&" | "|" | "^" => match (a, b) {
                (V::B(x), V::B(y)) => {
                    let bop = match op {
                        "&" => BOp::And,
                        "|" => BOp::Or,
                        _ => BOp::Xor,
                    };
                    Ok(V::B(BE::Bit(bop, Box::new((x, y)))))
                }
                (V::I(x), V::I(y)) => {
                    let iop = match op {
                        "&" => IOp::And,
                        "|" => IOp::Or,
                        _ => IOp::Xor,
                    };
                    Ok(V::I(i_bin(iop, x, y, line)))
                }
                (a, b) => unsupported(
                    pos,
                    format!("`{op}` on {} and {} is", a.describe(), b.describe()),
                ),
            },
            _ => unsupported(pos, format!("the operator `{op}` is")),
        }
    }

    fn as_f(x: Num) -> FE {
        match x {
            Num::F(x) => x,
            Num::I(x) => f_of_i(x),
        }
    }

    /// A function call (free or method syntax; `args` includes the object).
    fn call(&mut self, name: &str, mut args: Vec<V>, pos: Position) -> Result<V, String> {
        if self.script_fns.contains(&(name.to_string(), args.len())) {
            return unsupported(
                pos,
                format!("calls to other script functions (`{name}`) are"),
            );
        }
        let n = args.len();
        let what = format!("`{name}`");
        let line = line_no(pos);
        let f1 = match name {
            "sqrt" => Some(F1::Sqrt),
            "exp" => Some(F1::Exp),
            "ln" => Some(F1::Ln),
            "log" if n == 1 => Some(F1::Log10),
            "sin" => Some(F1::Sin),
            "cos" => Some(F1::Cos),
            "tan" => Some(F1::Tan),
            "sinh" => Some(F1::Sinh),
            "cosh" => Some(F1::Cosh),
            "tanh" => Some(F1::Tanh),
            "asin" => Some(F1::Asin),
            "acos" => Some(F1::Acos),
            "atan" if n == 1 => Some(F1::Atan),
            "asinh" => Some(F1::Asinh),
            "acosh" => Some(F1::Acosh),
            "atanh" => Some(F1::Atanh),
            "floor" => Some(F1::Floor),
            "ceiling" => Some(F1::Ceiling),
            "round" => Some(F1::Round),
            "int" => Some(F1::Trunc),
            "fraction" => Some(F1::Fract),
            "to_radians" => Some(F1::ToRadians),
            "to_degrees" => Some(F1::ToDegrees),
            "sqr" => Some(F1::Sqr),
            _ => None,
        };
        if let Some(f) = f1 {
            if n != 1 {
                return fail(pos, format!("{what} takes one argument, got {n}"));
            }
            let x = Self::float(args.pop().unwrap(), &what, pos)?;
            return Ok(V::F(f_1(f, x)));
        }
        match (name, n) {
            ("PI", 0) => Ok(V::F(FE::Const(std::f64::consts::PI))),
            ("E", 0) => Ok(V::F(FE::Const(std::f64::consts::E))),
            ("log" | "atan" | "hypot", 2) => {
                let y = Self::float(args.pop().unwrap(), &what, pos)?;
                let x = Self::float(args.pop().unwrap(), &what, pos)?;
                let f = match name {
                    "log" => F2::Log,
                    "atan" => F2::Atan2,
                    _ => F2::Hypot,
                };
                Ok(V::F(f_2(f, x, y)))
            }
            ("min" | "max", 2) => {
                let y = Self::num(args.pop().unwrap(), &what, pos)?;
                let x = Self::num(args.pop().unwrap(), &what, pos)?;
                let max = name == "max";
                Ok(match (x, y) {
                    (Num::I(x), Num::I(y)) => {
                        V::I(i_bin(if max { IOp::Max } else { IOp::Min }, x, y, line))
                    }
                    (x, y) => V::F(f_2(
                        if max { F2::Max } else { F2::Min },
                        Self::as_f(x),
                        Self::as_f(y),
                    )),
                })
            }
            ("abs", 1) => Ok(match Self::num(args.pop().unwrap(), &what, pos)? {
                Num::F(x) => V::F(f_1(F1::Abs, x)),
                Num::I(x) => V::I(i_1(I1::Abs, x, line)),
            }),
            ("sign", 1) => Ok(V::I(match Self::num(args.pop().unwrap(), &what, pos)? {
                Num::F(x) => i_of_f(FToI::Sign, x, line),
                Num::I(x) => i_1(I1::Sign, x, line),
            })),
            ("to_float", 1) => Ok(V::F(Self::as_f(Self::num(
                args.pop().unwrap(),
                &what,
                pos,
            )?))),
            ("to_int", 1) => Ok(V::I(match Self::num(args.pop().unwrap(), &what, pos)? {
                Num::F(x) => i_of_f(FToI::ToInt, x, line),
                Num::I(x) => x,
            })),
            ("is_nan" | "is_finite" | "is_infinite", 1) => {
                let x = Self::float(args.pop().unwrap(), &what, pos)?;
                let p = match name {
                    "is_nan" => FPred::Nan,
                    "is_finite" => FPred::Finite,
                    _ => FPred::Infinite,
                };
                Ok(V::B(BE::FPred(p, Box::new(x))))
            }
            ("is_zero", 1) => Ok(V::B(match Self::num(args.pop().unwrap(), &what, pos)? {
                Num::F(x) => BE::FPred(FPred::Zero, Box::new(x)),
                Num::I(x) => BE::IPred(IPred::Zero, Box::new(x)),
            })),
            ("is_odd" | "is_even", 1) => match args.pop().unwrap() {
                V::I(x) => Ok(V::B(BE::IPred(
                    if name == "is_odd" {
                        IPred::Odd
                    } else {
                        IPred::Even
                    },
                    Box::new(x),
                ))),
                other => unsupported(pos, format!("{what} on {} is", other.describe())),
            },
            ("print" | "debug", _) => unsupported(pos, format!("{what} is")),
            _ => unsupported(
                pos,
                format!(
                    "calls to {what} with {n} argument{} are",
                    if n == 1 { "" } else { "s" }
                ),
            ),
        }
    }
}
