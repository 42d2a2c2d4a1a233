//! Every node's cached [`Corner`]s in one contiguous array.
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

use super::node::Corner;

/// Free slots given to each node when laid out (a few flips' worth).
const ROOM: usize = 3;

/// Where one node's corners sit in the array.
#[derive(Debug, Clone, Copy, Default)]
struct Span {
    start: u32,
    len: u16,
    cap: u16,
}

/// The corners of all nodes, node by node.
#[derive(Debug, Clone, Default)]
pub(crate) struct CornerSlab {
    spans: Vec<Span>,
    corners: Vec<Corner>,
}

impl CornerSlab {
    /// Lay out `counts[i]` corners for node i (values reset to zero),
    /// packed with room to grow.
    pub(crate) fn lay_out(&mut self, counts: impl Iterator<Item = usize>) {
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
        self.spans[n].start = u32::try_from(start).expect("fewer than 2^32 corners");
        self.spans[n].cap = u16::try_from(cap).expect("valence below 2^16");
    }

    /// Insert corner `c` at slot `at` of node `n`.
    #[inline]
    pub(crate) fn insert(&mut self, n: usize, at: usize, c: Corner) {
        let len = self.spans[n].len as usize;
        self.set_len(n, len + 1);
        crate::mesh::shift_in(self.node_mut(n), at, c);
    }

    /// Remove slot `at` of node `n`.
    #[inline]
    pub(crate) fn remove(&mut self, n: usize, at: usize) {
        crate::mesh::shift_out(self.node_mut(n), at);
        let len = self.spans[n].len as usize;
        self.set_len(n, len - 1);
    }

    /// Replace node `n`'s corners by `cs`.
    pub(crate) fn replace(&mut self, n: usize, cs: &[Corner]) {
        self.set_len(n, cs.len());
        self.node_mut(n).copy_from_slice(cs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(x: f64) -> Corner {
        Corner([[x; 2]; 4])
    }

    /// Inserts past a span's room move it without disturbing the others.
    #[test]
    fn spans_grow_and_shrink_like_vecs() {
        let mut slab = CornerSlab::default();
        slab.lay_out([2, 3].into_iter());
        let mut model = [vec![corner(0.0); 2], vec![corner(0.0); 3]];
        for step in 0..30 {
            let n = step % 2;
            let at = step % (model[n].len() + 1);
            if step % 5 == 4 {
                let at = at.min(model[n].len() - 1);
                slab.remove(n, at);
                model[n].remove(at);
            } else {
                slab.insert(n, at, corner(step as f64));
                model[n].insert(at, corner(step as f64));
            }
            for (k, m) in model.iter().enumerate() {
                assert_eq!(slab.node(k), &m[..], "step {step}, node {k}");
            }
        }
        slab.replace(0, &[corner(7.0)]);
        assert_eq!(slab.node(0), &[corner(7.0)]);
        assert_eq!(slab.node(1), &model[1][..]);
    }
}
