//! The membrane: a mesh plus its per-node geometry, per-node spontaneous
//! curvature and the global sums, kept consistent through every move and flip
//! by local updates (only the nodes whose 1-ring changed), with exact undo.
//!
//! Each node caches its ring slots' [`Corner`](super::node::Corner)s (each
//! triangle's contribution to that node). A move re-evaluates only the moved node's triangles (each
//! once, for its three nodes: all of the moved node's corners and two of
//! each neighbour's) and re-folds each touched node's corners in ring order;
//! a flip evaluates its two new triangles. Since a recompute from scratch
//! evaluates the same triangles the same way and folds corners in the same
//! order, the caches stay bit-identical to
//! [`node_geometry`](super::node_geometry) at every moment.
//!
//! This file owns the [`Membrane`] (its fields, accessors and edits); the
//! updates are in submodules by concept: `sums` ([`Totals`], recomputes and
//! re-sums), `move_update` ([`MovePreview`]), `flip_update`
//! ([`FlipPreview`]), `undo` ([`MoveUndo`]), and `super::light` (the
//! area/volume-only updates).

mod flip_update;
mod move_update;
mod sums;
mod undo;

pub use flip_update::FlipPreview;
pub use move_update::MovePreview;
pub use sums::Totals;
pub use undo::MoveUndo;

use super::node::{fold_crosses, node_normal, NodeCache, NodeGeom};
use super::slab::CornerSlab;
use crate::mesh::{FlipTopology, Mesh, Vec3};

/// A node's [`NodeCache`] on a cache line of its own (the cache itself is
/// 8-aligned, so that copies of it in previews stay compact).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct CacheLine(NodeCache);

