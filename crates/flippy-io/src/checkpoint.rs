//! Membranes to and from egg files, and checkpoints. An updater checkpoint
//! ([`Checkpoint`]) is an egg plus one updater's complete state (RNG, sweep
//! count, parameters, edge list). A run checkpoint ([`RunCheckpoint`], what
//! `flippy run --checkpoint-every` and an interrupt write) adds what it takes
//! to continue the same *run*: the script's identity, its `--set` values,
//! seed and checkpoint options, and every updater the script made, in
//! creation order, with the parameters it was made with and the `kT` /
//! `step` changes the script applied. Files are written atomically.

use super::atomic::write_atomic;
use super::egg::EggError;
use super::egg::{egg_to_json, parse_egg, Egg, EggNode};
use flippy_core::energy::Energy;
use flippy_core::geometry::{Membrane, Totals};
use flippy_core::mc::{McParams, UpdaterState};
use flippy_core::mesh::{Boundary, Mesh, MeshError, Vec3};
use std::path::{Path, PathBuf};

/// A problem reading, checking or writing an egg file or a checkpoint. Its
/// `Display` is the message the user sees (naming the file where there is one).
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// A node's position is not a coordinate the mesh accepts.
    #[error("node {node}, field `pos`: {reason}")]
    BadPosition {
        /// The node.
        node: usize,
        /// Why the coordinate is refused.
        reason: String,
    },
    /// The rings do not make a valid mesh.
    #[error("invalid mesh: {0}")]
    InvalidMesh(#[source] MeshError),
    /// The rings could not be repaired.
    #[error("{0}")]
    RingRepair(String),
    /// The egg text is malformed.
    #[error(transparent)]
    Egg(#[from] EggError),
    /// The egg inside a checkpoint is malformed.
    #[error("checkpoint egg: {0}")]
    CheckpointEgg(#[source] EggError),
    /// An egg file could not be read.
    #[error("cannot read {}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An egg file could not be written.
    #[error("cannot write {}: {source}", .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A checkpoint file could not be read.
    #[error("cannot read checkpoint {}: {source}", .path.display())]
    ReadCheckpoint {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A checkpoint file could not be written.
    #[error("cannot write checkpoint {}: {source}", .path.display())]
    WriteCheckpoint {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The state could not be encoded as JSON.
    #[error("cannot encode checkpoint: {0}")]
    Encode(#[source] serde_json::Error),
    /// A problem found in a file, named with its path.
    #[error("{}: {source}", .path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// The problem.
        source: Box<CheckpointError>,
    },
    /// The JSON ends early.
    #[error("truncated checkpoint (line {line}, column {column}): {source}")]
    Truncated {
        /// The 1-based line where the text ends.
        line: usize,
        /// The column there.
        column: usize,
        /// The parser's report.
        source: serde_json::Error,
    },
    /// The JSON is malformed or does not have a checkpoint's fields.
    #[error("corrupt checkpoint: {0}")]
    Corrupt(#[source] serde_json::Error),
    /// The `format` field names something else.
    #[error("not a flippy checkpoint (format `{0}`)")]
    NotACheckpoint(String),
    /// The file has no `format` field.
    #[error("not a flippy checkpoint (it has no `format` field)")]
    NoFormat,
    /// An updater checkpoint's version this build does not read.
    #[error(
        "checkpoint version {0} is not supported (this flippy reads version {CHECKPOINT_VERSION})"
    )]
    UnsupportedVersion(u32),
    /// A run checkpoint's version this build does not read (as written, or
    /// `(none)`).
    #[error("run checkpoint version {0} is not supported (this flippy reads version {RUN_CHECKPOINT_VERSION})")]
    UnsupportedRunVersion(String),
    /// The checkpoint's surface kind and its egg's disagree.
    #[error(
        "checkpoint says the surface is {claimed:?} but its egg describes a {found:?} surface"
    )]
    BoundaryMismatch {
        /// What the checkpoint says.
        claimed: Boundary,
        /// What the egg's rings describe.
        found: Boundary,
    },
    /// The c0 array does not have one value per node.
    #[error("checkpoint has {values} c0 values for {nodes} nodes")]
    C0Count {
        /// Values in the checkpoint.
        values: usize,
        /// Nodes of its egg.
        nodes: usize,
    },
    /// The species array is neither empty nor one value per node.
    #[error("checkpoint has {values} species for {nodes} nodes")]
    SpeciesCount {
        /// Values in the checkpoint.
        values: usize,
        /// Nodes of its egg.
        nodes: usize,
    },
    /// An updater checkpoint given where a run checkpoint is needed.
    #[error(
        "this is an updater checkpoint (written by `checkpoint(mc, path)`), not a run checkpoint: \
         --resume needs one written by --checkpoint-every or an interrupt; load this one in the script with \
         `resume(mesh, energy, path)`"
    )]
    UpdaterCheckpoint,
    /// An egg file given where a run checkpoint is needed.
    #[error(
        "this is an egg file (a membrane), not a checkpoint: load it in the script with \
         `load_egg(path)`"
    )]
    EggFile,
    /// The run checkpoint names an updater it does not have.
    #[error("corrupt checkpoint: it was taken at updater {writer} of {count}")]
    WriterOutOfRange {
        /// The writer, 1-based.
        writer: usize,
        /// Updaters in the checkpoint.
        count: usize,
    },
    /// An updater's sweep count and its state's disagree.
    #[error("corrupt checkpoint: updater {updater} is at sweep {sweeps} but its state at sweep {state_sweeps}")]
    SweepMismatch {
        /// The updater, 1-based.
        updater: usize,
        /// Its recorded sweep count.
        sweeps: u64,
        /// Its state's sweep count.
        state_sweeps: u64,
    },
    /// The updater the checkpoint was taken at has no state.
    #[error("corrupt checkpoint: the updater it was taken at has no state")]
    WriterWithoutState,
    /// The replica-exchange ladder the checkpoint was taken at is missing or has no state.
    #[error("corrupt checkpoint: it was taken at replica-exchange ladder {ladder} of {count}, which has no state")]
    LadderWithoutState {
        /// The ladder, 1-based.
        ladder: usize,
        /// Ladders in the checkpoint.
        count: usize,
    },
}

