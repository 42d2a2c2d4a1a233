//! The Rhai scripting surface: an engine with flippy's types and functions
//! registered, a run context (output directory, seed override, checkpoints,
//! interrupts), and error reports that show file, line, column and source.

mod api_analysis;
pub mod api_docs;
mod api_spectrum;
pub mod api_mc_export {
    //! Checkpoint writing shared with the CLI.
    pub use super::api_mc::{capture_state, write_checkpoint, write_run_checkpoint};
}
mod api_energy;
mod api_io;
mod api_mc;
mod api_mesh;
mod api_misc;
mod api_terms;
pub mod convert;
pub mod handles;
pub mod lower;
pub mod overrides;
mod progress;
pub mod replay;
pub mod user;

use rhai::{Dynamic, Engine, EvalAltResult, Position, Scope, AST};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::{Rc, Weak};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// Set by the Ctrl-C / SIGTERM handler; checked between sweeps and by the
/// engine's progress hook, so a long loop stops with the state intact.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Which signal raised [`INTERRUPTED`] (a [`StopSignal`] code; 0 = SIGINT,
/// also for code that sets the flag directly).
static STOP_SIGNAL: AtomicU8 = AtomicU8::new(0);

/// Whether an interrupt is pending (and clear it).
pub fn take_interrupt() -> bool {
    take_stop().is_some()
}

/// The pending stop request, if any (and clear it).
pub fn take_stop() -> Option<StopSignal> {
    if INTERRUPTED.swap(false, Ordering::SeqCst) {
        Some(StopSignal::from_code(STOP_SIGNAL.swap(0, Ordering::SeqCst)))
    } else {
        None
    }
}

/// Ask the running script to stop at its next sweep boundary (what the
/// signal handler does; safe to call from any thread).
pub fn request_stop(signal: StopSignal) {
    STOP_SIGNAL.store(signal as u8, Ordering::SeqCst);
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// The signal that asked a run to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StopSignal {
    /// SIGINT (Ctrl-C): exit code 130.
    Interrupt = 0,
    /// SIGTERM (e.g. a batch system's time limit): exit code 143.
    Terminate = 1,
}

impl StopSignal {
    fn from_code(c: u8) -> StopSignal {
        if c == StopSignal::Terminate as u8 {
            StopSignal::Terminate
        } else {
            StopSignal::Interrupt
        }
    }

    /// The shell's exit code for a process stopped by this signal (128 + signal number).
    pub fn exit_code(self) -> i32 {
        match self {
            StopSignal::Interrupt => 130,
            StopSignal::Terminate => 143,
        }
    }

    /// What the run reports: "interrupted (Ctrl-C)" or "terminated (SIGTERM)".
    pub fn describe(self) -> &'static str {
        match self {
            StopSignal::Interrupt => "interrupted (Ctrl-C)",
            StopSignal::Terminate => "terminated (SIGTERM)",
        }
    }
}

/// The value an interrupted script stops with: carried as the token of
/// Rhai's `ErrorTerminated`, which a script cannot raise itself (`throw`
/// gives `ErrorRuntime`), so no script error is ever mistaken for a stop.
#[derive(Debug, Clone)]
pub struct Stopped {
    /// The signal.
    pub signal: StopSignal,
    /// The sweep the updater had completed, when the stop came between sweeps.
    pub after_sweep: Option<u64>,
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.signal.describe())?;
        if let Some(n) = self.after_sweep {
            write!(f, " after sweep {n}")?;
        }
        Ok(())
    }
}

impl Stopped {
    /// The Rhai error that carries this stop.
    pub fn into_error(self, pos: Position) -> Box<EvalAltResult> {
        EvalAltResult::ErrorTerminated(Dynamic::from(self), pos).into()
    }
}

/// The stop carried by a (possibly nested) script error, if it is one.
pub fn stopped_of(e: &EvalAltResult) -> Option<Stopped> {
    match e {
        EvalAltResult::ErrorTerminated(token, _) => token.clone().try_cast::<Stopped>(),
        EvalAltResult::ErrorInFunctionCall(_, _, inner, _) => stopped_of(inner),
        _ => None,
    }
}

/// Why a script run failed: stopped by a signal, or an error.
#[derive(Debug, Clone)]
pub struct ScriptFailure {
    /// The report (file, line, column, source line).
    pub message: String,
    /// Set when the script was stopped by a signal rather than failing.
    pub stopped: Option<Stopped>,
}

impl std::fmt::Display for ScriptFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

