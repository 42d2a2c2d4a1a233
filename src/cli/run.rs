//! `flippy run`: run one experiment script with overrides, seed, output
//! directory, periodic checkpoints, resume, and a clean stop on SIGINT /
//! SIGTERM (final checkpoint, exit 130 / 143).
//!
//! A resume takes the run's options from its checkpoint (script identity,
//! `--set` values, seed, checkpoint options); options given again must agree,
//! except that an integer constant may grow (`--set SWEEPS=…`, to extend a
//! run's total). See src/script/replay.rs for how the script is brought back
//! to its checkpoint.

use crate::io::checkpoint::{script_hash, RunCheckpoint, RunIdentity};
use crate::script::api_mc_export::write_run_checkpoint;
use crate::script::overrides::{self, ConstKind};
use crate::script::{RunOptions, ScriptHost};
use rhai::Scope;
use std::path::{Path, PathBuf};

/// What `flippy run` was asked to do.
pub struct RunArgs {
    /// The script.
    pub script: PathBuf,
    /// `--set NAME=VALUE` pairs.
    pub sets: Vec<(String, String)>,
    /// `--seed`, if given.
    pub seed: Option<u64>,
    /// `--checkpoint-every`, if given.
    pub checkpoint_every: Option<u64>,
    /// `--checkpoint`, if given.
    pub checkpoint: Option<PathBuf>,
    /// The other run options (`seed`, `checkpoint_every` and
    /// `checkpoint_path` in it are replaced by the resolved values).
    pub opts: RunOptions,
}

/// Install the SIGINT / SIGTERM handler once (it only raises a flag; the
/// run stops between sweeps with its state intact).
pub fn install_interrupt_handler() {
    super::signals::install_stop_handler();
}

/// Read a script and apply `--set` overrides.
pub fn load_script(path: &Path, sets: &[(String, String)]) -> Result<String, String> {
    let src = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read script {}: {e}", path.display()))?;
    overrides::apply_overrides(&src, sets)
}

/// A word as a POSIX shell reads it back.
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The options of a resumed run: the checkpoint's, with explicitly given
/// ones checked against them. An integer constant given a larger value is
/// an extension (returned for a notice); every other difference is listed.
fn resolve_resume(
    args: &RunArgs,
    raw: &str,
    hash: &str,
    ck: &RunCheckpoint,
) -> Result<(RunIdentity, Vec<String>), String> {
    let was = &ck.run;
    let mut diffs = Vec::new();
    let mut extended = Vec::new();
    if was.script_hash != hash {
        diffs.push(format!(
            "script: the checkpoint was written by another script ({} with identity {}; {} is {})",
            was.script,
            was.script_hash,
            args.script.display(),
            hash
        ));
    }
    let declared = overrides::declared_constants(raw).unwrap_or_default();
    let mut sets = was.sets.clone();
    for (name, value) in &args.sets {
        let before = sets
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
            .or_else(|| {
                declared
                    .iter()
                    .find(|d| d.name == *name)
                    .map(|d| d.value.clone())
            });
        let Some(before) = before else {
            continue; // apply_overrides reports the unknown name
        };
        if before.trim() == value.trim() {
            continue;
        }
        let is_int = declared
            .iter()
            .find(|d| d.name == *name)
            .is_some_and(|d| d.kind == ConstKind::Integer);
        let grow = match (
            before.trim().replace('_', "").parse::<i64>(),
            value.trim().replace('_', "").parse::<i64>(),
        ) {
            (Ok(a), Ok(b)) => is_int && b > a,
            _ => false,
        };
        if grow {
            extended.push(format!("{name} {before} → {value}"));
            match sets.iter_mut().find(|(n, _)| n == name) {
                Some(s) => s.1 = value.clone(),
                None => sets.push((name.clone(), value.clone())),
            }
        } else {
            diffs.push(format!(
                "--set {name}={value}: the checkpointed run had {name}={before} (on resume only an integer constant may change, and only to a larger value, to extend a run)"
            ));
        }
    }
    if let Some(s) = args.seed {
        if was.seed != Some(s) {
            diffs.push(format!(
                "--seed {s}: the checkpointed run had {}",
                was.seed
                    .map_or("no --seed".to_string(), |x| format!("--seed {x}"))
            ));
        }
    }
    if let Some(n) = args.checkpoint_every {
        if n != was.checkpoint_every {
            diffs.push(format!(
                "--checkpoint-every {n}: the checkpointed run had --checkpoint-every {}",
                was.checkpoint_every
            ));
        }
    }
    if let Some(p) = &args.checkpoint {
        let p = p.to_string_lossy();
        if p != was.checkpoint {
            diffs.push(format!(
                "--checkpoint {p}: the checkpointed run had --checkpoint {}",
                was.checkpoint
            ));
        }
    }
    if !diffs.is_empty() {
        return Err(diffs.join("\n  "));
    }
    Ok((
        RunIdentity {
            script: args.script.display().to_string(),
            script_hash: hash.to_string(),
            sets,
            seed: was.seed,
            checkpoint_every: was.checkpoint_every,
            checkpoint: was.checkpoint.clone(),
        },
        extended,
    ))
}

