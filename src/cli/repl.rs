//! `flippy repl`: an interactive session over the script API, with history,
//! multi-line input, `:help`, `:load`, `:vars`, tab completion and Ctrl-C
//! that stops a running loop while keeping the simulation state.
//!
//! Whether an entry is complete is decided by Rhai's own tokenizer (see
//! [`is_complete`]), so braces inside strings, character literals and
//! comments do not keep the prompt waiting. Errors are reported against the
//! entry or file whose text they are in: a function defined in an earlier
//! entry (or a `:load`ed file) is shown with that entry's name and line.

use crate::script::handles::{EnergySpec, McHandle, MeshHandle, NodeView};
use crate::script::sandbox::FsPolicy;
use crate::script::{api_docs, format_error, RunOptions, ScriptHost};
use rhai::{Dynamic, Engine, EvalAltResult, Scope, Token, AST};
use rustyline::completion::{Completer, Pair};
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::validate::{ValidationContext, ValidationResult, Validator};
use rustyline::{Context, Editor, Helper};
use std::collections::HashMap;
use std::io::{BufRead, IsTerminal};
use std::path::PathBuf;

struct ApiCompleter;

impl Completer for ApiCompleter {
    type Candidate = Pair;
    fn complete(
        &self,
        line: &str,
        pos: usize,
        _ctx: &Context<'_>,
    ) -> rustyline::Result<(usize, Vec<Pair>)> {
        let start = line[..pos]
            .rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
            .map(|k| k + 1)
            .unwrap_or(0);
        let word = &line[start..pos];
        let mut names: Vec<&str> = api_docs::names();
        names.extend([":help", ":load", ":vars", ":quit"]);
        let cands = names
            .into_iter()
            .filter(|n| n.starts_with(word) && !word.is_empty())
            .map(|n| Pair {
                display: n.to_string(),
                replacement: n.to_string(),
            })
            .collect();
        Ok((start, cands))
    }
}
impl Hinter for ApiCompleter {
    type Hint = String;
}
impl Highlighter for ApiCompleter {}
impl Validator for ApiCompleter {
    // Enter on an incomplete entry inserts a newline instead of submitting,
    // so a multi-line entry is edited, submitted and kept in history as one.
    fn validate(&self, ctx: &mut ValidationContext<'_>) -> rustyline::Result<ValidationResult> {
        Ok(if entry_is_complete(ctx.input()) {
            ValidationResult::Valid(None)
        } else {
            ValidationResult::Incomplete
        })
    }
}
impl Helper for ApiCompleter {}

/// Whether a REPL entry is ready to run: a `:command`, or script text that
/// [`is_complete`].
fn entry_is_complete(text: &str) -> bool {
    (text.trim_start().starts_with(':') && !text.contains('\n')) || is_complete(text)
}

/// Which bracket an entry has left open.
#[derive(PartialEq)]
enum Open {
    /// `{` or `#{`.
    Brace,
    /// `(`.
    Paren,
    /// `[`.
    Bracket,
    /// The `{` of a `${` inside a back-tick string: its `}` resumes the string.
    Interpolation,
}

