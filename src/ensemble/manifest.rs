//! The files an ensemble keeps: each member's `member.json` (written by the
//! thread or process that runs it), and `manifest.json` and `summary.csv`
//! gathered from them under --out. All written atomically.

use super::spec::Member;
use crate::analysis::stats::block_average;
use crate::io::atomic::write_atomic;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each member directory's status file.
pub const MEMBER_FILE: &str = "member.json";
/// The printed lines of a member's script.
pub const LOG_FILE: &str = "log.txt";
/// A member's checkpoint (its `--checkpoint`).
pub const CHECKPOINT_FILE: &str = "checkpoint.json";

/// Where a member stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Not started yet.
    Pending,
    /// Started and not (yet) finished; after a crash, resumed from its checkpoint.
    Running,
    /// Finished without error.
    Done,
    /// Stopped by an error (its message is kept); skipped on a rerun unless
    /// `--retry-failed`.
    Failed,
    /// Stopped by a signal or --max-time; resumed on a rerun.
    Interrupted,
}

impl Status {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Status::Pending => "pending",
            Status::Running => "running",
            Status::Done => "done",
            Status::Failed => "failed",
            Status::Interrupted => "interrupted",
        }
    }
}

/// One member, as recorded in its `member.json` and in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemberRecord {
    /// Directory under --out (the member's identity).
    pub dir: String,
    /// Its `--set` values (canonical).
    pub sets: BTreeMap<String, String>,
    /// Replicate number.
    pub replicate: u64,
    /// Its seed.
    pub seed: u64,
    /// Status.
    pub status: Status,
    /// The error of a failed member, or what stopped an interrupted one.
    #[serde(default)]
    pub message: Option<String>,
    /// Wall time of its runs so far, seconds (summed over resumed pieces).
    pub wall_seconds: f64,
    /// The `flippy run` command that reproduces it alone (from the directory
    /// the ensemble was started in).
    pub command: String,
    /// The same command as an argument list.
    pub argv: Vec<String>,
}

impl MemberRecord {
    /// A fresh record for `m`.
    pub fn new(m: &Member, argv: Vec<String>) -> MemberRecord {
        MemberRecord {
            dir: m.dir.clone(),
            sets: m.sets.clone(),
            replicate: m.replicate,
            seed: m.seed,
            status: Status::Running,
            message: None,
            wall_seconds: 0.0,
            command: shell_join(&argv),
            argv,
        }
    }

    /// Read `dir/member.json`, if there is one.
    pub fn load(dir: &Path) -> Result<Option<MemberRecord>, String> {
        let p = dir.join(MEMBER_FILE);
        match std::fs::read_to_string(&p) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .map_err(|e| format!("{}: {e}", p.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("cannot read {}: {e}", p.display())),
        }
    }

    /// Write `dir/member.json` atomically.
    pub fn save(&self, dir: &Path) -> Result<(), String> {
        let p = dir.join(MEMBER_FILE);
        let t = serde_json::to_string_pretty(self).map_err(|e| e.to_string())? + "\n";
        write_atomic(&p, t.as_bytes()).map_err(|e| format!("cannot write {}: {e}", p.display()))
    }
}

/// Quote an argument for a POSIX shell when it needs it.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// An argument list as one shell command line.
pub fn shell_join(argv: &[String]) -> String {
    argv.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `manifest.json`: how the ensemble was made and where every member stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The `flippy ensemble …` command line (last invocation).
    pub command: String,
    /// flippy's version.
    pub version: String,
    /// Git commit the binary was built from ("unknown" outside a checkout).
    pub git_commit: String,
    /// The script, as given.
    pub script: String,
    /// FNV-1a 64 of the script's text (hex); a changed script is refused.
    pub script_hash: String,
    /// Base seed.
    pub base_seed: u64,
    /// `--set` values common to every member (canonical).
    pub fixed: BTreeMap<String, String>,
    /// Grid names and canonical values, in the order given.
    pub grids: Vec<(String, Vec<String>)>,
    /// Replicates per grid point.
    pub seeds: u64,
    /// Each member's checkpoint interval in sweeps.
    pub checkpoint_every: u64,
    /// Members in enumeration order.
    pub members: Vec<MemberRecord>,
}

impl Manifest {
    /// Read `out/manifest.json`, if there is one.
    pub fn load(out: &Path) -> Result<Option<Manifest>, String> {
        let p = out.join("manifest.json");
        match std::fs::read_to_string(&p) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .map_err(|e| format!("{}: not an ensemble manifest: {e}", p.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("cannot read {}: {e}", p.display())),
        }
    }

