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
//!   helfrich_sum, reduced_volume, integrated_mean_curvature, delta_a, nodes}` (the
//!   last two walk the mesh, as in the interpreter), `node.{area, volume,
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
//!   [`NodeView::of`](crate::handles::NodeView::of) computes them.
//!
//! # Layout
//!
//! A function goes through four stages, each in its own module:
//!
//! * `frontend` walks Rhai's internal AST (the only module that does, so a
//!   change of the pinned `rhai` version touches only it) and builds the
//!   typed tree, with `typing` typing the operators, properties, `params`
//!   reads and built-in calls;
//! * `ir` is that typed tree (float, int and bool expressions, statements)
//!   and its constant-folding constructors;
//! * `builtins` holds the operations both the folding and the evaluator
//!   apply (math functions, Rhai's comparisons and checked integer
//!   arithmetic) and the mesh and node quantities, so folded and evaluated
//!   results are the same;
//! * `codegen` flattens the tree into the register program that `vm`
//!   executes.

mod builtins;
mod codegen;
mod frontend;
mod ir;
mod typing;
mod vm;

use crate::handles::UserSpec;
use flippy_core::geometry::Membrane;
use flippy_core::mc::{UserEnergy, UserEnergyForm};
use rhai::{NativeCallContext, INT};
use vm::{execute, Op, RegisterFile, RuntimeError};

/// Try to lower `spec`'s function; the error says why it cannot be lowered.
///
/// Looks up the script-defined function named `spec.fnptr.fn_name()` with
/// three parameters in the call context's namespaces and compiles its body
/// once into a [`LoweredEnergy`].
pub fn lower_user_energy(
    ctx: &NativeCallContext,
    spec: &UserSpec,
) -> Result<Box<dyn UserEnergy + Send>, String> {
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
) -> Result<Box<dyn UserEnergy + Send>, LowerFailure> {
    match LoweredEnergy::compile_checked(ctx, spec) {
        Ok(e) => Ok(Box::new(e)),
        Err((why, None)) => Err(LowerFailure::Unsupported(why)),
        Err((_, Some(invalid))) => Err(LowerFailure::Invalid(invalid)),
    }
}

/// A user energy compiled to the native evaluator (see the module docs).
pub struct LoweredEnergy {
    name: String,
    ops: Box<[Op]>,
    form: UserEnergyForm,
    f: RegisterFile<f64>,
    i: RegisterFile<INT>,
    b: RegisterFile<bool>,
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
        let (tree, locals) = frontend::lower_function(ctx, spec)?;
        let Some(program) = codegen::generate(&tree, locals) else {
            return Err((
                format!(
                    "`{name}` is too large for the native evaluator (more than {} values of one type)",
                    vm::REGISTERS
                ),
                None,
            ));
        };
        Ok(LoweredEnergy {
            name: name.to_string(),
            ops: program.ops,
            form: spec.form,
            f: program.f,
            i: program.i,
            b: program.b,
        })
    }

    /// Evaluate the function for `node` of `m`.
    pub fn eval(&mut self, node: usize, m: &Membrane) -> Result<f64, String> {
        execute(&self.ops, &mut self.f, &mut self.i, &mut self.b, m, node).map_err(
            |RuntimeError { what, line }| {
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