impl CheckpointError {
    /// This problem, named with the file it was found in.
    pub fn in_file(self, path: &Path) -> CheckpointError {
        CheckpointError::InFile {
            path: path.to_path_buf(),
            source: Box::new(self),
        }
    }

    /// A JSON parse error: truncated (ends early) or corrupt.
    fn json(e: serde_json::Error) -> CheckpointError {
        if e.is_eof() {
            CheckpointError::Truncated {
                line: e.line(),
                column: e.column(),
                source: e,
            }
        } else {
            CheckpointError::Corrupt(e)
        }
    }
}

/// Egg nodes of a membrane (the C++ flippy's layout and sign convention: its
/// `curvature_vec` points inward, i.e. it is −K in ours).
pub fn membrane_to_egg(m: &Membrane) -> Vec<EggNode> {
    (0..m.n_nodes())
        .map(|i| {
            let g = m.node(i);
            let p = m.mesh().position(i);
            EggNode {
                pos: [p.x, p.y, p.z],
                nn_ids: m.mesh().ring(i).to_vec(),
                area: Some(g.area),
                volume: Some(g.volume),
                unit_bending_energy: Some(g.unit_bending),
                curvature_vec: Some([-g.curvature.x, -g.curvature.y, -g.curvature.z]),
                verlet_list: Vec::new(),
            }
        })
        .collect()
}

