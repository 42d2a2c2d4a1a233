//! `flippy render EGG`: pictures of a saved shape without writing a script.
//!
//! `--out` is an output directory, as in every other command; the pictures
//! are named after the egg. A picture that already exists there is never
//! overwritten (it may be a run's own titled render): the new one gets the
//! next free name, and the command says so.

use crate::io::checkpoint::load_egg;
use crate::io::repair::{describe, load_egg_repaired, with_hint};
use crate::script::{RunOptions, ScriptHost};
use rhai::Scope;
use std::path::{Path, PathBuf};

/// The PNG and cross-section SVG to write for an egg with stem `stem` in
/// `dir`: `STEM.png` and `STEM_section.svg`, or with `-2`, `-3`, … after the
/// stem when either exists already.
pub fn output_names(dir: &Path, stem: &str) -> (PathBuf, PathBuf) {
    let names = |suffix: String| {
        (
            dir.join(format!("{stem}{suffix}.png")),
            dir.join(format!("{stem}{suffix}_section.svg")),
        )
    };
    let mut k = 1;
    loop {
        let (png, svg) = names(if k == 1 {
            String::new()
        } else {
            format!("-{k}")
        });
        if !png.exists() && !svg.exists() {
            return (png, svg);
        }
        k += 1;
    }
}

/// Render `egg` to a PNG and a cross-section SVG in `out` (default: the
/// egg's directory); `repair` orders and orients its rings first. Returns
/// the exit code.
pub fn render(egg: &Path, view: &str, out: Option<PathBuf>, repair: bool) -> i32 {
    let loaded = if repair {
        load_egg_repaired(egg)
            .map(|(_, report)| {
                println!("{}: {}", egg.display(), describe(&report));
            })
            .map_err(|e| e.to_string())
    } else {
        load_egg(egg)
            .map(|_| ())
            .map_err(|e| with_hint(&e.to_string()))
    };
    if let Err(e) = loaded {
        eprintln!("error: {e}");
        return 1;
    }
    let dir = out.unwrap_or_else(|| {
        egg.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    });
    if dir.exists() && !dir.is_dir() {
        eprintln!(
            "error: --out {} is a file; --out names the output directory (the pictures are named after the egg)",
            dir.display()
        );
        return 2;
    }
    if let Err(e) = std::fs::create_dir_all(&dir) {
        eprintln!(
            "error: cannot create the output directory {}: {e}",
            dir.display()
        );
        return 1;
    }
    let stem = egg
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "render".to_string());
    let (png, section) = output_names(&dir, &stem);
    let plain_png = dir.join(format!("{stem}.png"));
    // The script API already does views, colours and sections; reuse it with
    // absolute paths so nothing depends on an output directory.
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let title = egg
        .file_name()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    let src = format!(
        "let m = load_egg({:?}, #{{ repair: {repair} }});\nrender_png(m, {:?}, #{{ view: {:?}, title: {:?} }});\ncross_section(m, {:?}, #{{ title: {:?} }});\n",
        abs(egg).to_string_lossy(),
        abs(&png).to_string_lossy(),
        view,
        title,
        abs(&section).to_string_lossy(),
        format!("{title}: cross-section through its symmetry axis"),
    );
    let host = ScriptHost::new(RunOptions {
        quiet: true,
        ..RunOptions::default()
    });
    match host.run_source("<render>", &src, &mut Scope::new()) {
        Ok(()) => {
            if png != plain_png {
                println!(
                    "{} or its section exists already; not overwritten",
                    plain_png.display()
                );
            }
            println!("wrote {} and {}", png.display(), section.display());
            0
        }
        Err(e) => {
            eprintln!("{e}");
            1
        }
    }
}
