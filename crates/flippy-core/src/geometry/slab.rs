//! Every node's cached [`Corner`]s in one contiguous array, and optionally
//! their triangles' [`Cross`]es in a second one laid out the same way: only
//! scenes with some c0 ≠ 0 read normals in their updates, and for the others
//! keeping the crosses current cost more (cache misses at every commit) than
//! recomputing a normal when something asks for one.
//!
//! A move re-folds the corners of six random neighbours and a flip those of
//! four nodes. With one `Vec` per node each of those reads was two dependent
//! loads (the `Vec` header among 24-byte headers, then its heap block); here
//! a node's corners are found from an 8-byte span, and the spans of all
//! nodes fit in a few kilobytes that stay in cache.
//!
//! Each node's span has a little room to grow. A flip that adds a slot to a
//! full span moves that node's corners to the end of the array (the old
//! place stays unused); [`CornerSlab::lay_out`] packs everything again.
//! Valences fluctuate within a narrow band, so a node moves a few times at
//! most between re-layouts.

use super::node::{Corner, Cross};

/// Free slots given to each node when laid out (a few flips' worth).
const ROOM: usize = 3;

/// Where one node's corners sit in the array.
#[derive(Debug, Clone, Copy, Default)]
struct Span {
    start: u32,
    len: u16,
    cap: u16,
}

/// The corners of all nodes, node by node, and (if kept) the crosses of
/// their slots at the same indices.
#[derive(Debug, Clone, Default)]
pub(crate) struct CornerSlab {
    spans: Vec<Span>,
    corners: Vec<Corner>,
    /// Empty unless crosses are kept.
    crosses: Vec<Cross>,
    keep_crosses: bool,
}

impl CornerSlab {
    /// Lay out `counts[i]` corners for node i (values reset to zero),
    /// packed with room to grow, with crosses if `keep_crosses`.
    pub(crate) fn lay_out(&mut self, counts: impl Iterator<Item = usize>, keep_crosses: bool) {
        self.keep_crosses = keep_crosses;
        self.spans.clear();
        let mut start = 0usize;
        for len in counts {
            let cap = len + ROOM;
            self.spans.push(Span {
                start: u32::try_from(start).expect("fewer than 2^32 corners"),
                len: u16::try_from(len).expect("valence below 2^16"),
                cap: u16::try_from(cap).expect("valence below 2^16"),
            });
            start += cap;
        }
        self.corners.clear();
        self.corners.resize(start, Corner::default());
        self.crosses.clear();
        if keep_crosses {
            self.crosses.resize(start, Cross::default());
        }
    }

    /// Start loading node `n`'s span (a hint only).
    #[inline(always)]
    pub(crate) fn prefetch_span(&self, n: usize) {
        super::membrane::prefetch(self.spans.as_ptr().wrapping_add(n));
    }

    /// Whether the slot crosses are kept.
    #[inline(always)]
    pub(crate) fn has_crosses(&self) -> bool {
        self.keep_crosses
    }

    /// Node `n`'s corners in ring order.
    #[inline(always)]
    pub(crate) fn node(&self, n: usize) -> &[Corner] {
        let s = self.spans[n];
        let start = s.start as usize;
        &self.corners[start..start + s.len as usize]
    }

    /// Node `n`'s corners, to change in place.
    #[inline(always)]
    pub(crate) fn node_mut(&mut self, n: usize) -> &mut [Corner] {
        let s = self.spans[n];
        let start = s.start as usize;
        &mut self.corners[start..start + s.len as usize]
    }

    /// Node `n`'s slot crosses in ring order (crosses must be kept).
    #[inline(always)]
    pub(crate) fn crosses(&self, n: usize) -> &[Cross] {
        debug_assert!(self.keep_crosses);
        let s = self.spans[n];
        let start = s.start as usize;
        &self.crosses[start..start + s.len as usize]
    }

    /// Node `n`'s slot crosses, to change in place (crosses must be kept).
    #[inline(always)]
    pub(crate) fn crosses_mut(&mut self, n: usize) -> &mut [Cross] {
        debug_assert!(self.keep_crosses);
        let s = self.spans[n];
        let start = s.start as usize;
        &mut self.crosses[start..start + s.len as usize]
    }