/// Build a membrane from an egg's `pos` and `nn_ids` alone (stored geometry is
/// ignored and recomputed). Nodes whose ring is an open fan make it a framed
/// patch; `periodic` gives the box of a periodic patch.
pub fn membrane_from_egg(
    egg: &Egg,
    periodic: Option<(f64, f64)>,
) -> Result<Membrane, CheckpointError> {
    // Named by the egg's key here; the mesh's own check would not know it.
    // (The egg parser reads any finite double, so files round-trip exactly.)
    for (i, n) in egg.nodes.iter().enumerate() {
        flippy_core::mesh::check_position(n.pos)
            .map_err(|reason| CheckpointError::BadPosition { node: i, reason })?;
    }
    let pos: Vec<Vec3> = egg.nodes.iter().map(|n| Vec3::from(n.pos)).collect();
    let rings: Vec<Vec<u32>> = egg.nodes.iter().map(|n| n.nn_ids.clone()).collect();
    // A ring is closed when its last and first neighbours form a triangle with
    // the node in the same orientation, seen from the last neighbour.
    let frame: Vec<bool> = (0..rings.len())
        .map(|i| {
            let r = &rings[i];
            let (last, first) = (r[r.len() - 1] as usize, r[0]);
            let rl = &rings[last];
            match rl.iter().position(|&x| x as usize == i) {
                Some(k) => rl[(k + rl.len() - 1) % rl.len()] != first,
                None => true,
            }
        })
        .collect();
    let boundary = match periodic {
        Some((lx, ly)) => Boundary::Periodic { lx, ly },
        None if frame.iter().any(|&f| f) => Boundary::Frame,
        None => Boundary::Closed,
    };
    let mesh =
        Mesh::from_rings(pos, rings, frame, boundary).map_err(CheckpointError::InvalidMesh)?;
    Ok(Membrane::new(mesh))
}

