//! Where a script may read and write files: the one check every path a
//! script names goes through (`save_*`, `load_*`, `checkpoint`, `resume`,
//! Rhai's `import`).
//!
//! Scripts are shared and run in batches on clusters, so by default the
//! `flippy` commands confine them: writes go only under `--out`, reads only
//! under `--out`, the script's directory and the paths given on the command
//! line (the REPL: the current directory). `--allow-dir DIR` adds a
//! directory for both, `--allow-fs` lifts the confinement. A path is judged
//! by where it really leads: `..` components and symbolic links are
//! resolved first, so neither can step outside.

use rhai::module_resolvers::FileModuleResolver;
use rhai::{Engine, EvalAltResult, GlobalRuntimeState, ModuleResolver, Position, Scope};
use rhai::{Module, Shared, AST};

/// A shared Rhai module, as resolvers return it.
type SharedModule = Shared<Module>;
use std::path::{Component, Path, PathBuf};
use std::rc::Rc;

/// Which file-system accesses a script is allowed.
#[derive(Clone, Debug, Default)]
pub struct FsPolicy {
    /// Confine the script (else it may read and write anywhere).
    pub confined: bool,
    /// Files and directories it may read besides `--out` (the script's
    /// directory, the command line's paths).
    pub read_roots: Vec<PathBuf>,
    /// Directories it may read and write besides these (`--allow-dir`).
    pub allow_dirs: Vec<PathBuf>,
}

/// What a script does with a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Read a file.
    Read,
    /// Write (create or replace) a file.
    Write,
}

impl FsPolicy {
    /// No confinement (`--allow-fs`, and the library's default: a program
    /// that embeds the engine decides itself).
    pub fn unrestricted() -> FsPolicy {
        FsPolicy::default()
    }

    /// The `flippy` commands' default: writes under `--out` (and
    /// `allow_dirs`), reads there and under `read_roots`.
    pub fn confined(read_roots: Vec<PathBuf>, allow_dirs: Vec<PathBuf>) -> FsPolicy {
        FsPolicy {
            confined: true,
            read_roots,
            allow_dirs,
        }
    }

    /// Check that a script may `access` the file `path` (as it will be
    /// opened, i.e. already joined to `--out` for writes), with `out_dir`
    /// the run's `--out`. The error names the function (`what`), the path
    /// as the script wrote it (`given`), where it leads, and the options
    /// that allow it.
    pub fn check(
        &self,
        out_dir: &Path,
        what: &str,
        given: &str,
        path: &Path,
        access: Access,
    ) -> Result<(), String> {
        if !self.confined {
            return Ok(());
        }
        let real = resolve(path);
        let inside = |root: &Path| real.starts_with(resolve(root));
        let allowed = inside(out_dir)
            || self.allow_dirs.iter().any(|d| inside(d))
            || (access == Access::Read && self.read_roots.iter().any(|d| inside(d)));
        if allowed {
            return Ok(());
        }
        let leads = if real.as_path() == Path::new(given) {
            String::new()
        } else {
            format!(" (it leads to {})", real.display())
        };
        let dir = real.parent().unwrap_or(&real).display().to_string();
        Err(match access {
            Access::Write => format!(
                "{what}: cannot write `{given}`{leads}: scripts write only under the output \
                 directory {} (--out); to allow it, run with --allow-dir {dir} or --allow-fs",
                out_dir.display()
            ),
            Access::Read => format!(
                "{what}: cannot read `{given}`{leads}: scripts read only under {}; to allow \
                 it, run with --allow-dir {dir} or --allow-fs",
                self.readable(out_dir)
            ),
        })
    }

    /// The places a script may read, for the message.
    fn readable(&self, out_dir: &Path) -> String {
        let mut v: Vec<String> = self
            .read_roots
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        v.push(format!("{} (--out)", out_dir.display()));
        v.extend(
            self.allow_dirs
                .iter()
                .map(|d| format!("{} (--allow-dir)", d.display())),
        );
        v.join(", ")
    }
}

