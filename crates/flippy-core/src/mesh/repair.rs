//! Explicit repair of neighbour rings that list the right neighbours in the
//! wrong order or orientation (hand-written eggs, such as the icosahedra in
//! the C++ flippy's tests): each ring is put in cyclic order and the closed
//! surface is oriented outward.
//!
//! The repair only reorders; it never adds or removes a bond. It is exact
//! when the order is determined by the bonds: the neighbours of every node,
//! joined where they are bonded to each other, must form one cycle (true
//! for any triangulated closed surface without a separating triangle, which
//! includes every icosphere). Anything else — a node whose neighbours form
//! two cycles (a pinched vertex), a branch (an edge shared by three
//! triangles), an open rim, a surface that cannot be oriented — is refused,
//! so the repair never guesses.

use super::Vec3;

/// What [`repair_rings`] changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RepairReport {
    /// Nodes whose ring was put in a different cyclic order.
    pub reordered: usize,
    /// Nodes whose ring direction was reversed to agree with node 0's and to
    /// point outward.
    pub reversed: usize,
}

/// The rings of a closed surface in cyclic, consistent, outward order.
///
/// `rings[i]` lists node `i`'s neighbours in any order; bonds must be
/// symmetric. A ring already in order keeps its first neighbour and its
/// direction unless the orientation has to change, so a valid mesh comes
/// back unchanged. The error names the node where the rings cannot be
/// ordered without guessing.
pub fn repair_rings(
    pos: &[Vec3],
    rings: &[Vec<u32>],
) -> Result<(Vec<Vec<u32>>, RepairReport), String> {
    let n = rings.len();
    if pos.len() != n {
        return Err(format!("{} positions for {n} rings", pos.len()));
    }
    let bonded = |a: u32, b: u32| rings[a as usize].contains(&b);
    let mut report = RepairReport::default();
    let mut out: Vec<Vec<u32>> = Vec::with_capacity(n);
    for (i, ring) in rings.iter().enumerate() {
        let ordered = cyclic_order(i, ring, &bonded)?;
        if !same_cycle(&ordered, ring) {
            report.reordered += 1;
        }
        out.push(ordered);
    }
    // Orient every ring like its neighbours, breadth first from node 0:
    // triangle (i, a, b) seen from i must be (a, b, i) seen from a.
    let mut flipped = vec![false; n];
    let mut seen = vec![false; n];
    for root in 0..n {
        if seen[root] {
            continue;
        }
        seen[root] = true;
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(i) = queue.pop_front() {
            for k in 0..out[i].len() {
                let a = out[i][k] as usize;
                let b = out[i][(k + 1) % out[i].len()];
                let agrees = successor(&out[a], b) == Some(i as u32);
                if seen[a] {
                    if !agrees {
                        return Err(format!(
                            "cannot repair: the surface around node {i} and node {a} cannot be oriented consistently (it is not orientable, or not a manifold)"
                        ));
                    }
                    continue;
                }
                if !agrees {
                    reverse_keeping_first(&mut out[a]);
                    flipped[a] = !flipped[a];
                }
                seen[a] = true;
                queue.push_back(a);
            }
        }
    }
    // Outward: the enclosed volume is positive.
    let mut volume = 0.0;
    for (i, ring) in out.iter().enumerate() {
        for k in 0..ring.len() {
            let (a, b) = (ring[k] as usize, ring[(k + 1) % ring.len()] as usize);
            // Each triangle is seen from its three corners; count it once.
            if i < a && i < b {
                volume += pos[i].dot(&pos[a].cross(&pos[b])) / 6.0;
            }
        }
    }
    if volume < 0.0 {
        for (ring, f) in out.iter_mut().zip(&mut flipped) {
            reverse_keeping_first(ring);
            *f = !*f;
        }
    }
    report.reversed = flipped.iter().filter(|&&f| f).count();
    Ok((out, report))
}

/// Node `i`'s neighbours in the order of the cycle they form through their
/// mutual bonds, starting at `ring[0]` and going first towards whichever of
/// its two cycle neighbours comes earlier in `ring`.
fn cyclic_order(
    i: usize,
    ring: &[u32],
    bonded: &impl Fn(u32, u32) -> bool,
) -> Result<Vec<u32>, String> {
    if ring.len() < 3 {
        return Err(format!(
            "cannot repair: node {i} has {} neighbours, at least 3 are needed on a closed surface",
            ring.len()
        ));
    }
    // The link of node i: for each neighbour, the other neighbours it is bonded to.
    let link: Vec<Vec<usize>> = ring
        .iter()
        .map(|&a| {
            (0..ring.len())
                .filter(|&k| ring[k] != a && bonded(a, ring[k]))
                .collect()
        })
        .collect();
    if let Some(k) = (0..ring.len()).find(|&k| link[k].len() != 2) {
        return Err(format!(
            "cannot repair: around node {i}, neighbour {} is bonded to {} of node {i}'s other neighbours, not 2 (an open rim, a branched edge or a separating triangle: the ring order is not determined)",
            ring[k],
            link[k].len()
        ));
    }
    let mut order = vec![0usize];
    let mut prev = 0usize;
    let mut cur = link[0][0].min(link[0][1]);
    while cur != 0 {
        if order.len() == ring.len() {
            break;
        }
        order.push(cur);
        let next = if link[cur][0] == prev {
            link[cur][1]
        } else {
            link[cur][0]
        };
        prev = cur;
        cur = next;
    }
    if cur != 0 || order.len() != ring.len() {
        return Err(format!(
            "cannot repair: node {i}'s neighbours form more than one cycle (a pinched vertex: two sheets touch at node {i})"
        ));
    }
    Ok(order.into_iter().map(|k| ring[k]).collect())
}

