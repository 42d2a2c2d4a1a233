//! The evaluator: a flat register program ([`Op`]) and the loop that
//! executes it against a `&Membrane`, without allocation.

use super::builtins::{
    mean_curvature, mesh_quantity, node_quantity, BoolBitOp, Comparison, FloatFn1, FloatFn2,
    FloatPredicate, FloatToInt, IntBinOp, IntPredicate, IntUnOp, MeshQuantity, NodeQuantity,
};
use flippy_core::geometry::Membrane;
use rhai::INT;

/// A register: an index into the float, int or bool register file (locals,
/// then constants, then temporaries). Register files have [`REGISTERS`] entries,
/// so an index can never be out of bounds (and needs no check).
pub(super) type Reg = u8;

/// Registers per file.
pub(super) const REGISTERS: usize = 256;

/// A register file.
pub(super) type RegisterFile<T> = Box<[T; REGISTERS]>;

/// One instruction of the flat program the typed tree is translated to
/// (destination first; `u32` fields are jump targets or source lines).
#[derive(Debug, Clone, Copy)]
pub(super) enum Op {
    FArea(Reg),
    FVolume(Reg),
    FUnitBending(Reg),
    FMesh(Reg, MeshQuantity),
    /// M or (`true`) Δa; the `u32` is the source line for the framed-patch error.
    FMeanCurvature(Reg, bool, u32),
    FNode(Reg, NodeQuantity),
    FMov(Reg, Reg),
    FOfI(Reg, Reg),
    FAdd(Reg, Reg, Reg),
    FSub(Reg, Reg, Reg),
    FMul(Reg, Reg, Reg),
    FDiv(Reg, Reg, Reg),
    FNeg(Reg, Reg),
    FloatFn1(FloatFn1, Reg, Reg),
    FloatFn2(FloatFn2, Reg, Reg, Reg),
    INodes(Reg),
    INodeId(Reg),
    IValence(Reg),
    ISpecies(Reg),
    IMov(Reg, Reg),
    IBin(IntBinOp, Reg, Reg, Reg, u32),
    IUn(IntUnOp, Reg, Reg, u32),
    IOfF(FloatToInt, Reg, Reg, u32),
    BFrame(Reg),
    BMov(Reg, Reg),
    BNot(Reg, Reg),
    BBit(BoolBitOp, Reg, Reg, Reg),
    BCmpF(Comparison, Reg, Reg, Reg),
    BCmpI(Comparison, Reg, Reg, Reg),
    BCmpB(Comparison, Reg, Reg, Reg),
    BFPred(FloatPredicate, Reg, Reg),
    BIPred(IntPredicate, Reg, Reg),
    Jump(u32),
    JumpIf(Reg, u32),
    JumpIfNot(Reg, u32),
    Ret(Reg),
}

/// Execute a program for node `node` of `m`.
pub(super) fn execute(
    ops: &[Op],
    f: &mut [f64; REGISTERS],
    i: &mut [INT; REGISTERS],
    b: &mut [bool; REGISTERS],
    m: &Membrane,
    node: usize,
) -> Result<f64, RuntimeError> {
    let mut pc = 0;
    while let Some(&op) = ops.get(pc) {
        pc += 1;
        match op {
            Op::FArea(d) => f[d as usize] = m.area(),
            Op::FVolume(d) => f[d as usize] = m.volume(),
            Op::FUnitBending(d) => f[d as usize] = m.unit_bending_energy(),
            Op::FMesh(d, q) => f[d as usize] = mesh_quantity(m, q),
            Op::FMeanCurvature(d, reduced, line) => {
                f[d as usize] =
                    mean_curvature(m, reduced).map_err(|what| RuntimeError { what, line })?
            }
            Op::FNode(d, q) => f[d as usize] = node_quantity(m, node, q),
            Op::FMov(d, x) => f[d as usize] = f[x as usize],
            Op::FOfI(d, x) => f[d as usize] = i[x as usize] as f64,
            Op::FAdd(d, x, y) => f[d as usize] = f[x as usize] + f[y as usize],
            Op::FSub(d, x, y) => f[d as usize] = f[x as usize] - f[y as usize],
            Op::FMul(d, x, y) => f[d as usize] = f[x as usize] * f[y as usize],
            Op::FDiv(d, x, y) => f[d as usize] = f[x as usize] / f[y as usize],
            Op::FNeg(d, x) => f[d as usize] = -f[x as usize],
            Op::FloatFn1(g, d, x) => f[d as usize] = g.apply(f[x as usize]),
            Op::FloatFn2(g, d, x, y) => f[d as usize] = g.apply(f[x as usize], f[y as usize]),
            Op::INodes(d) => i[d as usize] = m.n_nodes() as INT,
            Op::INodeId(d) => i[d as usize] = node as INT,
            Op::IValence(d) => i[d as usize] = m.mesh().ring(node).len() as INT,
            Op::ISpecies(d) => i[d as usize] = m.species(node) as INT,
            Op::IMov(d, x) => i[d as usize] = i[x as usize],
            Op::IBin(g, d, x, y, line) => {
                i[d as usize] = g
                    .apply(i[x as usize], i[y as usize])
                    .map_err(|what| RuntimeError { what, line })?
            }
            Op::IUn(g, d, x, line) => {
                i[d as usize] = g
                    .apply(i[x as usize])
                    .map_err(|what| RuntimeError { what, line })?
            }
            Op::IOfF(g, d, x, line) => {
                i[d as usize] = g
                    .apply(f[x as usize])
                    .map_err(|what| RuntimeError { what, line })?
            }
            Op::BFrame(d) => b[d as usize] = m.mesh().is_frame(node),
            Op::BMov(d, x) => b[d as usize] = b[x as usize],
            Op::BNot(d, x) => b[d as usize] = !b[x as usize],
            Op::BBit(g, d, x, y) => {
                let (x, y) = (b[x as usize], b[y as usize]);
                b[d as usize] = match g {
                    BoolBitOp::And => x & y,
                    BoolBitOp::Or => x | y,
                    BoolBitOp::Xor => x ^ y,
                }
            }
            Op::BCmpF(c, d, x, y) => b[d as usize] = c.floats(f[x as usize], f[y as usize]),
            Op::BCmpI(c, d, x, y) => b[d as usize] = c.exact(i[x as usize], i[y as usize]),
            Op::BCmpB(c, d, x, y) => b[d as usize] = c.exact(b[x as usize], b[y as usize]),
            Op::BFPred(p, d, x) => {
                let x = f[x as usize];
                b[d as usize] = match p {
                    FloatPredicate::Nan => x.is_nan(),
                    FloatPredicate::Finite => x.is_finite(),
                    FloatPredicate::Infinite => x.is_infinite(),
                    FloatPredicate::Zero => x == 0.0,
                }
            }
            Op::BIPred(p, d, x) => {
                let x = i[x as usize];
                b[d as usize] = match p {
                    IntPredicate::Zero => x == 0,
                    IntPredicate::Odd => x % 2 != 0,
                    IntPredicate::Even => x % 2 == 0,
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
    Err(RuntimeError {
        what: "the function ended without a value",
        line: 0,
    })
}

/// A run-time error (integer arithmetic, or M on a framed patch).
#[derive(Debug, Clone, Copy)]
pub(super) struct RuntimeError {
    pub(super) what: &'static str,
    pub(super) line: u32,
}
