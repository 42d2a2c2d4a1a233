//! The run context of the library's script engine, in process: `--set`
//! overrides, periodic checkpoints named by sweep, resuming from one, the
//! seed override, the operation limit, an interrupt between sweeps, setup
//! notices (each printed once), absolute output paths and error formatting.
//!
//! The interrupt flag is process-wide, so everything that runs scripts here
//! is one test (the other tests do not run scripts).

mod common;

use flippy::io::checkpoint::RunCheckpoint;
use flippy::script::overrides::{apply_overrides, declared_consts};
use flippy::script::{format_error, take_interrupt, RunOptions, ScriptHost, INTERRUPTED};
use rhai::{Position, Scope};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// (declaration, value given, the rewritten declaration or the error fragment).
const OVERRIDES: &[(&str, &str, Result<&str, &str>)] = &[
    ("const N = 3;", "5", Ok("const N = 5;")),
    ("const N = 3;", "1_000", Ok("const N = 1000;")),
    ("const N = 3;", "4.0", Ok("const N = 4;")),
    (
        "const N = 3;",
        "4.5",
        Err("N is an integer constant (`const N = 3;` (line 2)): expected an integer, got `4.5`"),
    ),
    (
        "const N = 3;",
        "1e300",
        Err("expected an integer, got `1e300`"),
    ),
    ("const KAPPA = 20.0;", "7", Ok("const KAPPA = 7.0;")),
    ("const KAPPA = 2e1;", "0.5", Ok("const KAPPA = 0.5;")),
    (
        "const KAPPA = 20.0;",
        "soft",
        Err("expected a number, got `soft`"),
    ),
    (
        "const KAPPA = 20.0;",
        "inf",
        Err("expected a finite number, got `inf`"),
    ),
    (
        "const NAME = \"run\";",
        "b \"2\"",
        Ok("const NAME = \"b \\\"2\\\"\";"),
    ),
    ("const FLIPS = true;", "false", Ok("const FLIPS = false;")),
    ("const FLIPS = true;", "no", Err("expected true or false")),
];

