//! The file-access options shared by `flippy run`, `repl` and `check`
//! (`--allow-fs`, `--allow-dir`), and the policy they give a script (see
//! [`crate::script::sandbox`]).

use crate::script::sandbox::FsPolicy;
use std::path::{Path, PathBuf};

/// Options that widen what a script may read and write.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct FsArgs {
    /// Let the script read and write files anywhere (by default it writes
    /// only under --out and reads only under --out, its own directory and
    /// the paths on the command line).
    #[arg(long)]
    pub allow_fs: bool,
    /// Also let the script read and write under DIR (repeatable).
    #[arg(long = "allow-dir", value_name = "DIR")]
    pub allow_dirs: Vec<PathBuf>,
}

impl FsArgs {
    /// The policy for a script that may also read `read_roots` (files or
    /// directories named on the command line).
    pub fn policy(&self, read_roots: Vec<PathBuf>) -> FsPolicy {
        if self.allow_fs {
            FsPolicy::unrestricted()
        } else {
            FsPolicy::confined(read_roots, self.allow_dirs.clone())
        }
    }
}

/// The directory a script file is in (`.` for a bare file name).
pub fn script_dir(script: &Path) -> PathBuf {
    match script.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}
