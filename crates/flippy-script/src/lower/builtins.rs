//! The built-in operations and quantities a lowered function uses: math
//! functions, Rhai's comparisons and checked integer arithmetic, and the mesh
//! and node quantities the arguments expose.
//!
//! Constant folding ([`ir`](super::ir)) and the evaluator ([`vm`](super::vm))
//! both apply these, so a folded subtree has the value the evaluator would
//! have computed.

use flippy_core::geometry::Membrane;
use rhai::INT;

/// Float-valued mesh quantities.
#[derive(Debug, Clone, Copy)]
pub(super) enum MeshQuantity {
    Area,
    Volume,
    UnitBending,
    Helfrich,
    ReducedVolume,
}

/// Float-valued node quantities (as [`NodeView::of`](crate::handles::NodeView::of)).
#[derive(Debug, Clone, Copy)]
pub(super) enum NodeQuantity {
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
pub(super) enum NodeArray {
    Pos,
    Curvature,
    Normal,
}

/// One-argument float functions.
#[derive(Debug, Clone, Copy)]
pub(super) enum FloatFn1 {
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

impl FloatFn1 {
    #[inline]
    pub(super) fn apply(self, x: f64) -> f64 {
        match self {
            FloatFn1::Sqrt => x.sqrt(),
            FloatFn1::Exp => x.exp(),
            FloatFn1::Ln => x.ln(),
            FloatFn1::Log10 => x.log10(),
            FloatFn1::Sin => x.sin(),
            FloatFn1::Cos => x.cos(),
            FloatFn1::Tan => x.tan(),
            FloatFn1::Sinh => x.sinh(),
            FloatFn1::Cosh => x.cosh(),
            FloatFn1::Tanh => x.tanh(),
            FloatFn1::Asin => x.asin(),
            FloatFn1::Acos => x.acos(),
            FloatFn1::Atan => x.atan(),
            FloatFn1::Asinh => x.asinh(),
            FloatFn1::Acosh => x.acosh(),
            FloatFn1::Atanh => x.atanh(),
            FloatFn1::Abs => x.abs(),
            FloatFn1::Floor => x.floor(),
            FloatFn1::Ceiling => x.ceil(),
            FloatFn1::Round => x.round(),
            FloatFn1::Trunc => x.trunc(),
            FloatFn1::Fract => x.fract(),
            FloatFn1::ToRadians => x.to_radians(),
            FloatFn1::ToDegrees => x.to_degrees(),
            FloatFn1::Sqr => x * x,
        }
    }
}

/// Two-argument float operations.
#[derive(Debug, Clone, Copy)]
pub(super) enum FloatFn2 {
    Rem,
    Pow,
    Log,
    Atan2,
    Hypot,
    Min,
    Max,
}

impl FloatFn2 {
    #[inline]
    pub(super) fn apply(self, x: f64, y: f64) -> f64 {
        match self {
            FloatFn2::Rem => x % y,
            FloatFn2::Pow => x.powf(y),
            FloatFn2::Log => x.log(y),
            FloatFn2::Atan2 => x.atan2(y),
            FloatFn2::Hypot => x.hypot(y),
            // Rhai's definitions (not f64::min/max: they differ for NaN).
            FloatFn2::Min => {
                if x <= y {
                    x
                } else {
                    y
                }
            }
            FloatFn2::Max => {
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
pub(super) enum Comparison {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

impl Comparison {
    pub(super) fn of(op: &str) -> Option<Comparison> {
        Some(match op {
            "==" => Comparison::Eq,
            "!=" => Comparison::Ne,
            "<" => Comparison::Lt,
            "<=" => Comparison::Le,
            ">" => Comparison::Gt,
            ">=" => Comparison::Ge,
            _ => return None,
        })
    }

    /// Rhai's float comparison (checked build): relative to the larger magnitude.
    #[inline]
    #[allow(clippy::float_cmp)]
    pub(super) fn floats(self, x: f64, y: f64) -> bool {
        let max = if x * y == 0.0 {
            1.0
        } else {
            x.abs().max(y.abs())
        };
        if max == 0.0 {
            return matches!(self, Comparison::Eq | Comparison::Ge | Comparison::Le);
        }
        match self {
            Comparison::Eq => (x - y).abs() / max <= f64::EPSILON,
            Comparison::Ne => (x - y).abs() / max > f64::EPSILON,
            Comparison::Gt => (x - y) / max > f64::EPSILON,
            Comparison::Ge => (x - y) / max > -f64::EPSILON,
            Comparison::Lt => (y - x) / max > f64::EPSILON,
            Comparison::Le => (y - x) / max > -f64::EPSILON,
        }
    }

    #[inline]
    pub(super) fn exact<T: PartialOrd>(self, x: T, y: T) -> bool {
        match self {
            Comparison::Eq => x == y,
            Comparison::Ne => x != y,
            Comparison::Lt => x < y,
            Comparison::Le => x <= y,
            Comparison::Gt => x > y,
            Comparison::Ge => x >= y,
        }
    }
}

/// Integer binary operations (Rhai's checked semantics).
#[derive(Debug, Clone, Copy)]
pub(super) enum IntBinOp {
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

impl IntBinOp {
    /// The result, or the message of the error Rhai raises.
    #[inline]
    pub(super) fn apply(self, x: INT, y: INT) -> Result<INT, &'static str> {
        match self {
            IntBinOp::Add => x.checked_add(y).ok_or("addition overflow"),
            IntBinOp::Sub => x.checked_sub(y).ok_or("subtraction overflow"),
            IntBinOp::Mul => x.checked_mul(y).ok_or("multiplication overflow"),
            IntBinOp::Div => {
                if y == 0 {
                    Err("division by zero")
                } else {
                    x.checked_div(y).ok_or("division overflow")
                }
            }
            IntBinOp::Rem => x
                .checked_rem(y)
                .ok_or("modulo division by zero or overflow"),
            IntBinOp::Pow => {
                if y > u32::MAX as INT {
                    Err("exponential overflow")
                } else if y < 0 {
                    Err("integer raised to a negative power")
                } else {
                    x.checked_pow(y as u32).ok_or("exponential overflow")
                }
            }
            IntBinOp::And => Ok(x & y),
            IntBinOp::Or => Ok(x | y),
            IntBinOp::Xor => Ok(x ^ y),
            IntBinOp::Min => Ok(if x <= y { x } else { y }),
            IntBinOp::Max => Ok(if x >= y { x } else { y }),
        }
    }
}

/// Integer unary operations.
#[derive(Debug, Clone, Copy)]
pub(super) enum IntUnOp {
    Neg,
    Abs,
    Sign,
}

impl IntUnOp {
    #[inline]
    pub(super) fn apply(self, x: INT) -> Result<INT, &'static str> {
        match self {
            IntUnOp::Neg => x.checked_neg().ok_or("integer overflow"),
            IntUnOp::Abs => x.checked_abs().ok_or("negation overflow"),
            IntUnOp::Sign => Ok(x.signum()),
        }
    }
}

/// Float → integer conversions.
#[derive(Debug, Clone, Copy)]
pub(super) enum FloatToInt {
    ToInt,
    Sign,
}

impl FloatToInt {
    #[inline]
    pub(super) fn apply(self, x: f64) -> Result<INT, &'static str> {
        match self {
            FloatToInt::ToInt => {
                if x > INT::MAX as f64 || x < INT::MIN as f64 {
                    Err("integer overflow in to_int")
                } else {
                    Ok(x.trunc() as INT)
                }
            }
            FloatToInt::Sign => {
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
pub(super) enum FloatPredicate {
    Nan,
    Finite,
    Infinite,
    Zero,
}

/// Integer predicates.
#[derive(Debug, Clone, Copy)]
pub(super) enum IntPredicate {
    Zero,
    Odd,
    Even,
}

/// Non-short-circuit boolean operators (`&`, `|`, `^`).
#[derive(Debug, Clone, Copy)]
pub(super) enum BoolBitOp {
    And,
    Or,
    Xor,
}

// Not inlined: the optimiser would otherwise hoist every quantity (a `powf`
// for the reduced volume, square roots for node normals) out of the
// interpreter loop and compute all of them on every evaluation.
#[inline(never)]
pub(super) fn mesh_quantity(m: &Membrane, q: MeshQuantity) -> f64 {
    match q {
        MeshQuantity::Area => m.area(),
        MeshQuantity::Volume => m.volume(),
        MeshQuantity::UnitBending => m.unit_bending_energy(),
        MeshQuantity::Helfrich => m.totals().helfrich,
        MeshQuantity::ReducedVolume => m.reduced_volume(),
    }
}

#[inline(never)]
pub(super) fn node_quantity(m: &Membrane, i: usize, q: NodeQuantity) -> f64 {
    let g = m.node(i);
    match q {
        NodeQuantity::Area => g.area,
        NodeQuantity::Volume => g.volume,
        NodeQuantity::UnitBending => g.unit_bending,
        NodeQuantity::MeanCurvature => 0.5 * g.mean_curvature2(),
        NodeQuantity::C0 => m.c0(i),
        NodeQuantity::Energy => m.node_helfrich(i),
        NodeQuantity::Pos(k) => m.mesh().position(i)[k as usize],
        NodeQuantity::Curvature(k) => g.curvature[k as usize],
        NodeQuantity::Normal(k) => g.unit_normal()[k as usize],
    }
}
