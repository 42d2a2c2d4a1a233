//! The local update of a node move: [`MovePreview`] (what a move would
//! change, computed without changing anything — the moved node's triangles
//! evaluated once, four or two at a time where the CPU allows, and each
//! neighbour's corners re-folded) and its commit.

#[cfg(target_arch = "x86_64")]
use super::super::node::triangle_quad_at;
use super::super::node::{
    fold_crosses, is_periodic, slot_count, triangle_at, triangle_pair_at, Corner, CornerSum, Cross,
    NodeCache,
};
use super::super::slab::CornerSlab;
use super::{prefetch, CacheLine, Membrane, Totals};
use crate::mesh::{Ring, Vec3};

/// The per-node arrays a move reads for each neighbour, all cut to the
/// node count: one bounds check then covers every array (the compiler cannot
/// know that separate `Vec`s have equal lengths).
struct NodeSlices<'a> {
    rings: &'a [Ring],
    frame: &'a [bool],
    corners: &'a CornerSlab,
    cache: &'a [CacheLine],
}

impl<'a> NodeSlices<'a> {
    #[inline(always)]
    fn of(m: &'a Membrane) -> NodeSlices<'a> {
        let n = m.mesh.rings.len();
        NodeSlices {
            rings: &m.mesh.rings[..n],
            frame: &m.mesh.frame[..n],
            corners: &m.corners,
            cache: &m.cache[..n],
        }
    }
}

/// Marks a missing slot (an open fan has no slot past its ends).
const NO_SLOT: u32 = u32::MAX;

/// New state of one neighbour of a moved node: its two slots that contain
/// the moved node (their new corners are in [`MovePreview`]'s `before` and
/// `after`), and its re-folded geometry.
#[derive(Debug, Clone, Copy, Default)]
struct NeighbourUpdate {
    node: u32,
    slots: [u32; 2],
    geom: NodeCache,
}

/// A node move computed but not applied ([`Membrane::preview_move`]); what
/// [`Membrane::commit_move`] writes. Reused between attempts, so the hot loop
/// does not allocate.
#[derive(Debug, Clone, Default)]
pub struct MovePreview {
    /// Change of the global sums the move would cause.
    pub delta: Totals,
    node: usize,
    pos: Vec3,
    /// Per slot `k` of the moved node, the new corners of triangle
    /// `(node, ring[k], ring[k + 1])`: the node's own, `ring[k]`'s (its slot
    /// before the node) and `ring[k + 1]`'s (its slot after the node). One
    /// index per triangle, so that two triangles fill two consecutive entries.
    own: Vec<Corner>,
    before: Vec<Corner>,
    after: Vec<Corner>,
    /// Per slot `k`, the new cross of triangle k (shared by its three corners).
    cross: Vec<Cross>,
    n_own: usize,
    own_geom: NodeCache,
    ring: Vec<NeighbourUpdate>,
    n_ring: usize,
}

/// The two new corners of the neighbour at ring index `q` of a moved node of
/// valence `v` (from [`MovePreview`]'s `before` and `after`): its slot before
/// the moved node (triangle q) and after it (triangle q − 1). Stale for a
/// slot an open fan lacks.
#[inline(always)]
fn neighbour_corners<'a>(
    before: &'a [Corner],
    after: &'a [Corner],
    q: usize,
    v: usize,
) -> [&'a Corner; 2] {
    let prev = if q == 0 { v - 1 } else { q - 1 };
    [&before[q], &after[prev]]
}

impl MovePreview {
    /// The moved node.
    pub fn node(&self) -> usize {
        self.node
    }

    /// Target position (wrapped into the box for periodic meshes).
    pub fn position(&self) -> Vec3 {
        self.pos
    }

    /// Ids of the nodes whose geometry the move changes (the node, then its ring).
    pub fn touched(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(self.node).chain(self.ring[..self.n_ring].iter().map(|u| u.node as usize))
    }

