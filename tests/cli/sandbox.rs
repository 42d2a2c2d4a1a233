//! Scripts stay inside their sandbox: `flippy run`, `repl` and `check`, as
//! child processes, refuse a script's write outside `--out` (by `..`, by an
//! absolute path, through a symbolic link) and its read outside `--out`, its
//! own directory and the command line's paths, with a message naming the
//! path and the options that allow it; `--allow-fs` and `--allow-dir` allow
//! exactly that.

use crate::common;

use common::{flippy, scratch_dir, write_script};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

const MESH: &str = "let m = icosphere(1, icosphere_radius(1, 1.1));\n";

/// `d/s` (the script's directory), `d/o` (`--out`), `d/elsewhere` (neither).
struct Layout {
    _dir: common::Scratch,
    s: PathBuf,
    o: PathBuf,
    elsewhere: PathBuf,
}

fn layout(name: &str) -> Layout {
    let dir = scratch_dir("sandbox", name);
    let d = dir.canonicalize().unwrap();
    let (s, o, elsewhere) = (d.join("s"), d.join("o"), d.join("elsewhere"));
    for p in [&s, &o, &elsewhere] {
        std::fs::create_dir_all(p).unwrap();
    }
    Layout {
        _dir: dir,
        s,
        o,
        elsewhere,
    }
}

