//! Triangle–triangle intersection predicates, shared by the whole-mesh
//! self-intersection test ([`crate::self_intersect`]) and the
//! updater's strict self-avoidance ([`crate::mc`]): one copy, so the two
//! decide every pair alike.
//!
//! Two closed triangles meet iff an edge of one meets the other (the ends of
//! their common segment, or of their common polygon when coplanar, lie on
//! edges), so the test is six segment–triangle tests built on the sign of
//! orientation determinants, with a 2-D branch for coplanar cases. Mesh
//! triangles that share vertices always touch there; the question is then
//! whether they meet anywhere else:
//! * one shared vertex P, triangles (P, A, B) and (P, C, D): a ray from P
//!   inside both leaves each triangle through its far edge, so they meet
//!   beyond P iff edge AB meets (P, C, D) or edge CD meets (P, A, B);
//! * a shared edge PQ, third vertices A and B: unless the two are coplanar
//!   they meet only along PQ; coplanar, they overlap iff A and B lie on the
//!   same side of PQ (a fold flattened onto itself).
//!
//! Orientation determinants within 10⁻¹² of the points' extent cubed count
//! as zero, so touching (and nearly touching) counts as meeting: the
//! predicates err on the side of an intersection.

use crate::mesh::Vec3;

/// Relative size below which an orientation determinant counts as zero
/// (coplanar points), scaled by the cube of the points' extent.
const COPLANAR_EPS: f64 = 1e-12;

/// Six times the signed volume of the tetrahedron (a, b, c, d): positive when
/// d lies on the side of plane abc that (b − a) × (c − a) points away from.
#[inline]
fn orient3d(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    (a - d).dot(&(b - d).cross(&(c - d)))
}

/// Sign of `x` with values within `tol` of zero treated as zero.
#[inline]
fn sign(x: f64, tol: f64) -> i8 {
    if x > tol {
        1
    } else if x < -tol {
        -1
    } else {
        0
    }
}

/// Largest coordinate extent of a set of points (the scale of tolerances).
fn extent(pts: &[&Vec3]) -> f64 {
    let mut lo = *pts[0];
    let mut hi = *pts[0];
    for p in &pts[1..] {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).max()
}

