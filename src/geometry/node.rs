//! Geometry of one node from its 1-ring: the hot path of every move and flip.
//!
//! A node's quantities are sums over its triangles of per-triangle
//! contributions (a [`Corner`] each). Every triangle is computed by
//! [`triangle`] in the frame of its smallest node id, which yields all three
//! corners at once; the from-scratch path ([`node_geometry`]) and the
//! incremental path of [`super::Membrane`] both do that and fold a node's
//! corners in ring order with [`CornerSum`], so a cached value is
//! bit-identical to a recompute: the same floating-point operations in the
//! same order. (One evaluation serves the three nodes of a triangle: a move
//! evaluates each of the moved node's triangles once, not three times.)

use crate::mesh::{Boundary, Mesh, Vec3};

/// Geometric quantities attached to one node.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NodeGeom {
    /// Mixed-Voronoi area A_i (Meyer et al.): sums exactly to the surface area.
    pub area: f64,
    /// Node share of the enclosed volume (only the sum is physical).
    pub volume: f64,
    /// Curvature vector K_i = 2H_i n_i (outward on a sphere); zero on rim nodes.
    pub curvature: Vec3,
    /// Area-weighted normal Σ_T (e1 × e2) over the node's triangles (twice the
    /// vector area; not normalised).
    pub normal: Vec3,
    /// Unit bending energy ½ A_i |K_i|² (zero on rim nodes).
    pub unit_bending: f64,
}

impl NodeGeom {
    /// Outward unit normal (zero vector if undefined).
    pub fn unit_normal(&self) -> Vec3 {
        let n = self.normal.norm();
        if n > 0.0 {
            self.normal / n
        } else {
            Vec3::zeros()
        }
    }

    /// Signed mean curvature 2H = K · n̂.
    pub fn mean_curvature2(&self) -> f64 {
        self.curvature.dot(&self.unit_normal())
    }

    /// Bending energy per unit κ with spontaneous curvature c0:
    /// ½ A |K − c0 n̂|², equal to ½ A |K|² at c0 = 0 and to ½ A (2H − c0)² when
    /// K is parallel to the normal (it avoids a jump between the two forms).
    #[inline]
    pub fn helfrich(&self, c0: f64) -> f64 {
        if c0 == 0.0 {
            self.unit_bending
        } else {
            0.5 * self.area * (self.curvature - self.unit_normal() * c0).norm_squared()
        }
    }
}

/// One triangle's contribution to one of its corners. A node's ring slot `k`
/// is the triangle (node, ring[k], ring[k + 1]).
///
/// Stored as eight lanes `[share, cone, −kvec, cross]` (mixed-area share;
/// cone volume share times 3, 0 in periodic boxes; minus `a cot β + b cot α`
/// for edge vectors `a`, `b` from the corner; twice the vector area), so that
/// folding corners is four packed additions; one corner per cache line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(64))]
pub(crate) struct Corner(pub(crate) [[f64; 2]; 4]);

impl Corner {
    #[inline(always)]
    fn new(share: f64, cone: f64, kvec: &Vec3, cross: &Vec3) -> Corner {
        // Stored negated: adding −k is bit for bit subtracting k.
        Corner([
            [share, cone],
            [-kvec.x, -kvec.y],
            [-kvec.z, cross.x],
            [cross.y, cross.z],
        ])
    }
}