/// `flippy run SCRIPT --quiet --out OUT EXTRA...` for a script of `body`.
fn run(l: &Layout, body: &str, extra: &[&str]) -> Output {
    let script = write_script(&l.s, "case.rhai", &format!("{MESH}{body}\n"));
    common::run_quiet(&script, &l.o, extra)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The run failed with a message containing every fragment.
fn refused(o: &Output, fragments: &[&str]) {
    let e = stderr(o);
    assert!(!o.status.success(), "the script ran:\n{e}");
    for f in fragments {
        assert!(e.contains(f), "`{e}` lacks `{f}`");
    }
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// An egg in `dir/e.json`, written by a run whose `--out` is `dir`.
fn egg_in(l: &Layout, dir: &Path) -> PathBuf {
    let script = write_script(
        &l.s,
        "make.rhai",
        &format!("{MESH}save_egg(m, \"e.json\");\n"),
    );
    ok(&common::run_quiet(&script, dir, &[]));
    dir.join("e.json")
}

#[test]
fn a_write_that_leaves_out_by_dot_dot_is_refused() {
    let l = layout("dotdot");
    let o = run(&l, "save_egg(m, \"../x.json\");", &[]);
    refused(
        &o,
        &[
            "save_egg: cannot write `../x.json`",
            "--out",
            "--allow-dir",
            "--allow-fs",
            "case.rhai:2:",
        ],
    );
    assert!(!l.o.join("../x.json").exists());
    // A `..` that stays inside is fine.
    ok(&run(&l, "save_egg(m, \"sub/../y.json\");", &[]));
    assert!(l.o.join("y.json").exists());
}

#[test]
fn a_write_to_an_absolute_path_elsewhere_is_refused() {
    let l = layout("absolute");
    let target = l.elsewhere.join("x.json");
    let t = target.to_str().unwrap();
    let o = run(&l, &format!("save_egg(m, \"{t}\");"), &[]);
    refused(
        &o,
        &[
            &format!("cannot write `{t}`"),
            &format!("--allow-dir {}", l.elsewhere.display()),
        ],
    );
    assert!(!target.exists());
    // An absolute path inside --out is fine.
    let inside = l.o.join("in.json");
    ok(&run(
        &l,
        &format!("save_egg(m, \"{}\");", inside.display()),
        &[],
    ));
    assert!(inside.exists());
}

#[cfg(unix)]
#[test]
fn a_write_through_a_symlink_out_of_out_is_refused() {
    let l = layout("symlink");
    std::os::unix::fs::symlink(&l.elsewhere, l.o.join("link")).unwrap();
    let o = run(&l, "save_egg(m, \"link/x.json\");", &[]);
    refused(
        &o,
        &[
            "cannot write `link/x.json`",
            &format!("it leads to {}", l.elsewhere.join("x.json").display()),
        ],
    );
    assert!(!l.elsewhere.join("x.json").exists());
    // Other writers and the checkpoint function go through the same check.
    for call in ["save_ply(m, \"link/x.ply\")", "save_vtk(m, \"link/x.vtk\")"] {
        refused(&run(&l, call, &[]), &["cannot write `link/x."]);
    }
    let mc = "let mc = metropolis(m, helfrich(#{ kappa: 1.0 }), #{ l_min: 1.0, l_max: 1.6 });\n";
    refused(
        &run(&l, &format!("{mc}mc.checkpoint(\"link/c.json\");"), &[]),
        &["checkpoint: cannot write `link/c.json`"],
    );
}

#[test]
fn a_read_outside_the_allowed_places_is_refused() {
    let l = layout("read");
    let egg = egg_in(&l, &l.elsewhere);
    let e = egg.to_str().unwrap();
    let o = run(&l, &format!("let q = load_egg(\"{e}\");"), &[]);
    refused(
        &o,
        &[
            &format!("load_egg: cannot read `{e}`"),
            "scripts read only under",
            &l.s.display().to_string(),
            "--allow-fs",
        ],
    );
    // PLY and OBJ readers and Rhai's `import` too.
    std::fs::write(l.elsewhere.join("m.ply"), "ply\n").unwrap();
    let ply = l.elsewhere.join("m.ply");
    refused(
        &run(&l, &format!("load_ply(\"{}\");", ply.display()), &[]),
        &["load_ply: cannot read"],
    );
    std::fs::write(l.elsewhere.join("lib.rhai"), "fn f() { 1 }\n").unwrap();
    let lib = l.elsewhere.join("lib");
    let o = run(&l, &format!("import \"{}\" as lib;", lib.display()), &[]);
    refused(&o, &["import: cannot read"]);
    // Beside the script, under --out and a --resume path are readable.
    let beside = egg_in(&l, &l.s);
    ok(&run(
        &l,
        &format!("let q = load_egg(\"{}\");", beside.display()),
        &[],
    ));
    let in_out = egg_in(&l, &l.o);
    ok(&run(
        &l,
        &format!("let q = load_egg(\"{}\");", in_out.display()),
        &[],
    ));
}

#[test]
fn allow_fs_and_allow_dir_lift_the_limits() {
    let l = layout("allow");
    let egg = egg_in(&l, &l.elsewhere);
    let target = l.elsewhere.join("w.json");
    let body = format!(
        "let q = load_egg(\"{}\");\nsave_egg(q, \"{}\");",
        egg.display(),
        target.display()
    );
    refused(&run(&l, &body, &[]), &["cannot read"]);
    ok(&run(
        &l,
        &body,
        &["--allow-dir", l.elsewhere.to_str().unwrap()],
    ));
    assert!(target.exists());
    std::fs::remove_file(&target).unwrap();
    ok(&run(&l, &body, &["--allow-fs"]));
    assert!(target.exists());
    // --allow-dir adds that directory only.
    let other = l.o.parent().unwrap().join("x.json");
    let o = run(
        &l,
        &format!("save_egg(m, \"{}\");", other.display()),
        &["--allow-dir", l.elsewhere.to_str().unwrap()],
    );
    refused(&o, &["cannot write"]);
    ok(&run(&l, "save_egg(m, \"../x.json\");", &["--allow-fs"]));
    assert!(other.exists());
}

/// The REPL reads under the current directory by default; its writes stay
/// under --out; `--allow-fs` lifts it there too.
#[test]
fn the_repl_is_confined_the_same_way() {
    let l = layout("repl");
    let egg = egg_in(&l, &l.s);
    let repl = |input: &str, extra: &[&str]| {
        let mut c = flippy();
        c.current_dir(&l.s)
            .args(["repl", "--out", l.o.to_str().unwrap()])
            .args(extra)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = c.spawn().unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(input.as_bytes())
            .unwrap();
        child.wait_with_output().unwrap()
    };
    let input = format!("{MESH}let q = load_egg(\"{}\");\nprint(`read ${{q.nodes}}`);\nsave_egg(m, \"../x.json\");\n", egg.display());
    let o = repl(&input, &[]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("read 42"),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("save_egg: cannot write `../x.json`"),
        "{}",
        stderr(&o)
    );
    assert!(!l.o.join("../x.json").exists());
    let outside = egg_in(&l, &l.elsewhere);
    let o = repl(
        &format!("let q = load_egg(\"{}\");\n", outside.display()),
        &[],
    );
    assert!(
        stderr(&o).contains("load_egg: cannot read"),
        "{}",
        stderr(&o)
    );
    let o = repl(&input, &["--allow-fs"]);
    assert!(!stderr(&o).contains("cannot write"), "{}", stderr(&o));
    assert!(l.o.join("../x.json").exists());
}

#[test]
fn check_scripts_are_confined_too() {
    let l = layout("check");
    // Outside --out (checks write under --out/<script name>).
    let target = l.elsewhere.join("x.json");
    let t = target.to_str().unwrap();
    let script = write_script(&l.s, "c.rhai", &format!("{MESH}save_egg(m, \"{t}\");\n"));
    let run = |extra: &[&str]| {
        flippy()
            .args([
                "check",
                script.to_str().unwrap(),
                "--out",
                l.o.to_str().unwrap(),
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(
        !o.status.success() && all.contains(&format!("cannot write `{t}`")),
        "{all}"
    );
    assert!(!target.exists());
    ok(&run(&["--allow-fs"]));
    assert!(target.exists());
}