    /// Write `out/manifest.json` atomically.
    pub fn save(&self, out: &Path) -> Result<(), String> {
        let p = out.join("manifest.json");
        let t = serde_json::to_string_pretty(self).map_err(|e| e.to_string())? + "\n";
        write_atomic(&p, t.as_bytes()).map_err(|e| format!("cannot write {}: {e}", p.display()))
    }
}

/// A reported value: a number, or a series summarised by blocking.
enum Reported {
    Scalar(f64),
    Series(Vec<f64>),
}

fn read_report(dir: &Path) -> BTreeMap<String, Reported> {
    let mut out = BTreeMap::new();
    let Ok(t) = std::fs::read_to_string(dir.join(crate::script::REPORT_FILE)) else {
        return out;
    };
    let Ok(serde_json::Value::Object(map)) = serde_json::from_str::<serde_json::Value>(&t) else {
        return out;
    };
    for (k, v) in map {
        match v {
            serde_json::Value::Number(n) => {
                out.insert(k, Reported::Scalar(n.as_f64().unwrap_or(f64::NAN)));
            }
            serde_json::Value::Array(a) => {
                let xs = a.iter().filter_map(|x| x.as_f64()).collect();
                out.insert(k, Reported::Series(xs));
            }
            _ => {}
        }
    }
    out
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x:?}")
    } else {
        String::new()
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `summary.csv`: one row per member — directory, grid values, replicate,
/// seed, status, then every reported key (a series as `key_mean`, `key_err`
/// (Flyvbjerg–Petersen blocking) and `key_n`). No wall times, so an
/// interrupted and resumed ensemble gives the same bytes as an uninterrupted one.
pub fn summary_csv(manifest: &Manifest, out: &Path) -> String {
    let reports: Vec<_> = manifest
        .members
        .iter()
        .map(|m| read_report(&out.join(&m.dir)))
        .collect();
    let mut scalar_keys = BTreeSet::new();
    let mut series_keys = BTreeSet::new();
    for r in &reports {
        for (k, v) in r {
            match v {
                Reported::Scalar(_) => scalar_keys.insert(k.clone()),
                Reported::Series(_) => series_keys.insert(k.clone()),
            };
        }
    }
    let grid_names: Vec<&String> = manifest.grids.iter().map(|(n, _)| n).collect();
    let mut head = vec!["member".to_string()];
    head.extend(grid_names.iter().map(|n| n.to_string()));
    head.extend(["replicate", "seed", "status"].map(String::from));
    let mut cols: Vec<(String, bool)> = Vec::new();
    for k in scalar_keys.union(&series_keys) {
        if series_keys.contains(k) {
            head.extend([format!("{k}_mean"), format!("{k}_err"), format!("{k}_n")]);
            cols.push((k.clone(), true));
        } else {
            head.push(k.clone());
            cols.push((k.clone(), false));
        }
    }
    let mut s = head
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for (m, r) in manifest.members.iter().zip(&reports) {
        let mut row = vec![m.dir.clone()];
        row.extend(
            grid_names
                .iter()
                .map(|n| m.sets.get(*n).cloned().unwrap_or_default()),
        );
        row.extend([
            m.replicate.to_string(),
            m.seed.to_string(),
            m.status.name().to_string(),
        ]);
        for (k, series) in &cols {
            match (r.get(k), series) {
                (Some(Reported::Series(xs)), true) => {
                    let b = block_average(xs);
                    row.extend([num(b.mean), num(b.std_error), xs.len().to_string()]);
                }
                (Some(Reported::Scalar(x)), true) => {
                    row.extend([num(*x), String::new(), "1".into()]);
                }
                (Some(Reported::Scalar(x)), false) => row.push(num(*x)),
                (_, true) => row.extend([String::new(), String::new(), String::new()]),
                (_, false) => row.push(String::new()),
            }
        }
        s.push_str(
            &row.iter()
                .map(|f| csv_field(f))
                .collect::<Vec<_>>()
                .join(","),
        );
        s.push('\n');
    }
    s
}

/// Write `out/summary.csv` atomically.
pub fn save_summary(manifest: &Manifest, out: &Path) -> Result<(), String> {
    let p = out.join("summary.csv");
    write_atomic(&p, summary_csv(manifest, out).as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", p.display()))
}
