//! The integrated mean curvature M = ∮ H dA of a triangulated surface in the
//! edge (dihedral) form M = ½ Σ_edges l_e θ_e, with its exact local change for
//! a node move and a bond flip — what the area-difference elasticity reads.
//!
//! Why the edge form and not Σ_i A_i H_i from the curvature vectors: for a
//! polyhedron, ½ Σ l_e θ_e is exactly the first-order coefficient of the area
//! of its parallel surface (Steiner), A(±D/2) = A ± D M + O(D²), so 2DM *is*
//! the polyhedral bilayer's leaflet area difference, the quantity the ADE
//! model penalises; it needs no curvature vectors (any bending scheme, no
//! cached geometry), and a move or flip changes only the edges of the
//! triangles that contain the moved node or the flipped edge.
//!
//! Sign: θ_e is the signed angle between the outward normals of the edge's two
//! triangles, positive where the surface is convex, so a sphere has M = 4πR.
//!
//! The sum is kept in fixed point: each edge's l_e θ_e is rounded to a
//! multiple of 2⁻³⁶ and summed as an integer. Integer sums do not depend on
//! their order, so the running total after any sequence of moves and flips is
//! *exactly* the from-scratch total of the current mesh — a resumed run
//! recomputes it bit for bit without a checkpoint field, and the ADE energy
//! change is consistent with the totals to the last bit. (The rounding, at
//! most 2⁻³⁷ per edge, is many orders below the discretization error.)

use crate::mesh::{FlipTopology, Mesh, Vec3};

/// Fixed-point scale of one edge's l_e θ_e.
const SCALE: f64 = (1u64 << 36) as f64;

/// M in fixed point: Σ_e round(l_e θ_e · 2³⁶); M = ½ · sum / 2³⁶.
pub type FixedM = i64;

/// Convert a fixed-point edge sum to M = ½ Σ l_e θ_e.
#[inline]
pub fn fixed_to_m(q: FixedM) -> f64 {
    0.5 * q as f64 / SCALE
}

/// Whether the edge form is defined on `mesh` (every ring closed: closed
/// surfaces and periodic patches; a framed patch's rim edges have one triangle).
pub fn supports(mesh: &Mesh) -> bool {
    (0..mesh.n_nodes()).all(|i| mesh.ring_closed(i))
}

/// Position of node `n`, or `p` if `n` is the moved node.
#[inline(always)]
fn at(mesh: &Mesh, moved: Option<(usize, &Vec3)>, n: usize) -> Vec3 {
    match moved {
        Some((m, p)) if m == n => *p,
        _ => mesh.position(n),
    }
}

/// The node following `x` in `y`'s ring (so that (y, x, w) is a triangle).
#[inline]
fn next_in_ring(mesh: &Mesh, y: usize, x: usize) -> usize {
    let r = mesh.ring(y);
    let p = r
        .iter()
        .position(|&n| n as usize == x)
        .expect("next_in_ring: not bonded");
    r[if p + 1 == r.len() { 0 } else { p + 1 }] as usize
}

/// Fixed-point l θ of the edge a–b whose triangles are (a, b, c) and (b, a, d)
/// (both oriented outward). Always evaluated from the smaller id, so the same
/// edge gives the same bits from every caller.
#[inline]
fn term(
    mesh: &Mesh,
    moved: Option<(usize, &Vec3)>,
    a: usize,
    b: usize,
    c: usize,
    d: usize,
) -> FixedM {
    let (a, b, c, d) = if a < b { (a, b, c, d) } else { (b, a, d, c) };
    let xa = at(mesh, moved, a);
    let e = mesh.min_image(at(mesh, moved, b) - xa);
    let ec = mesh.min_image(at(mesh, moved, c) - xa);
    let ed = mesh.min_image(at(mesh, moved, d) - xa);
    // n1 = e × ec (triangle a, b, c); n2 = (−e) × (ed − e) = ed × e (triangle b, a, d).
    let n1 = e.cross(&ec);
    let n2 = ed.cross(&e);
    let l = e.norm();
    let theta = (n1.cross(&n2).dot(&e) / l).atan2(n1.dot(&n2));
    (l * theta * SCALE).round() as FixedM
}