/// All three corners of the counter-clockwise triangle (u, v, w), computed
/// once from u's frame with edge vectors `e_uv = x_v − x_u`, `e_uw = x_w − x_u`,
/// returned in the order (u's, v's, w's). `with_cone` is false in periodic
/// boxes, where positions are wrapped and the cone from the origin means nothing.
#[inline(always)]
pub(crate) fn triangle(xu: &Vec3, e_uv: &Vec3, e_uw: &Vec3, with_cone: bool) -> [Corner; 3] {
    let e_vw = e_uw - e_uv;
    let cross = e_uv.cross(e_uw);
    let two_area = cross.norm();
    let inv = 1.0 / two_area;
    // Cosine-like dot products of the two edges at each vertex.
    let dot_u = e_uv.dot(e_uw);
    let dot_v = -e_uv.dot(&e_vw);
    let dot_w = e_uw.dot(&e_vw);
    let (cot_u, cot_v, cot_w) = (dot_u * inv, dot_v * inv, dot_w * inv);
    // Mixed area (Meyer et al. 2003): Voronoi shares for a non-obtuse
    // triangle, else half of it to the obtuse vertex and a quarter to each
    // other one, so that shares stay positive and sum to the triangle's area.
    // About half the triangles of a fluid membrane are obtuse, so both forms
    // are computed and selected without branches (the same values as
    // branching: only the choice is made differently).
    let (half, quarter) = (0.25 * two_area, 0.125 * two_area);
    let (l_uv, l_uw, l_vw) = (
        e_uv.norm_squared(),
        e_uw.norm_squared(),
        e_vw.norm_squared(),
    );
    let voronoi = [
        0.125 * (cot_v * l_uw + cot_w * l_uv),
        0.125 * (cot_u * l_vw + cot_w * l_uv),
        0.125 * (cot_u * l_vw + cot_v * l_uw),
    ];
    // Which form applies, as a table row: the first obtuse vertex in the
    // order u, v, w (0–2), or none (3), found as the lowest set bit. NaN
    // compares false, as with branches: a degenerate triangle takes the
    // Voronoi form. (Float selects or an if-chain compile to branches or a
    // jump table; this stays branch-free.)
    let (ou, ov, ow) = (dot_u < 0.0, dot_v < 0.0, dot_w < 0.0);
    let row = ((ou as u32) | (ov as u32) << 1 | (ow as u32) << 2 | 8).trailing_zeros() as usize;
    let forms = [
        [half, quarter, quarter],
        [quarter, half, quarter],
        [quarter, quarter, half],
        voronoi,
    ];
    let share = forms[row];
    // The triangle's cone from the origin, (1/3) A_T (x_T · n̂_T), shared in
    // proportion to the mixed-area parts (stored times 3).
    let height = if with_cone { xu.dot(&cross) * inv } else { 0.0 };
    // Each edge is weighted by the cotangent of the angle opposite it.
    let kvec = [
        e_uv * cot_w + e_uw * cot_v,
        e_vw * cot_u - e_uv * cot_w,
        -(e_uw * cot_v + e_vw * cot_u),
    ];
    std::array::from_fn(|k| Corner::new(share[k], share[k] * height, &kvec[k], &cross))
}

/// The corners of triangle `ids` (counter-clockwise) at positions `pos`,
/// written to `out` in the order of `ids`. The triangle is always computed
/// from the frame of its smallest node id, so each of its three nodes gets
/// the same numbers whichever ring it is read from and whichever node moved.
#[inline(always)]
pub(crate) fn triangle_at<const PERIODIC: bool>(
    mesh: &Mesh,
    ids: [u32; 3],
    pos: [&Vec3; 3],
    out: [&mut Corner; 3],
) {
    // r: where the smallest id sits. Which one it is looks random to the
    // branch predictor, so the rotation is done by indexing, not branching.
    let (a, b, c) = (ids[0], ids[1], ids[2]);
    let r = if a < b {
        if a < c {
            0
        } else {
            2
        }
    } else if b < c {
        1
    } else {
        2
    };
    // (u, v, w): the rotation of the input order that starts at r.
    let ring = [pos[0], pos[1], pos[2], pos[0], pos[1]];
    let (xu, xv, xw) = (ring[r], ring[r + 1], ring[r + 2]);
    let t = triangle(
        xu,
        &edge::<PERIODIC>(mesh, xu, xv),
        &edge::<PERIODIC>(mesh, xu, xw),
        !PERIODIC,
    );
    // Rotated slot j is input slot (j + r) mod 3: each corner is stored
    // straight through the selected reference.
    const TO: [[usize; 3]; 3] = [[0, 1, 2], [1, 2, 0], [2, 0, 1]];
    for (c, &k) in t.into_iter().zip(&TO[r]) {
        *out[k] = c;
    }
}

/// Running sum of a node's corners, folded in ring order starting from zero
/// (the order fixes the rounding, so every path must fold the same way).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct CornerSum([[f64; 2]; 4]);

