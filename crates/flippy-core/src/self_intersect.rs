//! Self-intersection of a triangulated surface: every pair of faces that
//! meets anywhere other than at shared vertices and edges, found over the
//! whole mesh and independently of the Monte Carlo's own checks (the hard-bead
//! cell list and the strict updater's local search). The stability suite
//! uses it to show whether a set-up lets the membrane pass through itself.
//!
//! The pair predicates are [`crate::geometry::intersect`] (re-exported here).
//! Candidate pairs come from a uniform grid over the triangles' bounding
//! boxes; each pair is tested once, in the grid cell that holds the lower
//! corner of the overlap of the two boxes.

use crate::geometry::intersect::{boxes_overlap, triangle_box};
pub use crate::geometry::intersect::{
    mesh_triangles_intersect, segment_meets_triangle, triangles_intersect,
};
use crate::mesh::{Boundary, Mesh, Vec3};

/// Self-intersections of a mesh: pairs of triangles that meet anywhere other
/// than at shared vertices and edges.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Intersections {
    /// Intersecting pairs as indices into [`Mesh::triangles`] (lower index first).
    pub pairs: Vec<[usize; 2]>,
    /// Number of candidate pairs the grid let through to the exact test.
    pub candidates: usize,
}

impl Intersections {
    /// Number of intersecting triangle pairs.
    pub fn count(&self) -> usize {
        self.pairs.len()
    }
}

/// Find every pair of intersecting triangles of a closed or framed mesh.
/// Periodic meshes are refused (their triangles cross the box walls).
pub fn self_intersections(mesh: &Mesh) -> Result<Intersections, String> {
    if let Boundary::Periodic { .. } = mesh.boundary() {
        return Err(
            "self_intersections: periodic meshes are not supported (triangles cross the box)"
                .into(),
        );
    }
    let tris = mesh.triangles();
    let x = |i: u32| mesh.position(i as usize);
    if tris.is_empty() {
        return Ok(Intersections::default());
    }
    let boxes: Vec<(Vec3, Vec3)> = tris.iter().map(|t| triangle_box(&t.map(x))).collect();
    // Cells as wide as the largest triangle box: each triangle spans at most
    // two cells per axis.
    let mut lo = boxes[0].0;
    let mut hi = boxes[0].1;
    let mut cell = 0.0f64;
    for (bl, bh) in &boxes {
        lo = lo.inf(bl);
        hi = hi.sup(bh);
        cell = cell.max((bh - bl).max());
    }
    if !(cell.is_finite() && lo.iter().chain(hi.iter()).all(|v| v.is_finite())) {
        return Err("self_intersections: the mesh has non-finite positions".into());
    }
    let cell = cell.max(1e-300);
    let dims: [usize; 3] =
        std::array::from_fn(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).min(1 << 20));
    let coord = |p: &Vec3| -> [usize; 3] {
        std::array::from_fn(|k| {
            (((p[k] - lo[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1)
        })
    };
    let index = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    let mut cells: std::collections::HashMap<usize, Vec<u32>> = std::collections::HashMap::new();
    for (t, (bl, bh)) in boxes.iter().enumerate() {
        let (c0, c1) = (coord(bl), coord(bh));
        for cz in c0[2]..=c1[2] {
            for cy in c0[1]..=c1[1] {
                for cx in c0[0]..=c1[0] {
                    cells.entry(index([cx, cy, cz])).or_default().push(t as u32);
                }
            }
        }
    }
    let mut out = Intersections::default();
    let mut keys: Vec<usize> = cells.keys().copied().collect();
    keys.sort_unstable();
    for key in keys {
        let members = &cells[&key];
        for (s, &a) in members.iter().enumerate() {
            for &b in &members[s + 1..] {
                let (ba, bb) = (&boxes[a as usize], &boxes[b as usize]);
                if !boxes_overlap(ba, bb) {
                    continue;
                }
                // Test the pair only in the cell of the overlap's lower corner.
                if index(coord(&ba.0.sup(&bb.0))) != key {
                    continue;
                }
                out.candidates += 1;
                if mesh_triangles_intersect(tris[a as usize], tris[b as usize], x) {
                    let (i, j) = (a.min(b) as usize, a.max(b) as usize);
                    out.pairs.push([i, j]);
                }
            }
        }
    }
    out.pairs.sort_unstable();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;

    #[test]
    fn sphere_is_clean_until_a_node_is_pushed_through() {
        let m = icosphere(3, 5.0).unwrap();
        let r = self_intersections(&m).unwrap();
        assert_eq!(r.count(), 0);
        assert!(r.candidates > m.n_triangles());
        let mut m2 = m.clone();
        let p = m2.position(0);
        m2.set_position(0, -p * 1.5);
        assert!(self_intersections(&m2).unwrap().count() > 0);
        // A small dent inwards is no intersection.
        let mut m3 = m.clone();
        m3.set_position(0, p * 0.8);
        assert_eq!(self_intersections(&m3).unwrap().count(), 0);
    }

    /// The grid finds exactly the pairs a brute-force scan finds.
    #[test]
    fn grid_matches_brute_force() {
        let mut m = icosphere(4, 4.0).unwrap();
        // Crumple: push every fifth node through the centre.
        for i in (0..m.n_nodes()).step_by(5) {
            let p = m.position(i);
            m.set_position(i, -p * 0.7);
        }
        let tris = m.triangles();
        let mut brute = Vec::new();
        for a in 0..tris.len() {
            for b in a + 1..tris.len() {
                if mesh_triangles_intersect(tris[a], tris[b], |i| m.position(i as usize)) {
                    brute.push([a, b]);
                }
            }
        }
        let grid = self_intersections(&m).unwrap();
        assert!(!brute.is_empty());
        assert_eq!(grid.pairs, brute);
    }
}