/// M of `mesh` from scratch, in fixed point (every ring must be closed).
pub fn total_fixed(mesh: &Mesh) -> FixedM {
    let mut q: FixedM = 0;
    for a in 0..mesh.n_nodes() {
        let r = mesh.ring(a);
        let v = r.len();
        for p in 0..v {
            let b = r[p] as usize;
            if a < b {
                let c = r[if p + 1 == v { 0 } else { p + 1 }] as usize;
                let d = r[if p == 0 { v - 1 } else { p - 1 }] as usize;
                q += term(mesh, None, a, b, c, d);
            }
        }
    }
    q
}

/// M = ½ Σ l_e θ_e of `mesh` (every ring must be closed).
pub fn integrated_mean_curvature(mesh: &Mesh) -> f64 {
    fixed_to_m(total_fixed(mesh))
}

/// The edges a move of node `i` changes, each with its triangles' third
/// nodes: the spokes i–r[k] and the rim edges r[k]–r[k+1].
fn move_terms(mesh: &Mesh, i: usize, moved: Option<(usize, &Vec3)>) -> FixedM {
    let r = mesh.ring(i);
    let v = r.len();
    let mut q: FixedM = 0;
    for k in 0..v {
        let j = r[k] as usize;
        let jn = r[if k + 1 == v { 0 } else { k + 1 }] as usize;
        let jp = r[if k == 0 { v - 1 } else { k - 1 }] as usize;
        // Spoke i–j: triangles (i, j, jn) and (j, i, jp).
        q += term(mesh, moved, i, j, jn, jp);
        // Rim j–jn: triangle (j, jn, i) and the outer one (jn, j, w).
        q += term(mesh, moved, j, jn, i, next_in_ring(mesh, jn, j));
    }
    q
}

/// Exact fixed-point change of M when node `i` (closed ring) moves to `p`.
pub fn move_delta_fixed(mesh: &Mesh, i: usize, p: &Vec3) -> FixedM {
    move_terms(mesh, i, Some((i, p))) - move_terms(mesh, i, None)
}

/// Exact fixed-point change of M when edge i–j flips to k–l: the old
/// triangles (i, j, k), (i, l, j) become (i, l, k), (j, k, l); the flipped
/// edge and the quadrilateral's four sides change.
pub fn flip_delta_fixed(mesh: &Mesh, t: &FlipTopology) -> FixedM {
    let (i, j, k, l) = (t.i, t.j, t.k, t.l);
    // Third nodes of the outer triangles across the four sides.
    let w_jk = next_in_ring(mesh, k, j);
    let w_ki = next_in_ring(mesh, i, k);
    let w_il = next_in_ring(mesh, l, i);
    let w_lj = next_in_ring(mesh, j, l);
    let tm = |a, b, c, d| term(mesh, None, a, b, c, d);
    let before = tm(i, j, k, l)
        + tm(j, k, i, w_jk)
        + tm(k, i, j, w_ki)
        + tm(i, l, j, w_il)
        + tm(l, j, i, w_lj);
    let after = tm(k, l, j, i)
        + tm(j, k, l, w_jk)
        + tm(k, i, l, w_ki)
        + tm(i, l, k, w_il)
        + tm(l, j, k, w_lj);
    after - before
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;
    use std::f64::consts::PI;

    /// The edge form on icospheres: M → 4πR, within 0.2 % from 642 nodes
    /// (an inscribed polyhedron lies inside the sphere, so M < 4πR).
    #[test]
    fn sphere_has_m_4pi_r() {
        for (n, tol) in [(3, 0.01), (7, 0.002), (15, 0.0005)] {
            let r = 3.0;
            let mesh = icosphere(n, r).unwrap();
            let m = integrated_mean_curvature(&mesh);
            let rel = m / (4.0 * PI * r) - 1.0;
            assert!(rel.abs() < tol, "n = {n}: relative error {rel}");
        }
    }
}