    /// Set slot `k` of node `n` (the cross only if kept).
    #[inline(always)]
    pub(crate) fn set(&mut self, n: usize, k: usize, c: Corner, x: Cross) {
        self.node_mut(n)[k] = c;
        if self.keep_crosses {
            self.crosses_mut(n)[k] = x;
        }
    }

    /// Make node `n`'s span hold `len` corners (the first ones kept; new
    /// ones zero), moving it to the end of the array if it has no room.
    #[inline(always)]
    fn set_len(&mut self, n: usize, len: usize) {
        if len > self.spans[n].cap as usize {
            self.relocate(n, len);
        }
        self.spans[n].len = u16::try_from(len).expect("valence below 2^16");
    }

    /// Move node `n`'s corners to the end of the array, with room for `len`
    /// and some more.
    #[cold]
    fn relocate(&mut self, n: usize, len: usize) {
        let s = self.spans[n];
        let start = self.corners.len();
        let cap = len + ROOM;
        self.corners.resize(start + cap, Corner::default());
        let old = s.start as usize;
        self.corners.copy_within(old..old + s.len as usize, start);
        if self.keep_crosses {
            self.crosses.resize(start + cap, Cross::default());
            self.crosses.copy_within(old..old + s.len as usize, start);
        }
        self.spans[n].start = u32::try_from(start).expect("fewer than 2^32 corners");
        self.spans[n].cap = u16::try_from(cap).expect("valence below 2^16");
    }

    /// Insert corner `c` with cross `x` at slot `at` of node `n`.
    #[inline]
    pub(crate) fn insert(&mut self, n: usize, at: usize, c: Corner, x: Cross) {
        let len = self.spans[n].len as usize;
        self.set_len(n, len + 1);
        crate::mesh::shift_in(self.node_mut(n), at, c);
        if self.keep_crosses {
            crate::mesh::shift_in(self.crosses_mut(n), at, x);
        }
    }

    /// Remove slot `at` of node `n`.
    #[inline]
    pub(crate) fn remove(&mut self, n: usize, at: usize) {
        crate::mesh::shift_out(self.node_mut(n), at);
        if self.keep_crosses {
            crate::mesh::shift_out(self.crosses_mut(n), at);
        }
        let len = self.spans[n].len as usize;
        self.set_len(n, len - 1);
    }

    /// Replace node `n`'s corners by `cs` and (if kept) its crosses by `xs`.
    pub(crate) fn replace(&mut self, n: usize, cs: &[Corner], xs: &[Cross]) {
        self.set_len(n, cs.len());
        self.node_mut(n).copy_from_slice(cs);
        if self.keep_crosses {
            self.crosses_mut(n).copy_from_slice(xs);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(x: f64) -> Corner {
        Corner([[x; 2]; 3])
    }

    /// Inserts past a span's room move it without disturbing the others.
    #[test]
    fn spans_grow_and_shrink_like_vecs() {
        let mut slab = CornerSlab::default();
        slab.lay_out([2, 3].into_iter(), true);
        let mut model = [vec![corner(0.0); 2], vec![corner(0.0); 3]];
        for step in 0..30 {
            let n = step % 2;
            let at = step % (model[n].len() + 1);
            if step % 5 == 4 {
                let at = at.min(model[n].len() - 1);
                slab.remove(n, at);
                model[n].remove(at);
            } else {
                let x = step as f64;
                slab.insert(n, at, corner(x), [x, -x, 2.0 * x]);
                model[n].insert(at, corner(x));
            }
            for (k, m) in model.iter().enumerate() {
                assert_eq!(slab.node(k), &m[..], "step {step}, node {k}");
                // Each corner's cross moved with it.
                let xs: Vec<Cross> = m
                    .iter()
                    .map(|c| [c.0[0][0], -c.0[0][0], 2.0 * c.0[0][0]])
                    .collect();
                assert_eq!(slab.crosses(k), &xs[..], "step {step}, node {k}");
            }
        }
        slab.replace(0, &[corner(7.0)], &[[1.0, 2.0, 3.0]]);
        assert_eq!(slab.node(0), &[corner(7.0)]);
        assert_eq!(slab.crosses(0), &[[1.0, 2.0, 3.0]]);
        assert_eq!(slab.node(1), &model[1][..]);
    }
}