impl CornerSum {
    /// Add the next corner in ring order.
    #[inline(always)]
    pub(crate) fn add(&mut self, c: &Corner) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_add_pd, _mm_load_pd, _mm_loadu_pd, _mm_storeu_pd};
            // Four packed additions (the compiler's own vectorization pairs
            // the lanes badly here). Per lane this is the plain f64 addition.
            for (s, x) in self.0.iter_mut().zip(&c.0) {
                // SAFETY: SSE2 is part of x86_64; both pointers address two
                // f64s, and `x` is 16-byte aligned (Corner is 64-aligned and
                // its pairs sit at multiples of 16 bytes).
                unsafe {
                    let sum = _mm_add_pd(_mm_loadu_pd(s.as_ptr()), _mm_load_pd(x.as_ptr()));
                    _mm_storeu_pd(s.as_mut_ptr(), sum);
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        for (s, x) in self.0.iter_mut().zip(&c.0) {
            s[0] += x[0];
            s[1] += x[1];
        }
    }

    /// Add a run of consecutive corners.
    #[inline(always)]
    pub(crate) fn add_all(&mut self, cs: &[Corner]) {
        for c in cs {
            self.add(c);
        }
    }

    /// The node geometry; curvature only for closed rings.
    #[inline]
    pub(crate) fn finish(self, closed: bool) -> NodeGeom {
        let [[area, cone], [kx, ky], [kz, nx], [ny, nz]] = self.0;
        let (curvature, unit_bending) = if closed && area > 0.0 {
            let kv = Vec3::new(kx, ky, kz) / (2.0 * area);
            (kv, 0.5 * area * kv.norm_squared())
        } else {
            (Vec3::zeros(), 0.0)
        };
        NodeGeom {
            area,
            volume: cone / 3.0,
            curvature,
            normal: Vec3::new(nx, ny, nz),
            unit_bending,
        }
    }
}

/// Whether positions live in a periodic box (edge vectors use the minimum image).
#[inline(always)]
pub(crate) fn is_periodic(mesh: &Mesh) -> bool {
    matches!(mesh.boundary, Boundary::Periodic { .. })
}

/// Edge vector `to − from`, with the minimum image in a periodic box.
/// `PERIODIC` is a constant so that the hot paths carry no boundary test.
#[inline(always)]
pub(crate) fn edge<const PERIODIC: bool>(mesh: &Mesh, from: &Vec3, to: &Vec3) -> Vec3 {
    let d = to - from;
    if PERIODIC {
        mesh.min_image(d)
    } else {
        d
    }
}

/// Number of ring slots (triangles) of node `i`: its valence for a closed
/// ring, one less for an open fan.
#[inline(always)]
pub(crate) fn slot_count(mesh: &Mesh, i: usize) -> usize {
    let v = mesh.rings[i].len();
    if mesh.ring_closed(i) {
        v
    } else {
        v - 1
    }
}

/// Call `f(corner)` for each of node `i`'s ring slots in order, with node
/// `moved` (if any) at `moved_pos` instead of its stored position.
#[inline(always)]
pub(crate) fn for_each_corner(
    mesh: &Mesh,
    i: usize,
    moved: Option<(usize, &Vec3)>,
    f: impl FnMut(Corner),
) {
    if is_periodic(mesh) {
        for_each_corner_in::<true>(mesh, i, moved, f);
    } else {
        for_each_corner_in::<false>(mesh, i, moved, f);
    }
}

#[inline(always)]
fn for_each_corner_in<const P: bool>(
    mesh: &Mesh,
    i: usize,
    moved: Option<(usize, &Vec3)>,
    mut f: impl FnMut(Corner),
) {
    let pos_of = |n: usize| -> &Vec3 {
        match moved {
            Some((m, p)) if m == n => p,
            _ => &mesh.pos[n],
        }
    };
    let ring = &mesh.rings[i];
    let v = ring.len();
    // The other two corners of each triangle belong to other nodes.
    let (mut c, mut others) = (Corner::default(), [Corner::default(); 2]);
    for k in 0..slot_count(mesh, i) {
        let (a, b) = (ring[k], if k + 1 == v { ring[0] } else { ring[k + 1] });
        let [o1, o2] = &mut others;
        triangle_at::<P>(
            mesh,
            [i as u32, a, b],
            [pos_of(i), pos_of(a as usize), pos_of(b as usize)],
            [&mut c, o1, o2],
        );
        f(c);
    }
}

/// Compute node `i`'s geometry from its ring, with node `moved` (if any)
/// temporarily at `moved_pos` instead of its stored position.
#[inline]
pub fn node_geometry(mesh: &Mesh, i: usize, moved: Option<(usize, &Vec3)>) -> NodeGeom {
    let mut s = CornerSum::default();
    for_each_corner(mesh, i, moved, |c| s.add(&c));
    s.finish(mesh.ring_closed(i))
}
