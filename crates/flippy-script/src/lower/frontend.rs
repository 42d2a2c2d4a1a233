//! The front end: the only module that reads Rhai's internal AST (the
//! `internals` feature, pinned because it is not covered by semver). It
//! finds the energy function, walks its statements and expressions, and
//! builds the typed tree ([`ir`](super::ir)), leaving the typing of
//! operators, properties and calls to [`typing`](super::typing).

use super::builtins::{NodeArray, NodeQuantity};
use super::ir::{int_to_float, BoolExpr, FloatExpr, IntExpr, Statement};
use super::typing::{fail, unsupported, Value, ValueType};
use crate::handles::UserSpec;
use rhai::{
    ASTFlags, ASTNode, Dynamic, Expr, FnCallExpr, Map, Module, NativeCallContext, Position, Stmt,
    AST,
};
use std::collections::HashSet;

/// Find `spec`'s function (three parameters) in the call context's
/// namespaces and compile its body into the typed tree; also returns the
/// number of local slots per register file (float, int, bool).
///
/// The error also carries, when the function reads a `params` key that does
/// not exist, that message.
#[allow(clippy::type_complexity)]
pub(super) fn lower_function(
    ctx: &NativeCallContext,
    spec: &UserSpec,
) -> Result<(Vec<Statement>, [usize; 3]), (String, Option<String>)> {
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
    Ok((tree, locals))
}