/// Whether `text` is complete script input, or needs more lines: it ends
/// inside an unclosed `{` / `(` / `[`, a block comment, a back-tick string or
/// a string continued with `\`. Text with a syntax error that more lines
/// cannot fix (an unmatched closer, a bad token) counts as complete, so the
/// parser reports the error at once instead of the prompt waiting.
///
/// The text is read with Rhai's own tokenizer, so brackets inside strings,
/// character literals and comments do not count.
pub fn is_complete(text: &str) -> bool {
    let engine = Engine::new_raw();
    let inputs = [text];
    let (mut it, _control) = engine.lex(&inputs);
    let mut stack: Vec<Open> = Vec::new();
    let mut interpolation_next = false;
    loop {
        // Raw tokens, not the iterator: the iterator turns "end of input
        // inside a multi-line string" into the same error as a string left
        // open on one line, and only the first can be completed.
        let (token, _) = rhai::get_next_token(&mut it.stream, &mut it.state, &mut it.pos);
        match token {
            Token::EOF => return it.state.comment_level == 0 && stack.is_empty(),
            Token::StringConstant(_) if it.state.is_within_text_terminated_by.is_some() => {
                return false
            }
            Token::InterpolatedString(_) => interpolation_next = true,
            Token::LeftBrace if interpolation_next => {
                interpolation_next = false;
                stack.push(Open::Interpolation);
            }
            Token::LeftBrace | Token::MapStart => stack.push(Open::Brace),
            Token::LeftParen => stack.push(Open::Paren),
            Token::LeftBracket => stack.push(Open::Bracket),
            Token::RightBrace => match stack.pop() {
                Some(Open::Brace) => {}
                // The parser would switch the tokenizer back to the string here.
                Some(Open::Interpolation) => {
                    it.state.is_within_text_terminated_by = Some("`".into());
                }
                _ => return true,
            },
            Token::RightParen if stack.pop() != Some(Open::Paren) => return true,
            Token::RightBracket if stack.pop() != Some(Open::Bracket) => return true,
            Token::LexError(_) => return true,
            _ => {}
        }
    }
}

/// One entry (or loaded file) of the session: its name and text.
struct Entry {
    name: String,
    source: String,
}

/// The REPL state: engine, variables and the functions defined so far.
pub struct Repl {
    host: ScriptHost,
    scope: Scope<'static>,
    functions: AST,
    /// Every entry so far, to show the source line of an error inside a
    /// function defined in an earlier one.
    entries: Vec<Entry>,
    /// The entry that defined each function (by name; the latest wins, as
    /// in `functions`).
    defined_in: HashMap<String, usize>,
}

impl Repl {
    /// A new session writing outputs under `out_dir`.
    pub fn new(out_dir: PathBuf) -> Repl {
        Repl::with_policy(out_dir, FsPolicy::unrestricted())
    }

    /// A new session whose scripts may touch files only as `fs` allows.
    pub fn with_policy(out_dir: PathBuf, fs: FsPolicy) -> Repl {
        let host = ScriptHost::new(RunOptions {
            out_dir,
            progress_bar: false,
            fs,
            ..RunOptions::default()
        });
        Repl {
            host,
            scope: Scope::new(),
            functions: AST::empty(),
            entries: Vec::new(),
            defined_in: HashMap::new(),
        }
    }

    /// Evaluate one complete input, named `<repl N>`; returns the value of an
    /// expression as text.
    pub fn eval(&mut self, input: &str) -> Result<Option<String>, String> {
        let name = format!("<repl {}>", self.entries.len() + 1);
        self.eval_named(&name, input)
    }

    /// Evaluate `input` as the entry or file `name` (errors are labelled with it).
    pub fn eval_named(&mut self, name: &str, input: &str) -> Result<Option<String>, String> {
        let index = self.entries.len();
        self.entries.push(Entry {
            name: name.to_string(),
            source: input.to_string(),
        });
        let ast = self.host.compile(name, input)?;
        for f in ast.iter_functions() {
            self.defined_in.insert(f.name.to_string(), index);
        }
        let merged = self.functions.merge(&ast);
        let r: Result<Dynamic, _> = self
            .host
            .engine
            .eval_ast_with_scope(&mut self.scope, &merged);
        // Keep function definitions for later lines, whether or not the statements failed.
        self.functions = merged.clone_functions_only();
        match r {
            Ok(v) if v.is_unit() => Ok(None),
            Ok(v) => Ok(Some(v.to_string())),
            Err(e) => Err(self.describe(index, &e)),
        }
    }

