//! The command line as a user meets it: REPL on piped input, error messages
//! for typos and syntax errors, `flippy check`, `--set`, determinism.

use crate::common;

use common::{flippy, run_quiet, scratch_dir, write_script, Scratch};
use std::io::Write;
use std::process::Stdio;

fn tmp(name: &str) -> Scratch {
    scratch_dir("cli", name)
}

/// Run a one-file script in its own directory; returns exit code and stderr.
fn run_script(dir: &str, file: &str, text: &str) -> (Option<i32>, String) {
    let d = tmp(dir);
    let s = write_script(&d, file, text);
    let out = flippy()
        .args(["run", s.to_str().unwrap(), "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn repl_reads_piped_input() {
    let mut child = flippy()
        .arg("repl")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(
            b"let m = icosphere(3, 10.0);\nprint(m.nodes);\nfn twice(x) {\n  x * 2\n}\ntwice(21)\nprint(`n = ${m.nodes}`);\n",
        )
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(
        lines,
        vec!["162", "42", "n = 162"],
        "state and functions are kept between lines; a template string ends at its backtick"
    );
}

/// Feed `input` to `flippy repl` in `dir` (the REPL reads piped standard
/// input); returns the exit code, stdout and stderr.
fn repl_session(dir: &Scratch, input: &str) -> (Option<i32>, String, String) {
    let mut child = flippy()
        .arg("repl")
        .args(["--out", dir.join("out").to_str().unwrap()])
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn repl_brackets_in_comments_strings_and_chars_do_not_keep_it_waiting() {
    // Counting `{` characters left these entries open for ever; Rhai's
    // tokenizer knows they are inside a comment, a char and a string.
    let d = tmp("repl_brackets");
    let (code, out, err) = repl_session(
        &d,
        "let q = 5; /* { */\nprint(q);\nprint('{');\nprint(\"( [\");\nlet s = `a\n}`;\nprint(s.len());\n",
    );
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert_eq!(
        out.lines().collect::<Vec<_>>(),
        vec!["5", "{", "( [", "3"],
        "{err}"
    );
}

#[test]
fn repl_errors_point_into_the_entry_or_file_that_defined_the_function() {
    let d = tmp("repl_errors");
    std::fs::write(
        d.join("lib.rhai"),
        "fn g(x) {\n  let y = x + 1;\n  y.nope()\n}\nlet z = 1;\n",
    )
    .unwrap();
    std::fs::write(d.join("bad.rhai"), "let w = 1;\nw.oops();\n").unwrap();
    let (code, _out, err) = repl_session(
        &d,
        "fn f(x) {\n  let y = x;\n  y.missing_fn()\n}\nlet a = 1;\nf(2)\n:load lib.rhai\ng(3)\n:load bad.rhai\n",
    );
    assert_eq!(code, Some(0), "{err}");
    // The error inside `f` is at line 3 of entry 1, with its text; the call
    // in entry 3 is a note.
    assert!(
        err.contains("<repl 1>:3:5: error: Function not found: missing_fn"),
        "{err}"
    );
    assert!(err.contains("3 |   y.missing_fn()"), "{err}");
    assert!(
        err.contains("<repl 3>:1:1: note: `f` was called from here"),
        "{err}"
    );
    // A function from a loaded file: the file's name and line.
    assert!(
        err.contains("lib.rhai:3:5: error: Function not found: nope"),
        "{err}"
    );
    assert!(err.contains("3 |   y.nope()"), "{err}");
    // An error in a loaded file's own statements is labelled with the file.
    assert!(
        err.contains("bad.rhai:2:3: error: Function not found: oops"),
        "{err}"
    );
    assert!(!err.contains("|  \n"), "no empty source line: {err}");
}

#[test]
fn repl_vars_say_what_each_value_is() {
    let d = tmp("repl_vars");
    let (code, out, err) = repl_session(
        &d,
        ":vars\nlet m = icosphere(2, icosphere_radius(2, 1.1));\nlet mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6, seed: 1 });\nmc.sweep(3);\nlet k = 2.5;\nconst NAME = \"run\";\nlet e = helfrich(#{ kappa: 10.0 });\n:vars\n",
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("no variables yet"), "{out}");
    assert!(out.contains("m = mesh, 92 nodes"), "{out}");
    assert!(out.contains("mc = updater at sweep 3"), "{out}");
    assert!(out.contains("k = 2.5"), "{out}");
    assert!(out.contains("const NAME = \"run\""), "{out}");
    assert!(out.contains("e = Energy: helfrich(kappa = 10)"), "{out}");
    assert!(!out.contains("flippy::"), "no Rust type names: {out}");
}

#[test]
fn typo_in_parameter_names_key_valid_keys_and_line() {
    let (code, err) = run_script(
        "typo",
        "typo.rhai",
        "let m = icosphere(2, 3.0);\nlet e = helfrich(#{ kapa: 10.0 });\n",
    );
    assert_eq!(code, Some(1));
    assert!(err.contains("typo.rhai:2:"), "names file and line: {err}");
    assert!(
        err.contains("`kapa`") && err.contains("valid keys: kappa"),
        "{err}"
    );
}

#[test]
fn syntax_error_shows_line_and_column() {
    let (code, err) = run_script("syntax", "bad.rhai", "let a = 1;\nlet b = (a + ;\n");
    assert_eq!(code, Some(1));
    assert!(
        err.contains("bad.rhai:2:") && err.contains("syntax error"),
        "{err}"
    );
    assert!(
        err.contains("let b = (a + ;"),
        "shows the source line: {err}"
    );
}

#[test]
fn nan_parameter_is_an_error() {
    let (code, err) = run_script(
        "nan",
        "nan.rhai",
        "let e = helfrich(#{ kappa: 0.0 / 0.0 });\n",
    );
    assert_eq!(code, Some(1));
    assert!(err.contains("kappa") && err.contains("finite"), "{err}");
}

#[test]
fn check_passes_and_fails() {
    let out = flippy().args(["check", "tests/checks"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    let last = stdout.lines().last().unwrap();
    assert!(last.ends_with("passed, 0 failed"), "{last}");
    let out = flippy()
        .args(["check", "tests/fixtures/failing_check.rhai"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success());
    assert!(
        stdout.contains("failing_check.rhai:3:"),
        "failing line reported: {stdout}"
    );
    assert_eq!(stdout.lines().last().unwrap(), "0 passed, 1 failed");
}

const SMALL_RUN: &str = r#"
const SWEEPS = 200;
const KAPPA = 10.0;
let mesh = icosphere(3, icosphere_radius(3, 1.2));
let A0 = mesh.area;
let V0 = mesh.volume;
let e = helfrich(#{ kappa: KAPPA }) + area_constraint(#{ k: 1000.0, target: A0 }) + volume_constraint(#{ k: 1000.0, target: 0.7 * V0 });
let mc = metropolis(mesh, e, #{ l_min: 1.0, l_max: 1.7, seed: 5 });
mc.run(SWEEPS, 50);
save_egg(mesh, "final.json");
save_trace(mc, "trace.csv");
print(`kappa ${KAPPA} sweeps ${mc.sweeps}`);
"#;

#[test]
fn same_seed_gives_identical_files_and_set_overrides_constants() {
    let d = tmp("det");
    let s = write_script(&d, "small.rhai", SMALL_RUN);
    let run = |out: &str, extra: &[&str]| {
        let o = d.join(out);
        let r = run_quiet(&s, &o, extra);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        (o, String::from_utf8_lossy(&r.stdout).to_string())
    };
    let (a, _) = run("a", &[]);
    let (b, _) = run("b", &[]);
    for f in ["final.json", "trace.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between identical runs"
        );
    }
    let (c, stdout) = run(
        "c",
        &["--seed", "6", "--set", "SWEEPS=100", "--set", "KAPPA=12"],
    );
    assert!(stdout.contains("kappa 12.0 sweeps 100"), "{stdout}");
    assert_ne!(
        std::fs::read(a.join("final.json")).unwrap(),
        std::fs::read(c.join("final.json")).unwrap()
    );
    let r = flippy()
        .args(["run", s.to_str().unwrap(), "--set", "SWEPS=1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2));
    assert!(
        err.contains("SWEPS") && err.contains("SWEEPS, KAPPA"),
        "{err}"
    );
}

#[test]
fn render_writes_a_png_and_a_section_from_an_egg() {
    let d = tmp("render");
    let egg = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/cpp/n3_squashed_sphere.json"
    );
    // --out is the directory; the pictures are named after the egg.
    let png = d.join("n3_squashed_sphere.png");
    let out = flippy()
        .args([
            "render",
            egg,
            "--view",
            "side",
            "--out",
            d.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    assert!(
        std::fs::read_to_string(d.join("n3_squashed_sphere_section.svg"))
            .unwrap()
            .contains("<svg")
    );
    let out = flippy()
        .args(["render", d.join("missing.json").to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn render_repairs_on_request_and_never_overwrites() {
    use flippy::geometry::Membrane;
    use flippy::io::checkpoint::membrane_to_egg;
    use flippy::io::egg::egg_to_json;
    let d = tmp("render_repair");
    let mesh = flippy::mesh::icosphere(2, 3.0).unwrap();
    let mut nodes = membrane_to_egg(&Membrane::new(mesh));
    // Rings listed out of cyclic order and in both directions, as in
    // hand-written eggs.
    for (i, n) in nodes.iter_mut().enumerate() {
        n.nn_ids.swap(0, 2);
        if i % 2 == 0 {
            n.nn_ids.reverse();
        }
    }
    let egg = d.join("hand.json");
    std::fs::write(&egg, egg_to_json(&nodes)).unwrap();
    let render = |extra: &[&str]| {
        flippy()
            .arg("render")
            .arg(&egg)
            .args(["--out", d.join("pics").to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let refused = render(&[]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{err}");
    assert!(
        err.contains("--repair"),
        "the refusal says how to repair: {err}"
    );
    let first = render(&["--repair"]);
    let out = String::from_utf8_lossy(&first.stdout);
    assert!(
        first.status.success(),
        "{out} {}",
        String::from_utf8_lossy(&first.stderr)
    );
    assert!(out.contains("put in cyclic order"), "{out}");
    let png = d.join("pics/hand.png");
    let before = std::fs::read(&png).expect("hand.png written into the --out directory");
    assert!(d.join("pics/hand_section.svg").exists());
    let second = render(&["--repair", "--view", "x"]);
    let out = String::from_utf8_lossy(&second.stdout);
    assert!(second.status.success(), "{out}");
    assert!(
        out.contains("not overwritten") && out.contains("hand-2.png"),
        "{out}"
    );
    assert_eq!(
        std::fs::read(&png).unwrap(),
        before,
        "the first picture is untouched"
    );
    assert!(d.join("pics/hand-2_section.svg").exists());
}
