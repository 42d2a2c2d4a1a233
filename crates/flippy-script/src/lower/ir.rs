//! The typed tree the front end builds: float, int and bool expressions and
//! statements over fixed local slots, and constructors that fold constant
//! subtrees with the same functions the evaluator uses.

use super::builtins::{
    BoolBitOp, Comparison, FloatFn1, FloatFn2, FloatPredicate, FloatToInt, IntBinOp, IntPredicate,
    IntUnOp, MeshQuantity, NodeQuantity,
};
use rhai::INT;

/// A float-valued expression.
#[derive(Debug)]
pub(super) enum FloatExpr {
    Const(f64),
    Local(u32),
    Mesh(MeshQuantity),
    /// `mesh.integrated_mean_curvature` (`true`: `mesh.delta_a`), which fails on a
    /// framed patch; the `u32` is its source line.
    MeanCurvature(bool, u32),
    Node(NodeQuantity),
    Int(Box<IntExpr>),
    Add(Box<(FloatExpr, FloatExpr)>),
    Sub(Box<(FloatExpr, FloatExpr)>),
    Mul(Box<(FloatExpr, FloatExpr)>),
    Div(Box<(FloatExpr, FloatExpr)>),
    Neg(Box<FloatExpr>),
    FloatFn1(FloatFn1, Box<FloatExpr>),
    FloatFn2(FloatFn2, Box<(FloatExpr, FloatExpr)>),
    If(Box<(BoolExpr, FloatExpr, FloatExpr)>),
    Block(Box<(Box<[Statement]>, FloatExpr)>),
}

/// An integer-valued expression; `u32` fields are source lines for errors.
#[derive(Debug)]
pub(super) enum IntExpr {
    Const(INT),
    Local(u32),
    MeshNodes,
    NodeId,
    NodeValence,
    NodeSpecies,
    Bin(IntBinOp, Box<(IntExpr, IntExpr)>, u32),
    Un(IntUnOp, Box<IntExpr>, u32),
    FromF(FloatToInt, Box<FloatExpr>, u32),
    If(Box<(BoolExpr, IntExpr, IntExpr)>),
    Block(Box<(Box<[Statement]>, IntExpr)>),
}

/// A boolean-valued expression.
#[derive(Debug)]
pub(super) enum BoolExpr {
    Const(bool),
    Local(u32),
    NodeFrame,
    Not(Box<BoolExpr>),
    And(Box<[BoolExpr]>),
    Or(Box<[BoolExpr]>),
    Bit(BoolBitOp, Box<(BoolExpr, BoolExpr)>),
    CmpF(Comparison, Box<(FloatExpr, FloatExpr)>),
    CmpI(Comparison, Box<(IntExpr, IntExpr)>),
    CmpB(Comparison, Box<(BoolExpr, BoolExpr)>),
    FloatPredicate(FloatPredicate, Box<FloatExpr>),
    IntPredicate(IntPredicate, Box<IntExpr>),
    If(Box<(BoolExpr, BoolExpr, BoolExpr)>),
    Block(Box<(Box<[Statement]>, BoolExpr)>),
}

/// A list of statements.
pub(super) type Statements = Box<[Statement]>;

/// A statement.
#[derive(Debug)]
pub(super) enum Statement {
    SetF(u32, FloatExpr),
    SetI(u32, IntExpr),
    SetB(u32, BoolExpr),
    EvalF(FloatExpr),
    EvalI(IntExpr),
    EvalB(BoolExpr),
    If(Box<(BoolExpr, Statements, Statements)>),
    Return(FloatExpr),
}

// Constant-folding constructors: a subtree of constants is evaluated now with
// the same functions the evaluator uses, so the result is the same.

pub(super) fn float_binary(op: &str, a: FloatExpr, b: FloatExpr) -> FloatExpr {
    if let (FloatExpr::Const(x), FloatExpr::Const(y)) = (&a, &b) {
        let (x, y) = (*x, *y);
        let v = match op {
            "+" => x + y,
            "-" => x - y,
            "*" => x * y,
            "/" => x / y,
            "%" => x % y,
            _ => x.powf(y),
        };
        return FloatExpr::Const(v);
    }
    let ab = Box::new((a, b));
    match op {
        "+" => FloatExpr::Add(ab),
        "-" => FloatExpr::Sub(ab),
        "*" => FloatExpr::Mul(ab),
        "/" => FloatExpr::Div(ab),
        "%" => FloatExpr::FloatFn2(FloatFn2::Rem, ab),
        _ => FloatExpr::FloatFn2(FloatFn2::Pow, ab),
    }
}

pub(super) fn float_fn1(f: FloatFn1, a: FloatExpr) -> FloatExpr {
    match a {
        FloatExpr::Const(x) => FloatExpr::Const(f.apply(x)),
        a => FloatExpr::FloatFn1(f, Box::new(a)),
    }
}

pub(super) fn float_fn2(f: FloatFn2, a: FloatExpr, b: FloatExpr) -> FloatExpr {
    match (a, b) {
        (FloatExpr::Const(x), FloatExpr::Const(y)) => FloatExpr::Const(f.apply(x, y)),
        (a, b) => FloatExpr::FloatFn2(f, Box::new((a, b))),
    }
}

pub(super) fn int_binary(op: IntBinOp, a: IntExpr, b: IntExpr, line: u32) -> IntExpr {
    if let (IntExpr::Const(x), IntExpr::Const(y)) = (&a, &b) {
        if let Ok(v) = op.apply(*x, *y) {
            return IntExpr::Const(v);
        }
    }
    IntExpr::Bin(op, Box::new((a, b)), line)
}

pub(super) fn int_unary(op: IntUnOp, a: IntExpr, line: u32) -> IntExpr {
    if let IntExpr::Const(x) = a {
        if let Ok(v) = op.apply(x) {
            return IntExpr::Const(v);
        }
    }
    IntExpr::Un(op, Box::new(a), line)
}

pub(super) fn int_to_float(a: IntExpr) -> FloatExpr {
    match a {
        IntExpr::Const(x) => FloatExpr::Const(x as f64),
        a => FloatExpr::Int(Box::new(a)),
    }
}

pub(super) fn float_to_int(op: FloatToInt, a: FloatExpr, line: u32) -> IntExpr {
    if let FloatExpr::Const(x) = a {
        if let Ok(v) = op.apply(x) {
            return IntExpr::Const(v);
        }
    }
    IntExpr::FromF(op, Box::new(a), line)
}
