//! The local update of a bond flip: [`FlipPreview`] (what a flip would
//! change — its two new triangles evaluated once, and the four nodes' rings
//! edited in their corner sums — computed without changing anything) and
//! its commit.

use super::super::node::{
    fold_crosses, is_periodic, triangle_pair_at, Corner, CornerSum, Cross, NodeCache,
};
use super::{Membrane, Totals};
use crate::mesh::{FlipRecord, FlipTopology};

/// How a flip edits one node's ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum RingEdit {
    /// The ring loses the neighbour at this index; its two slots merge into one.
    #[default]
    Remove,
    /// The ring gains a neighbour at this index; one slot splits into two.
    Insert,
}

/// New state of one of the four nodes of a flip.
#[derive(Debug, Clone, Copy, Default)]
struct FlipNode {
    node: usize,
    edit: RingEdit,
    at: usize,
    /// Remove: `[merged slot, unused]`; Insert: `[slot at - 1, slot at]`.
    corners: [Corner; 2],
    /// The crosses of the same slots.
    crosses: [Cross; 2],
    geom: NodeCache,
}

/// A flip computed but not applied ([`Membrane::preview_flip`]); what
/// [`Membrane::commit_flip`] writes.
#[derive(Debug, Clone, Default)]
pub struct FlipPreview {
    /// Change of the global sums the flip would cause.
    pub delta: Totals,
    topo: Option<FlipTopology>,
    nodes: [FlipNode; 4],
}

impl FlipPreview {
    /// New areas of the flip's four nodes (i, j, k, l).
    pub fn areas(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes.iter().map(|f| (f.node, f.geom.area))
    }

    /// New Helfrich terms of the flip's four nodes (i, j, k, l).
    pub fn helfrichs(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes.iter().map(|f| (f.node, f.geom.helf))
    }
}