/// 2-D cross product (b − a) × (c − a).
#[inline]
fn orient2d(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether 2-D point p lies on segment ab, given that the three are collinear.
fn on_segment_2d(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> bool {
    p[0] >= a[0].min(b[0])
        && p[0] <= a[0].max(b[0])
        && p[1] >= a[1].min(b[1])
        && p[1] <= a[1].max(b[1])
}

/// Whether closed 2-D segments pq and ab meet (collinear overlaps included).
fn segments_meet_2d(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    let d1 = sign(orient2d(a, b, p), tol);
    let d2 = sign(orient2d(a, b, q), tol);
    let d3 = sign(orient2d(p, q, a), tol);
    let d4 = sign(orient2d(p, q, b), tol);
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && on_segment_2d(a, b, p))
        || (d2 == 0 && on_segment_2d(a, b, q))
        || (d3 == 0 && on_segment_2d(p, q, a))
        || (d4 == 0 && on_segment_2d(p, q, b))
}

/// Whether 2-D point p lies in the closed triangle abc (either orientation).
fn point_in_triangle_2d(p: [f64; 2], t: [[f64; 2]; 3], tol: f64) -> bool {
    let s = [
        sign(orient2d(t[0], t[1], p), tol),
        sign(orient2d(t[1], t[2], p), tol),
        sign(orient2d(t[2], t[0], p), tol),
    ];
    !(s.contains(&1) && s.contains(&-1))
}

/// Drop the coordinate along which `n` is largest, so that the plane with
/// normal `n` projects onto the other two without collapsing.
fn project(n: &Vec3) -> impl Fn(&Vec3) -> [f64; 2] {
    let a = n.abs();
    let drop = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    move |p: &Vec3| match drop {
        0 => [p.y, p.z],
        1 => [p.z, p.x],
        _ => [p.x, p.y],
    }
}

/// Whether the closed segment pq meets the closed triangle t.
///
/// Robust for the cases the mesh test meets: an end point on the triangle's
/// plane, the segment through an edge or vertex, and a segment lying in the
/// plane (decided in 2-D). Orientation determinants within 10⁻¹² of the
/// points' extent cubed count as zero.
pub fn segment_meets_triangle(p: &Vec3, q: &Vec3, t: &[Vec3; 3]) -> bool {
    let [a, b, c] = t;
    let scale = extent(&[p, q, a, b, c]);
    if scale == 0.0 {
        return true;
    }
    let tol = COPLANAR_EPS * scale.powi(3);
    let sp = sign(orient3d(a, b, c, p), tol);
    let sq = sign(orient3d(a, b, c, q), tol);
    if sp * sq > 0 {
        return false;
    }
    if sp == 0 && sq == 0 {
        // In the triangle's plane: a 2-D question.
        let n = (b - a).cross(&(c - a));
        let pr = project(&n);
        let (p2, q2) = (pr(p), pr(q));
        let t2 = [pr(a), pr(b), pr(c)];
        let tol2 = COPLANAR_EPS * scale * scale;
        return point_in_triangle_2d(p2, t2, tol2)
            || point_in_triangle_2d(q2, t2, tol2)
            || (0..3).any(|k| segments_meet_2d(p2, q2, t2[k], t2[(k + 1) % 3], tol2));
    }
    // The segment meets the plane in one point; the line pq passes through
    // the closed triangle iff it turns the same way around all three edges.
    let s = [
        sign(orient3d(p, q, a, b), tol),
        sign(orient3d(p, q, b, c), tol),
        sign(orient3d(p, q, c, a), tol),
    ];
    !(s.contains(&1) && s.contains(&-1))
}

/// Whether two closed triangles share at least one point (triangles with a
/// common vertex always do: use [`mesh_triangles_intersect`] for mesh faces).
pub fn triangles_intersect(t1: &[Vec3; 3], t2: &[Vec3; 3]) -> bool {
    // An edge test fails at once when its ends lie strictly on one side of
    // the other triangle's plane. With the tolerance of all six points (at
    // least that of any edge test's five), a triangle wholly on one side
    // fails all three of its edge tests, which are then skipped: the same
    // answer, faster.
    let scale = extent(&[&t1[0], &t1[1], &t1[2], &t2[0], &t2[1], &t2[2]]);
    let tol = COPLANAR_EPS * scale.powi(3);
    let one_side = |t: &[Vec3; 3], of: &[Vec3; 3]| {
        let s = t.map(|p| sign(orient3d(&of[0], &of[1], &of[2], &p), tol));
        s[0] != 0 && s[0] == s[1] && s[1] == s[2]
    };
    (!one_side(t1, t2) && (0..3).any(|k| segment_meets_triangle(&t1[k], &t1[(k + 1) % 3], t2)))
        || (!one_side(t2, t1)
            && (0..3).any(|k| segment_meets_triangle(&t2[k], &t2[(k + 1) % 3], t1)))
}

/// Whether mesh faces `f1` and `f2` (node ids, positions from `x`) meet
/// anywhere other than at the vertices and edge they share. Identical faces
/// are not an intersection.
pub fn mesh_triangles_intersect(f1: [u32; 3], f2: [u32; 3], x: impl Fn(u32) -> Vec3) -> bool {
    mesh_faces_intersect(f1, &f1.map(&x), f2, &f2.map(&x))
}

/// [`mesh_triangles_intersect`] with the faces' corner positions given
/// (`t1[k]` the position of node `f1[k]`): no allocation, for hot loops.
pub fn mesh_faces_intersect(f1: [u32; 3], t1: &[Vec3; 3], f2: [u32; 3], t2: &[Vec3; 3]) -> bool {
    // Corners of f1 that f2 shares, in f1's order, and where f2 has them.
    let mut shared = [(0usize, 0usize); 3];
    let mut n = 0;
    for (k1, v) in f1.iter().enumerate() {
        if let Some(k2) = f2.iter().position(|w| w == v) {
            shared[n] = (k1, k2);
            n += 1;
        }
    }
    match n {
        0 => triangles_intersect(t1, t2),
        1 => {
            // Far edges: the edge of each face that avoids the shared vertex.
            let (k1, k2) = shared[0];
            let (a, b) = (t1[(k1 + 1) % 3], t1[(k1 + 2) % 3]);
            let (c, d) = (t2[(k2 + 1) % 3], t2[(k2 + 2) % 3]);
            segment_meets_triangle(&a, &b, t2) || segment_meets_triangle(&c, &d, t1)
        }
        2 => {
            let (p, q) = (t1[shared[0].0], t1[shared[1].0]);
            // The third corner of each: the index the two shared ones miss.
            let a = t1[3 - shared[0].0 - shared[1].0];
            let b = t2[3 - shared[0].1 - shared[1].1];
            let scale = extent(&[&p, &q, &a, &b]);
            let tol = COPLANAR_EPS * scale.powi(3);
            if sign(orient3d(&p, &q, &a, &b), tol) != 0 {
                return false;
            }
            // Coplanar: same side of PQ means the two faces overlap.
            let e = q - p;
            e.cross(&(a - p)).dot(&e.cross(&(b - p))) > 0.0
        }
        _ => false,
    }
}

/// Axis-aligned bounding boxes `(lo, hi)` that overlap (closed boxes: touching
/// counts). The whole-mesh test and the strict updater screen pairs with it.
#[inline]
pub fn boxes_overlap(a: &(Vec3, Vec3), b: &(Vec3, Vec3)) -> bool {
    !(0..3).any(|k| a.1[k] < b.0[k] || b.1[k] < a.0[k])
}

/// Bounding box `(lo, hi)` of a triangle.
#[inline]
pub fn triangle_box(t: &[Vec3; 3]) -> (Vec3, Vec3) {
    (t[0].inf(&t[1]).inf(&t[2]), t[0].sup(&t[1]).sup(&t[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3::new(x, y, z)
    }

    /// Unit right triangle in the plane z = 0.
    fn base() -> [Vec3; 3] {
        [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(0.0, 1.0, 0.0)]
    }

    #[test]
    fn piercing_and_separate_triangles() {
        // A vertical triangle through the middle of the base.
        let pierce = [v(0.2, 0.2, -1.0), v(0.3, 0.2, 1.0), v(0.2, 0.3, 1.0)];
        assert!(triangles_intersect(&base(), &pierce));
        assert!(triangles_intersect(&pierce, &base()));
        // The same triangle moved beyond the hypotenuse: no contact.
        let off = pierce.map(|p| p + v(1.0, 1.0, 0.0));
        assert!(!triangles_intersect(&base(), &off));
        // Parallel planes.
        let above = base().map(|p| p + v(0.0, 0.0, 0.1));
        assert!(!triangles_intersect(&base(), &above));
        // Crossing planes, but the line of intersection misses one triangle.
        let miss = [v(2.0, 0.0, -1.0), v(2.0, 1.0, -1.0), v(2.0, 0.5, 1.0)];
        assert!(!triangles_intersect(&base(), &miss));
    }

    #[test]
    fn touching_counts_as_meeting() {
        // A vertex of the second triangle lies on the base's hypotenuse.
        let t = [v(0.5, 0.5, 0.0), v(1.0, 1.0, 1.0), v(1.0, 1.0, -1.0)];
        assert!(triangles_intersect(&base(), &t));
    }

    #[test]
    fn coplanar_triangles() {
        // Overlapping in the plane (edges cross).
        let over = [v(0.2, -0.5, 0.0), v(0.8, 0.8, 0.0), v(-0.5, 0.2, 0.0)];
        assert!(triangles_intersect(&base(), &over));
        // One inside the other (no edges cross).
        let inside = [v(0.1, 0.1, 0.0), v(0.3, 0.1, 0.0), v(0.1, 0.3, 0.0)];
        assert!(triangles_intersect(&base(), &inside));
        assert!(triangles_intersect(&inside, &base()));
        // Disjoint in the same plane.
        let apart = [v(1.0, 1.0, 0.0), v(2.0, 1.0, 0.0), v(1.0, 2.0, 0.0)];
        assert!(!triangles_intersect(&base(), &apart));
    }

    /// Positions for hand-made faces: node k at `pts[k]`.
    fn faces(pts: &[Vec3], f1: [u32; 3], f2: [u32; 3]) -> bool {
        mesh_triangles_intersect(f1, f2, |i| pts[i as usize])
    }

    #[test]
    fn shared_vertex_cases() {
        let p = v(0.0, 0.0, 0.0);
        // Two faces of a flat fan around node 0, separated by a gap: only the
        // shared vertex in common.
        let fan = [
            p,
            v(1.0, 0.0, 0.0),
            v(0.5, 0.9, 0.0),
            v(-1.0, 0.0, 0.0),
            v(-0.5, -0.9, 0.0),
        ];
        assert!(!faces(&fan, [0, 1, 2], [0, 3, 4]));
        // The second face folded back over the first (coplanar overlap).
        let folded = [
            p,
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.8, 0.1, 0.0),
            v(0.1, 0.8, 0.0),
        ];
        assert!(faces(&folded, [0, 1, 2], [0, 3, 4]));
        // A face through the other one, sharing a vertex (not coplanar).
        let through = [
            p,
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.6, 0.6, -0.5),
            v(0.6, 0.6, 0.5),
        ];
        assert!(faces(&through, [0, 1, 2], [0, 3, 4]));
        // The same, tilted so it passes beside the first face.
        let beside = [
            p,
            v(1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(-0.6, -0.6, -0.5),
            v(-0.6, -0.6, 0.5),
        ];
        assert!(!faces(&beside, [0, 1, 2], [0, 3, 4]));
        // The general test, which ignores ids, sees the shared vertex.
        assert!(triangles_intersect(
            &[fan[0], fan[1], fan[2]],
            &[fan[0], fan[3], fan[4]]
        ));
    }

    #[test]
    fn shared_edge_cases() {
        let pts = [
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(0.5, 1.0, 0.0),
            v(0.5, -1.0, 0.0),
            v(0.5, 0.5, 0.0),
            v(0.5, 0.5, 0.7),
        ];
        // Flat neighbours on opposite sides of the edge.
        assert!(!faces(&pts, [0, 1, 2], [1, 0, 3]));
        // Folded flat onto each other (same side, coplanar).
        assert!(faces(&pts, [0, 1, 2], [1, 0, 4]));
        // A sharp but not flat fold meets only along the edge.
        assert!(!faces(&pts, [0, 1, 2], [1, 0, 5]));
    }
}
