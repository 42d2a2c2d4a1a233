//! The membrane's global sums ([`Totals`]) and everything computed from
//! scratch: recomputing every node's corners and geometry, re-summing the
//! totals in node order, bringing stale caches up to date after
//! area/volume-only updates, and the from-scratch checks of the caches.

use super::super::node::{
    fold_crosses, for_each_corner, node_geometry, slot_count, CornerSum, NodeCache,
};
use super::Membrane;
use crate::mesh::Vec3;

/// Global sums of node quantities.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Totals {
    /// Total area Σ A_i.
    pub area: f64,
    /// Enclosed volume Σ V_i (closed meshes).
    pub volume: f64,
    /// Unit bending energy Σ ½ A_i |K_i|² (8π for any sphere in the continuum).
    pub unit_bending: f64,
    /// Helfrich sum Σ ½ A_i |K_i − c0_i n̂_i|² (equals `unit_bending` when c0 = 0).
    pub helfrich: f64,
}

impl Totals {
    #[inline(always)]
    fn add_node(&mut self, g: &NodeCache, sign: f64) {
        self.area += sign * g.area;
        self.volume += sign * g.volume;
        self.unit_bending += sign * g.unit_bending;
        self.helfrich += sign * g.helf;
    }

    /// Add the change of one node from `old` to `new` (always in this order,
    /// so every path rounds the same way).
    #[inline(always)]
    pub(super) fn add_change(&mut self, old: &NodeCache, new: &NodeCache) {
        self.add_node(old, -1.0);
        self.add_node(new, 1.0);
    }

    #[inline(always)]
    pub(super) fn accumulate(&mut self, d: &Totals) {
        self.area += d.area;
        self.volume += d.volume;
        self.unit_bending += d.unit_bending;
        self.helfrich += d.helfrich;
    }
}

impl Membrane {
    /// Recompute every node's geometry and re-sum the totals from scratch.
    pub fn recompute_all(&mut self) {
        self.recompute_nodes();
        self.resum();
        self.generation += 1;
    }

    /// Recompute every node's corners, geometry and Helfrich term.
    pub(super) fn recompute_nodes(&mut self) {
        self.stale = false;
        let mesh = &self.mesh;
        // Only Helfrich terms with c0 ≠ 0 read normals during updates.
        let keep_crosses = self.c0.iter().any(|&c| c != 0.0);
        self.corners.lay_out(
            (0..mesh.n_nodes()).map(|i| slot_count(mesh, i)),
            keep_crosses,
        );
        for i in 0..self.n_nodes() {
            let mut s = CornerSum::default();
            let (mut k, corners) = (0, &mut self.corners);
            for_each_corner(&self.mesh, i, None, |c, x| {
                s.add(&c);
                corners.set(i, k, c, x);
                k += 1;
            });
            let g = &mut self.cache[i].0;
            *g = s.finish(self.mesh.ring_closed(i), self.c0[i]);
            if g.c0 != 0.0 {
                g.set_spontaneous(fold_crosses(self.corners.crosses(i)));
            }
        }
    }

    /// Bring node caches and bending sums up to date after area/volume-only
    /// updates, keeping the area and volume sums as they are (so reading a
    /// stale membrane never changes what later updates do). No-op if fresh.
    pub fn refresh(&mut self) {
        if !self.stale {
            return;
        }
        self.recompute_nodes();
        let t = self.node_sums();
        self.totals.unit_bending = t.unit_bending;
        self.totals.helfrich = t.helfrich;
    }

    /// Whether area/volume-only updates left node caches out of date.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Re-sum the totals from the node caches (removes round-off drift of the
    /// incremental sums; deterministic: always the same order).
    pub fn resum(&mut self) {
        self.refresh();
        self.totals = self.node_sums();
    }

    /// The sums of the node caches, always in node order.
    fn node_sums(&self) -> Totals {
        let mut t = Totals::default();
        for g in &self.cache {
            t.add_node(&g.0, 1.0);
        }
        t
    }

    /// Totals computed from scratch, without touching the caches (for tests
    /// and drift checks).
    pub fn totals_from_scratch(&self) -> Totals {
        let mut t = Totals::default();
        for i in 0..self.n_nodes() {
            let g = node_geometry(&self.mesh, i, None);
            let c = NodeCache {
                area: g.area,
                volume: g.volume,
                unit_bending: g.unit_bending,
                helf: g.helfrich(self.c0[i]),
                c0: self.c0[i],
                curvature: g.curvature,
            };
            t.add_node(&c, 1.0);
        }
        t
    }

    /// Whether every cached corner, node geometry and Helfrich term is
    /// bit-identical to a recompute from scratch (for tests).
    pub fn caches_match_scratch(&self) -> bool {
        (0..self.n_nodes()).all(|i| {
            let (mut fresh, mut fresh_x) = (Vec::new(), Vec::new());
            for_each_corner(&self.mesh, i, None, |c, x| {
                fresh.push(c);
                fresh_x.push(x);
            });
            let g = node_geometry(&self.mesh, i, None);
            let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
            let same_v = |a: &Vec3, b: &Vec3| (0..3).all(|k| same(a[k], b[k]));
            let cached = self.corners.node(i);
            let corners_same = fresh.len() == cached.len()
                && fresh.iter().zip(cached).all(|(a, b)| {
                    a.0.iter()
                        .flatten()
                        .zip(b.0.iter().flatten())
                        .all(|(&x, &y)| same(x, y))
                })
                && (!self.corners.has_crosses()
                    || fresh_x
                        .iter()
                        .flatten()
                        .zip(self.corners.crosses(i).iter().flatten())
                        .all(|(&x, &y)| same(x, y)));
            let c = &self.cache[i].0;
            let n = self.node(i);
            corners_same
                && same(g.area, c.area)
                && same(g.volume, c.volume)
                && same(g.unit_bending, c.unit_bending)
                && same_v(&g.curvature, &c.curvature)
                && same_v(&g.normal, &n.normal)
                && same(g.helfrich(self.c0[i]), c.helf)
                && same(self.c0[i], c.c0)
        })
    }
}