    /// The report of a runtime error of entry `index`: where the innermost
    /// error is, in the text of the entry that defined the function it is in,
    /// and the call in this entry that led there.
    fn describe(&self, index: usize, e: &EvalAltResult) -> String {
        let here = &self.entries[index];
        let mut calls = Vec::new();
        let mut inner = e;
        while let EvalAltResult::ErrorInFunctionCall(f, _, err, pos) = inner {
            calls.push((f.as_str(), *pos));
            inner = err;
        }
        let Some(&(innermost, _)) = calls.last() else {
            return self.host.describe(&here.name, &here.source, e);
        };
        let home = self.defined_in.get(innermost).copied().unwrap_or(index);
        if home == index || inner.position().is_none() {
            return self.host.describe(&here.name, &here.source, e);
        }
        let def = &self.entries[home];
        let mut report = self.host.describe(&def.name, &def.source, inner);
        let called = format_error(
            &here.name,
            &here.source,
            calls[0].1,
            &format!("`{}` was called from here", calls[0].0),
        );
        report.push('\n');
        report.push_str(&called.replacen(": error: ", ": note: ", 1));
        report
    }

    /// What `:vars` prints: one line per variable, or that there are none.
    pub fn vars(&self) -> String {
        if self.scope.is_empty() {
            return "  (no variables yet; `let x = …;` makes one)".to_string();
        }
        self.scope
            .iter()
            .map(|(name, constant, value)| {
                format!(
                    "  {}{name} = {}",
                    if constant { "const " } else { "" },
                    self.describe_value(&value)
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// A value as the user knows it: a mesh by its size, an updater by its
    /// sweep count, numbers and strings by their value.
    fn describe_value(&self, v: &Dynamic) -> String {
        if let Some(m) = v.read_lock::<MeshHandle>() {
            return match m.0.try_borrow() {
                Ok(m) => format!("mesh, {} nodes", m.n_nodes()),
                Err(_) => "mesh (in use by a running updater)".to_string(),
            };
        }
        if let Some(mc) = v.read_lock::<McHandle>() {
            return match mc.0.try_borrow() {
                Ok(s) => format!(
                    "updater at sweep {}, kT = {}",
                    s.updater.sweeps(),
                    s.updater.params().kt
                ),
                Err(_) => "updater (running)".to_string(),
            };
        }
        if let Some(e) = v.read_lock::<EnergySpec>() {
            return crate::script::describe_energy(&e);
        }
        if let Some(n) = v.read_lock::<NodeView>() {
            return format!(
                "node {} at ({}, {}, {})",
                n.id, n.pos[0], n.pos[1], n.pos[2]
            );
        }
        if v.is_string() {
            return short(&format!("{:?}", v.to_string()));
        }
        if v.is_variant() {
            // Another flippy type: its script name, not the Rust one.
            return self.host.engine.map_type_name(v.type_name()).to_string();
        }
        short(&v.to_string())
    }

    /// Handle a `:command`; returns false on `:quit`.
    pub fn command(&mut self, line: &str) -> bool {
        let mut parts = line.splitn(2, char::is_whitespace);
        match parts.next().unwrap_or("") {
            ":quit" | ":q" | ":exit" => return false,
            ":help" | ":h" => {
                println!("flippy REPL: type script statements; blocks may span lines. Commands: :help, :load FILE, :vars, :quit");
                for (_, sig, doc) in api_docs::API {
                    println!("  {sig:<60} {doc}");
                }
            }
            ":vars" => println!("{}", self.vars()),
            ":load" => match parts.next().map(str::trim) {
                Some(f) if !f.is_empty() => match std::fs::read_to_string(f) {
                    Ok(src) => match self.eval_named(f, &src) {
                        Ok(Some(v)) => println!("{v}"),
                        Ok(None) => {}
                        Err(e) => eprintln!("{e}"),
                    },
                    Err(e) => eprintln!("error: cannot read {f}: {e}"),
                },
                _ => eprintln!("usage: :load FILE"),
            },
            other => eprintln!("unknown command {other}; try :help"),
        }
        true
    }
}

fn short(s: &str) -> String {
    if s.chars().count() > 100 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(100).map(|c| c.0).unwrap_or(s.len())]
        )
    } else {
        s.to_string()
    }
}

/// Run the REPL (reads piped stdin line by line when it is not a terminal).
pub fn repl(script: Option<PathBuf>, out_dir: PathBuf, fs: FsPolicy) -> i32 {
    super::run::install_interrupt_handler();
    let _ = std::fs::create_dir_all(&out_dir);
    let mut repl = Repl::with_policy(out_dir, fs);
    if let Some(s) = script {
        if !repl.command(&format!(":load {}", s.display())) {
            return 0;
        }
    }
    // Runs one complete entry; false on `:quit`.
    let handle = |repl: &mut Repl, input: &str| -> bool {
        if input.trim_start().starts_with(':') {
            return repl.command(input.trim());
        }
        if input.trim().is_empty() {
            return true;
        }
        match repl.eval(input) {
            Ok(Some(v)) => println!("{v}"),
            Ok(None) => {}
            Err(e) => eprintln!("{e}"),
        }
        true
    };
    if !std::io::stdin().is_terminal() {
        let mut pending = String::new();
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            pending.push_str(&line);
            if !entry_is_complete(&pending) {
                pending.push('\n');
                continue;
            }
            let input = std::mem::take(&mut pending);
            if !handle(&mut repl, &input) {
                return 0;
            }
        }
        if !pending.trim().is_empty() {
            eprintln!("error: input ended inside an open block, comment or string:\n{pending}");
            return 1;
        }
        return 0;
    }
    let mut ed: Editor<ApiCompleter, rustyline::history::DefaultHistory> = match Editor::new() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot start the line editor: {e}");
            return 1;
        }
    };
    ed.set_helper(Some(ApiCompleter));
    let history = std::env::var_os("FLIPPY_HISTORY")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".flippy_history")));
    if let Some(h) = &history {
        let _ = ed.load_history(h);
    }
    println!(
        "flippy {} REPL — :help lists the API, :quit leaves; Ctrl-C stops a running loop",
        env!("CARGO_PKG_VERSION")
    );
    loop {
        // The validator keeps an incomplete entry open for more lines, so
        // `readline` returns a whole (possibly multi-line) entry.
        match ed.readline("flippy> ") {
            Ok(entry) => {
                let _ = ed.add_history_entry(entry.as_str());
                if !handle(&mut repl, &entry) {
                    break;
                }
            }
            Err(ReadlineError::Interrupted) => {
                println!("(Ctrl-C: input cleared; :quit to leave)");
            }
            Err(ReadlineError::Eof) => break,
            Err(e) => {
                eprintln!("error: {e}");
                break;
            }
        }
    }
    if let Some(h) = &history {
        let _ = ed.save_history(h);
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brackets_in_strings_chars_and_comments_do_not_count() {
        for text in [
            "let q = 5; /* { */",
            "print('{');",
            "print(\"{ [ (\");",
            "let s = `a { b`;",
            "let x = 1; // {",
            "/* nested /* { */ still comment */ let y = 2;",
            "let t = `n = ${ 1 + 2 } {`;",
            "let m = #{ a: 1 };",
            "fn f(x) {\n  x * 2\n}",
        ] {
            assert!(is_complete(text), "{text:?} is complete");
        }
    }

    #[test]
    fn open_blocks_comments_and_strings_wait_for_more() {
        for text in [
            "fn f(x) {",
            "let a = [1, 2,",
            "print(1 +",
            "let m = #{ a: 1,",
            "/* a comment that goes on",
            "let s = `first line",
            "let s = \"continued \\",
            "let t = `${ if true {",
            "let t = `${ 1 } and still open",
            "if x { print('}'); ",
        ] {
            assert!(!is_complete(text), "{text:?} needs more input");
        }
    }

    #[test]
    fn errors_that_more_lines_cannot_fix_are_complete() {
        // The parser reports these at once.
        for text in ["let a = 1; }", "print(]", "let s = \"open", "let c = '';"] {
            assert!(is_complete(text), "{text:?} is reported, not continued");
        }
    }

    #[test]
    fn commands_are_complete_entries() {
        assert!(entry_is_complete(":vars"));
        assert!(entry_is_complete(":load a{b.rhai"));
        assert!(!entry_is_complete("fn f() {"));
    }
}
