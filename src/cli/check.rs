//! `flippy check`: run regression scripts, report each as pass or fail with
//! the failing line, and end with `N passed, N failed`.

use super::fs_args::{script_dir, FsArgs};
use crate::script::{RunOptions, ScriptHost};
use rhai::Scope;
use std::path::{Path, PathBuf};

/// The `.rhai` files named by `paths` (directories are searched, sorted).
pub fn collect(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| format!("cannot read directory {}: {e}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|q| q.extension().map(|x| x == "rhai").unwrap_or(false))
                .collect();
            v.sort();
            out.extend(v);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(format!("{} does not exist", p.display()));
        }
    }
    Ok(out)
}

/// Run one check script; Err holds the report.
pub fn run_one(path: &Path, out_dir: &Path, fs: &FsArgs) -> Result<(), String> {
    let source = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let opts = RunOptions {
        out_dir: out_dir.join(stem),
        quiet: true,
        // Reads: the check's own directory.
        fs: fs.policy(vec![script_dir(path)]),
        ..RunOptions::default()
    };
    std::fs::create_dir_all(&opts.out_dir)
        .map_err(|e| format!("cannot create {}: {e}", opts.out_dir.display()))?;
    let host = ScriptHost::new(opts);
    let mut scope = Scope::new();
    host.run_source(&path.display().to_string(), &source, &mut scope)
}

/// Run all checks; returns the exit code.
pub fn check(paths: &[PathBuf], out_dir: &Path, fs: &FsArgs) -> i32 {
    super::run::install_interrupt_handler();
    let files = match collect(paths) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    if files.is_empty() {
        let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        eprintln!(
            "error: no check scripts found: {} holds no .rhai files",
            names.join(", ")
        );
        return 1;
    }
    if out_dir.is_file() {
        eprintln!(
            "error: --out {} is a file; --out names the directory the checks write into",
            out_dir.display()
        );
        return 2;
    }
    let (mut passed, mut failed) = (0, 0);
    for f in &files {
        match run_one(f, out_dir, fs) {
            Ok(()) => {
                passed += 1;
                println!("PASS  {}", f.display());
            }
            Err(e) => {
                failed += 1;
                println!("FAIL  {}", f.display());
                for line in e.lines() {
                    println!("      {line}");
                }
            }
        }
    }
    println!("{passed} passed, {failed} failed");
    i32::from(failed > 0)
}