thread_local! {
    /// Set while an updater runs a sweep or move (which may call an
    /// interpreted energy function): the progress hook then leaves a pending
    /// interrupt to the check after the sweep, so a run stops on a sweep
    /// boundary and its checkpoint resumes bit for bit.
    static IN_UPDATER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f` with the progress hook's interrupt check deferred (see `IN_UPDATER`).
pub(crate) fn in_updater<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            IN_UPDATER.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(IN_UPDATER.with(|c| c.replace(true)));
    f()
}

/// Settings of one script run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Directory that relative output paths are written under.
    pub out_dir: PathBuf,
    /// Overrides the `seed` of every `metropolis(...)` call.
    pub seed: Option<u64>,
    /// Write a checkpoint every this many sweeps (0 = never).
    pub checkpoint_every: u64,
    /// Where periodic / final checkpoints go (relative to `out_dir`).
    pub checkpoint_path: PathBuf,
    /// Resume the run from this run checkpoint (see [`replay`]).
    pub resume: Option<PathBuf>,
    /// Suppress progress output.
    pub quiet: bool,
    /// Show a progress bar (stderr is a terminal).
    pub progress_bar: bool,
    /// Maximum number of script operations (0 = unlimited).
    pub max_operations: u64,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            out_dir: PathBuf::from("out"),
            seed: None,
            checkpoint_every: 0,
            checkpoint_path: PathBuf::from("checkpoint.json"),
            resume: None,
            quiet: false,
            progress_bar: false,
            max_operations: 0,
        }
    }
}

/// Shared state of a run, captured by the registered functions.
pub struct Ctx {
    /// Options.
    pub opts: RunOptions,
    /// Updaters created so far (for final checkpoints on interrupt).
    pub updaters: RefCell<Vec<Weak<RefCell<handles::McState>>>>,
    /// Notices already printed (each once).
    pub notices: RefCell<Vec<String>>,
    /// Every updater of the run, and the plan of a resumed run.
    pub run: RefCell<replay::RunLog>,
    /// Why `opts.resume` could not be read (reported by the first `metropolis`).
    pub resume_error: RefCell<Option<String>>,
}

impl Ctx {
    /// Resolve an output path under the output directory.
    pub fn out_path(&self, p: &str) -> PathBuf {
        let p = Path::new(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.opts.out_dir.join(p)
        }
    }

    /// Where the checkpoint of sweep `n` goes: `--checkpoint` under the output
    /// directory, with `{sweep}` replaced by `n` (to keep a series of them).
    pub fn checkpoint_path(&self, n: u64) -> PathBuf {
        let p = self
            .opts
            .checkpoint_path
            .to_string_lossy()
            .replace("{sweep}", &n.to_string());
        self.out_path(&p)
    }

    /// Print a one-line notice to stderr once.
    pub fn notice(&self, msg: String) {
        let mut n = self.notices.borrow_mut();
        if !n.contains(&msg) {
            eprintln!("{msg}");
            n.push(msg);
        }
    }

    /// The most recently created live updater.
    pub fn last_updater(&self) -> Option<handles::McHandle> {
        self.updaters
            .borrow()
            .iter()
            .rev()
            .find_map(|w| w.upgrade())
            .map(handles::McHandle)
    }
}

/// A Rhai engine with the flippy API, plus its run context.
pub struct ScriptHost {
    /// The engine.
    pub engine: Engine,
    /// Run context.
    pub ctx: Rc<Ctx>,
}

impl ScriptHost {
    /// Build an engine with every flippy function registered.
    pub fn new(opts: RunOptions) -> ScriptHost {
        let ctx = Rc::new(Ctx {
            opts,
            updaters: RefCell::new(Vec::new()),
            notices: RefCell::new(Vec::new()),
            run: RefCell::new(replay::RunLog::default()),
            resume_error: RefCell::new(None),
        });
        if let Some(path) = &ctx.opts.resume {
            match crate::io::checkpoint::RunCheckpoint::load(path) {
                Ok(plan) => ctx.run.borrow_mut().start_replay(plan),
                Err(e) => *ctx.resume_error.borrow_mut() = Some(e),
            }
        }
        let mut engine = Engine::new();
        engine.set_max_expr_depths(256, 256);
        engine.set_fail_on_invalid_map_property(true);
        if ctx.opts.max_operations > 0 {
            engine.set_max_operations(ctx.opts.max_operations);
        }
        engine.on_progress(|_| {
            if IN_UPDATER.with(|c| c.get()) {
                return None;
            }
            take_stop().map(|signal| {
                Dynamic::from(Stopped {
                    signal,
                    after_sweep: None,
                })
            })
        });
        // A resumed run's prints before its checkpoint were printed by the
        // run that made it (and would show the replay's unadvanced state).
        let c = ctx.clone();
        engine.on_print(move |s| {
            if !c.run.borrow().replaying() {
                println!("{s}");
            }
        });
        api_mesh::register(&mut engine, &ctx);
        api_energy::register(&mut engine, &ctx);
        api_mc::register(&mut engine, &ctx);
        api_io::register(&mut engine, &ctx);
        api_misc::register(&mut engine, &ctx);
        api_analysis::register(&mut engine, &ctx);
        api_spectrum::register(&mut engine);
        api_terms::register(&mut engine);
        ScriptHost { engine, ctx }
    }

    /// Compile a script (the error shows line, column and the source line).
    pub fn compile(&self, name: &str, source: &str) -> Result<AST, String> {
        self.engine
            .compile(source)
            .map(|mut ast| {
                ast.set_source(name);
                ast
            })
            .map_err(|e| {
                let pos = e.position();
                format_error(
                    name,
                    source,
                    pos,
                    &format!("syntax error: {}", e.err_type()),
                )
            })
    }

    /// Run a script file's source to completion.
    pub fn run_source(&self, name: &str, source: &str, scope: &mut Scope) -> Result<(), String> {
        self.run_script(name, source, scope).map_err(|f| f.message)
    }

    /// Run a script file's source to completion, telling a stop by a signal
    /// (see [`Stopped`]) from an error.
    pub fn run_script(
        &self,
        name: &str,
        source: &str,
        scope: &mut Scope,
    ) -> Result<(), ScriptFailure> {
        let ast = self
            .compile(name, source)
            .map_err(|message| ScriptFailure {
                message,
                stopped: None,
            })?;
        self.engine
            .run_ast_with_scope(scope, &ast)
            .map_err(|e| ScriptFailure {
                message: describe_eval_error(name, source, &e),
                stopped: stopped_of(&e),
            })
    }
}

/// The innermost position and message of a (possibly nested) runtime error.
pub fn describe_eval_error(name: &str, source: &str, e: &EvalAltResult) -> String {
    // Errors raised inside functions are wrapped; report the call-site line in
    // the script together with the innermost message.
    let mut msg = plain_message(e);
    let mut pos = e.position();
    let mut inner = e;
    while let EvalAltResult::ErrorInFunctionCall(_, _, err, p) = inner {
        if pos.is_none() {
            pos = *p;
        }
        inner = err;
        msg = plain_message(inner);
    }
    if let EvalAltResult::ErrorInFunctionCall(..) = e {
        // Prefer the innermost position when it is inside this same source.
        let ip = inner.position();
        if !ip.is_none() {
            pos = ip;
        }
    }
    format_error(name, source, pos, &msg)
}

/// The reason a script was stopped by the progress hook (an interrupt), which
/// Rhai itself only reports as "Script terminated".
pub fn termination_reason(e: &EvalAltResult) -> Option<String> {
    match e {
        EvalAltResult::ErrorTerminated(token, _) => {
            Some(match token.clone().try_cast::<Stopped>() {
                Some(stop) => stop.to_string(),
                None => token
                    .clone()
                    .into_string()
                    .unwrap_or_else(|_| "script terminated".to_string()),
            })
        }
        EvalAltResult::ErrorInFunctionCall(_, _, inner, _) => termination_reason(inner),
        _ => None,
    }
}

fn plain_message(e: &EvalAltResult) -> String {
    match e {
        EvalAltResult::ErrorRuntime(d, _) => d.to_string(),
        EvalAltResult::ErrorTerminated(..) => termination_reason(e).unwrap_or_default(),
        EvalAltResult::ErrorInFunctionCall(_, _, inner, _) => plain_message(inner),
        other => {
            let s = other.to_string();
            // Rhai appends " (line x, position y)"; we print our own location.
            match s.rfind(" (line ") {
                Some(k) => s[..k].to_string(),
                None => s,
            }
        }
    }
}

/// `file:line:col: message`, then the source line and a caret.
pub fn format_error(name: &str, source: &str, pos: Position, msg: &str) -> String {
    match (pos.line(), pos.position()) {
        (Some(line), col) => {
            let col = col.unwrap_or(1);
            let text = source.lines().nth(line - 1).unwrap_or("");
            format!(
                "{name}:{line}:{col}: error: {msg}\n  {line:>4} | {text}\n       | {caret:>width$}",
                caret = "^",
                width = col
            )
        }
        _ => format!("{name}: error: {msg}"),
    }
}