    /// New areas of the touched nodes, in the order of [`MovePreview::touched`].
    pub fn areas(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        std::iter::once((self.node, self.own_geom.area)).chain(
            self.ring[..self.n_ring]
                .iter()
                .map(|u| (u.node as usize, u.geom.area)),
        )
    }

    /// New Helfrich terms ½A|K − c0 n̂|² of the touched nodes, in the order
    /// of [`MovePreview::touched`] (what per-species κ weighs).
    pub fn helfrichs(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        std::iter::once((self.node, self.own_geom.helf)).chain(
            self.ring[..self.n_ring]
                .iter()
                .map(|u| (u.node as usize, u.geom.helf)),
        )
    }
}

impl Membrane {
    /// Start loading what previewing a move of node `i` reads about its
    /// neighbours (rings, caches, corner spans): their misses then overlap
    /// instead of waiting one neighbour at a time. (Prefetching the corners
    /// themselves as well was slower: too many loads in flight.)
    #[inline(always)]
    fn prefetch_move(&self, i: usize) {
        for &j in self.mesh.rings[i].iter() {
            let j = j as usize;
            prefetch(&self.mesh.rings[j]);
            prefetch(&self.cache[j]);
            self.corners.prefetch_span(j);
        }
    }

    /// Compute what moving node `i` to `p` would change, without changing
    /// anything: the change of the global sums (`pv.delta`) and everything
    /// [`Membrane::commit_move`] needs. Used by the native hot path.
    pub fn preview_move(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.assert_fresh();
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above).
            unsafe { self.preview_move_avx(i, p, pv) };
            return;
        }
        self.preview_move_plain(i, p, pv);
    }

    /// [`Membrane::preview_move`] compiled for AVX: the same operations in
    /// three-operand encoding, so fewer register copies and the same bits
    /// (AVX alone enables no fused multiply-add).
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn preview_move_avx(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.preview_move_lanes::<true>(i, p, pv);
    }

    #[inline(always)]
    fn preview_move_plain(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.preview_move_lanes::<false>(i, p, pv);
    }

    /// `QUAD`: evaluate triangles four at a time in `F4` lanes (only
    /// from [`Membrane::preview_move_avx`]).
    #[inline(always)]
    fn preview_move_lanes<const QUAD: bool>(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        if is_periodic(&self.mesh) {
            self.preview_move_in::<true, QUAD>(i, p, pv);
        } else {
            self.preview_move_in::<false, QUAD>(i, p, pv);
        }
    }

    #[inline(always)]
    fn preview_move_in<const P: bool, const QUAD: bool>(
        &self,
        i: usize,
        p: &Vec3,
        pv: &mut MovePreview,
    ) {
        let mesh = &self.mesh;
        // Compute with the position that will be stored, so the caches match
        // a recompute bit for bit also when the move crosses a periodic wall.
        let x = mesh.wrap(*p);
        pv.node = i;
        pv.pos = x;
        pv.delta = Totals::default();
        let ring = &mesh.rings[i];
        let v = ring.len();
        // Filled in place (no push of a large struct); entries past the
        // valence are stale and ignored.
        if pv.ring.len() < v {
            pv.ring.resize(v, NeighbourUpdate::default());
            for cs in [&mut pv.own, &mut pv.before, &mut pv.after] {
                cs.resize(v, Corner::default());
            }
            pv.cross.resize(v, Cross::default());
        }
        pv.n_ring = v;
        self.prefetch_move(i);
        // Each of i's triangles once: i's corner, and the corners of its other
        // two nodes, which are the slots of those neighbours next to i.
        let count = slot_count(mesh, i);
        pv.n_own = count;
        let crosses = self.corners.has_crosses();
        let tri = |k: usize| {
            let k1 = if k + 1 == v { 0 } else { k + 1 };
            let (a, b) = (ring[k], ring[k1]);
            (
                [i as u32, a, b],
                [&x, &mesh.pos[a as usize], &mesh.pos[b as usize]],
            )
        };
        // On AVX four triangles at a time, then two at a time (one per
        // lane), then the odd one: the same bits whichever way (see `lanes`).
        let quads = if QUAD { count / 4 } else { 0 };
        #[cfg(target_arch = "x86_64")]
        {
            let (own4, before4, after4, cross4) = (
                pv.own[..4 * quads].chunks_exact_mut(4),
                pv.before[..4 * quads].chunks_exact_mut(4),
                pv.after[..4 * quads].chunks_exact_mut(4),
                pv.cross[..4 * quads].chunks_exact_mut(4),
            );
            for (q, (((o, b), a), xc)) in own4.zip(before4).zip(after4).zip(cross4).enumerate() {
                // Only the last entry can wrap (four slots fit in the ring).
                let fan = std::array::from_fn(|t| {
                    let k = 4 * q + t;
                    ring[if k == v { 0 } else { k }]
                });
                let o: &mut [Corner; 4] = o.try_into().expect("chunks of four");
                let b: &mut [Corner; 4] = b.try_into().expect("chunks of four");
                let a: &mut [Corner; 4] = a.try_into().expect("chunks of four");
                let xc: &mut [Cross; 4] = xc.try_into().expect("chunks of four");
                // SAFETY: QUAD is true only in the instantiation that
                // `preview_move_avx` calls (these helpers are private and no
                // other caller passes true), and that is called only after
                // `is_x86_feature_detected!("avx")`: the CPU has AVX.
                // Crosses are read only where they are kept (some c0 ≠ 0).
                unsafe {
                    triangle_quad_at::<P>(
                        mesh,
                        i as u32,
                        &x,
                        fan,
                        o,
                        b,
                        a,
                        if crosses { Some(xc) } else { None },
                    )
                };
            }
        }
        let k0 = 4 * quads;
        let pairs = (count - k0) / 2;
        let end = k0 + 2 * pairs;
        let (own2, before2, after2, cross2) = (
            pv.own[k0..end].chunks_exact_mut(2),
            pv.before[k0..end].chunks_exact_mut(2),
            pv.after[k0..end].chunks_exact_mut(2),
            pv.cross[k0..end].chunks_exact_mut(2),
        );
        for (p, (((o, b), a), x)) in own2.zip(before2).zip(after2).zip(cross2).enumerate() {
            let ((ids0, pos0), (ids1, pos1)) = (tri(k0 + 2 * p), tri(k0 + 2 * p + 1));
            let ([o0, o1], [b0, b1], [a0, a1]) = (o, b, a) else {
                unreachable!("chunks of two")
            };
            let xs = triangle_pair_at::<P>(
                mesh,
                [ids0, ids1],
                [pos0, pos1],
                [[o0, b0, a0], [o1, b1, a1]],
            );
            if crosses {
                x.copy_from_slice(&xs);
            }
        }
        if end < count {
            let k = count - 1;
            let (ids, pos) = tri(k);
            let x = triangle_at::<P>(
                mesh,
                ids,
                pos,
                [&mut pv.own[k], &mut pv.before[k], &mut pv.after[k]],
            );
            if crosses {
                pv.cross[k] = x;
            }
        }
        let mut s = CornerSum::default();
        s.add_all(&pv.own[..count]);
        pv.own_geom = s.finish(mesh.ring_closed(i), self.cache[i].0.c0);
        if pv.own_geom.c0 != 0.0 {
            pv.own_geom
                .set_spontaneous(fold_crosses(&pv.cross[..count]));
        }
        pv.delta.add_change(&self.cache[i].0, &pv.own_geom);
        let nodes = NodeSlices::of(self);
        let (before, after) = (&pv.before[..v], &pv.after[..v]);
        let cross = &pv.cross[..v];
        for (q, (&j, u)) in ring.iter().zip(pv.ring.iter_mut()).enumerate() {
            let j = j as usize;
            let new = neighbour_corners(before, after, q, v);
            Self::neighbour_after_move(&nodes, j, i, new, cross, q, u);
            pv.delta.add_change(&nodes.cache[j].0, &u.geom);
        }
    }

    /// Neighbour `j` (at index `q` of i's ring) and its new geometry when
    /// its neighbour `i` moves, from its two new corners `new` (before and
    /// after i) and the moved node's new triangle crosses `cross`.
    #[inline(always)]
    fn neighbour_after_move(
        nodes: &NodeSlices,
        j: usize,
        i: usize,
        new: [&Corner; 2],
        cross: &[Cross],
        q_in_i: usize,
        u: &mut NeighbourUpdate,
    ) {
        let rj = &nodes.rings[j];
        let vj = rj.len();
        let closed = !nodes.frame[j];
        let q = rj
            .iter()
            .position(|&n| n as usize == i)
            .expect("rings are symmetric");
        let old = nodes.corners.node(j);
        u.node = j as u32;
        // Slot before i: (rj[q − 1], i); slot after i: (i, rj[q + 1]). An open
        // fan has no slot before its first or after its last neighbour.
        let s0 = if closed || q > 0 {
            if q == 0 {
                vj - 1
            } else {
                q - 1
            }
        } else {
            NO_SLOT as usize
        };
        let s1 = if q < old.len() { q } else { NO_SLOT as usize };
        u.slots = [s0 as u32, s1 as u32];
        // One pass in ring order, picking the new corner at the two slots
        // (a select, not a split loop whose trip counts vary with q).
        let mut sum = CornerSum::default();
        for (k, c) in old.iter().enumerate() {
            let c = if k == s0 {
                new[0]
            } else if k == s1 {
                new[1]
            } else {
                c
            };
            sum.add(c);
        }
        u.geom = sum.finish(closed, nodes.cache[j].0.c0);
        if u.geom.c0 != 0.0 {
            // The same substitution for the crosses, whose new values are
            // those of triangles q and q − 1 of i's ring.
            let v = cross.len();
            let new = [
                &cross[q_in_i],
                &cross[if q_in_i == 0 { v - 1 } else { q_in_i - 1 }],
            ];
            let old = nodes.corners.crosses(j);
            u.geom
                .set_spontaneous(fold_crosses(old.iter().enumerate().map(|(k, x)| {
                    if k == s0 {
                        new[0]
                    } else if k == s1 {
                        new[1]
                    } else {
                        x
                    }
                })));
        }
    }

    /// Commit a previewed move (the membrane must not have changed since the preview).
    pub fn commit_move(&mut self, pv: &MovePreview) {
        let i = pv.node;
        self.mesh.pos[i] = pv.pos;
        let crosses = self.corners.has_crosses();
        self.corners
            .node_mut(i)
            .copy_from_slice(&pv.own[..pv.n_own]);
        if crosses {
            self.corners
                .crosses_mut(i)
                .copy_from_slice(&pv.cross[..pv.n_own]);
        }
        self.cache[i].0 = pv.own_geom;
        let v = pv.n_ring;
        for (q, u) in pv.ring[..v].iter().enumerate() {
            let n = u.node as usize;
            let cs = self.corners.node_mut(n);
            let new = neighbour_corners(&pv.before, &pv.after, q, v);
            for (&s, c) in u.slots.iter().zip(new) {
                if s != NO_SLOT {
                    cs[s as usize] = *c;
                }
            }
            if crosses {
                // Slot before i: triangle q of i's ring; after i: triangle q − 1.
                let xs = self.corners.crosses_mut(n);
                let new_x = [&pv.cross[q], &pv.cross[if q == 0 { v - 1 } else { q - 1 }]];
                for (&s, x) in u.slots.iter().zip(new_x) {
                    if s != NO_SLOT {
                        xs[s as usize] = *x;
                    }
                }
            }
            self.cache[n].0 = u.geom;
        }
        self.totals.accumulate(&pv.delta);
        self.generation += 1;
    }
}