#[test]
fn overrides_keep_the_declared_kind() {
    let mut failures = Vec::new();
    for &(decl, value, want) in OVERRIDES {
        let src = format!("// a script\n{decl}\nprint(1);\n");
        let name = decl[6..].split(' ').next().unwrap();
        let got = apply_overrides(&src, &[(name.to_string(), value.to_string())]);
        match (got, want) {
            (Ok(out), Ok(line)) => {
                if out != format!("// a script\n{line}\nprint(1);\n") {
                    failures.push(format!("{decl} <- {value}: got {out:?}"));
                }
            }
            (Err(e), Err(fragment)) => {
                if !e.contains(fragment) || !e.starts_with(&format!("--set {name}={value}: ")) {
                    failures.push(format!("{decl} <- {value}: `{e}` lacks `{fragment}`"));
                }
            }
            (got, _) => failures.push(format!("{decl} <- {value}: got {got:?}, want {want:?}")),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn only_top_level_constants_can_be_set() {
    let src = "const A = 1;\nfn f() {\n  const B = 2;\n  B\n}\nif true { const C = 3; }\n  const D = 4.5; // indented, still top level\n";
    let names: Vec<String> = declared_consts(src)
        .into_iter()
        .map(|(_, (n, _))| n)
        .collect();
    assert_eq!(names, ["A", "D"]);
    let e = apply_overrides(src, &[("B".into(), "5".into())]).unwrap_err();
    assert_eq!(
        e,
        "--set B: the script declares no top-level `const B`; its constants are: A, D"
    );
    let e = apply_overrides("print(1);\n", &[("B".into(), "5".into())]).unwrap_err();
    assert!(e.ends_with("its constants are: (none)"), "{e}");
}

#[test]
fn errors_show_the_line_and_a_caret() {
    let src = "let a = 1;\nlet bb = a + \"x\";\n";
    assert_eq!(
        format_error("s.rhai", src, Position::new(2, 12), "boom"),
        "s.rhai:2:12: error: boom\n     2 | let bb = a + \"x\";\n       |            ^"
    );
    assert_eq!(
        format_error("s.rhai", src, Position::NONE, "boom"),
        "s.rhai: error: boom"
    );
}

/// Errors raised inside script functions point at the innermost line with the innermost
/// message; an interrupt inside a function is reported by its reason. (A plain engine:
/// no progress hook reads the process-wide interrupt flag here.)
#[test]
fn nested_errors_report_the_innermost_line_and_reason() {
    use flippy::script::{describe_eval_error, termination_reason};
    let src = "fn inner(x) {\n  x + sqrt(\"a\")\n}\nfn outer() { inner(1) }\nouter();\n";
    let e = rhai::Engine::new().run(src).unwrap_err();
    let msg = describe_eval_error("n.rhai", src, &e);
    assert!(msg.starts_with("n.rhai:2:"), "{msg}");
    assert!(msg.contains("sqrt"), "{msg}");
    assert!(msg.contains("  x + sqrt(\"a\")"), "{msg}");
    assert!(termination_reason(&e).is_none());
    let src = "fn spin() { loop { } }\nspin();\n";
    let mut engine = rhai::Engine::new();
    engine.on_progress(|n| (n > 1000).then(|| "stopped by the test".into()));
    let e = engine.run(src).unwrap_err();
    assert_eq!(
        termination_reason(&e).as_deref(),
        Some("stopped by the test")
    );
    let msg = describe_eval_error("t.rhai", src, &e);
    assert!(msg.contains("error: stopped by the test"), "{msg}");
}

fn dir(name: &str) -> common::Scratch {
    common::scratch_dir("run-options", name)
}

fn host(out: &Path, f: impl FnOnce(&mut RunOptions)) -> ScriptHost {
    let mut opts = RunOptions {
        out_dir: out.to_path_buf(),
        quiet: true,
        ..RunOptions::default()
    };
    f(&mut opts);
    ScriptHost::new(opts)
}

fn run(h: &ScriptHost, src: &str) -> Result<(), String> {
    h.run_source("run.rhai", src, &mut Scope::new())
}

/// A run that saves its final energy bits and position of node 5.
const CHAIN: &str = "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
    let mc = metropolis(m, helfrich(#{ kappa: 2.0 }) + volume_constraint(#{ k: 1.0, target: 9.0 }),\n\
                        #{ l_min: 1.0, l_max: 1.6, seed: 3 });\n\
    mc.run(6, 2);\n\
    save_csv(\"end.csv\", [\"sweeps\", \"energy\", \"x\"], [[mc.sweeps, mc.energy, m.node(5).x]]);\n";

fn end_state(out: &Path) -> String {
    std::fs::read_to_string(out.join("end.csv")).unwrap()
}

#[test]
fn run_options_act_on_the_script() {
    // Periodic checkpoints, one per sweep number.
    let full = dir("full");
    let h = host(&full, |o| {
        o.checkpoint_every = 2;
        o.checkpoint_path = PathBuf::from("ck_{sweep}.json");
    });
    run(&h, CHAIN).unwrap();
    for n in [2u64, 4, 6] {
        let ck = RunCheckpoint::load(&full.join(format!("ck_{n}.json"))).unwrap();
        assert_eq!(ck.sweep(), n, "ck_{n}.json");
        let state = ck.updaters[ck.writer].state.as_ref().unwrap();
        assert_eq!(state.updater.params.seed, 3);
    }
    assert!(!full.join("ck_1.json").exists() && !full.join("ck_3.json").exists());

    // Resuming from sweep 4 ends bit for bit where the full run ended.
    let resumed = dir("resumed");
    let h = host(&resumed, |o| o.resume = Some(full.join("ck_4.json")));
    run(&h, CHAIN).unwrap();
    assert_eq!(end_state(&resumed), end_state(&full));

    // The seed override wins over the script's seed, for every updater.
    let seeded = dir("seeded");
    let h = host(&seeded, |o| o.seed = Some(99));
    run(
        &h,
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let a = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 3 });\n\
         let b = metropolis(m.copy(), helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n\
         assert(a.seed == 99 && b.seed == 99, `seeds ${a.seed} ${b.seed}`);\n",
    )
    .unwrap();

    // The operation limit stops a runaway loop.
    let h = host(&seeded, |o| o.max_operations = 10_000);
    let e = run(&h, "let x = 0;\nloop { x += 1; }\n").unwrap_err();
    assert!(
        e.contains("run.rhai:2:")
            && e.contains("more than 10000 operations, the limit set by --max-operations"),
        "{e}"
    );

    // A pending interrupt stops the script at its next operation, with the
    // message the CLI recognises (it then checkpoints the last updater).
    let h = host(&seeded, |_| {});
    INTERRUPTED.store(true, Ordering::SeqCst);
    let e = run(&h, "let x = 1;\nprint(x);\n").unwrap_err();
    assert!(
        e.starts_with("run.rhai:1:") && e.contains("error: interrupted (Ctrl-C)"),
        "{e}"
    );
    assert!(!take_interrupt(), "the interrupt was consumed");
    // One that arrives inside a sweep, here while an interpreted energy
    // function runs, waits for the end of the sweep: the state stays on a
    // sweep boundary, which a checkpoint can resume bit for bit.
    let mut h = host(&seeded, |_| {});
    h.engine.register_fn("raise_interrupt", || {
        INTERRUPTED.store(true, Ordering::SeqCst)
    });
    // The CLI keeps the scope (and so the updaters) alive past the error.
    let mut scope = Scope::new();
    let e = h
        .run_source(
            "run.rhai",
            "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let e = custom_energy(|n, mesh, p| { raise_interrupt(); 0.0 }, #{});\n\
         let mc = metropolis(m, helfrich(#{ kappa: 1.0 }) + e, #{ l_min: 1.0, l_max: 1.6 });\n\
         mc.run(1000, 0);\n",
            &mut scope,
        )
        .unwrap_err();
    assert!(
        e.starts_with("run.rhai:4:") && e.contains("interrupted (Ctrl-C) after sweep 1"),
        "{e}"
    );
    assert!(!take_interrupt());
    let mc = h
        .ctx
        .last_updater()
        .expect("the updater outlives the error");
    assert_eq!(mc.0.borrow().updater.sweeps(), 1);

    // Setup notices: bonds outside the window, the self-avoidance warning and
    // the interpreter fallback, each recorded once however often it happens.
    let h = host(&seeded, |o| o.quiet = false);
    run(
        &h,
        "let m = icosphere(1, icosphere_radius(1, 1.1));\n\
         let e = helfrich(#{ kappa: 1.0 }) + custom_energy(|n, mesh, p| mesh.node(0).area, #{});\n\
         for k in 0..2 {\n\
           let mc = metropolis(m.copy(), e, #{ l_min: 1.2, l_max: 2.5, hard_core: false });\n\
         }\n",
    )
    .unwrap();
    let notices = h.ctx.notices.borrow().clone();
    assert_eq!(notices.len(), 3, "{notices:#?}");
    assert!(
        notices[0].contains("runs in the Rhai interpreter (slower)"),
        "{}",
        notices[0]
    );
    assert!(
        notices[1].starts_with("setup: ")
            && notices[1].contains("bonds start outside [l_min, l_max] = [1.2, 2.5]"),
        "{}",
        notices[1]
    );
    assert!(
        notices[2].contains("warning: l_max = 2.5 > √3·l_min"),
        "{}",
        notices[2]
    );

    // Absolute output paths are used as they are.
    let elsewhere = dir("elsewhere");
    let h = host(&seeded, |_| {});
    let target = elsewhere.join("abs.json");
    run(
        &h,
        &format!("save_egg(icosphere(0, 1.0), \"{}\");\n", target.display()),
    )
    .unwrap();
    assert!(target.exists() && !seeded.join("abs.json").exists());

    for d in [full, resumed, seeded, elsewhere] {
        let _ = std::fs::remove_dir_all(d);
    }
}
