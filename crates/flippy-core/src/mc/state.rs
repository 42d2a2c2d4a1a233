//! What an updater keeps about its membrane besides the energy — the
//! hard-bead cell list, the edge list of uniform-edge flips, the visit
//! layout — kept in step with edits made behind its back ([`Updater`]'s
//! `sync`), and its serializable state for checkpoints ([`UpdaterState`],
//! [`Updater::state`], [`Updater::restore`]).

use super::{barostat, layout, strict, McParams, SpeciesMoves, Stats, Updater};
use crate::geometry::Membrane;
use crate::mesh::Mesh;
use crate::spatial::CellList;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The serializable state of an updater (for checkpoints).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct UpdaterState {
    /// Parameters.
    pub params: McParams,
    /// RNG state.
    pub rng: Xoshiro256PlusPlus,
    /// Edge list used by the uniform-edge flip mode (its order matters).
    pub edges: Vec<[u32; 2]>,
    /// Statistics so far.
    pub stats: Stats,
    /// Completed sweeps.
    pub sweeps: u64,
    /// The edge list is out of date (single-edge flips leave it so) and is
    /// rebuilt in canonical order before the next uniform-edge use.
    #[serde(default)]
    pub edges_stale: bool,
    /// The visit layout (node ids along the Morton curve of the positions
    /// when the updater was built); empty in checkpoints written before it
    /// existed, then recomputed from the checkpointed positions.
    #[serde(default)]
    pub layout: Vec<u32>,
    /// Species moves per sweep (absent: none).
    #[serde(default, skip_serializing_if = "SpeciesMoves::is_none")]
    pub species_moves: SpeciesMoves,
    /// Domains of the parallel move sweep (0: serial; absent in older
    /// checkpoints and in serial ones).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub domains: usize,
}

fn is_zero(d: &usize) -> bool {
    *d == 0
}

impl Updater {
    /// Snapshot of the state for checkpoints.
    pub fn state(&self) -> UpdaterState {
        UpdaterState {
            params: self.params.clone(),
            rng: self.rng.clone(),
            // A stale list is rebuilt on restore, as the uninterrupted run
            // would rebuild it before its next use: nothing to store.
            edges: if self.edges_stale {
                Vec::new()
            } else {
                self.edges.clone()
            },
            stats: self.stats.clone(),
            sweeps: self.sweeps,
            edges_stale: self.edges_stale,
            layout: self.layout.clone(),
            species_moves: self.species_moves,
            domains: self.domains(),
        }
    }

    /// Restore a checkpointed state (the membrane must be the checkpointed one).
    pub fn restore(&mut self, m: &Membrane, s: UpdaterState) -> Result<(), String> {
        s.params.validate()?;
        if s.params.strict_self_avoidance {
            strict::check_mesh(m.mesh())?;
            self.strict.reset(m.mesh());
        }
        barostat::check_scene(m, &s.params)?;
        self.set_species_moves(s.species_moves)?;
        self.params = s.params;
        self.rng = s.rng;
        self.stats = s.stats;
        self.sweeps = s.sweeps;
        self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
        if s.edges_stale {
            // The uninterrupted run would rebuild it in canonical order before use.
            canonical_edges_into(m.mesh(), &mut self.edges);
        } else {
            let mut canon = s.edges.clone();
            canon.iter_mut().for_each(|e| e.sort_unstable());
            canon.sort_unstable();
            let mut bonds = m.mesh().edges();
            bonds.sort_unstable();
            if canon != bonds {
                return Err("checkpoint edge list does not match the mesh's bonds".into());
            }
            self.edges = s.edges;
        }
        self.edges_stale = false;
        if s.layout.is_empty() {
            self.layout = layout::morton_layout(m.mesh().positions());
        } else if layout::is_permutation(&s.layout, m.n_nodes()) {
            self.layout = s.layout;
        } else {
            return Err(format!(
                "checkpoint visit layout is not a permutation of the mesh's {} nodes",
                m.n_nodes()
            ));
        }
        self.set_domains(m, s.domains)?;
        self.synced = m.generation();
        Ok(())
    }

    /// Rebuild cell list and edge list if the membrane changed behind our back.
    pub(super) fn sync(&mut self, m: &Membrane) {
        if self.synced != m.generation() {
            if self.params.hard_core || self.params.strict_self_avoidance {
                self.cells = Some(CellList::new(m.mesh(), self.params.l_min));
            }
            if self.params.strict_self_avoidance {
                self.strict.reset(m.mesh());
            }
            self.edges_stale = true;
            // Edits that keep the node count keep the layout: any
            // permutation is a valid one, and the chain's definition stays fixed.
            if self.layout.len() != m.n_nodes() {
                self.layout = layout::morton_layout(m.mesh().positions());
            }
            self.synced = m.generation();
        }
    }

    /// The edge list for uniform-edge proposals, rebuilt in canonical order if
    /// stale (only this mode reads it, so other updates never pay for it).
    pub(super) fn fresh_edges(&mut self, m: &Membrane) {
        if self.edges_stale {
            canonical_edges_into(m.mesh(), &mut self.edges);
            self.edges_stale = false;
        }
    }
}

/// [`Mesh::edges`] written into an existing list: the same canonical order,
/// without allocating a new list every flip sweep.
fn canonical_edges_into(mesh: &Mesh, edges: &mut Vec<[u32; 2]>) {
    // Branch-free: write every bond, keep it only from its lower end (a
    // filter's branch is a coin flip per bond, mispredicted half the time).
    edges.clear();
    edges.reserve(2 * mesh.n_edges());
    let spare = edges.spare_capacity_mut();
    let mut len = 0;
    for i in 0..mesh.n_nodes() {
        let me = i as u32;
        for &j in mesh.ring(i) {
            spare[len].write([me, j]);
            len += (me < j) as usize;
        }
    }
    // SAFETY: `len` ≤ the capacity (every write indexed `spare[len]`, a
    // bounds-checked index that panics rather than overrun), and the first
    // `len` slots are initialised: `len` grows only just after slot `len`
    // was written. `[u32; 2]` has no drop, so overwritten slots leak nothing.
    unsafe { edges.set_len(len) };
    debug_assert!(*edges == mesh.edges());
}