/// Save a membrane as an egg file (atomically).
pub fn save_egg(m: &Membrane, path: &Path) -> Result<(), CheckpointError> {
    write_atomic(path, egg_to_json(&membrane_to_egg(m)).as_bytes()).map_err(|source| {
        CheckpointError::Write {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Load an egg file into a membrane (closed or framed).
pub fn load_egg(path: &Path) -> Result<Membrane, CheckpointError> {
    let text = std::fs::read_to_string(path).map_err(|source| CheckpointError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let egg = parse_egg(&text).map_err(|e| CheckpointError::from(e).in_file(path))?;
    membrane_from_egg(&egg, None).map_err(|e| e.in_file(path))
}

/// Format tag of checkpoint files.
pub const CHECKPOINT_FORMAT: &str = "flippy-checkpoint";
/// Current checkpoint version.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Everything needed to continue a run exactly.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// Always [`CHECKPOINT_FORMAT`].
    pub format: String,
    /// [`CHECKPOINT_VERSION`].
    pub version: u32,
    /// Surface kind (and periodic box).
    pub boundary: Boundary,
    /// The membrane in egg layout.
    pub egg: serde_json::Value,
    /// Spontaneous curvature per node.
    pub c0: Vec<f64>,
    /// Lipid species per node (absent: the membrane has none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub species: Vec<u8>,
    /// The running global sums, bit for bit.
    pub totals: Totals,
    /// Native energy terms.
    pub energy: Energy,
    /// Updater state.
    pub updater: UpdaterState,
    /// Script-level state (trace rows, user-energy name), opaque here.
    pub extra: serde_json::Value,
}

impl Checkpoint {
    /// Capture a membrane and updater state.
    pub fn capture(
        m: &Membrane,
        energy: &Energy,
        updater: UpdaterState,
        extra: serde_json::Value,
    ) -> Checkpoint {
        let egg: serde_json::Value = serde_json::from_str(&egg_to_json(&membrane_to_egg(m)))
            .expect("an egg we wrote is valid JSON");
        Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            version: CHECKPOINT_VERSION,
            boundary: m.mesh().boundary(),
            egg,
            c0: m.c0_all().to_vec(),
            species: m.species_all().to_vec(),
            totals: *m.totals(),
            energy: energy.clone(),
            updater,
            extra,
        }
    }

    /// Write atomically: a crash never leaves a half-written checkpoint.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        save_json(self, path)
    }

    /// Read and check a checkpoint file.
    pub fn load(path: &Path) -> Result<Checkpoint, CheckpointError> {
        Checkpoint::parse(&read_text(path)?).map_err(|e| e.in_file(path))
    }

    /// Parse a checkpoint from text.
    pub fn parse(text: &str) -> Result<Checkpoint, CheckpointError> {
        let c: Checkpoint = serde_json::from_str(text).map_err(CheckpointError::json)?;
        if c.format != CHECKPOINT_FORMAT {
            return Err(CheckpointError::NotACheckpoint(c.format));
        }
        if c.version != CHECKPOINT_VERSION {
            return Err(CheckpointError::UnsupportedVersion(c.version));
        }
        Ok(c)
    }

    /// Rebuild the membrane exactly as it was captured.
    pub fn membrane(&self) -> Result<Membrane, CheckpointError> {
        let egg = parse_egg(&self.egg.to_string()).map_err(CheckpointError::CheckpointEgg)?;
        let periodic = match self.boundary {
            Boundary::Periodic { lx, ly } => Some((lx, ly)),
            _ => None,
        };
        let mesh = membrane_from_egg(&egg, periodic)?;
        // The surface kind of a closed or framed egg is read off its rings; a
        // checkpoint that claims another kind was edited or mixed up.
        if mesh.mesh().boundary() != self.boundary {
            return Err(CheckpointError::BoundaryMismatch {
                claimed: self.boundary,
                found: mesh.mesh().boundary(),
            });
        }
        if self.c0.len() != mesh.n_nodes() {
            return Err(CheckpointError::C0Count {
                values: self.c0.len(),
                nodes: mesh.n_nodes(),
            });
        }
        let mut m = Membrane::with_c0(mesh.mesh().clone(), self.c0.clone());
        if m.set_species_all(self.species.clone()).is_err() {
            return Err(CheckpointError::SpeciesCount {
                values: self.species.len(),
                nodes: m.n_nodes(),
            });
        }
        m.restore_totals(self.totals);
        Ok(m)
    }
}

/// Format tag of run checkpoint files.
pub const RUN_CHECKPOINT_FORMAT: &str = "flippy-run-checkpoint";
/// Current run checkpoint version.
pub const RUN_CHECKPOINT_VERSION: u32 = 1;

/// The identity of a script: FNV-1a (64 bit) of its bytes, as
/// `fnv1a64:<16 hex digits>`. It names the text, not its meaning: a changed
/// comment is another script. Not a defence against forgery, only against
/// resuming the wrong file by mistake (two different scripts collide with
/// probability 2⁻⁶⁴).
pub fn script_hash(source: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in source.as_bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// What a run was asked to do: enough to run it again the same way.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RunIdentity {
    /// The script as it was named on the command line (informational).
    pub script: String,
    /// [`script_hash`] of the script's text *before* `--set`.
    pub script_hash: String,
    /// `--set NAME=VALUE` pairs, in the order given.
    pub sets: Vec<(String, String)>,
    /// `--seed`, if given.
    pub seed: Option<u64>,
    /// `--checkpoint-every` (0 = none).
    pub checkpoint_every: u64,
    /// `--checkpoint` pattern (`{sweep}` is replaced by the sweep number).
    pub checkpoint: String,
}

/// How an updater was made: the `metropolis(...)` call's parameters (after
/// `--seed`), its native energy, the user energy's name, and the mesh it was
/// given. A resumed run must make the same updaters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdaterOrigin {
    /// Parameters at creation (later `kT` / `step` changes are in [`UpdaterRecord::changes`]).
    pub params: McParams,
    /// Native energy terms at creation.
    pub energy: Energy,
    /// Name of the script energy function, if any.
    pub user_energy: Option<String>,
    /// Nodes of the mesh at creation.
    pub nodes: usize,
    /// Surface kind of the mesh at creation.
    pub boundary: Boundary,
}

impl UpdaterOrigin {
    /// The origin of an updater made with the parameters and energy of an
    /// updater checkpoint, on its membrane (for building a run checkpoint
    /// around one, e.g. the first state of a new run).
    pub fn of_checkpoint(ck: &Checkpoint) -> UpdaterOrigin {
        UpdaterOrigin {
            params: ck.updater.params.clone(),
            energy: ck.energy.clone(),
            user_energy: ck
                .extra
                .get("user_energy")
                .and_then(|v| v.as_str())
                .map(str::to_string),
            nodes: ck.c0.len(),
            boundary: ck.boundary,
        }
    }

    /// Every field that differs, as `field: checkpoint value ≠ this value`
    /// lines (`self` is the checkpoint's).
    pub fn differences(&self, now: &UpdaterOrigin) -> Vec<String> {
        let a = serde_json::to_value(self).unwrap_or_default();
        let b = serde_json::to_value(now).unwrap_or_default();
        let mut out = Vec::new();
        json_differences("", &a, &b, &mut out);
        out
    }
}

/// A `mc.kT = …` or `mc.step = …` assignment, at the sweep count it was made.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParamChange {
    /// Sweeps the updater had completed.
    pub sweep: u64,
    /// `"kT"` or `"step"`.
    pub name: String,
    /// The value assigned.
    pub value: f64,
}