/// Ask the CPU to start loading the cache line of `x` (no effect on results).
#[inline(always)]
pub(super) fn prefetch<T>(x: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint and never faults, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// A triangulated membrane with its geometry kept current.
#[derive(Debug, Clone)]
pub struct Membrane {
    pub(super) mesh: Mesh,
    /// Per node, what updates read and write (c0 included, a copy of `c0`).
    cache: Vec<CacheLine>,
    c0: Vec<f64>,
    /// Per node, its lipid species (empty: no species; see [`super::species`]).
    pub(super) species: Vec<u8>,
    /// Per node, the corners of its ring slots in ring order.
    corners: CornerSlab,
    pub(super) totals: Totals,
    pub(super) generation: u64,
    /// Positions or rings changed by area/volume-only updates
    /// ([`super::light`]): node caches and bending sums are out of date
    /// until [`Membrane::refresh`].
    pub(super) stale: bool,
}

impl Membrane {
    /// Wrap a mesh and compute all geometry.
    pub fn new(mesh: Mesh) -> Membrane {
        let n = mesh.n_nodes();
        let mut m = Membrane {
            mesh,
            cache: vec![CacheLine::default(); n],
            c0: vec![0.0; n],
            species: Vec::new(),
            corners: CornerSlab::default(),
            totals: Totals::default(),
            generation: 0,
            stale: false,
        };
        m.recompute_all();
        m
    }

    /// The mesh (connectivity and positions).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.mesh.n_nodes()
    }

    /// Geometry of node `i` (its normal folded from the slot crosses, with
    /// the bits a recompute gives). Panics if area/volume-only updates left
    /// the caches out of date: call [`Membrane::refresh`] first.
    pub fn node(&self, i: usize) -> NodeGeom {
        self.assert_fresh();
        self.cache[i].0.geometry(self.normal_of(i))
    }

    /// All node geometry, in node order (see [`Membrane::node`] on staleness).
    pub fn nodes(&self) -> Vec<NodeGeom> {
        (0..self.n_nodes()).map(|i| self.node(i)).collect()
    }

    /// Mixed-Voronoi area of node `i` (what [`Membrane::node`] gives, without
    /// folding the normal; see there on staleness).
    #[inline]
    pub fn node_area(&self, i: usize) -> f64 {
        self.assert_fresh();
        self.cache[i].0.area
    }

    /// Node `i`'s area-weighted normal: from the cached slot crosses if
    /// they are kept (some c0 ≠ 0), else recomputed (the same bits).
    #[inline]
    fn normal_of(&self, i: usize) -> Vec3 {
        if self.corners.has_crosses() {
            fold_crosses(self.corners.crosses(i))
        } else {
            node_normal(&self.mesh, i)
        }
    }

    #[inline]
    fn assert_fresh(&self) {
        assert!(
            !self.stale,
            "node geometry is out of date after area/volume-only updates: call Membrane::refresh()"
        );
    }

    /// Spontaneous curvature of node `i`.
    pub fn c0(&self, i: usize) -> f64 {
        self.c0[i]
    }

    /// All spontaneous curvatures.
    pub fn c0_all(&self) -> &[f64] {
        &self.c0
    }

    /// Helfrich energy density sum term of node `i` (per unit κ).
    pub fn node_helfrich(&self, i: usize) -> f64 {
        self.assert_fresh();
        self.cache[i].0.helf
    }

    /// Global sums, kept current incrementally. After area/volume-only
    /// updates the bending sums are NaN until [`Membrane::refresh`].
    pub fn totals(&self) -> &Totals {
        &self.totals
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        self.totals.area
    }

    /// Enclosed volume.
    pub fn volume(&self) -> f64 {
        self.totals.volume
    }

    /// Unit bending energy Σ ½ A |K|².
    pub fn unit_bending_energy(&self) -> f64 {
        self.totals.unit_bending
    }

    /// Reduced volume v = 6√π V / A^{3/2} (1 for a sphere).
    pub fn reduced_volume(&self) -> f64 {
        6.0 * std::f64::consts::PI.sqrt() * self.totals.volume / self.totals.area.powf(1.5)
    }

    /// A counter that changes whenever the membrane changes; updaters use it
    /// to notice edits made behind their back (and rebuild their cell lists).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Set the spontaneous curvature of node `i` (updates energies and sums).
    pub fn set_c0(&mut self, i: usize, c0: f64) {
        self.refresh();
        let old = self.cache[i].0.helf;
        self.c0[i] = c0;
        if c0 != 0.0 && !self.corners.has_crosses() {
            // From now on updates read normals: keep the slot crosses.
            self.recompute_nodes();
        }
        let h = self.node(i).helfrich(c0);
        let g = &mut self.cache[i].0;
        self.totals.helfrich += h - old;
        g.helf = h;
        g.c0 = c0;
        self.generation += 1;
    }

    /// Move node `i` to `p` outside any updater (recomputes its 1-ring).
    pub fn set_position(&mut self, i: usize, p: Vec3) {
        let mut undo = MoveUndo::default();
        self.apply_move(i, p, &mut undo);
    }

    /// Replace all positions (same connectivity) and recompute everything.
    pub fn set_positions(&mut self, pos: Vec<Vec3>) {
        assert_eq!(pos.len(), self.n_nodes());
        for (i, p) in pos.into_iter().enumerate() {
            self.mesh.set_position(i, p);
        }
        self.recompute_all();
    }

    /// Scale all positions component-wise and recompute.
    pub fn scale(&mut self, s: Vec3) {
        self.mesh.scale(s);
        self.recompute_all();
    }

    /// Start loading node `i`'s ring and position (for the next node of a
    /// sweep: its loads then overlap the current node's update). A hint
    /// only: nothing changes.
    #[inline(always)]
    pub fn prefetch_node(&self, i: usize) {
        prefetch(&self.mesh.rings[i]);
        prefetch(&self.mesh.pos[i]);
    }

    /// Start loading what previewing flip `t` reads about its four nodes
    /// (a hint only).
    #[inline(always)]
    pub fn prefetch_flip(&self, t: &FlipTopology) {
        for n in [t.k, t.l] {
            prefetch(&self.mesh.rings[n]);
        }
        for n in [t.i, t.j, t.k, t.l] {
            prefetch(&self.cache[n]);
            self.corners.prefetch_span(n);
        }
    }

    /// Mutable access to the mesh for whole-mesh edits; geometry is recomputed.
    pub fn edit_mesh<R>(&mut self, f: impl FnOnce(&mut Mesh) -> R) -> R {
        // Rings may have changed while stale: recompute_all rebuilds all caches.
        let r = f(&mut self.mesh);
        // The edit may have added or removed nodes.
        let n = self.mesh.n_nodes();
        self.cache.resize(n, CacheLine::default());
        self.c0.resize(n, 0.0);
        if !self.species.is_empty() {
            self.species.resize(n, 0);
        }
        self.recompute_all();
        r
    }

    /// Build a membrane from a mesh and per-node spontaneous curvature.
    pub fn with_c0(mesh: Mesh, c0: Vec<f64>) -> Membrane {
        let mut m = Membrane::new(mesh);
        assert_eq!(c0.len(), m.n_nodes());
        m.c0 = c0;
        m.recompute_all();
        m
    }

    /// Restore the totals exactly (checkpoint resume: the running sums carry
    /// round-off that a re-sum would not reproduce bit for bit).
    pub fn restore_totals(&mut self, t: Totals) {
        self.totals = t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::node_geometry;
    use crate::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Random moves and flips, each committed or applied and reverted, keep
    /// every cache bit-identical to a recompute from scratch. With
    /// `spontaneous`, every fourth node has c0 ≠ 0 from the start (slot
    /// crosses kept); else c0 = 0 (normals recomputed on demand) until one
    /// node gets c0 ≠ 0 halfway.
    fn caches_stay_bit_identical(mesh: Mesh, step_size: f64, spontaneous: bool) {
        let c0 = (0..mesh.n_nodes())
            .map(|i| if spontaneous && i % 4 == 0 { 0.2 } else { 0.0 })
            .collect();
        let mut m = Membrane::with_c0(mesh, c0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let (mut pv, mut fp, mut undo) = (
            MovePreview::default(),
            FlipPreview::default(),
            MoveUndo::default(),
        );
        let n = m.n_nodes();
        let mut flips = 0;
        for step in 0..3000 {
            if step == 1500 && !spontaneous {
                // (Re-summed first: the running sums of this test's wild
                // moves may have gone through degenerate triangles.)
                m.resum();
                m.set_c0(n / 2, 0.3);
                let (kept, fresh) = (m.totals().helfrich, m.totals_from_scratch().helfrich);
                assert!((kept - fresh).abs() <= 1e-9 * fresh.abs().max(1.0));
            }
            let i = rng.gen_range(0..n);
            if m.mesh().is_frame(i) {
                continue;
            }
            if step % 2 == 0 {
                let s = step_size;
                let p = m.mesh().position(i)
                    + Vec3::new(
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                    );
                m.preview_move(i, &p, &mut pv);
                let x = m.mesh().wrap(p);
                assert_eq!(
                    pv.areas().next().unwrap().1.to_bits(),
                    node_geometry(m.mesh(), i, Some((i, &x))).area.to_bits()
                );
                if step % 3 == 0 {
                    m.apply_move(i, p, &mut undo);
                    m.revert(&undo);
                } else {
                    m.commit_move(&pv);
                }
            } else {
                let ring = m.mesh().ring(i);
                let j = ring[rng.gen_range(0..ring.len())] as usize;
                let Some(t) = m.mesh().flip_topology(i, j) else {
                    continue;
                };
                if m.mesh().bonded(t.k, t.l) || m.mesh().valence(i) <= 4 || m.mesh().valence(j) <= 4
                {
                    continue;
                }
                if step % 3 == 0 {
                    m.apply_flip(t, &mut undo);
                    m.revert(&undo);
                } else {
                    m.preview_flip(t, &mut fp);
                    m.commit_flip(&fp);
                }
                flips += 1;
            }
            assert!(m.caches_match_scratch(), "step {step}");
        }
        assert!(flips > 100);
    }

    #[test]
    fn caches_stay_bit_identical_on_a_vesicle() {
        let r = icosphere_radius_for_bond(3, 1.0);
        let mut mesh = icosphere(3, r).unwrap();
        mesh.scale(Vec3::new(1.0, 1.0, 0.8));
        for spontaneous in [true, false] {
            caches_stay_bit_identical(mesh.clone(), 0.2, spontaneous);
        }
    }

    #[test]
    fn caches_stay_bit_identical_on_a_framed_patch() {
        for spontaneous in [true, false] {
            caches_stay_bit_identical(planar_patch(12, 12, 1.0).unwrap(), 0.2, spontaneous);
        }
    }

    #[test]
    fn caches_stay_bit_identical_in_a_periodic_box() {
        // Large steps, so that moves cross the periodic walls.
        for spontaneous in [true, false] {
            caches_stay_bit_identical(periodic_patch(8, 8, 1.0).unwrap(), 0.6, spontaneous);
        }
    }

    #[test]
    fn moving_a_rim_node_keeps_the_caches() {
        // The updater never moves a frame (rim) node, but `set_position`
        // (a script's `mesh.set_position`) may. Then the moved node can be
        // the first or the last neighbour of a rim neighbour's open fan,
        // which has no slot before or after it: the only moves that reach
        // that branch of `neighbour_after_move`.
        for spontaneous in [false, true] {
            let mesh = planar_patch(6, 6, 1.0).unwrap();
            let c0 = (0..mesh.n_nodes())
                .map(|i| if spontaneous && i % 2 == 0 { 0.3 } else { 0.0 })
                .collect();
            let mut m = Membrane::with_c0(mesh, c0);
            let mut rim = 0;
            for i in 0..m.n_nodes() {
                if m.mesh().ring_closed(i) {
                    continue;
                }
                rim += 1;
                let p = m.mesh().position(i) + Vec3::new(0.05, -0.04, 0.2);
                m.set_position(i, p);
                assert!(m.caches_match_scratch(), "rim node {i}");
            }
            assert_eq!(rim, 20);
        }
    }
}