/// Where `p` really leads: absolute, with every symbolic link of the part
/// that exists resolved, and `.` / `..` of the rest applied to the text
/// (a directory that does not exist yet cannot be a link; writers create
/// it, so `new/../x` means `x`).
pub fn resolve(p: &Path) -> PathBuf {
    let abs = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    // The longest prefix that exists, canonicalized, then the rest.
    let comps: Vec<Component> = abs.components().collect();
    for k in (0..=comps.len()).rev() {
        let head: PathBuf = comps[..k].iter().collect();
        if let Ok(mut real) = head.canonicalize() {
            for c in &comps[k..] {
                match c {
                    Component::ParentDir => {
                        real.pop();
                    }
                    Component::Normal(s) => real.push(s),
                    _ => {}
                }
            }
            return real;
        }
    }
    abs
}

/// Rhai's file module resolver (`import "path" as m;`), with each module
/// file checked against the policy as a read first.
pub struct CheckedModules {
    inner: FileModuleResolver,
    policy: Rc<FsPolicy>,
    out_dir: PathBuf,
}

impl CheckedModules {
    /// Resolver under `policy` for a run writing to `out_dir`.
    pub fn new(policy: Rc<FsPolicy>, out_dir: PathBuf) -> CheckedModules {
        CheckedModules {
            inner: FileModuleResolver::new(),
            policy,
            out_dir,
        }
    }

    fn check(
        &self,
        source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Result<(), Box<EvalAltResult>> {
        // The file the inner resolver will open (relative to the importing
        // script's directory, `.rhai` appended).
        let file = self
            .inner
            .get_file_path(path, source.and_then(|s| Path::new(s).parent()));
        self.policy
            .check(&self.out_dir, "import", path, &file, Access::Read)
            .map_err(|e| Box::new(EvalAltResult::ErrorRuntime(e.into(), pos)))
    }
}

impl ModuleResolver for CheckedModules {
    fn resolve(
        &self,
        engine: &Engine,
        source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Result<SharedModule, Box<EvalAltResult>> {
        self.check(source, path, pos)?;
        self.inner.resolve(engine, source, path, pos)
    }

    fn resolve_raw(
        &self,
        engine: &Engine,
        global: &mut GlobalRuntimeState,
        scope: &mut Scope,
        path: &str,
        pos: Position,
    ) -> Result<SharedModule, Box<EvalAltResult>> {
        self.check(global.source(), path, pos)?;
        self.inner.resolve_raw(engine, global, scope, path, pos)
    }

    fn resolve_ast(
        &self,
        engine: &Engine,
        source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Option<Result<AST, Box<EvalAltResult>>> {
        if let Err(e) = self.check(source, path, pos) {
            return Some(Err(e));
        }
        self.inner.resolve_ast(engine, source, path, pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolve_applies_dot_dot_and_links() {
        let d = std::env::temp_dir().join(format!("flippy-sandbox-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("out")).unwrap();
        let d = d.canonicalize().unwrap();
        assert_eq!(resolve(&d.join("out/new/../x.json")), d.join("out/x.json"));
        assert_eq!(resolve(&d.join("out/../x.json")), d.join("x.json"));
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&d, d.join("out/up")).unwrap();
            assert_eq!(resolve(&d.join("out/up/y.json")), d.join("y.json"));
        }
        let p = FsPolicy::confined(vec![], vec![]);
        let out = d.join("out");
        assert!(p
            .check(
                &out,
                "save_egg",
                "a.json",
                &out.join("a.json"),
                Access::Write
            )
            .is_ok());
        let e = p
            .check(
                &out,
                "save_egg",
                "../a.json",
                &out.join("../a.json"),
                Access::Write,
            )
            .unwrap_err();
        assert!(e.contains("--allow-dir") && e.contains("--out"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