/// The top-level statements of a script function's body.
///
/// The body's type is not exported by Rhai, so the function is put alone in a
/// module and the statements are collected by walking that module's AST.
pub(super) fn body_statements(def: &rhai::Shared<rhai::ScriptFuncDef>) -> Vec<Stmt> {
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

/// What a name refers to.
#[derive(Debug, Clone, Copy)]
pub(super) enum Binding {
    Node,
    Mesh,
    Params,
    Local {
        ty: ValueType,
        slot: u32,
        constant: bool,
    },
}

/// Compiles a function body.
pub(super) struct Compiler {
    /// Names in scope, innermost last.
    pub(super) scope: Vec<(String, Binding)>,
    /// Slots used so far: float, int, bool.
    pub(super) n: [u32; 3],
    /// Nesting depth of expression blocks (where `return` is not allowed).
    pub(super) in_expr: u32,
    /// (name, arity) of every script function (they shadow built-ins).
    pub(super) script_fns: HashSet<(String, usize)>,
    /// The `params` argument.
    pub(super) params: Dynamic,
    /// Set when the function reads a `params` key that does not exist: an
    /// error in the script, not a limit of the evaluator.
    pub(super) missing_key: std::cell::RefCell<Option<String>>,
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

    fn declare(&mut self, name: &str, ty: ValueType, constant: bool) -> u32 {
        let k = match ty {
            ValueType::Float => 0,
            ValueType::Int => 1,
            ValueType::Bool => 2,
        };
        let slot = self.n[k];
        self.n[k] += 1;
        self.scope
            .push((name.to_string(), Binding::Local { ty, slot, constant }));
        slot
    }

    fn set(slot: u32, v: Value) -> Statement {
        match v {
            Value::Float(x) => Statement::SetF(slot, x),
            Value::Int(x) => Statement::SetI(slot, x),
            Value::Bool(x) => Statement::SetB(slot, x),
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
        out: &mut Vec<Statement>,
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
        out: &mut Vec<Statement>,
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

    fn tail_stmt(
        &mut self,
        s: &Stmt,
        end: Position,
        out: &mut Vec<Statement>,
    ) -> Result<(), String> {
        match s {
            Stmt::Expr(e) => match &**e {
                Expr::Stmt(block) => self.tail_block(block.statements(), block.end_position(), out),
                e => {
                    let v = self.value(e)?;
                    out.push(Statement::Return(self.result(v, e.start_position())?));
                    Ok(())
                }
            },
            Stmt::FnCall(fc, pos) => {
                let v = self.fn_call(fc, *pos)?;
                out.push(Statement::Return(self.result(v, *pos)?));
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
                out.push(Statement::If(Box::new((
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
    fn result(&self, v: Value, pos: Position) -> Result<FloatExpr, String> {
        match v {
            Value::Float(x) => Ok(x),
            Value::Int(x) => Ok(int_to_float(x)),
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
    fn stmt_block(&mut self, stmts: &[Stmt]) -> Result<Box<[Statement]>, String> {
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
    fn stmt(&mut self, s: &Stmt, out: &mut Vec<Statement>) -> Result<bool, String> {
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
                            ValueType::Float => Value::Float(FloatExpr::Local(slot)),
                            ValueType::Int => Value::Int(IntExpr::Local(slot)),
                            ValueType::Bool => Value::Bool(BoolExpr::Local(slot)),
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
                    BoolExpr::Const(true) => out.extend(a.into_vec()),
                    BoolExpr::Const(false) => out.extend(b.into_vec()),
                    cond => out.push(Statement::If(Box::new((cond, a, b)))),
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
                out.push(Statement::Return(self.result(v, *pos)?));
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
    fn inline_block(&mut self, stmts: &[Stmt], out: &mut Vec<Statement>) -> Result<bool, String> {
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
    fn discard(v: Value, out: &mut Vec<Statement>) {
        match v {
            Value::Float(FloatExpr::Const(_) | FloatExpr::Local(_))
            | Value::Int(IntExpr::Const(_) | IntExpr::Local(_))
            | Value::Bool(BoolExpr::Const(_) | BoolExpr::Local(_)) => {}
            Value::Float(x) => out.push(Statement::EvalF(x)),
            Value::Int(x) => out.push(Statement::EvalI(x)),
            Value::Bool(x) => out.push(Statement::EvalB(x)),
            _ => {}
        }
    }

    /// A condition (must be a bool).
    fn cond(&mut self, e: &Expr) -> Result<BoolExpr, String> {
        match self.value(e)? {
            Value::Bool(b) => Ok(b),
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
    fn value_block(&mut self, stmts: &[Stmt], end: Position) -> Result<Value, String> {
        let mark = self.scope.len();
        self.in_expr += 1;
        let r = self.value_block_inner(stmts, end);
        self.in_expr -= 1;
        self.scope.truncate(mark);
        r
    }

    fn value_block_inner(&mut self, stmts: &[Stmt], end: Position) -> Result<Value, String> {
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
                    BoolExpr::Const(true) => a,
                    BoolExpr::Const(false) => b,
                    cond => match (a, b) {
                        (Value::Float(a), Value::Float(b)) => {
                            Value::Float(FloatExpr::If(Box::new((cond, a, b))))
                        }
                        (Value::Int(a), Value::Int(b)) => {
                            Value::Int(IntExpr::If(Box::new((cond, a, b))))
                        }
                        (Value::Bool(a), Value::Bool(b)) => {
                            Value::Bool(BoolExpr::If(Box::new((cond, a, b))))
                        }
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
            Value::Float(x) => Value::Float(FloatExpr::Block(Box::new((pre, x)))),
            Value::Int(x) => Value::Int(IntExpr::Block(Box::new((pre, x)))),
            Value::Bool(x) => Value::Bool(BoolExpr::Block(Box::new((pre, x)))),
            other => other,
        })
    }

    fn value(&mut self, e: &Expr) -> Result<Value, String> {
        match e {
            Expr::FloatConstant(x, _) => Ok(Value::Float(FloatExpr::Const(**x))),
            Expr::IntegerConstant(x, _) => Ok(Value::Int(IntExpr::Const(*x))),
            Expr::BoolConstant(x, _) => Ok(Value::Bool(BoolExpr::Const(*x))),
            Expr::DynamicConstant(d, pos) => Self::constant(d, *pos, "this constant"),
            Expr::Variable(x, _, pos) => {
                if !x.2.is_empty() {
                    return unsupported(*pos, format!("the module variable `{}::{}` is", x.2, x.1));
                }
                let name = x.1.as_str();
                match self.lookup(name) {
                    Some(Binding::Node) => Ok(Value::Node),
                    Some(Binding::Mesh) => Ok(Value::Mesh),
                    Some(Binding::Params) => match self.params.read_lock::<Map>() {
                        Some(m) => Ok(Value::Map(m.clone(), name.to_string())),
                        None => fail(
                            *pos,
                            format!("the params argument `{name}` is {}, not an object map", crate::convert::type_name(&self.params)),
                        ),
                    },
                    Some(Binding::Local { ty: ValueType::Float, slot, .. }) => Ok(Value::Float(FloatExpr::Local(slot))),
                    Some(Binding::Local { ty: ValueType::Int, slot, .. }) => Ok(Value::Int(IntExpr::Local(slot))),
                    Some(Binding::Local { ty: ValueType::Bool, slot, .. }) => Ok(Value::Bool(BoolExpr::Local(slot))),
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
                        Value::Bool(b) => v.push(b),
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
                Ok(Value::Bool(if matches!(e, Expr::And(..)) {
                    BoolExpr::And(v)
                } else {
                    BoolExpr::Or(v)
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

    /// Follow a `.` / `[]` chain from `cur` (Rhai nests chains to the right:
    /// an index that is not the last link holds the rest of the chain with the
    /// index expression on its left).
    fn chain(
        &mut self,
        cur: Value,
        index: bool,
        rhs: &Expr,
        flags: ASTFlags,
        pos: Position,
    ) -> Result<Value, String> {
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
    fn dot_step(&mut self, cur: Value, e: &Expr) -> Result<Value, String> {
        match e {
            Expr::Property(p, pos) => self.property(cur, p.2.as_str(), *pos),
            Expr::MethodCall(fc, pos) => {
                match cur {
                    Value::Mesh if fc.name == "node" => {
                        return unsupported(*pos, "`mesh.node(j)` (reading other nodes) is");
                    }
                    Value::Node | Value::Mesh | Value::Map(..) | Value::NodeArray(_) => {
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

    fn index(&mut self, cur: Value, idx: &Expr, pos: Position) -> Result<Value, String> {
        match cur {
            Value::Map(m, what) => match idx {
                Expr::StringConstant(s, p) => self.map_key(&m, &what, s.as_str(), *p),
                _ => unsupported(pos, "indexing params with a computed key is"),
            },
            Value::NodeArray(a) => {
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
                Ok(Value::Float(FloatExpr::Node(match a {
                    NodeArray::Pos => NodeQuantity::Pos(k),
                    NodeArray::Curvature => NodeQuantity::Curvature(k),
                    NodeArray::Normal => NodeQuantity::Normal(k),
                })))
            }
            other => unsupported(pos, format!("indexing {} is", other.describe())),
        }
    }

    fn fn_call(&mut self, fc: &FnCallExpr, pos: Position) -> Result<Value, String> {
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
}
