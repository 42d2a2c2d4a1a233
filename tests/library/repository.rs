//! The repository is self-contained: no tracked file refers to a path outside
//! it. CI runs with a sibling `shared` directory beside the clone, so a test
//! or a link that reads from there would pass in CI and fail on a user's
//! machine; this test fails instead.

use std::path::{Component, Path, PathBuf};
use std::process::Command;

/// Tracked files (from git), or every file under the root when this is not a
/// git checkout (a source archive).
fn tracked_files(root: &Path) -> Vec<PathBuf> {
    let git = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output();
    if let Ok(out) = git {
        if out.status.success() && !out.stdout.is_empty() {
            return out
                .stdout
                .split(|&b| b == 0)
                .filter(|p| !p.is_empty())
                .map(|p| PathBuf::from(String::from_utf8_lossy(p).into_owned()))
                .collect();
        }
    }
    let mut files = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for entry in std::fs::read_dir(root.join(&rel)).unwrap() {
            let entry = entry.unwrap();
            let name = entry.file_name();
            if name == "target" || name == ".git" {
                continue;
            }
            let p = rel.join(&name);
            if entry.file_type().unwrap().is_dir() {
                stack.push(p);
            } else {
                files.push(p);
            }
        }
    }
    files
}

/// How many directories `path` (relative, with `..` components) climbs above
/// `depth` levels of directory: > 0 means it leaves the repository.
fn escapes(depth: usize, path: &str) -> bool {
    let mut level = depth as isize;
    for c in Path::new(path).components() {
        match c {
            Component::ParentDir => level -= 1,
            Component::Normal(_) => level += 1,
            _ => {}
        }
        if level < 0 {
            return true;
        }
    }
    false
}

/// Every offending reference in `text` of the file at `rel`: a relative path
/// that climbs out of the repository from the file's directory, or a
/// reference to the sibling directory by name.
fn offences(rel: &Path, text: &str) -> Vec<String> {
    // Built at run time so this file does not name what it forbids.
    let sibling = ["..", "/", "shared"].concat();
    // A string literal that starts by climbing (a quote, a slash, two dots),
    // meant to be appended to a base
    // such as CARGO_MANIFEST_DIR or the working directory.
    let climbing_literal = ["\"/", ".."].concat();
    let depth = rel.components().count() - 1;
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let at = format!("{}:{}", rel.display(), n + 1);
        if line.contains(&sibling) {
            found.push(format!("{at}: names the directory beside the repository"));
        }
        if line.contains(&climbing_literal) {
            found.push(format!(
                "{at}: a path literal climbs above its base directory"
            ));
        }
        // Each maximal run of path characters that starts with "../".
        let mut rest = line;
        while let Some(i) = rest.find("../") {
            let before = rest[..i].chars().last();
            let start = if matches!(before, Some('.')) {
                i - 1
            } else {
                i
            };
            let tail = &rest[start..];
            let end = tail
                .find(|c: char| !(c.is_alphanumeric() || "./_-".contains(c)))
                .unwrap_or(tail.len());
            let path = &tail[..end];
            if path.starts_with("../") && escapes(depth, path) {
                found.push(format!("{at}: `{path}` leaves the repository"));
            }
            rest = &tail[end.max(3)..];
        }
    }
    found
}

#[test]
fn no_tracked_file_refers_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = tracked_files(root);
    assert!(files.len() > 50, "found only {} files", files.len());
    let mut all = Vec::new();
    for rel in &files {
        let Ok(bytes) = std::fs::read(root.join(rel)) else {
            continue; // deleted in the work tree but still tracked
        };
        let Ok(text) = String::from_utf8(bytes) else {
            continue; // binary (pictures)
        };
        all.extend(offences(rel, &text));
    }
    assert!(
        all.is_empty(),
        "references outside the repository:\n{}",
        all.join("\n")
    );
}

#[test]
fn the_check_itself_sees_what_it_forbids() {
    let sibling = ["..", "/", "shared/reference/x.tex"].concat();
    assert_eq!(offences(Path::new("README.md"), &sibling).len(), 2);
    let manifest = ["concat!(env!(\"CARGO_MANIFEST_DIR\"), \"/", "../x\")"].concat();
    assert!(!offences(Path::new("src/io/egg.rs"), &manifest).is_empty());
    // Inside the repository is fine: docs/x.md linking ../README.md.
    assert!(offences(Path::new("docs/x.md"), "[r](../README.md)").is_empty());
    let above = ["[r](../", "../x.md)"].concat();
    assert!(!offences(Path::new("docs/x.md"), &above).is_empty());
    assert!(offences(Path::new("a.rs"), "let x = a..b; let y = [0..3];").is_empty());
}
