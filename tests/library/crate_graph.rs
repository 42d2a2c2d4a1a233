//! The crate graph is the architecture (docs/ARCHITECTURE.md): `cargo tree`
//! shows that flippy-core pulls in no scripting, command line, line editor or
//! picture crate, and that each workspace crate depends only on the flippy
//! crates below it. A new `use` across a layer then fails to compile, and a new
//! Cargo edge across a layer fails here.

use std::collections::BTreeSet;
use std::process::Command;

/// The packages `package` depends on (normal and build edges, transitively, or
/// only direct ones with `depth1`), by name.
fn deps(package: &str, depth1: bool) -> BTreeSet<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args([
        "tree",
        "--offline",
        "-p",
        package,
        "-e",
        "normal,build",
        "--prefix",
        "none",
        "--format",
        "{p}",
    ]);
    if depth1 {
        cmd.args(["--depth", "1"]);
    }
    let out = cmd.output().expect("cargo tree starts");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| *name != package)
        .map(str::to_owned)
        .collect()
}

#[test]
fn core_has_no_scripting_cli_or_picture_dependency() {
    let all = deps("flippy-core", false);
    assert!(
        all.contains("nalgebra"),
        "cargo tree output not understood: {all:?}"
    );
    let banned = ["rhai", "clap", "rustyline", "png", "indicatif", "ctrlc"];
    let found: Vec<_> = banned.iter().filter(|b| all.contains(**b)).collect();
    assert!(found.is_empty(), "flippy-core depends on {found:?}");
    let flippy: Vec<_> = all.iter().filter(|d| d.starts_with("flippy")).collect();
    assert!(flippy.is_empty(), "flippy-core depends on {flippy:?}");
}

#[test]
fn each_crate_depends_only_on_the_flippy_crates_below_it() {
    let allowed: [(&str, &[&str]); 6] = [
        ("flippy-core", &[]),
        ("flippy-plot", &[]),
        ("flippy-io", &["flippy-core"]),
        ("flippy-analysis", &["flippy-core"]),
        (
            "flippy-experiments",
            &["flippy-core", "flippy-io", "flippy-plot", "flippy-analysis"],
        ),
        (
            "flippy-script",
            &[
                "flippy-core",
                "flippy-io",
                "flippy-plot",
                "flippy-analysis",
                "flippy-experiments",
            ],
        ),
    ];
    for (package, below) in allowed {
        let direct: BTreeSet<_> = deps(package, true)
            .into_iter()
            .filter(|d| d.starts_with("flippy"))
            .collect();
        let extra: Vec<_> = direct
            .iter()
            .filter(|d| !below.contains(&d.as_str()))
            .collect();
        assert!(
            extra.is_empty(),
            "{package} depends on {extra:?}, above or beside it"
        );
    }
    // Pictures are not I/O and not the engine: only the rendering crate has png.
    for package in ["flippy-io", "flippy-analysis"] {
        assert!(
            !deps(package, false).contains("png"),
            "{package} pulls in png"
        );
    }
}
