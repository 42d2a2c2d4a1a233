//! Building ordered rings from a triangle list, and `Mesh::validate()`:
//! manifoldness, consistent orientation and Euler characteristic.

use super::{Boundary, Mesh, MeshError};

/// The largest coordinate magnitude a node may have. The geometry forms
/// products of up to six lengths (squared cross products of edge vectors,
/// volumes, their squares in the constraints), and with |x| ≤ 1e50 a bond is
/// below 4e50, so even its sixth power (≈ 4e303) stays finite. Far beyond
/// any physical scene, a coordinate near 1e300 would make areas and
/// curvatures inf or NaN while every input number is finite.
pub const MAX_COORDINATE: f64 = 1e50;

/// Refuse a position with a coordinate beyond ±[`MAX_COORDINATE`] (or not
/// finite), saying which coordinate and why.
pub fn check_position(p: [f64; 3]) -> Result<(), String> {
    for (axis, c) in ["x", "y", "z"].iter().zip(p) {
        if !c.is_finite() || c.abs() > MAX_COORDINATE {
            return Err(format!(
                "position {p:?}: {axis} = {c:e} is beyond ±{MAX_COORDINATE:e}, where areas and curvatures overflow to inf/NaN"
            ));
        }
    }
    Ok(())
}

/// Ordered neighbour rings from oriented triangles. Returns the rings and a
/// flag per node telling whether its ring is open (the node lies on the rim).
/// Fails, naming the node, when the triangles do not form an oriented manifold
/// around it.
pub fn rings_from_triangles(
    n_nodes: usize,
    tris: &[[u32; 3]],
) -> Result<(Vec<Vec<u32>>, Vec<bool>), MeshError> {
    // For node i, each triangle (i, a, b) contributes the directed link a → b.
    let mut links: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_nodes];
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let i = tri[k] as usize;
            if i >= n_nodes {
                return Err(MeshError::global(format!(
                    "triangle {t} refers to node {i}, but there are only {n_nodes} nodes"
                )));
            }
            let a = tri[(k + 1) % 3];
            let b = tri[(k + 2) % 3];
            if a as usize == i || b as usize == i || a == b {
                return Err(MeshError::at(
                    i,
                    format!("triangle {t} is degenerate: {tri:?}"),
                ));
            }
            links[i].push((a, b));
        }
    }
    let mut rings = Vec::with_capacity(n_nodes);
    let mut open = Vec::with_capacity(n_nodes);
    for (i, l) in links.iter().enumerate() {
        if l.is_empty() {
            return Err(MeshError::at(i, "belongs to no triangle"));
        }
        let mut starts: Vec<u32> = l.iter().map(|&(a, _)| a).collect();
        let mut ends: Vec<u32> = l.iter().map(|&(_, b)| b).collect();
        starts.sort_unstable();
        ends.sort_unstable();
        if starts.windows(2).any(|w| w[0] == w[1]) || ends.windows(2).any(|w| w[0] == w[1]) {
            return Err(MeshError::at(
                i,
                "non-manifold or inconsistently oriented: an edge around it is shared by more than two triangles or two triangles disagree in orientation",
            ));
        }
        // An open fan starts at the link whose start is no other link's end.
        let first = l
            .iter()
            .position(|&(a, _)| ends.binary_search(&a).is_err())
            .unwrap_or(0);
        let is_open = ends.binary_search(&l[first].0).is_err();
        let mut ring = vec![l[first].0];
        let mut cur = l[first];
        let mut used = 1;
        loop {
            let next = cur.1;
            if !is_open && next == ring[0] {
                break;
            }
            ring.push(next);
            match l.iter().find(|&&(a, _)| a == next) {
                Some(&nl) if used < l.len() => {
                    cur = nl;
                    used += 1;
                }
                _ => break,
            }
        }
        if used != l.len() {
            return Err(MeshError::at(
                i,
                "its triangles form more than one fan (non-manifold vertex)",
            ));
        }
        rings.push(ring);
        open.push(is_open);
    }
    Ok((rings, open))
}

/// The most neighbours a node may have: the geometry kernel stores ring
/// lengths in 16 bits (`geometry/slab.rs`), so validation refuses more.
pub const MAX_VALENCE: usize = u16::MAX as usize;

