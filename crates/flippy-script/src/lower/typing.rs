//! The front end's compile-time values and the typing of what is done to
//! them: operators, properties of the arguments, `params` reads (resolved to
//! constants) and built-in calls, each giving a typed [`ir`](super::ir)
//! expression or an error naming the construct and its line.
//!
//! Nothing here reads Rhai's AST; [`frontend`](super::frontend) does that and
//! hands the pieces over.

use super::builtins::{
    BoolBitOp, Comparison, FloatFn1, FloatFn2, FloatPredicate, FloatToInt, IntBinOp, IntPredicate,
    IntUnOp, MeshQuantity, NodeArray, NodeQuantity,
};
use super::frontend::Compiler;
use super::ir::{
    float_binary, float_fn1, float_fn2, float_to_int, int_binary, int_to_float, int_unary,
    BoolExpr, FloatExpr, IntExpr,
};
use rhai::{Dynamic, Map, Position};

/// Value types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ValueType {
    Float,
    Int,
    Bool,
}

impl ValueType {
    pub(super) fn name(self) -> &'static str {
        match self {
            ValueType::Float => "float",
            ValueType::Int => "int",
            ValueType::Bool => "bool",
        }
    }
}

/// A compile-time value: a typed expression or one of the arguments.
pub(super) enum Value {
    Float(FloatExpr),
    Int(IntExpr),
    Bool(BoolExpr),
    Node,
    Mesh,
    Map(Map, String),
    NodeArray(NodeArray),
}

impl Value {
    pub(super) fn describe(&self) -> String {
        match self {
            Value::Float(_) => "a float".into(),
            Value::Int(_) => "an int".into(),
            Value::Bool(_) => "a bool".into(),
            Value::Node => "the node argument".into(),
            Value::Mesh => "the mesh argument".into(),
            Value::Map(_, what) => format!("the map `{what}`"),
            Value::NodeArray(_) => "an array".into(),
        }
    }

    pub(super) fn ty(&self) -> Option<ValueType> {
        match self {
            Value::Float(_) => Some(ValueType::Float),
            Value::Int(_) => Some(ValueType::Int),
            Value::Bool(_) => Some(ValueType::Bool),
            _ => None,
        }
    }
}

/// Numeric value.
pub(super) enum Number {
    Float(FloatExpr),
    Int(IntExpr),
}

pub(super) fn loc(pos: Position) -> String {
    match pos.line() {
        Some(l) => format!("line {l}: "),
        None => String::new(),
    }
}

pub(super) fn line_no(pos: Position) -> u32 {
    pos.line().unwrap_or(0) as u32
}

/// "line N: `what` … not supported by the native evaluator".
pub(super) fn unsupported<T>(pos: Position, what: impl std::fmt::Display) -> Result<T, String> {
    Err(format!(
        "{}{what} not supported by the native evaluator",
        loc(pos)
    ))
}

pub(super) fn fail<T>(pos: Position, msg: impl std::fmt::Display) -> Result<T, String> {
    Err(format!("{}{msg}", loc(pos)))
}

