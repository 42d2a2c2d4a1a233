//! Code generation: the typed tree ([`ir`](super::ir)) flattened into the
//! register program the evaluator ([`vm`](super::vm)) runs, with locals,
//! constants and temporaries in fixed registers.

use super::builtins::MeshQuantity;
use super::ir::{BoolExpr, FloatExpr, IntExpr, Statement};
use super::vm::{Op, Reg, RegisterFile, REGISTERS};
use rhai::INT;

/// A generated program and its register files, with the constants in place.
pub(super) struct Program {
    pub(super) ops: Box<[Op]>,
    pub(super) f: RegisterFile<f64>,
    pub(super) i: RegisterFile<INT>,
    pub(super) b: RegisterFile<bool>,
}

/// Generate the program for `tree`, whose locals use `locals` slots per
/// register file (float, int, bool); `None` when it needs more registers than
/// a file has.
pub(super) fn generate(tree: &[Statement], locals: [usize; 3]) -> Option<Program> {
    let mut g = CodeGen::new(locals, None);
    g.stmts(tree);
    let mut g = CodeGen::new(locals, Some(g));
    g.stmts(tree);
    if g.max.iter().any(|&n| n > REGISTERS) || g.ops.len() > u32::MAX as usize {
        return None;
    }
    let mut f = Box::new([0.0; REGISTERS]);
    for &(bits, r) in &g.kf {
        f[r as usize] = f64::from_bits(bits);
    }
    let mut i = Box::new([0; REGISTERS]);
    for &(v, r) in &g.ki {
        i[r as usize] = v;
    }
    let mut b = Box::new([false; REGISTERS]);
    for &(v, r) in &g.kb {
        b[r as usize] = v;
    }
    debug_assert_eq!(g.nk, [g.kf.len(), g.ki.len(), g.kb.len()]);
    Some(Program {
        ops: g.ops.into_boxed_slice(),
        f,
        i,
        b,
    })
}

/// Translates the typed tree into [`Op`]s with stack-allocated temporaries.
///
/// Run twice: the first pass only collects the constants (whose registers
/// sit between the locals and the temporaries), the second emits the program.
struct CodeGen {
    ops: Vec<Op>,
    /// Number of locals per register file (float, int, bool).
    locals: [usize; 3],
    /// Constants per register file, with their register.
    kf: Vec<(u64, Reg)>,
    ki: Vec<(INT, Reg)>,
    kb: Vec<(bool, Reg)>,
    /// Number of constants per file known when this pass started.
    nk: [usize; 3],
    /// Current top of the temporaries, and its high-water mark.
    top: [usize; 3],
    max: [usize; 3],
}

