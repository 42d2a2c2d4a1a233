//! Every experiment script in `scripts/` runs (shortened through its
//! constants, as `flippy run --set` would) and writes output, and every
//! regression script in `tests/checks/` passes — in process, so the script
//! layer is exercised (and traced by coverage tools) directly.

use flippy::script::{overrides, RunOptions, ScriptHost};
use std::path::{Path, PathBuf};

/// Short values for the run-length and size constants the scripts declare.
const SHORT: &[(&str, &str)] = &[
    ("SWEEPS", "300"),
    ("STAGES", "2"),
    ("SWEEPS_PER_STAGE", "100"),
    ("COOL_SWEEPS", "100"),
    ("RAMP", "100"),
    ("HOLD", "200"),
    ("EQUIL", "100"),
    ("SAMPLES", "20"),
    ("EVERY", "100"),
    ("N_TRIANG", "3"),
    ("NX", "12"),
    ("NY", "12"),
    ("N", "16"),
    ("ROUNDS", "200"),
];

fn files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "rhai"))
        .collect();
    v.sort();
    v
}

fn run(path: &Path, sets: &[(String, String)], out: &Path) -> Result<(), String> {
    let src = std::fs::read_to_string(path).unwrap();
    let src = overrides::apply_overrides(&src, sets)?;
    std::fs::create_dir_all(out).unwrap();
    let host = ScriptHost::new(RunOptions {
        out_dir: out.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    });
    host.run_source(&path.display().to_string(), &src, &mut rhai::Scope::new())
}

#[test]
fn every_experiment_script_runs_and_writes_output() {
    let scripts = files("scripts");
    assert!(scripts.len() >= 6, "scripts/ lost its experiments");
    for path in scripts {
        let src = std::fs::read_to_string(&path).unwrap();
        let declared: Vec<String> = overrides::declared_consts(&src)
            .into_iter()
            .map(|(_, (name, _))| name)
            .collect();
        let sets: Vec<(String, String)> = SHORT
            .iter()
            .filter(|(n, _)| declared.iter().any(|d| d == n))
            .map(|(n, v)| (n.to_string(), v.to_string()))
            .collect();
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        let out = std::env::temp_dir().join(format!("flippy_smoke_{}_{stem}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        if let Err(e) = run(&path, &sets, &out) {
            panic!("{} failed with {sets:?}:\n{e}", path.display());
        }
        let written = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
        assert!(written > 0, "{} wrote no output", path.display());
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn every_regression_check_passes_in_process() {
    let checks = files("tests/checks");
    assert!(!checks.is_empty());
    for path in checks {
        let out = std::env::temp_dir().join(format!("flippy_checks_{}", std::process::id()));
        if let Err(e) = run(&path, &[], &out) {
            panic!("{} failed:\n{e}", path.display());
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}