impl Compiler {
    /// A constant (a folded literal, or a value from params).
    pub(super) fn constant(d: &Dynamic, pos: Position, what: &str) -> Result<Value, String> {
        let d = d.flatten_clone();
        if let Ok(x) = d.as_float() {
            Ok(Value::Float(FloatExpr::Const(x)))
        } else if let Ok(x) = d.as_int() {
            Ok(Value::Int(IntExpr::Const(x)))
        } else if let Ok(x) = d.as_bool() {
            Ok(Value::Bool(BoolExpr::Const(x)))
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
                crate::convert::type_name(&d)
            };
            fail(pos, format!("{what} is {kind}; the native evaluator supports only numbers and bools (arrays, strings and maps are not supported)"))
        }
    }

    pub(super) fn property(
        &mut self,
        cur: Value,
        name: &str,
        pos: Position,
    ) -> Result<Value, String> {
        match cur {
            Value::Node => Ok(match name {
                "area" => Value::Float(FloatExpr::Node(NodeQuantity::Area)),
                "volume" => Value::Float(FloatExpr::Node(NodeQuantity::Volume)),
                "unit_bending_energy" => Value::Float(FloatExpr::Node(NodeQuantity::UnitBending)),
                "mean_curvature" => Value::Float(FloatExpr::Node(NodeQuantity::MeanCurvature)),
                "c0" => Value::Float(FloatExpr::Node(NodeQuantity::C0)),
                "energy" => Value::Float(FloatExpr::Node(NodeQuantity::Energy)),
                "x" => Value::Float(FloatExpr::Node(NodeQuantity::Pos(0))),
                "y" => Value::Float(FloatExpr::Node(NodeQuantity::Pos(1))),
                "z" => Value::Float(FloatExpr::Node(NodeQuantity::Pos(2))),
                "id" => Value::Int(IntExpr::NodeId),
                "valence" => Value::Int(IntExpr::NodeValence),
                "species" => Value::Int(IntExpr::NodeSpecies),
                "frame" => Value::Bool(BoolExpr::NodeFrame),
                "pos" => Value::NodeArray(NodeArray::Pos),
                "curvature" => Value::NodeArray(NodeArray::Curvature),
                "normal" => Value::NodeArray(NodeArray::Normal),
                "neighbours" => {
                    return unsupported(pos, "`node.neighbours` (an array of other nodes) is")
                }
                other => return fail(pos, format!("a node has no property `{other}`")),
            }),
            Value::Mesh => Ok(match name {
                "area" => Value::Float(FloatExpr::Mesh(MeshQuantity::Area)),
                "volume" => Value::Float(FloatExpr::Mesh(MeshQuantity::Volume)),
                "unit_bending_energy" => Value::Float(FloatExpr::Mesh(MeshQuantity::UnitBending)),
                "helfrich_sum" => Value::Float(FloatExpr::Mesh(MeshQuantity::Helfrich)),
                "reduced_volume" => Value::Float(FloatExpr::Mesh(MeshQuantity::ReducedVolume)),
                "integrated_mean_curvature" => {
                    Value::Float(FloatExpr::MeanCurvature(false, line_no(pos)))
                }
                "delta_a" => Value::Float(FloatExpr::MeanCurvature(true, line_no(pos))),
                "nodes" => Value::Int(IntExpr::MeshNodes),
                "edges" | "triangles" => return unsupported(pos, format!("`mesh.{name}` is")),
                other => return fail(pos, format!("the mesh has no property `{other}`")),
            }),
            Value::Map(m, what) => self.map_key(&m, &what, name, pos),
            Value::Float(x) => {
                let f1 = match name {
                    "floor" => FloatFn1::Floor,
                    "ceiling" => FloatFn1::Ceiling,
                    "round" => FloatFn1::Round,
                    "int" => FloatFn1::Trunc,
                    "fraction" => FloatFn1::Fract,
                    "is_nan" | "is_finite" | "is_infinite" | "is_zero" => {
                        let p = match name {
                            "is_nan" => FloatPredicate::Nan,
                            "is_finite" => FloatPredicate::Finite,
                            "is_infinite" => FloatPredicate::Infinite,
                            _ => FloatPredicate::Zero,
                        };
                        return Ok(Value::Bool(BoolExpr::FloatPredicate(p, Box::new(x))));
                    }
                    other => return unsupported(pos, format!("the float property `{other}` is")),
                };
                Ok(Value::Float(float_fn1(f1, x)))
            }
            Value::Int(x) => {
                let p = match name {
                    "is_zero" => IntPredicate::Zero,
                    "is_odd" => IntPredicate::Odd,
                    "is_even" => IntPredicate::Even,
                    other => return unsupported(pos, format!("the int property `{other}` is")),
                };
                Ok(Value::Bool(BoolExpr::IntPredicate(p, Box::new(x))))
            }
            other => unsupported(pos, format!("reading `{name}` of {} is", other.describe())),
        }
    }

    pub(super) fn map_key(
        &self,
        m: &Map,
        what: &str,
        key: &str,
        pos: Position,
    ) -> Result<Value, String> {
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
            return Ok(Value::Map(inner.clone(), format!("{what}.{key}")));
        }
        Self::constant(&v, pos, &format!("`{what}.{key}`"))
    }

    pub(super) fn num(v: Value, what: &str, pos: Position) -> Result<Number, String> {
        match v {
            Value::Float(x) => Ok(Number::Float(x)),
            Value::Int(x) => Ok(Number::Int(x)),
            other => unsupported(pos, format!("{what} on {} is", other.describe())),
        }
    }

    pub(super) fn float(v: Value, what: &str, pos: Position) -> Result<FloatExpr, String> {
        match v {
            Value::Float(x) => Ok(x),
            Value::Int(_) => fail(
                pos,
                format!("{what} needs a float, not an int (Rhai has no integer version: write e.g. `4.0`, or use `to_float`)"),
            ),
            other => unsupported(pos, format!("{what} on {} is", other.describe())),
        }
    }

    pub(super) fn unary(&mut self, op: &str, a: Value, pos: Position) -> Result<Value, String> {
        match (op, a) {
            ("-", Value::Float(x)) => Ok(Value::Float(match x {
                FloatExpr::Const(c) => FloatExpr::Const(-c),
                x => FloatExpr::Neg(Box::new(x)),
            })),
            ("-", Value::Int(x)) => Ok(Value::Int(int_unary(IntUnOp::Neg, x, line_no(pos)))),
            ("+", Value::Float(x)) => Ok(Value::Float(x)),
            ("+", Value::Int(x)) => Ok(Value::Int(x)),
            ("!", Value::Bool(x)) => Ok(Value::Bool(match x {
                BoolExpr::Const(c) => BoolExpr::Const(!c),
                x => BoolExpr::Not(Box::new(x)),
            })),
            (op, a) => unsupported(pos, format!("the operator `{op}` on {} is", a.describe())),
        }
    }

    pub(super) fn binary(
        &mut self,
        op: &str,
        a: Value,
        b: Value,
        pos: Position,
    ) -> Result<Value, String> {
        let line = line_no(pos);
        if let Some(c) = Comparison::of(op) {
            return Ok(Value::Bool(match (a, b) {
                (Value::Int(x), Value::Int(y)) => match (&x, &y) {
                    (IntExpr::Const(p), IntExpr::Const(q)) => BoolExpr::Const(c.exact(*p, *q)),
                    _ => BoolExpr::CmpI(c, Box::new((x, y))),
                },
                (Value::Bool(x), Value::Bool(y)) => match (&x, &y) {
                    (BoolExpr::Const(p), BoolExpr::Const(q)) => BoolExpr::Const(c.exact(*p, *q)),
                    _ => BoolExpr::CmpB(c, Box::new((x, y))),
                },
                (a, b) => {
                    let x = Self::num(a, &format!("`{op}`"), pos)?;
                    let y = Self::num(b, &format!("`{op}`"), pos)?;
                    let (x, y) = (Self::as_float(x), Self::as_float(y));
                    match (&x, &y) {
                        (FloatExpr::Const(p), FloatExpr::Const(q)) => {
                            BoolExpr::Const(c.floats(*p, *q))
                        }
                        _ => BoolExpr::CmpF(c, Box::new((x, y))),
                    }
                }
            }));
        }
        match op {
            "+" | "-" | "*" | "/" | "%" | "**" => {
                let x = Self::num(a, &format!("`{op}`"), pos)?;
                let y = Self::num(b, &format!("`{op}`"), pos)?;
                Ok(match (x, y) {
                    (Number::Int(x), Number::Int(y)) => {
                        let iop = match op {
                            "+" => IntBinOp::Add,
                            "-" => IntBinOp::Sub,
                            "*" => IntBinOp::Mul,
                            "/" => IntBinOp::Div,
                            "%" => IntBinOp::Rem,
                            _ => IntBinOp::Pow,
                        };
                        Value::Int(int_binary(iop, x, y, line))
                    }
                    (x, y) => Value::Float(float_binary(op, Self::as_float(x), Self::as_float(y))),
                })
            }
            "&" | "|" | "^" => match (a, b) {
                (Value::Bool(x), Value::Bool(y)) => {
                    let bop = match op {
                        "&" => BoolBitOp::And,
                        "|" => BoolBitOp::Or,
                        _ => BoolBitOp::Xor,
                    };
                    Ok(Value::Bool(BoolExpr::Bit(bop, Box::new((x, y)))))
                }
                (Value::Int(x), Value::Int(y)) => {
                    let iop = match op {
                        "&" => IntBinOp::And,
                        "|" => IntBinOp::Or,
                        _ => IntBinOp::Xor,
                    };
                    Ok(Value::Int(int_binary(iop, x, y, line)))
                }
                (a, b) => unsupported(
                    pos,
                    format!("`{op}` on {} and {} is", a.describe(), b.describe()),
                ),
            },
            _ => unsupported(pos, format!("the operator `{op}` is")),
        }
    }

    pub(super) fn as_float(x: Number) -> FloatExpr {
        match x {
            Number::Float(x) => x,
            Number::Int(x) => int_to_float(x),
        }
    }

    /// A function call (free or method syntax; `args` includes the object).
    pub(super) fn call(
        &mut self,
        name: &str,
        mut args: Vec<Value>,
        pos: Position,
    ) -> Result<Value, String> {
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
            "sqrt" => Some(FloatFn1::Sqrt),
            "exp" => Some(FloatFn1::Exp),
            "ln" => Some(FloatFn1::Ln),
            "log" if n == 1 => Some(FloatFn1::Log10),
            "sin" => Some(FloatFn1::Sin),
            "cos" => Some(FloatFn1::Cos),
            "tan" => Some(FloatFn1::Tan),
            "sinh" => Some(FloatFn1::Sinh),
            "cosh" => Some(FloatFn1::Cosh),
            "tanh" => Some(FloatFn1::Tanh),
            "asin" => Some(FloatFn1::Asin),
            "acos" => Some(FloatFn1::Acos),
            "atan" if n == 1 => Some(FloatFn1::Atan),
            "asinh" => Some(FloatFn1::Asinh),
            "acosh" => Some(FloatFn1::Acosh),
            "atanh" => Some(FloatFn1::Atanh),
            "floor" => Some(FloatFn1::Floor),
            "ceiling" => Some(FloatFn1::Ceiling),
            "round" => Some(FloatFn1::Round),
            "int" => Some(FloatFn1::Trunc),
            "fraction" => Some(FloatFn1::Fract),
            "to_radians" => Some(FloatFn1::ToRadians),
            "to_degrees" => Some(FloatFn1::ToDegrees),
            "sqr" => Some(FloatFn1::Sqr),
            _ => None,
        };
        if let Some(f) = f1 {
            if n != 1 {
                return fail(pos, format!("{what} takes one argument, got {n}"));
            }
            let x = Self::float(args.pop().unwrap(), &what, pos)?;
            return Ok(Value::Float(float_fn1(f, x)));
        }
        match (name, n) {
            ("PI", 0) => Ok(Value::Float(FloatExpr::Const(std::f64::consts::PI))),
            ("E", 0) => Ok(Value::Float(FloatExpr::Const(std::f64::consts::E))),
            ("log" | "atan" | "hypot", 2) => {
                let y = Self::float(args.pop().unwrap(), &what, pos)?;
                let x = Self::float(args.pop().unwrap(), &what, pos)?;
                let f = match name {
                    "log" => FloatFn2::Log,
                    "atan" => FloatFn2::Atan2,
                    _ => FloatFn2::Hypot,
                };
                Ok(Value::Float(float_fn2(f, x, y)))
            }
            ("min" | "max", 2) => {
                let y = Self::num(args.pop().unwrap(), &what, pos)?;
                let x = Self::num(args.pop().unwrap(), &what, pos)?;
                let max = name == "max";
                Ok(match (x, y) {
                    (Number::Int(x), Number::Int(y)) => Value::Int(int_binary(
                        if max { IntBinOp::Max } else { IntBinOp::Min },
                        x,
                        y,
                        line,
                    )),
                    (x, y) => Value::Float(float_fn2(
                        if max { FloatFn2::Max } else { FloatFn2::Min },
                        Self::as_float(x),
                        Self::as_float(y),
                    )),
                })
            }
            ("abs", 1) => Ok(match Self::num(args.pop().unwrap(), &what, pos)? {
                Number::Float(x) => Value::Float(float_fn1(FloatFn1::Abs, x)),
                Number::Int(x) => Value::Int(int_unary(IntUnOp::Abs, x, line)),
            }),
            ("sign", 1) => Ok(Value::Int(
                match Self::num(args.pop().unwrap(), &what, pos)? {
                    Number::Float(x) => float_to_int(FloatToInt::Sign, x, line),
                    Number::Int(x) => int_unary(IntUnOp::Sign, x, line),
                },
            )),
            ("to_float", 1) => Ok(Value::Float(Self::as_float(Self::num(
                args.pop().unwrap(),
                &what,
                pos,
            )?))),
            ("to_int", 1) => Ok(Value::Int(
                match Self::num(args.pop().unwrap(), &what, pos)? {
                    Number::Float(x) => float_to_int(FloatToInt::ToInt, x, line),
                    Number::Int(x) => x,
                },
            )),
            ("is_nan" | "is_finite" | "is_infinite", 1) => {
                let x = Self::float(args.pop().unwrap(), &what, pos)?;
                let p = match name {
                    "is_nan" => FloatPredicate::Nan,
                    "is_finite" => FloatPredicate::Finite,
                    _ => FloatPredicate::Infinite,
                };
                Ok(Value::Bool(BoolExpr::FloatPredicate(p, Box::new(x))))
            }
            ("is_zero", 1) => Ok(Value::Bool(
                match Self::num(args.pop().unwrap(), &what, pos)? {
                    Number::Float(x) => BoolExpr::FloatPredicate(FloatPredicate::Zero, Box::new(x)),
                    Number::Int(x) => BoolExpr::IntPredicate(IntPredicate::Zero, Box::new(x)),
                },
            )),
            ("is_odd" | "is_even", 1) => match args.pop().unwrap() {
                Value::Int(x) => Ok(Value::Bool(BoolExpr::IntPredicate(
                    if name == "is_odd" {
                        IntPredicate::Odd
                    } else {
                        IntPredicate::Even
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