impl CodeGen {
    fn new(locals: [usize; 3], prev: Option<CodeGen>) -> CodeGen {
        let (kf, ki, kb) = match prev {
            Some(g) => (g.kf, g.ki, g.kb),
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        let nk = [kf.len(), ki.len(), kb.len()];
        let top = [locals[0] + nk[0], locals[1] + nk[1], locals[2] + nk[2]];
        CodeGen {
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

    // Register numbers are narrowed with `as Reg`; a number that does not fit
    // also raises `max` above [`REGISTERS`], and such a program is rejected.
    fn tmp(&mut self, file: usize) -> Reg {
        let r = self.top[file];
        self.top[file] += 1;
        self.max[file] = self.max[file].max(self.top[file]);
        r as Reg
    }

    fn dst(&mut self, dst: Option<Reg>, file: usize) -> Reg {
        match dst {
            Some(d) => d,
            None => self.tmp(file),
        }
    }

    fn kreg<T: PartialEq + Copy>(list: &mut Vec<(T, Reg)>, locals: usize, v: T) -> Reg {
        if let Some((_, r)) = list.iter().find(|(k, _)| *k == v) {
            return *r;
        }
        let r = (locals + list.len()) as Reg;
        list.push((v, r));
        r
    }

    /// A value already in register `r`, moved to `dst` if one is asked for.
    fn place_f(&mut self, r: Reg, dst: Option<Reg>) -> Reg {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::FMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn place_i(&mut self, r: Reg, dst: Option<Reg>) -> Reg {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::IMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn place_b(&mut self, r: Reg, dst: Option<Reg>) -> Reg {
        match dst {
            Some(d) if d != r => {
                self.emit(Op::BMov(d, r));
                d
            }
            _ => r,
        }
    }

    fn stmts(&mut self, stmts: &[Statement]) {
        for s in stmts {
            self.stmt(s);
        }
    }

    fn stmt(&mut self, s: &Statement) {
        let mark = self.mark();
        match s {
            Statement::SetF(k, x) => {
                self.float_expr(x, Some(*k as Reg));
            }
            Statement::SetI(k, x) => {
                self.int_expr(x, Some(*k as Reg));
            }
            Statement::SetB(k, x) => {
                self.bool_expr(x, Some(*k as Reg));
            }
            Statement::EvalF(x) => {
                self.float_expr(x, None);
            }
            Statement::EvalI(x) => {
                self.int_expr(x, None);
            }
            Statement::EvalB(x) => {
                self.bool_expr(x, None);
            }
            Statement::If(x) => {
                let c = self.bool_expr(&x.0, None);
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
            Statement::Return(x) => {
                let r = self.float_expr(x, None);
                self.emit(Op::Ret(r));
            }
        }
        self.reset(mark);
    }

    /// Code for a float expression; the result is in the returned register
    /// (`dst` if given). The destination is written last, so `dst` may be a
    /// local the expression reads.
    fn float_expr(&mut self, e: &FloatExpr, dst: Option<Reg>) -> Reg {
        let mark = self.mark();
        match e {
            FloatExpr::Const(x) => {
                let r = Self::kreg(&mut self.kf, self.locals[0], x.to_bits());
                self.place_f(r, dst)
            }
            FloatExpr::Local(k) => self.place_f(*k as Reg, dst),
            FloatExpr::Mesh(q) => {
                let d = self.dst(dst, 0);
                self.emit(match q {
                    MeshQuantity::Area => Op::FArea(d),
                    MeshQuantity::Volume => Op::FVolume(d),
                    MeshQuantity::UnitBending => Op::FUnitBending(d),
                    q => Op::FMesh(d, *q),
                });
                d
            }
            FloatExpr::MeanCurvature(reduced, line) => {
                let d = self.dst(dst, 0);
                self.emit(Op::FMeanCurvature(d, *reduced, *line));
                d
            }
            FloatExpr::Node(q) => {
                let d = self.dst(dst, 0);
                self.emit(Op::FNode(d, *q));
                d
            }
            FloatExpr::Int(a) => {
                let x = self.int_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(Op::FOfI(d, x));
                d
            }
            FloatExpr::Add(ab)
            | FloatExpr::Sub(ab)
            | FloatExpr::Mul(ab)
            | FloatExpr::Div(ab)
            | FloatExpr::FloatFn2(_, ab) => {
                let x = self.float_expr(&ab.0, None);
                let y = self.float_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(match e {
                    FloatExpr::Add(_) => Op::FAdd(d, x, y),
                    FloatExpr::Sub(_) => Op::FSub(d, x, y),
                    FloatExpr::Mul(_) => Op::FMul(d, x, y),
                    FloatExpr::Div(_) => Op::FDiv(d, x, y),
                    FloatExpr::FloatFn2(g, _) => Op::FloatFn2(*g, d, x, y),
                    _ => unreachable!(),
                });
                d
            }
            FloatExpr::Neg(a) | FloatExpr::FloatFn1(_, a) => {
                let x = self.float_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 0);
                self.emit(match e {
                    FloatExpr::FloatFn1(g, _) => Op::FloatFn1(*g, d, x),
                    _ => Op::FNeg(d, x),
                });
                d
            }
            FloatExpr::If(x) => {
                let d = self.dst(dst, 0);
                let inner = self.mark();
                let c = self.bool_expr(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.float_expr(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.float_expr(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            FloatExpr::Block(x) => {
                self.stmts(&x.0);
                self.float_expr(&x.1, dst)
            }
        }
    }

    fn int_expr(&mut self, e: &IntExpr, dst: Option<Reg>) -> Reg {
        let mark = self.mark();
        match e {
            IntExpr::Const(x) => {
                let r = Self::kreg(&mut self.ki, self.locals[1], *x);
                self.place_i(r, dst)
            }
            IntExpr::Local(k) => self.place_i(*k as Reg, dst),
            IntExpr::MeshNodes | IntExpr::NodeId | IntExpr::NodeValence | IntExpr::NodeSpecies => {
                let d = self.dst(dst, 1);
                self.emit(match e {
                    IntExpr::MeshNodes => Op::INodes(d),
                    IntExpr::NodeId => Op::INodeId(d),
                    IntExpr::NodeSpecies => Op::ISpecies(d),
                    _ => Op::IValence(d),
                });
                d
            }
            IntExpr::Bin(g, ab, line) => {
                let x = self.int_expr(&ab.0, None);
                let y = self.int_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IBin(*g, d, x, y, *line));
                d
            }
            IntExpr::Un(g, a, line) => {
                let x = self.int_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IUn(*g, d, x, *line));
                d
            }
            IntExpr::FromF(g, a, line) => {
                let x = self.float_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 1);
                self.emit(Op::IOfF(*g, d, x, *line));
                d
            }
            IntExpr::If(x) => {
                let d = self.dst(dst, 1);
                let inner = self.mark();
                let c = self.bool_expr(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.int_expr(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.int_expr(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            IntExpr::Block(x) => {
                self.stmts(&x.0);
                self.int_expr(&x.1, dst)
            }
        }
    }

    fn bool_expr(&mut self, e: &BoolExpr, dst: Option<Reg>) -> Reg {
        let mark = self.mark();
        match e {
            BoolExpr::Const(x) => {
                let r = Self::kreg(&mut self.kb, self.locals[2], *x);
                self.place_b(r, dst)
            }
            BoolExpr::Local(k) => self.place_b(*k as Reg, dst),
            BoolExpr::NodeFrame => {
                let d = self.dst(dst, 2);
                self.emit(Op::BFrame(d));
                d
            }
            BoolExpr::Not(a) => {
                let x = self.bool_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BNot(d, x));
                d
            }
            BoolExpr::And(xs) | BoolExpr::Or(xs) => {
                // Short-circuit through a fresh temporary: `dst` may be a
                // local that a later operand reads.
                let t = self.tmp(2);
                let inner = self.mark();
                let mut exits = Vec::new();
                for (k, x) in xs.iter().enumerate() {
                    self.bool_expr(x, Some(t));
                    self.reset(inner);
                    if k + 1 < xs.len() {
                        exits.push(self.emit(if matches!(e, BoolExpr::And(_)) {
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
            BoolExpr::Bit(g, ab) => {
                let x = self.bool_expr(&ab.0, None);
                let y = self.bool_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BBit(*g, d, x, y));
                d
            }
            BoolExpr::CmpF(c, ab) => {
                let x = self.float_expr(&ab.0, None);
                let y = self.float_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpF(*c, d, x, y));
                d
            }
            BoolExpr::CmpI(c, ab) => {
                let x = self.int_expr(&ab.0, None);
                let y = self.int_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpI(*c, d, x, y));
                d
            }
            BoolExpr::CmpB(c, ab) => {
                let x = self.bool_expr(&ab.0, None);
                let y = self.bool_expr(&ab.1, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BCmpB(*c, d, x, y));
                d
            }
            BoolExpr::FloatPredicate(p, a) => {
                let x = self.float_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BFPred(*p, d, x));
                d
            }
            BoolExpr::IntPredicate(p, a) => {
                let x = self.int_expr(a, None);
                self.reset(mark);
                let d = self.dst(dst, 2);
                self.emit(Op::BIPred(*p, d, x));
                d
            }
            BoolExpr::If(x) => {
                let d = self.dst(dst, 2);
                let inner = self.mark();
                let c = self.bool_expr(&x.0, None);
                self.reset(inner);
                let j_else = self.emit(Op::JumpIfNot(c, 0));
                self.bool_expr(&x.1, Some(d));
                self.reset(inner);
                let j_end = self.emit(Op::Jump(0));
                self.patch(j_else);
                self.bool_expr(&x.2, Some(d));
                self.reset(inner);
                self.patch(j_end);
                d
            }
            BoolExpr::Block(x) => {
                self.stmts(&x.0);
                self.bool_expr(&x.1, dst)
            }
        }
    }
}