impl Mesh {
    /// Check manifoldness, orientation, frame flags and the Euler
    /// characteristic; the error names the first bad node.
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.n_nodes();
        for i in 0..n {
            let ring = &self.rings[i];
            let closed = self.ring_closed(i);
            if self.frame[i] && self.boundary != Boundary::Frame {
                return Err(MeshError::at(
                    i,
                    "has an open neighbour ring (rim node) but the surface is not a framed patch",
                ));
            }
            if ring.len() > MAX_VALENCE {
                return Err(MeshError::at(
                    i,
                    format!(
                        "has {} neighbours; at most {MAX_VALENCE} are supported",
                        ring.len()
                    ),
                ));
            }
            let min = if closed { 3 } else { 2 };
            if ring.len() < min {
                return Err(MeshError::at(
                    i,
                    format!("has only {} neighbours (at least {min} needed)", ring.len()),
                ));
            }
            if !self.pos[i].iter().all(|c| c.is_finite()) {
                return Err(MeshError::at(i, "position is not finite"));
            }
            check_position([self.pos[i].x, self.pos[i].y, self.pos[i].z])
                .map_err(|m| MeshError::at(i, m))?;
            for (k, &j) in ring.iter().enumerate() {
                let j = j as usize;
                if j >= n {
                    return Err(MeshError::at(
                        i,
                        format!("neighbour {j} does not exist (only {n} nodes)"),
                    ));
                }
                if j == i {
                    return Err(MeshError::at(i, "lists itself as a neighbour"));
                }
                if ring[..k].contains(&(j as u32)) {
                    return Err(MeshError::at(i, format!("lists neighbour {j} twice")));
                }
                if !self.rings[j].contains(&(i as u32)) {
                    return Err(MeshError::at(
                        i,
                        format!("lists {j} as a neighbour but {j} does not list {i}"),
                    ));
                }
            }
            // Every triangle (i, a, b) must appear with the same orientation at a and b.
            let v = ring.len();
            let count = if closed { v } else { v - 1 };
            for k in 0..count {
                let a = ring[k] as usize;
                let b = ring[(k + 1) % v] as usize;
                if !self.has_triangle_at(a, b as u32, i as u32)
                    || !self.has_triangle_at(b, i as u32, a as u32)
                {
                    return Err(MeshError::at(
                        i,
                        format!("triangle ({i}, {a}, {b}) is not seen with the same orientation from nodes {a} and {b}"),
                    ));
                }
            }
        }
        let chi = self.euler_characteristic();
        let expected = self.expected_euler_characteristic();
        if chi != expected {
            return Err(MeshError::global(format!(
                "Euler characteristic V − E + F = {chi}, expected {expected} for this kind of surface"
            )));
        }
        if self.boundary == Boundary::Closed {
            let mut vol = 0.0;
            for [a, b, c] in self.triangles() {
                let (a, b, c) = (
                    self.pos[a as usize],
                    self.pos[b as usize],
                    self.pos[c as usize],
                );
                vol += a.dot(&b.cross(&c)) / 6.0;
            }
            if vol <= 0.0 {
                return Err(MeshError::global(format!(
                    "the closed surface is oriented inward (enclosed volume {vol:.6e} ≤ 0): neighbour rings must run counter-clockwise seen from outside"
                )));
            }
        }
        Ok(())
    }

    /// Whether node `i` has the triangle `(i, a, b)`, i.e. `b` follows `a` in its ring.
    fn has_triangle_at(&self, i: usize, a: u32, b: u32) -> bool {
        let ring = &self.rings[i];
        let v = ring.len();
        match ring.iter().position(|&x| x == a) {
            Some(k) => {
                if k + 1 < v {
                    ring[k + 1] == b
                } else {
                    self.ring_closed(i) && ring[0] == b
                }
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Vec3;

    /// A regular tetrahedron with outward-oriented triangles.
    fn tetra() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let pos = vec![
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ];
        let tris = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]
            .map(|[a, b, c]: [u32; 3]| {
                let (pa, pb, pc) = (pos[a as usize], pos[b as usize], pos[c as usize]);
                if (pb - pa).cross(&(pc - pa)).dot(&(pa + pb + pc)) > 0.0 {
                    [a, b, c]
                } else {
                    [a, c, b]
                }
            })
            .to_vec();
        (pos, tris)
    }

    fn from_rings(pos: Vec<Vec3>, rings: Vec<Vec<u32>>) -> Result<Mesh, MeshError> {
        let n = pos.len();
        Mesh::from_rings(pos, rings, vec![false; n], Boundary::Closed)
    }

    fn message(r: Result<Mesh, MeshError>) -> String {
        r.map(|_| ()).expect_err("must be rejected").to_string()
    }

    #[test]
    fn tetrahedron_is_a_valid_closed_surface() {
        let (pos, tris) = tetra();
        let (rings, open) = rings_from_triangles(4, &tris).unwrap();
        assert_eq!(open, vec![false; 4]);
        assert!(rings.iter().all(|r| r.len() == 3));
        let m = from_rings(pos, rings).unwrap();
        assert_eq!(m.euler_characteristic(), 2);
    }

    #[test]
    fn bad_triangle_lists_name_the_node() {
        let (_, tris) = tetra();
        let e = rings_from_triangles(3, &tris).unwrap_err();
        assert!(e.node.is_none());
        assert!(
            e.message
                .contains("refers to node 3, but there are only 3 nodes"),
            "{e}"
        );
        let e = rings_from_triangles(4, &[[0, 0, 1]]).unwrap_err();
        assert_eq!(e.node, Some(0));
        assert!(e.message.contains("triangle 0 is degenerate"), "{e}");
        let e = rings_from_triangles(5, &tris).unwrap_err();
        assert_eq!(e.to_string(), "node 4: belongs to no triangle");
        // Two tetrahedra sharing node 0 only: two closed fans around it.
        let mut bowtie = tris.clone();
        bowtie.extend(
            tris.iter()
                .map(|t| t.map(|i| if i == 0 { 0 } else { i + 3 })),
        );
        let e = rings_from_triangles(7, &bowtie).unwrap_err();
        assert_eq!(e.node, Some(0));
        assert!(e.message.contains("more than one fan"), "{e}");
        let mut twice = tris.clone();
        twice.push(tris[0]);
        let e = rings_from_triangles(4, &twice).unwrap_err();
        assert!(
            e.message.contains("shared by more than two triangles"),
            "{e}"
        );
    }

    #[test]
    fn bad_rings_name_the_node_and_the_problem() {
        let (pos, tris) = tetra();
        let (rings, _) = rings_from_triangles(4, &tris).unwrap();
        let with = |i: usize, ring: Vec<u32>| {
            let mut r = rings.clone();
            r[i] = ring;
            from_rings(pos.clone(), r)
        };
        assert_eq!(
            message(with(0, vec![1, 2])),
            "node 0: has only 2 neighbours (at least 3 needed)"
        );
        let r0 = rings[0].clone();
        assert_eq!(
            message(with(0, vec![r0[0], r0[1], 9])),
            "node 0: neighbour 9 does not exist (only 4 nodes)"
        );
        assert_eq!(
            message(with(0, vec![r0[0], r0[1], 0])),
            "node 0: lists itself as a neighbour"
        );
        assert_eq!(
            message(with(0, vec![r0[0], r0[1], r0[2], r0[0]])),
            format!("node 0: lists neighbour {} twice", r0[0])
        );
        let reversed: Vec<u32> = r0.iter().rev().copied().collect();
        assert!(message(with(0, reversed)).contains("is not seen with the same orientation"));
        let mut bad = pos.clone();
        bad[2].y = f64::NAN;
        assert_eq!(
            message(from_rings(bad, rings.clone())),
            "node 2: position is not finite"
        );
        // A fifth node that names neighbours which do not name it back.
        let mut p5 = pos.clone();
        p5.push(Vec3::new(0.0, 0.0, 3.0));
        let mut r5 = rings.clone();
        r5.push(vec![0, 3, 1]);
        assert_eq!(
            message(from_rings(p5, r5)),
            "node 4: lists 0 as a neighbour but 0 does not list 4"
        );
        let e = message(Mesh::from_rings(
            pos.clone(),
            rings.clone(),
            vec![false; 3],
            Boundary::Closed,
        ));
        assert!(
            e.contains("4 positions but 4 neighbour rings and 3 frame flags"),
            "{e}"
        );
    }

    #[test]
    fn a_node_with_more_than_65535_neighbours_is_refused_not_a_panic() {
        // The geometry kernel keeps ring lengths in 16 bits and used to
        // panic ("valence below 2^16") on such a hub.
        let n = MAX_VALENCE + 2;
        let pos = (0..n).map(|k| Vec3::new(k as f64, 0.0, 0.0)).collect();
        let mut rings = vec![vec![0u32]; n];
        rings[0] = (1..n as u32).collect();
        let e = message(from_rings(pos, rings));
        assert!(
            e.contains("node 0") && e.contains("has 65536 neighbours; at most 65535"),
            "{e}"
        );
    }

    #[test]
    fn inward_oriented_surface_is_rejected() {
        let (pos, tris) = tetra();
        let inward: Vec<[u32; 3]> = tris.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let (rings, _) = rings_from_triangles(4, &inward).unwrap();
        let e = message(from_rings(pos, rings));
        assert!(e.contains("oriented inward"), "{e}");
    }
}