/// One updater of a run: how it was made, how far it got, what the script
/// changed, and its complete state if it was still alive at the checkpoint.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct UpdaterRecord {
    /// How it was made.
    pub origin: UpdaterOrigin,
    /// Sweeps completed at the checkpoint (for a discarded updater: when it was discarded).
    pub sweeps: u64,
    /// `kT` / `step` assignments so far, in order.
    pub changes: Vec<ParamChange>,
    /// Its state (membrane, RNG, statistics, trace), unless the script had
    /// already dropped it.
    pub state: Option<Checkpoint>,
}

/// A checkpoint of a whole run (see the module documentation).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RunCheckpoint {
    /// Always [`RUN_CHECKPOINT_FORMAT`].
    pub format: String,
    /// [`RUN_CHECKPOINT_VERSION`].
    pub version: u32,
    /// What the run was asked to do.
    pub run: RunIdentity,
    /// Index in `updaters` of the one whose sweep the checkpoint was taken
    /// at: a resumed run is back at the checkpoint when this one reaches its
    /// sweep count.
    pub writer: usize,
    /// Every updater the script made, in creation order.
    pub updaters: Vec<UpdaterRecord>,
    /// Every replica-exchange ladder the script made, in creation order
    /// (absent from the file when there are none, so runs without one
    /// write what they wrote before ladders existed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ladders: Vec<LadderRecord>,
    /// The ladder whose exchange round the checkpoint was taken at, when it
    /// was taken in one (then `writer` only names an updater that exists).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub writer_ladder: Option<usize>,
}

/// One replica-exchange ladder of a run: how it was made, how many exchange
/// rounds it had done, and its complete state (every walker's membrane and
/// updater, the swap stream, counters, histories and samples) if the script
/// still held it. Origin and state are the script layer's JSON, opaque here.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LadderRecord {
    /// How it was made (rungs, parameters, exchange interval).
    pub origin: serde_json::Value,
    /// Exchange rounds completed at the checkpoint.
    pub rounds: u64,
    /// Its state, unless the script had already dropped it.
    pub state: Option<serde_json::Value>,
}

impl RunCheckpoint {
    /// The sweep count of the updater the checkpoint was taken at.
    pub fn sweep(&self) -> u64 {
        self.updaters.get(self.writer).map_or(0, |u| u.sweeps)
    }