/// Run a script; returns the process exit code.
pub fn run(args: RunArgs) -> i32 {
    install_interrupt_handler();
    let name = args.script.display().to_string();
    let raw = match std::fs::read_to_string(&args.script) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot read script {name}: {e}");
            return 2;
        }
    };
    let hash = script_hash(&raw);
    let mut opts = args.opts.clone();
    let identity = match &opts.resume {
        None => RunIdentity {
            script: name.clone(),
            script_hash: hash.clone(),
            sets: args.sets.clone(),
            seed: args.seed,
            checkpoint_every: args.checkpoint_every.unwrap_or(0),
            checkpoint: args
                .checkpoint
                .as_ref()
                .map_or("checkpoint.json".into(), |p| {
                    p.to_string_lossy().into_owned()
                }),
        },
        Some(r) => {
            if !r.exists() {
                eprintln!("error: checkpoint {} does not exist", r.display());
                return 2;
            }
            let ck = match RunCheckpoint::load(r) {
                Ok(c) => c,
                Err(e) => {
                    eprintln!("error: {e}");
                    return 1;
                }
            };
            match resolve_resume(&args, &raw, &hash, &ck) {
                Ok((id, extended)) => {
                    if !extended.is_empty() && !opts.quiet {
                        eprintln!("extending the run: {}", extended.join(", "));
                    }
                    id
                }
                Err(diffs) => {
                    eprintln!(
                        "error: cannot resume {} from {}: it differs from the run that wrote the checkpoint:\n  {diffs}",
                        name,
                        r.display()
                    );
                    return 2;
                }
            }
        }
    };
    opts.seed = identity.seed;
    opts.checkpoint_every = identity.checkpoint_every;
    opts.checkpoint_path = PathBuf::from(&identity.checkpoint);
    let source = match overrides::apply_overrides(&raw, &identity.sets) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    if opts.out_dir.exists() && !opts.out_dir.is_dir() {
        eprintln!(
            "error: --out {} names a file, but --out must be a directory (the run writes its outputs inside it); give a directory's name",
            opts.out_dir.display()
        );
        return 2;
    }
    if let Err(e) = std::fs::create_dir_all(&opts.out_dir) {
        eprintln!(
            "error: cannot create output directory {}: {e}",
            opts.out_dir.display()
        );
        return 2;
    }
    let host = ScriptHost::new(opts.clone());
    host.ctx.run.borrow_mut().identity = identity;
    let mut scope = Scope::new();
    let result = host.run_script(&name, &source, &mut scope);
    let replaying = host.ctx.run.borrow().replaying();
    match result {
        Ok(()) if replaying => {
            eprintln!(
                "error: {name} ended before it was back at the checkpoint it was resumed from: it does not make the updaters and sweeps the checkpointed run made"
            );
            1
        }
        Ok(()) => 0,
        Err(f) => {
            eprintln!("{}", f.message);
            let Some(stop) = f.stopped else {
                return 1;
            };
            let code = stop.signal.exit_code();
            if replaying {
                eprintln!(
                    "stopped before the run was back at its checkpoint; resume again from {}",
                    opts.resume
                        .as_ref()
                        .map_or(String::new(), |p| p.display().to_string())
                );
                return code;
            }
            let Some(mc) = host.ctx.run.borrow().current() else {
                return code;
            };
            let n = match mc.read() {
                Ok(st) => st.updater.sweeps(),
                Err(_) => return code,
            };
            let total = host.ctx.run.borrow().total_sweeps();
            let path = host.ctx.checkpoint_path(total);
            match write_run_checkpoint(&host.ctx, &mc, &path) {
                Ok(()) => {
                    let mut cmd = format!(
                        "flippy run {} --resume {}",
                        shell_word(&name),
                        shell_word(&path.display().to_string())
                    );
                    if opts.out_dir != Path::new("out") {
                        cmd +=
                            &format!(" --out {}", shell_word(&opts.out_dir.display().to_string()));
                    }
                    let at = match host.ctx.run.borrow().ladder_step() {
                        Some(r) => format!("exchange round {r}"),
                        None => format!("sweep {n}"),
                    };
                    eprintln!(
                        "stopped at {at}; checkpoint written to {}\nresume with: {cmd}",
                        path.display()
                    );
                }
                Err(e) => eprintln!("error: could not write the final checkpoint: {e}"),
            }
            code
        }
    }
}