/// The neighbour after `b` in `ring`, cyclically.
fn successor(ring: &[u32], b: u32) -> Option<u32> {
    let k = ring.iter().position(|&x| x == b)?;
    Some(ring[(k + 1) % ring.len()])
}

/// Reverse the cyclic direction, keeping the first neighbour first.
fn reverse_keeping_first(ring: &mut [u32]) {
    ring[1..].reverse();
}

/// Whether `a` is `b` in the same cyclic order and direction.
fn same_cycle(a: &[u32], b: &[u32]) -> bool {
    a.len() == b.len()
        && match b.iter().position(|&x| x == a[0]) {
            Some(s) => (0..a.len()).all(|k| a[k] == b[(s + k) % b.len()]),
            None => false,
        }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, Mesh};
    use std::collections::BTreeSet;

    /// The triangles of a ring set, each as its rotation starting at its smallest id.
    fn triangles(rings: &[Vec<u32>]) -> BTreeSet<[u32; 3]> {
        let mut t = BTreeSet::new();
        for (i, r) in rings.iter().enumerate() {
            for k in 0..r.len() {
                let tri = [i as u32, r[k], r[(k + 1) % r.len()]];
                let m = (0..3).min_by_key(|&j| tri[j]).unwrap();
                t.insert([tri[m], tri[(m + 1) % 3], tri[(m + 2) % 3]]);
            }
        }
        t
    }

    fn lcg(s: &mut u64) -> u64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *s >> 33
    }

    fn sphere() -> (Vec<Vec3>, Vec<Vec<u32>>) {
        let m: Mesh = icosphere(2, 3.0).expect("icosphere");
        let pos = (0..m.n_nodes()).map(|i| m.position(i)).collect();
        let rings = (0..m.n_nodes()).map(|i| m.ring(i).to_vec()).collect();
        (pos, rings)
    }

    #[test]
    fn shuffled_and_reversed_rings_come_back_exactly() {
        let (pos, rings) = sphere();
        let mut s = 7u64;
        let mut bad = rings.clone();
        for r in bad.iter_mut() {
            for k in (1..r.len()).rev() {
                let j = (lcg(&mut s) as usize) % (k + 1);
                r.swap(k, j);
            }
            if lcg(&mut s).is_multiple_of(2) {
                r.reverse();
            }
        }
        assert!(Mesh::from_rings(
            pos.clone(),
            bad.clone(),
            vec![false; pos.len()],
            crate::mesh::Boundary::Closed
        )
        .is_err());
        let (fixed, report) = repair_rings(&pos, &bad).expect("repairable");
        assert_eq!(
            triangles(&fixed),
            triangles(&rings),
            "the same triangles, outward"
        );
        assert!(report.reordered > 0);
        Mesh::from_rings(
            pos.clone(),
            fixed,
            vec![false; pos.len()],
            crate::mesh::Boundary::Closed,
        )
        .expect("the repaired rings are a valid outward surface");
    }

    #[test]
    fn an_inward_surface_is_turned_outward_and_a_valid_one_is_unchanged() {
        let (pos, rings) = sphere();
        let (same, report) = repair_rings(&pos, &rings).unwrap();
        assert_eq!(same, rings, "valid rings are kept as they are");
        assert_eq!(report, RepairReport::default());
        let inward: Vec<Vec<u32>> = rings
            .iter()
            .map(|r| r.iter().rev().copied().collect())
            .collect();
        let (fixed, report) = repair_rings(&pos, &inward).unwrap();
        assert_eq!(triangles(&fixed), triangles(&rings));
        assert_eq!(report.reversed, pos.len());
    }

    #[test]
    fn a_pinched_vertex_is_refused() {
        // Two tetrahedra sharing node 0: its neighbours form two triangles.
        let pos: Vec<Vec3> = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, -1.0],
        ]
        .iter()
        .map(|&p| Vec3::from(p))
        .collect();
        let rings = vec![
            vec![1, 2, 3, 4, 5, 6],
            vec![0, 2, 3],
            vec![0, 1, 3],
            vec![0, 1, 2],
            vec![0, 5, 6],
            vec![0, 4, 6],
            vec![0, 4, 5],
        ];
        let e = repair_rings(&pos, &rings).unwrap_err();
        assert!(
            e.contains("node 0") && e.contains("more than one cycle"),
            "{e}"
        );
    }

    #[test]
    fn a_branched_edge_is_refused() {
        // Three triangles on edge 0–1 (nodes 2, 3, 4): node 0's neighbour 1
        // is bonded to three of its other neighbours.
        let pos: Vec<Vec3> = (0..5)
            .map(|k| Vec3::new(k as f64, (k * k) as f64, 1.0))
            .collect();
        let rings = vec![
            vec![1, 2, 3, 4],
            vec![0, 2, 3, 4],
            vec![0, 1],
            vec![0, 1],
            vec![0, 1],
        ];
        let e = repair_rings(&pos, &rings).unwrap_err();
        assert!(e.contains("cannot repair"), "{e}");
    }
}
