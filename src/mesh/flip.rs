//! Bond flips on the ring representation: find the two nodes opposite an
//! edge, replace the edge by the other diagonal, and undo that exactly.
//!
//! Edge i–j with triangles (i, j, k) and (i, l, j) becomes edge k–l with
//! triangles (i, l, k) and (j, k, l). Ring edits are recorded by index so that
//! `unflip` restores every ring to the same order, bit for bit.

use super::Mesh;

/// The four nodes of a flip: old edge `i–j`, new edge `k–l`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlipTopology {
    /// First endpoint of the old edge.
    pub i: usize,
    /// Second endpoint of the old edge.
    pub j: usize,
    /// Node following `j` in `i`'s ring (triangle i, j, k).
    pub k: usize,
    /// Node preceding `j` in `i`'s ring (triangle i, l, j).
    pub l: usize,
}

/// What a flip changed, so it can be undone exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlipRecord {
    /// The nodes involved.
    pub topo: FlipTopology,
    at_i: usize,
    at_j: usize,
    at_k: usize,
    at_l: usize,
}

impl Mesh {
    /// The flip quadrilateral of edge `i–j`, or `None` if `i` and `j` are not
    /// bonded or the edge lies on the rim (only one triangle).
    pub fn flip_topology(&self, i: usize, j: usize) -> Option<FlipTopology> {
        let ring = &self.rings[i];
        let v = ring.len();
        let p = ring.iter().position(|&x| x as usize == j)?;
        let closed = self.ring_closed(i);
        if !closed && (p == 0 || p + 1 == v) {
            return None;
        }
        // Neighbours in the ring with wrap-around, by a compare instead of
        // `%` (an integer division: four of them were a tenth of a flip
        // attempt's time).
        let k = ring[next(p, v)] as usize;
        let l = ring[prev(p, v)] as usize;
        // j must see the same two triangles (j, k, i) and (j, i, l).
        let rj = &self.rings[j];
        let vj = rj.len();
        let q = rj.iter().position(|&x| x as usize == i)?;
        if !self.ring_closed(j) && (q == 0 || q + 1 == vj) {
            return None;
        }
        if rj[prev(q, vj)] as usize != k || rj[next(q, vj)] as usize != l {
            return None;
        }
        Some(FlipTopology { i, j, k, l })
    }

    /// Replace edge i–j by k–l. The caller has checked validity (the new edge
    /// does not exist, valences); this only edits the rings.
    pub fn flip(&mut self, t: FlipTopology) -> FlipRecord {
        let FlipTopology { i, j, k, l } = t;
        let at_i = self.rings[i].iter().position(|&x| x as usize == j).unwrap();
        self.rings[i].remove(at_i);
        let at_j = self.rings[j].iter().position(|&x| x as usize == i).unwrap();
        self.rings[j].remove(at_j);
        // In k's ring i is followed by j: insert l between them.
        let at_k = insert_between(&mut self.rings[k], i as u32, l as u32);
        // In l's ring j is followed by i: insert k between them.
        let at_l = insert_between(&mut self.rings[l], j as u32, k as u32);
        FlipRecord {
            topo: t,
            at_i,
            at_j,
            at_k,
            at_l,
        }
    }

    /// Undo a flip exactly (rings back in their previous order).
    pub fn unflip(&mut self, r: &FlipRecord) {
        let FlipTopology { i, j, k, l } = r.topo;
        self.rings[l].remove(r.at_l);
        self.rings[k].remove(r.at_k);
        self.rings[j].insert(r.at_j, i as u32);
        self.rings[i].insert(r.at_i, j as u32);
    }
}

/// Index after `p` in a ring of length `v`, wrapping to 0.
#[inline(always)]
fn next(p: usize, v: usize) -> usize {
    if p + 1 == v {
        0
    } else {
        p + 1
    }
}

/// Index before `p` in a ring of length `v`, wrapping to `v − 1`.
#[inline(always)]
fn prev(p: usize, v: usize) -> usize {
    if p == 0 {
        v - 1
    } else {
        p - 1
    }
}

/// Insert `x` right after `after` in a ring; returns the insertion index.
fn insert_between(ring: &mut Vec<u32>, after: u32, x: u32) -> usize {
    let p = ring.iter().position(|&y| y == after).unwrap();
    // After the last element of a closed ring, append rather than insert at 0,
    // so the ring rotation stays as it was.
    let at = p + 1;
    ring.insert(at, x);
    at
}
