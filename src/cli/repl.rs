//! `flippy repl`: an interactive session over the script API, with history,
//! multi-line input, `:help`, `:load`, `:vars`, tab completion and Ctrl-C
//! that stops a running loop while keeping the simulation state.

use crate::script::sandbox::FsPolicy;
use crate::script::{api_docs, describe_eval_error, RunOptions, ScriptHost};
use rhai::{Dynamic, Scope, AST};
use rustyline::completion::{Completer, Pair};
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::validate::Validator;
use rustyline::{Context, Editor, Helper};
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
impl Validator for ApiCompleter {}
impl Helper for ApiCompleter {}

/// Net count of open braces, brackets and parentheses (outside strings and
/// comments), to know when a multi-line input is complete.
fn open_depth(text: &str) -> i64 {
    let mut depth = 0i64;
    for line in text.lines() {
        // The quote that opened the current string literal, if inside one.
        let mut quote: Option<char> = None;
        let mut prev = ' ';
        for c in line.chars() {
            match quote {
                Some(q) => {
                    if c == q && prev != '\\' {
                        quote = None;
                    }
                }
                None => match c {
                    '"' | '`' => quote = Some(c),
                    '/' if prev == '/' => break,
                    '{' | '(' | '[' => depth += 1,
                    '}' | ')' | ']' => depth -= 1,
                    _ => {}
                },
            }
            prev = c;
        }
    }
    depth
}

/// The REPL state: engine, variables and the functions defined so far.
pub struct Repl {
    host: ScriptHost,
    scope: Scope<'static>,
    functions: AST,
    line_no: usize,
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
            line_no: 0,
        }
    }

    /// Evaluate one complete input; prints the value of an expression.
    pub fn eval(&mut self, input: &str) -> Result<Option<String>, String> {
        self.line_no += 1;
        let name = format!("<repl {}>", self.line_no);
        let ast = self.host.compile(&name, input)?;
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
            Err(e) => Err(describe_eval_error(&name, input, &e)),
        }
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
            ":vars" => {
                for (name, constant, value) in self.scope.iter() {
                    println!(
                        "  {}{name} = {}",
                        if constant { "const " } else { "" },
                        short(&value)
                    );
                }
            }
            ":load" => match parts.next().map(str::trim) {
                Some(f) if !f.is_empty() => match std::fs::read_to_string(f) {
                    Ok(src) => match self.eval(&src) {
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

fn short(v: &Dynamic) -> String {
    let s = v.to_string();
    if s.len() > 100 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(100).map(|c| c.0).unwrap_or(s.len())]
        )
    } else {
        s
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
    let interactive = std::io::stdin().is_terminal();
    let mut pending = String::new();
    let handle = |repl: &mut Repl, line: &str, pending: &mut String| -> bool {
        if pending.is_empty() && line.trim_start().starts_with(':') {
            return repl.command(line.trim());
        }
        pending.push_str(line);
        pending.push('\n');
        if open_depth(pending) > 0 {
            return true;
        }
        let input = std::mem::take(pending);
        if input.trim().is_empty() {
            return true;
        }
        match repl.eval(&input) {
            Ok(Some(v)) => println!("{v}"),
            Ok(None) => {}
            Err(e) => eprintln!("{e}"),
        }
        true
    };
    if !interactive {
        for line in std::io::stdin().lock().lines() {
            let Ok(line) = line else { break };
            if !handle(&mut repl, &line, &mut pending) {
                return 0;
            }
        }
        if !pending.trim().is_empty() {
            eprintln!("error: input ended inside an open block");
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
        let prompt = if pending.is_empty() {
            "flippy> "
        } else {
            "   ...> "
        };
        match ed.readline(prompt) {
            Ok(line) => {
                let _ = ed.add_history_entry(line.as_str());
                if !handle(&mut repl, &line, &mut pending) {
                    break;
                }
            }
            Err(ReadlineError::Interrupted) => {
                pending.clear();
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