impl Membrane {
    /// Compute what flipping the edge described by `t` would change (validity
    /// already checked), without changing anything.
    pub fn preview_flip(&self, t: FlipTopology, pv: &mut FlipPreview) {
        self.assert_fresh();
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above).
            unsafe { self.preview_flip_avx(t, pv) };
            return;
        }
        self.preview_flip_plain(t, pv);
    }

    /// [`Membrane::preview_flip`] compiled for AVX (see `preview_move_avx`).
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn preview_flip_avx(&self, t: FlipTopology, pv: &mut FlipPreview) {
        self.preview_flip_plain(t, pv);
    }

    #[inline(always)]
    fn preview_flip_plain(&self, t: FlipTopology, pv: &mut FlipPreview) {
        if is_periodic(&self.mesh) {
            self.preview_flip_in::<true>(t, pv);
        } else {
            self.preview_flip_in::<false>(t, pv);
        }
    }

    #[inline(always)]
    fn preview_flip_in<const P: bool>(&self, t: FlipTopology, pv: &mut FlipPreview) {
        let FlipTopology { i, j, k, l } = t;
        debug_assert!(k != l, "degenerate flip");
        let mesh = &self.mesh;
        let rings = &mesh.rings;
        let pos_in = |n: usize, x: usize| {
            rings[n]
                .iter()
                .position(|&y| y as usize == x)
                .expect("flip quadrilateral")
        };
        pv.topo = Some(t);
        pv.delta = Totals::default();
        // The two new triangles, each evaluated once for its three nodes.
        let [mut ti, mut tl1, mut tk1, mut tj, mut tk2, mut tl2] = [Corner::default(); 6];
        let pos = &mesh.pos;
        let [x1, x2] = triangle_pair_at::<P>(
            mesh,
            [
                [i as u32, l as u32, k as u32],
                [j as u32, k as u32, l as u32],
            ],
            [[&pos[i], &pos[l], &pos[k]], [&pos[j], &pos[k], &pos[l]]],
            [[&mut ti, &mut tl1, &mut tk1], [&mut tj, &mut tk2, &mut tl2]],
        );
        // The same ring edits as `Mesh::flip`: i and j lose each other, l is
        // inserted after i in k's ring (slots (k, i, l), (k, l, j)), k after j
        // in l's ring (slots (l, j, k), (l, k, i)).
        let [fi, fj, fk, fl] = &mut pv.nodes;
        self.flip_remove(i, pos_in(i, j), (ti, x1), fi);
        self.flip_remove(j, pos_in(j, i), (tj, x2), fj);
        self.flip_insert(k, pos_in(k, i) + 1, [tk1, tk2], [x1, x2], fk);
        self.flip_insert(l, pos_in(l, j) + 1, [tl2, tl1], [x2, x1], fl);
        for f in &pv.nodes {
            pv.delta.add_change(&self.cache[f.node].0, &f.geom);
        }
    }

    /// Node `n` after the neighbour at ring index `p` is removed: slots
    /// p − 1 and p merge into one, with corner and cross `merged`.
    #[inline(always)]
    fn flip_remove(&self, n: usize, p: usize, merged: (Corner, Cross), f: &mut FlipNode) {
        let (merged, merged_x) = merged;
        let mesh = &self.mesh;
        debug_assert!(
            mesh.ring_closed(n) || (p > 0 && p + 1 < mesh.rings[n].len()),
            "flip of a rim edge"
        );
        let old = self.corners.node(n);
        // In the new ring the merged slot sits at p − 1, or last when p = 0
        // (slots v − 1 and 0 merge).
        let mut s = CornerSum::default();
        if p == 0 {
            s.add_all(&old[1..old.len() - 1]);
            s.add(&merged);
        } else {
            s.add_all(&old[..p - 1]);
            s.add(&merged);
            s.add_all(&old[p + 1..]);
        }
        f.node = n;
        f.edit = RingEdit::Remove;
        f.at = p;
        f.corners[0] = merged;
        f.crosses[0] = merged_x;
        f.geom = s.finish(mesh.ring_closed(n), self.cache[n].0.c0);
        if f.geom.c0 != 0.0 {
            let old = self.corners.crosses(n);
            f.geom.set_spontaneous(if p == 0 {
                fold_crosses(old[1..old.len() - 1].iter().chain([&merged_x]))
            } else {
                fold_crosses(old[..p - 1].iter().chain([&merged_x]).chain(&old[p + 1..]))
            });
        }
    }

    /// Node `n` after a neighbour is inserted at ring index `q` (1 ≤ q ≤
    /// valence): slot q − 1 splits into two, with corners `split`.
    #[inline(always)]
    fn flip_insert(
        &self,
        n: usize,
        q: usize,
        split: [Corner; 2],
        split_x: [Cross; 2],
        f: &mut FlipNode,
    ) {
        let old = self.corners.node(n);
        let mut s = CornerSum::default();
        s.add_all(&old[..q - 1]);
        s.add(&split[0]);
        s.add(&split[1]);
        s.add_all(&old[q..]);
        f.node = n;
        f.edit = RingEdit::Insert;
        f.at = q;
        f.corners = split;
        f.crosses = split_x;
        f.geom = s.finish(self.mesh.ring_closed(n), self.cache[n].0.c0);
        if f.geom.c0 != 0.0 {
            let old = self.corners.crosses(n);
            f.geom.set_spontaneous(fold_crosses(
                old[..q - 1].iter().chain(&split_x).chain(&old[q..]),
            ));
        }
    }

    /// Commit a previewed flip (the membrane must not have changed since the
    /// preview); returns the record that
    /// [`Mesh::unflip`](crate::mesh::Mesh::unflip) needs.
    pub fn commit_flip(&mut self, pv: &FlipPreview) -> FlipRecord {
        // The preview found the ring indices (nodes i, j, k, l in order).
        let at = pv.nodes.map(|f| f.at);
        let rec = self.mesh.flip_at(pv.topo.expect("a previewed flip"), at);
        for f in &pv.nodes {
            let (n, cs) = (f.node, &mut self.corners);
            match f.edit {
                RingEdit::Remove => {
                    cs.remove(n, f.at);
                    let len = cs.node(n).len();
                    let merged = if f.at == 0 { len - 1 } else { f.at - 1 };
                    cs.set(n, merged, f.corners[0], f.crosses[0]);
                }
                RingEdit::Insert => {
                    cs.insert(n, f.at, f.corners[1], f.crosses[1]);
                    cs.set(n, f.at - 1, f.corners[0], f.crosses[0]);
                }
            }
            self.cache[f.node].0 = f.geom;
        }
        self.totals.accumulate(&pv.delta);
        self.generation += 1;
        rec
    }
}