    /// Write atomically.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        save_json(self, path)
    }

    /// Read and check a run checkpoint file.
    pub fn load(path: &Path) -> Result<RunCheckpoint, CheckpointError> {
        RunCheckpoint::parse(&read_text(path)?).map_err(|e| e.in_file(path))
    }

    /// Parse a run checkpoint; an updater checkpoint or an egg file is named
    /// as such, with what to do with it instead.
    pub fn parse(text: &str) -> Result<RunCheckpoint, CheckpointError> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(CheckpointError::json)?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(RUN_CHECKPOINT_FORMAT) => {}
            Some(CHECKPOINT_FORMAT) => return Err(CheckpointError::UpdaterCheckpoint),
            Some(f) => return Err(CheckpointError::NotACheckpoint(f.to_string())),
            None if v.get("0").is_some_and(|n| n.get("nn_ids").is_some()) => {
                return Err(CheckpointError::EggFile)
            }
            None => return Err(CheckpointError::NoFormat),
        }
        let version = v.get("version").and_then(|x| x.as_u64());
        if version != Some(RUN_CHECKPOINT_VERSION as u64) {
            return Err(CheckpointError::UnsupportedRunVersion(
                v.get("version")
                    .map_or("(none)".to_string(), |x| x.to_string()),
            ));
        }
        let c: RunCheckpoint = serde_json::from_value(v).map_err(CheckpointError::Corrupt)?;
        if c.writer >= c.updaters.len() {
            return Err(CheckpointError::WriterOutOfRange {
                writer: c.writer + 1,
                count: c.updaters.len(),
            });
        }
        for (k, u) in c.updaters.iter().enumerate() {
            if let Some(st) = &u.state {
                if st.updater.sweeps != u.sweeps {
                    return Err(CheckpointError::SweepMismatch {
                        updater: k + 1,
                        sweeps: u.sweeps,
                        state_sweeps: st.updater.sweeps,
                    });
                }
            }
        }
        if let Some(l) = c.writer_ladder {
            if c.ladders.get(l).is_none_or(|r| r.state.is_none()) {
                return Err(CheckpointError::LadderWithoutState {
                    ladder: l + 1,
                    count: c.ladders.len(),
                });
            }
        } else if c.updaters[c.writer].state.is_none() {
            return Err(CheckpointError::WriterWithoutState);
        }
        Ok(c)
    }
}

/// Leaf-by-leaf differences of two JSON values, as `path: a ≠ b` lines.
pub fn json_differences(
    path: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
    out: &mut Vec<String>,
) {
    use serde_json::Value;
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            let null = Value::Null;
            for k in keys {
                json_differences(
                    &join(k),
                    x.get(k).unwrap_or(&null),
                    y.get(k).unwrap_or(&null),
                    out,
                );
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (i, (p, q)) in x.iter().zip(y).enumerate() {
                json_differences(&join(&i.to_string()), p, q, out);
            }
        }
        _ if a != b => {
            // A term or option one side lacks is serialized as null.
            let say = |v: &Value| match v {
                Value::Null => "absent".to_string(),
                v => v.to_string(),
            };
            out.push(format!(
                "{}: {} in the checkpoint, {} now",
                if path.is_empty() { "(value)" } else { path },
                say(a),
                say(b)
            ))
        }
        _ => {}
    }
}

/// Encode a checkpoint as JSON and write it atomically (both kinds of checkpoint).
fn save_json<T: serde::Serialize>(value: &T, path: &Path) -> Result<(), CheckpointError> {
    let text = serde_json::to_string(value).map_err(CheckpointError::Encode)?;
    write_atomic(path, text.as_bytes()).map_err(|source| CheckpointError::WriteCheckpoint {
        path: path.to_path_buf(),
        source,
    })
}

/// A checkpoint file's text.
fn read_text(path: &Path) -> Result<String, CheckpointError> {
    std::fs::read_to_string(path).map_err(|source| CheckpointError::ReadCheckpoint {
        path: path.to_path_buf(),
        source,
    })
}
