//! The visit layout of node-ordered sweeps: which nodes share a visit block.
//!
//! A move sweep (and the C++ flip protocol's sweep) makes one attempt per
//! node. Visiting the nodes in one shuffled order over the whole membrane
//! touches a random node's position, caches and ring at every attempt, so the
//! cost of an attempt grows with the membrane once its arrays outgrow the
//! caches. Instead the nodes are listed along a Morton (Z-order) curve over
//! their positions when the updater is built, the list is cut into blocks of
//! [`VISIT_BLOCK`] nodes, and a sweep visits the blocks in a random order,
//! the nodes of each block in a random order. A block and the neighbours of
//! its nodes are one compact patch of membrane, whose data stays in cache
//! while the block is visited whatever the size of the membrane.
//!
//! Why this is still a valid Metropolis sweep: every attempt is a kernel that
//! leaves the Boltzmann distribution invariant (a move's proposal is its own
//! reverse), and so does any sequence of such kernels whose order is drawn
//! independently of the state. The layout is a function of the positions at
//! the updater's creation only, then fixed for the updater's lifetime (it is
//! carried in checkpoints): it is part of the chain's fixed definition, not a
//! function of the current state. (Re-computing it from the current positions
//! as the membrane flows would make the scan order state-dependent, which
//! breaks invariance in general; that is why it is not done.) The order's
//! distribution is also symmetric under reversal — reversing the block order
//! and each block's order gives an order of equal probability — so, as for the
//! fully shuffled sweep, the sweep averaged over orders is reversible.

use crate::mesh::Vec3;

/// Nodes per visit block: ~256 nodes and their neighbours' positions, node
/// caches and rings stay well inside a 512 KB L2.
pub const VISIT_BLOCK: usize = 256;

/// Spread the low 21 bits of `v` to every third bit.
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Morton (Z-order) code of `p` quantised to 21 bits per axis of the box
/// `[lo, lo + extent]`.
fn morton(p: &Vec3, lo: &Vec3, inv: &Vec3) -> u64 {
    let q = |k: usize| {
        let t = ((p[k] - lo[k]) * inv[k]).clamp(0.0, 1.0);
        (t * ((1u64 << 21) - 1) as f64) as u64
    };
    spread3(q(0)) | (spread3(q(1)) << 1) | (spread3(q(2)) << 2)
}

/// Node ids in Morton order of their positions (ties and non-finite
/// coordinates by id, so the layout is a deterministic function of the positions).
pub fn morton_layout(pos: &[Vec3]) -> Vec<u32> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for p in pos.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let inv = (hi - lo).map(|e| {
        if e > 0.0 && e.is_finite() {
            1.0 / e
        } else {
            0.0
        }
    });
    let lo = lo.map(|c| if c.is_finite() { c } else { 0.0 });
    let mut keyed: Vec<(u64, u32)> = pos
        .iter()
        .enumerate()
        .map(|(i, p)| (morton(p, &lo, &inv), i as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Whether `layout` lists each of the `n` nodes exactly once.
pub fn is_permutation(layout: &[u32], n: usize) -> bool {
    if layout.len() != n {
        return false;
    }
    let mut seen = vec![false; n];
    layout
        .iter()
        .all(|&i| (i as usize) < n && !std::mem::replace(&mut seen[i as usize], true))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;

    #[test]
    fn morton_codes_interleave_axes() {
        let lo = Vec3::zeros();
        let inv = Vec3::repeat(1.0);
        let top = (1u64 << 21) - 1;
        assert_eq!(morton(&Vec3::new(1.0, 0.0, 0.0), &lo, &inv), spread3(top));
        assert_eq!(spread3(top).count_ones(), 21);
        assert_eq!(spread3(0b11), 0b1001);
        assert_eq!(
            morton(&Vec3::new(0.0, 1.0, 0.0), &lo, &inv),
            spread3(top) << 1
        );
    }

    #[test]
    fn layout_is_a_permutation_and_blocks_are_compact() {
        let m = icosphere(31, 1.0).unwrap();
        let layout = morton_layout(m.positions());
        assert!(is_permutation(&layout, m.n_nodes()));
        assert!(!is_permutation(&layout[1..], m.n_nodes()));
        // A block's nodes lie in a patch much smaller than the sphere: the
        // mean distance to the block's centroid is a small fraction of R.
        let mut spread = 0.0f64;
        let blocks = layout.chunks(VISIT_BLOCK);
        let nb = blocks.len() as f64;
        for b in blocks {
            let c: Vec3 = b.iter().map(|&i| m.position(i as usize)).sum::<Vec3>() / b.len() as f64;
            let d: f64 = b
                .iter()
                .map(|&i| (m.position(i as usize) - c).norm())
                .sum::<f64>()
                / b.len() as f64;
            spread += d / nb;
        }
        // 256 of 10242 nodes cover 2.5 % of the sphere, a cap of angular
        // radius ~0.32 (mean distance to its centre ~0.21); Z-order blocks
        // are sometimes two such patches. Blocks of random nodes: ~1.
        assert!(spread < 0.35, "mean spread of a block {spread}");
    }
}
