//! The Rhai scripting surface: an engine with flippy's types and functions
//! registered, a run context (output directory, seed override, checkpoints,
//! interrupts), and error reports that show file, line, column and source.

#![warn(missing_docs)]
// Every `unsafe` block states why it is sound, and so does every unsafe
// operation inside an `unsafe fn` (its body is not one blanket licence).
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

mod api_analysis;
pub mod api_docs;
mod api_spectrum;
pub mod api_mc_export {
    //! Checkpoint writing shared with the CLI.
    pub use super::api_mc::{capture_state, write_checkpoint, write_run_checkpoint};
}
mod api_energy;
pub mod api_exchange;
mod api_io;
mod api_mc;
mod api_mesh;
mod api_misc;
mod api_report;
mod api_species;
mod api_terms;
mod api_vtu;
pub mod convert;
pub mod handles;
pub mod lower;
pub mod overrides;
pub use api_report::REPORT_FILE;
mod progress;
pub mod replay;
pub mod sandbox;
pub mod user;

/// One-line description of an energy's terms (as its `to_string`).
pub use api_energy::describe as describe_energy;

use rhai::{Dynamic, Engine, EvalAltResult, Position, Scope, AST};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::{Rc, Weak};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::Arc;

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

/// The pending stop request, if any (and clear it). On a thread given a
/// stop flag ([`set_thread_stop_flag`], an ensemble member) the flag is read
/// and left set, so every member of the ensemble sees one stop request.
pub fn take_stop() -> Option<StopSignal> {
    if let Some(flag) = STOP_FLAG.with(|f| f.borrow().clone()) {
        return flag
            .load(Ordering::SeqCst)
            .then(|| StopSignal::from_code(STOP_SIGNAL.load(Ordering::SeqCst)));
    }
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

/// Make this thread's runs stop when `flag` is raised (instead of consuming
/// the process-wide [`INTERRUPTED`], which only one thread would see), and
/// send this thread's notices to `log` instead of stderr. `None` restores both.
pub fn set_thread_stop_flag(flag: Option<Arc<AtomicBool>>, log: Option<std::fs::File>) {
    STOP_FLAG.with(|f| *f.borrow_mut() = flag);
    NOTICE_LOG.with(|f| *f.borrow_mut() = log);
}

thread_local! {
    /// Set while an updater runs a sweep or move (which may call an
    /// interpreted energy function): the progress hook then leaves a pending
    /// interrupt to the check after the sweep, so a run stops on a sweep
    /// boundary and its checkpoint resumes bit for bit.
    static IN_UPDATER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// The stop flag of an ensemble member running on this thread.
    static STOP_FLAG: RefCell<Option<Arc<AtomicBool>>> = const { RefCell::new(None) };
    /// Where this thread's notices go (an ensemble member's log), if not stderr.
    static NOTICE_LOG: RefCell<Option<std::fs::File>> = const { RefCell::new(None) };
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
    /// Where the script may read and write files (default: anywhere; the
    /// `flippy` commands confine it, see [`sandbox`]).
    pub fs: sandbox::FsPolicy,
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
            fs: sandbox::FsPolicy::unrestricted(),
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
    /// `.pvd` time series written as updaters sweep (see `api_vtu`).
    pub(crate) trajectories: RefCell<Vec<api_vtu::Trajectory>>,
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

    /// A path a script function `what` writes: resolved as
    /// [`Ctx::out_path`] does, then checked against the run's file policy.
    pub fn write_path(&self, what: &str, p: &str) -> convert::SResult<PathBuf> {
        if p.trim().is_empty() {
            // Joined to the output directory, "" would name the directory
            // itself and fail later with an unhelpful "Not a directory".
            return convert::err(format!(
                "{what}: the file name is empty; give a path such as \"shape.json\""
            ));
        }
        let path = self.out_path(p);
        let o = &self.opts;
        o.fs.check(&o.out_dir, what, p, &path, sandbox::Access::Write)
            .or_else(convert::err)?;
        Ok(path)
    }

    /// A path a script function `what` reads (relative to the current
    /// directory, as given), checked against the run's file policy.
    pub fn read_path(&self, what: &str, p: &str) -> convert::SResult<PathBuf> {
        let path = PathBuf::from(p);
        let o = &self.opts;
        o.fs.check(&o.out_dir, what, p, &path, sandbox::Access::Read)
            .or_else(convert::err)?;
        Ok(path)
    }

    /// Where the checkpoint of sweep `n` goes: `--checkpoint` under the output
    /// directory, with `{sweep}` replaced by `n` (to keep a series of them).
    /// A run passes its total sweep count ([`replay::RunLog::total_sweeps`]),
    /// not one updater's, so that a script with an updater per stage does
    /// not overwrite the previous stages' checkpoints.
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
            let logged = NOTICE_LOG.with(|f| {
                f.borrow_mut()
                    .as_mut()
                    .map(|file| std::io::Write::write_all(file, format!("{msg}\n").as_bytes()))
                    .is_some()
            });
            if !logged {
                eprintln!("{msg}");
            }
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
            trajectories: RefCell::new(Vec::new()),
            run: RefCell::new(replay::RunLog::default()),
            resume_error: RefCell::new(None),
        });
        if let Some(path) = &ctx.opts.resume {
            match flippy_io::checkpoint::RunCheckpoint::load(path) {
                Ok(plan) => ctx.run.borrow_mut().start_replay(plan),
                Err(e) => *ctx.resume_error.borrow_mut() = Some(e.to_string()),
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
        if ctx.opts.fs.confined {
            engine.set_module_resolver(sandbox::CheckedModules::new(
                Rc::new(ctx.opts.fs.clone()),
                ctx.opts.out_dir.clone(),
            ));
        }
        api_mesh::register(&mut engine, &ctx);
        api_energy::register(&mut engine, &ctx);
        api_mc::register(&mut engine, &ctx);
        api_io::register(&mut engine, &ctx);
        api_vtu::register(&mut engine, &ctx);
        api_misc::register(&mut engine, &ctx);
        api_analysis::register(&mut engine, &ctx);
        api_spectrum::register(&mut engine);
        api_terms::register(&mut engine);
        api_report::register(&mut engine, &ctx);
        api_species::register(&mut engine, &ctx);
        api_exchange::register(&mut engine, &ctx);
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
                message: self.describe(name, source, &e),
                stopped: stopped_of(&e),
            })
    }

    /// [`describe_eval_error`], with the operations limit named (Rhai only
    /// says "Too many operations").
    pub fn describe(&self, name: &str, source: &str, e: &EvalAltResult) -> String {
        let mut innermost = e;
        while let EvalAltResult::ErrorInFunctionCall(_, _, inner, _) = innermost {
            innermost = inner;
        }
        if let EvalAltResult::ErrorTooManyOperations(pos) = innermost {
            let pos = if pos.is_none() { e.position() } else { *pos };
            return format_error(
                name,
                source,
                pos,
                &format!(
                    "the script ran more than {} operations, the limit set by --max-operations; raise it (e.g. --max-operations {}) or pass --max-operations 0 for no limit",
                    self.ctx.opts.max_operations,
                    self.ctx.opts.max_operations.saturating_mul(10)
                ),
            );
        }
        let text = describe_eval_error(name, source, e);
        match self.unknown_property(&text) {
            Some((rhai_words, ours)) => text.replacen(&rhai_words, &ours, 1),
            None => text,
        }
    }

    /// Rhai's "Unknown property 'p' - a getter is not registered for type
    /// 'T'" or "No writable property 'p' - a setter is not registered for
    /// type 'T' to handle 'U'" (found in `text`) and the same said in the
    /// user's words: the value's kind as scripts call it (a `mesh`, also
    /// inside a custom energy; a `node`, an `updater`, an `energy`), its
    /// valid properties (the getters, or setters, the engine has for that
    /// type) and a close match.
    fn unknown_property(&self, text: &str) -> Option<(String, String)> {
        let forms = [
            (
                "Unknown property '",
                "' - a getter is not registered for type '",
                "get$",
            ),
            (
                "No writable property '",
                "' - a setter is not registered for type '",
                "set$",
            ),
        ];
        let (head, mid, prefix, start) = forms
            .iter()
            .find_map(|&(h, m, p)| text.find(h).map(|k| (h, m, p, k)))?;
        let rest = &text[start + head.len()..];
        let (prop, rest) = rest.split_once(mid)?;
        let (ty, tail) = rest.split_once('\'')?;
        let mut rhai_words = format!("{head}{prop}{mid}{ty}'");
        if prefix == "set$" {
            // "… to handle 'i64'": the value's type is not the problem.
            if let Some(handle) = tail
                .strip_prefix(" to handle '")
                .and_then(|t| t.split_once('\''))
            {
                rhai_words += &format!(" to handle '{}'", handle.0);
            }
        }
        let kind = match ty {
            "Mesh" | "MeshView" => "mesh",
            "Node" => "node",
            "Updater" => "updater",
            "Energy" => "energy",
            "HeightSpectrum" => "height spectrum",
            // Rhai's own types (numbers, strings…): its words are clear.
            _ => return None,
        };
        // Every getter (setter) of the same user-facing kind (a custom
        // energy's mesh is a view type with the mesh's getters).
        let mut props: Vec<String> = self
            .engine
            .gen_fn_signatures(false)
            .iter()
            .filter_map(|sig| {
                let sig = sig.strip_prefix(prefix)?;
                let (name, params) = sig.split_once('(')?;
                let first = params.split([',', ')']).next()?;
                let t = first
                    .rsplit(':')
                    .next()?
                    .trim()
                    .trim_start_matches("&mut ")
                    .trim();
                let same = t == ty || (kind == "mesh" && matches!(t, "Mesh" | "MeshView"));
                same.then(|| name.to_string())
            })
            .collect();
        props.sort();
        props.dedup();
        let a = article(kind);
        let mut ours = if prefix == "get$" {
            format!("{a} {kind} has no property `{prop}`")
        } else {
            format!("{a} {kind} has no property `{prop}` that a script can set")
        };
        let list = if prefix == "get$" {
            "its properties are"
        } else {
            "the ones it can set are"
        };
        if props.is_empty() {
            ours += &if prefix == "get$" {
                format!(" ({a} {kind} has no properties)")
            } else {
                format!(" (no property of {a} {kind} can be set)")
            };
        } else {
            if let Some(close) = props.iter().find(|p| convert::similar(prop, p)) {
                ours += &format!(" (did you mean `{close}`?)");
            }
            ours += &format!("; {list}: {}", props.join(", "));
        }
        Some((rhai_words, ours))
    }
}

/// "a" or "an" before a word.
fn article(word: &str) -> &'static str {
    if word.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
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
            // Rhai puts some positions (the end of input) at column 0; users count from 1.
            let col = col.unwrap_or(1).max(1);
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
