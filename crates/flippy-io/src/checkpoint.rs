//! Membranes to and from egg files, and checkpoints: an egg plus the
//! updater's complete state (RNG, sweep count, parameters, edge list), so a
//! resumed run continues bit for bit. Files are written atomically.

use super::atomic::write_atomic;
use super::egg::{egg_to_json, parse_egg, Egg, EggNode};
use crate::energy::Energy;
use crate::geometry::{Membrane, Totals};
use crate::mc::UpdaterState;
use crate::mesh::{Boundary, Mesh, Vec3};
use std::path::Path;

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
pub fn membrane_from_egg(egg: &Egg, periodic: Option<(f64, f64)>) -> Result<Membrane, String> {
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
        Mesh::from_rings(pos, rings, frame, boundary).map_err(|e| format!("invalid mesh: {e}"))?;
    Ok(Membrane::new(mesh))
}

/// Save a membrane as an egg file (atomically).
pub fn save_egg(m: &Membrane, path: &Path) -> Result<(), String> {
    write_atomic(path, egg_to_json(&membrane_to_egg(m)).as_bytes())
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Load an egg file into a membrane (closed or framed).
pub fn load_egg(path: &Path) -> Result<Membrane, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let egg = parse_egg(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    membrane_from_egg(&egg, None).map_err(|e| format!("{}: {e}", path.display()))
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
            totals: *m.totals(),
            energy: energy.clone(),
            updater,
            extra,
        }
    }

    /// Write atomically: a crash never leaves a half-written checkpoint.
    pub fn save(&self, path: &Path) -> Result<(), String> {
        let text =
            serde_json::to_string(self).map_err(|e| format!("cannot encode checkpoint: {e}"))?;
        write_atomic(path, text.as_bytes())
            .map_err(|e| format!("cannot write checkpoint {}: {e}", path.display()))
    }

    /// Read and check a checkpoint file.
    pub fn load(path: &Path) -> Result<Checkpoint, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read checkpoint {}: {e}", path.display()))?;
        Checkpoint::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Parse a checkpoint from text.
    pub fn parse(text: &str) -> Result<Checkpoint, String> {
        let c: Checkpoint = serde_json::from_str(text).map_err(|e| {
            if e.is_eof() {
                format!(
                    "truncated checkpoint (line {}, column {}): {e}",
                    e.line(),
                    e.column()
                )
            } else {
                format!("corrupt checkpoint: {e}")
            }
        })?;
        if c.format != CHECKPOINT_FORMAT {
            return Err(format!("not a flippy checkpoint (format `{}`)", c.format));
        }
        if c.version != CHECKPOINT_VERSION {
            return Err(format!("checkpoint version {} is not supported (this flippy reads version {CHECKPOINT_VERSION})", c.version));
        }
        Ok(c)
    }

    /// Rebuild the membrane exactly as it was captured.
    pub fn membrane(&self) -> Result<Membrane, String> {
        let egg = parse_egg(&self.egg.to_string()).map_err(|e| format!("checkpoint egg: {e}"))?;
        let periodic = match self.boundary {
            Boundary::Periodic { lx, ly } => Some((lx, ly)),
            _ => None,
        };
        let mesh = membrane_from_egg(&egg, periodic)?;
        // The surface kind of a closed or framed egg is read off its rings; a
        // checkpoint that claims another kind was edited or mixed up.
        if mesh.mesh().boundary() != self.boundary {
            return Err(format!(
                "checkpoint says the surface is {:?} but its egg describes a {:?} surface",
                self.boundary,
                mesh.mesh().boundary()
            ));
        }
        if self.c0.len() != mesh.n_nodes() {
            return Err(format!(
                "checkpoint has {} c0 values for {} nodes",
                self.c0.len(),
                mesh.n_nodes()
            ));
        }
        let mut m = Membrane::with_c0(mesh.mesh().clone(), self.c0.clone());
        m.restore_totals(self.totals);
        Ok(m)
    }
}
