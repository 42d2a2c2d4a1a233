//! Geometry of one node from its 1-ring: the hot path of every move and flip.
//!
//! A node's quantities are sums over its triangles of per-triangle
//! contributions (a [`Corner`] each). Every triangle is computed by
//! [`triangle_lanes`] in the frame of its smallest node id, which yields all
//! three corners at once (for one triangle, or for two in the lanes of an
//! [`F2`], or four in an [`F4`] on AVX, with the same bits); the from-scratch path ([`node_geometry`]) and the
//! incremental path of [`super::Membrane`] both do that and fold a node's
//! corners in ring order with [`CornerSum`], so a cached value is
//! bit-identical to a recompute: the same floating-point operations in the
//! same order. (One evaluation serves the three nodes of a triangle: a move
//! evaluates each of the moved node's triangles once, not three times.)
//!
//! A triangle's normal (its [`Cross`]) is kept apart from its corners: only
//! Helfrich terms with c0 ≠ 0 and readers of [`NodeGeom::normal`] need it, so
//! the corners that every move re-folds stay small.

#[cfg(target_arch = "x86_64")]
use super::lanes::F4;
use super::lanes::{Lane, F2};
use crate::mesh::{Boundary, Mesh, Vec3};

/// Geometric quantities attached to one node. The three that every update
/// sums into the totals come first, in one 24-byte run (`repr(C)` keeps the
/// order), so reading them for a random node usually touches one cache line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct NodeGeom {
    /// Mixed-Voronoi area A_i (Meyer et al.): sums exactly to the surface area.
    pub area: f64,
    /// Node share of the enclosed volume (only the sum is physical).
    pub volume: f64,
    /// Unit bending energy ½ A_i |K_i|² (zero on rim nodes).
    pub unit_bending: f64,
    /// Curvature vector K_i = 2H_i n_i (outward on a sphere); zero on rim nodes.
    pub curvature: Vec3,
    /// Area-weighted normal Σ_T (e1 × e2) over the node's triangles (twice the
    /// vector area; not normalised).
    pub normal: Vec3,
}

impl NodeGeom {
    /// Outward unit normal (zero vector if undefined).
    pub fn unit_normal(&self) -> Vec3 {
        unit(&self.normal)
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
            helfrich_with(self.area, &self.curvature, &self.normal, c0)
        }
    }
}

/// One triangle's contribution to one of its corners. A node's ring slot `k`
/// is the triangle (node, ring[k], ring[k + 1]).
///
/// Stored as six lanes `[share, cone, −kvec, 0]` (mixed-area share; cone
/// volume share times 3, 0 in periodic boxes; minus `a cot β + b cot α` for
/// edge vectors `a`, `b` from the corner; a zero pad), so that folding
/// corners is three packed additions on 16-byte aligned pairs. (With the
/// triangle's normal in two more lanes a corner filled a cache line; a move
/// re-folds some forty corners of random nodes, so the bytes count.)
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(16))]
pub(crate) struct Corner(pub(crate) [[f64; 2]; 3]);

/// A triangle's `e_uv × e_uw` in the frame of its smallest node id (twice
/// its vector area), the same for its three corners; a node's
/// area-weighted normal is the sum over its ring slots, in slot order.
pub(crate) type Cross = [f64; 3];

/// The sum of a node's slot crosses in ring order from zero, lane by lane.
#[inline(always)]
pub(crate) fn fold_crosses<'a>(xs: impl IntoIterator<Item = &'a Cross>) -> Vec3 {
    let mut n = [0.0; 3];
    for x in xs {
        n[0] += x[0];
        n[1] += x[1];
        n[2] += x[2];
    }
    Vec3::new(n[0], n[1], n[2])
}

/// A 3-vector of lanes (one coordinate per field, each holding one or two
/// triangles' values).
type V3<T> = [T; 3];

#[inline(always)]
fn sub3<T: Lane>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a · b` summed as nalgebra does for 3-vectors: (x + y) + z.
#[inline(always)]
fn dot3<T: Lane>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross3<T: Lane>(a: &V3<T>, b: &V3<T>) -> V3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn scale<T: Lane>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a s + b t`, component by component.
#[inline(always)]
fn combine<T: Lane>(a: &V3<T>, s: T, b: &V3<T>, t: T) -> V3<T> {
    [
        a[0] * s + b[0] * t,
        a[1] * s + b[1] * t,
        a[2] * s + b[2] * t,
    ]
}

/// All three corners of the counter-clockwise triangle (u, v, w), computed
/// once from u's frame with edge vectors `e_uv = x_v − x_u`, `e_uw = x_w − x_u`,
/// returned in the order (u's, v's, w's) as the six lanes of a [`Corner`],
/// with the triangle's cross product.
/// `with_cone` is false in periodic boxes, where positions are wrapped and
/// the cone from the origin means nothing. Generic over [`Lane`] so that one
/// source serves one triangle or two at once, with the same bits.
#[inline(always)]
fn triangle_lanes<T: Lane>(
    xu: &V3<T>,
    e_uv: &V3<T>,
    e_uw: &V3<T>,
    with_cone: bool,
) -> ([[T; 6]; 3], V3<T>) {
    let e_vw = sub3(e_uw, e_uv);
    let cross = cross3(e_uv, e_uw);
    // |cross|: nalgebra's norm adds the squares to 0.0 first, which changes
    // no bits of a sum of squares (it is never −0).
    let two_area = dot3(&cross, &cross).sqrt();
    let inv = T::splat(two_area, 1.0) / two_area;
    // Cosine-like dot products of the two edges at each vertex.
    let dot_u = dot3(e_uv, e_uw);
    let dot_v = -dot3(e_uv, &e_vw);
    let dot_w = dot3(e_uw, &e_vw);
    let (cot_u, cot_v, cot_w) = (dot_u * inv, dot_v * inv, dot_w * inv);
    // Mixed area (Meyer et al. 2003): Voronoi shares for a non-obtuse
    // triangle, else half of it to the obtuse vertex and a quarter to each
    // other one, so that shares stay positive and sum to the triangle's area.
    // About half the triangles of a fluid membrane are obtuse, so both forms
    // are computed and selected without branches.
    let (half, quarter) = (
        T::splat(two_area, 0.25) * two_area,
        T::splat(two_area, 0.125) * two_area,
    );
    let (l_uv, l_uw, l_vw) = (dot3(e_uv, e_uv), dot3(e_uw, e_uw), dot3(&e_vw, &e_vw));
    let eighth = T::splat(two_area, 0.125);
    let voronoi = [
        eighth * (cot_v * l_uw + cot_w * l_uv),
        eighth * (cot_u * l_vw + cot_w * l_uv),
        eighth * (cot_u * l_vw + cot_v * l_uw),
    ];
    // The half share goes to the first obtuse vertex in the order u, v, w
    // (a degenerate triangle may have more than one; NaN compares false,
    // so it takes the Voronoi form); any obtuse vertex gives the others a
    // quarter.
    let ou = dot_u.negative_mask();
    let ov = T::and_not(dot_v.negative_mask(), ou);
    let ow = T::and_not(T::and_not(dot_w.negative_mask(), ou), ov);
    let any = T::or(T::or(ou, ov), ow);
    // (Written out, not `array::from_fn`: a generic helper that is not
    // inlined would leave the `F4` operations in it as calls.)
    let share_of =
        |first: T::Mask, voronoi: T| T::select(first, half, T::select(any, quarter, voronoi));
    let share = [
        share_of(ou, voronoi[0]),
        share_of(ov, voronoi[1]),
        share_of(ow, voronoi[2]),
    ];
    // The triangle's cone from the origin, (1/3) A_T (x_T · n̂_T), shared in
    // proportion to the mixed-area parts (stored times 3).
    let height = if with_cone {
        dot3(xu, &cross) * inv
    } else {
        T::splat(two_area, 0.0)
    };
    // Each edge is weighted by the cotangent of the angle opposite it
    // (stored negated: adding −k is bit for bit subtracting k).
    let k_u = combine(e_uv, cot_w, e_uw, cot_v);
    let k_v = sub3(&scale(&e_vw, cot_u), &scale(e_uv, cot_w));
    let w = combine(e_uw, cot_v, &e_vw, cot_u);
    let k_w = [-w[0], -w[1], -w[2]];
    let corner = |s: T, k: &V3<T>| [s, s * height, -k[0], -k[1], -k[2], T::splat(s, 0.0)];
    let corners = [
        corner(share[0], &k_u),
        corner(share[1], &k_v),
        corner(share[2], &k_w),
    ];
    (corners, cross)
}

/// The corners of lane `lane` of a [`triangle_lanes`] result.
#[inline(always)]
fn corners_of<T: Lane>(t: &[[T; 6]; 3], lane: usize) -> [Corner; 3] {
    t.map(|c| corner_of(&c, lane))
}

/// Lane `lane` of one corner's six lanes.
#[inline(always)]
fn corner_of<T: Lane>(c: &[T; 6], lane: usize) -> Corner {
    Corner([
        T::pair(c[0], c[1], lane),
        T::pair(c[2], c[3], lane),
        T::pair(c[4], c[5], lane),
    ])
}

/// The cross product of lane `lane` of a [`triangle_lanes`] result.
#[inline(always)]
fn cross_of<T: Lane>(x: &V3<T>, lane: usize) -> Cross {
    let [a, _] = T::pair(x[0], x[1], lane);
    let [b, c] = T::pair(x[1], x[2], lane);
    [a, b, c]
}

/// A triangle set up in the frame of its smallest node id `u`: the rotation
/// `r` of the input order that starts at u, u's position and its two edges.
struct Frame {
    r: usize,
    xu: Vec3,
    e_uv: Vec3,
    e_uw: Vec3,
}

impl Frame {
    /// Always the frame of the smallest id, so each of the triangle's three
    /// nodes gets the same numbers whichever ring it is read from and
    /// whichever node moved.
    #[inline(always)]
    fn of<const PERIODIC: bool>(mesh: &Mesh, ids: [u32; 3], pos: [&Vec3; 3]) -> Frame {
        let (r, [xu, xv, xw]) = Frame::rotation(ids, pos);
        Frame {
            r,
            xu: *xu,
            e_uv: edge::<PERIODIC>(mesh, xu, xv),
            e_uw: edge::<PERIODIC>(mesh, xu, xw),
        }
    }

    /// The rotation `r` that starts at the smallest id, and the positions
    /// of (u, v, w).
    #[inline(always)]
    fn rotation(ids: [u32; 3], pos: [&Vec3; 3]) -> (usize, [&Vec3; 3]) {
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
        let ring = [pos[0], pos[1], pos[2], pos[0], pos[1]];
        (r, [ring[r], ring[r + 1], ring[r + 2]])
    }

    /// Store the corners (u's, v's, w's) to `out` in the input order: rotated
    /// slot j is input slot (j + r) mod 3, each corner stored straight
    /// through the selected reference.
    #[inline(always)]
    fn store(&self, corners: [Corner; 3], out: [&mut Corner; 3]) {
        const TO: [[usize; 3]; 3] = [[0, 1, 2], [1, 2, 0], [2, 0, 1]];
        for (c, &k) in corners.into_iter().zip(&TO[self.r]) {
            *out[k] = c;
        }
    }
}

/// The corners of triangle `ids` (counter-clockwise) at positions `pos`,
/// written to `out` in the order of `ids` (see [`Frame::of`]); returns the
/// triangle's cross product.
#[inline(always)]
pub(crate) fn triangle_at<const PERIODIC: bool>(
    mesh: &Mesh,
    ids: [u32; 3],
    pos: [&Vec3; 3],
    out: [&mut Corner; 3],
) -> Cross {
    let f = Frame::of::<PERIODIC>(mesh, ids, pos);
    let (t, x) = triangle_lanes::<f64>(&f.xu.into(), &f.e_uv.into(), &f.e_uw.into(), !PERIODIC);
    f.store(corners_of(&t, 0), out);
    cross_of(&x, 0)
}

/// [`triangle_at`] for two triangles at once, one per lane of an [`F2`]:
/// the same bits as two calls, in about half the arithmetic instructions.
#[inline(always)]
pub(crate) fn triangle_pair_at<const PERIODIC: bool>(
    mesh: &Mesh,
    ids: [[u32; 3]; 2],
    pos: [[&Vec3; 3]; 2],
    out: [[&mut Corner; 3]; 2],
) -> [Cross; 2] {
    let f = [
        Frame::of::<PERIODIC>(mesh, ids[0], pos[0]),
        Frame::of::<PERIODIC>(mesh, ids[1], pos[1]),
    ];
    let pack = |p: &Vec3, q: &Vec3| [F2::new(p.x, q.x), F2::new(p.y, q.y), F2::new(p.z, q.z)];
    let (t, x) = triangle_lanes::<F2>(
        &pack(&f[0].xu, &f[1].xu),
        &pack(&f[0].e_uv, &f[1].e_uv),
        &pack(&f[0].e_uw, &f[1].e_uw),
        !PERIODIC,
    );
    let [out0, out1] = out;
    f[0].store(corners_of(&t, 0), out0);
    f[1].store(corners_of(&t, 1), out1);
    [cross_of(&x, 0), cross_of(&x, 1)]
}

/// [`triangle_at`] for four consecutive triangles of the fan around node
/// `i` at `xi`, one per lane of an [`F4`]: triangle t is (i, fan[t],
/// fan[t + 1]), its corners go to `own[t]` (i's), `before[t]` (fan[t]'s)
/// and `after[t]` (fan[t + 1]'s), its cross to `cross[t]` if given (only
/// some c0 ≠ 0 needs them). Compact arguments, since this is a call: the
/// same bits as four [`triangle_at`] calls.
///
/// Compiled with AVX as a function of its own: inlined into the large move
/// preview, some AVX intrinsics stayed calls.
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn triangle_quad_at<const PERIODIC: bool>(
    mesh: &Mesh,
    i: u32,
    xi: &Vec3,
    fan: [u32; 5],
    own: &mut [Corner; 4],
    before: &mut [Corner; 4],
    after: &mut [Corner; 4],
    cross: Option<&mut [Cross; 4]>,
) {
    use std::arch::x86_64::*;
    let pack = |v: [&Vec3; 4]| {
        // SAFETY: the caller guarantees AVX (this function's contract).
        let c = |k: usize| unsafe { F4::new([v[0][k], v[1][k], v[2][k], v[3][k]]) };
        [c(0), c(1), c(2)]
    };
    let p = &mesh.pos;
    let ids: [_; 4] = std::array::from_fn(|t| [i, fan[t], fan[t + 1]]);
    let xs = fan.map(|n| &p[n as usize]);
    let pos: [_; 4] = std::array::from_fn(|t| [xi, xs[t], xs[t + 1]]);
    let rot: [_; 4] = std::array::from_fn(|t| Frame::rotation(ids[t], pos[t]));
    let rots = rot.map(|(r, _)| r);
    let at = |k: usize| pack(rot.map(|(_, x)| x[k]));
    let xu = at(0);
    // Without a box an edge is a plain difference, lane by lane the
    // scalar one; a periodic edge takes its minimum image in `Frame::of`.
    let (e_uv, e_uw) = if PERIODIC {
        // From the rotated positions above, as `Frame::of` takes them.
        let edges = |k: usize| rot.map(|(_, x)| edge::<PERIODIC>(mesh, x[0], x[k]));
        let (uv, uw) = (edges(1), edges(2));
        (pack(uv.each_ref()), pack(uw.each_ref()))
    } else {
        (sub3(&at(1), &xu), sub3(&at(2), &xu))
    };
    let (t, x) = triangle_lanes::<F4>(&xu, &e_uv, &e_uw, !PERIODIC);
    // Each corner's six values, from six registers of four lanes to one
    // corner per lane: a 4 × 4 transpose for the first four, an interleave
    // with the zero pad for the last two; then stored straight to the
    // rotated slot (see `Frame::store`). Shuffles only move bits.
    const TO: [[usize; 3]; 3] = [[0, 1, 2], [1, 2, 0], [2, 0, 1]];
    let ptr = |c: &mut Corner| c as *mut Corner as *mut f64;
    let out: [_; 4] =
        std::array::from_fn(|t| [ptr(&mut own[t]), ptr(&mut before[t]), ptr(&mut after[t])]);
    for (c, v) in t.iter().enumerate() {
        let r: [__m256d; 6] = std::array::from_fn(|k| v[k].raw());
        let (t0, t1) = (
            _mm256_unpacklo_pd(r[0], r[1]),
            _mm256_unpackhi_pd(r[0], r[1]),
        );
        let (t2, t3) = (
            _mm256_unpacklo_pd(r[2], r[3]),
            _mm256_unpackhi_pd(r[2], r[3]),
        );
        let (lo, hi) = (
            _mm256_unpacklo_pd(r[4], r[5]),
            _mm256_unpackhi_pd(r[4], r[5]),
        );
        let heads = [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ];
        let tails = [
            _mm256_castpd256_pd128(lo),
            _mm256_castpd256_pd128(hi),
            _mm256_extractf128_pd::<1>(lo),
            _mm256_extractf128_pd::<1>(hi),
        ];
        for lane in 0..4 {
            let dst = out[lane][TO[rots[lane]][c]];
            // SAFETY: `dst` is a `&mut Corner`: six f64s.
            unsafe {
                _mm256_storeu_pd(dst, heads[lane]);
                _mm_storeu_pd(dst.add(4), tails[lane]);
            }
        }
    }
    if let Some(xs) = cross {
        for (lane, xo) in xs.iter_mut().enumerate() {
            *xo = cross_of(&x, lane);
        }
    }
}

/// Running sum of a node's corners, folded in ring order starting from zero
/// (the order fixes the rounding, so every path must fold the same way).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct CornerSum([[f64; 2]; 3]);

impl CornerSum {
    /// Add the next corner in ring order.
    #[inline(always)]
    pub(crate) fn add(&mut self, c: &Corner) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_add_pd, _mm_load_pd, _mm_loadu_pd, _mm_storeu_pd};
            // Three packed additions (the compiler's own vectorization pairs
            // the lanes badly here). Per lane this is the plain f64 addition.
            for (s, x) in self.0.iter_mut().zip(&c.0) {
                // SAFETY: SSE2 is part of x86_64; both pointers address two
                // f64s, and `x` is 16-byte aligned (Corner is 16-aligned and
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

    /// The node's cached quantities, curvature only for closed rings, with
    /// spontaneous curvature `c0`. With c0 ≠ 0 the Helfrich term also needs
    /// the normal: the caller sets it with [`NodeCache::set_spontaneous`]
    /// (folding the normal only then keeps the common path short).
    #[inline(always)]
    pub(crate) fn finish(self, closed: bool, c0: f64) -> NodeCache {
        let [[area, cone], [kx, ky], [kz, _]] = self.0;
        let (curvature, unit_bending) = if closed && area > 0.0 {
            let kv = Vec3::new(kx, ky, kz) / (2.0 * area);
            (kv, 0.5 * area * kv.norm_squared())
        } else {
            (Vec3::zeros(), 0.0)
        };
        NodeCache {
            area,
            volume: cone / 3.0,
            unit_bending,
            // Right for c0 = 0; else replaced by `set_spontaneous`.
            helf: unit_bending,
            c0,
            curvature,
        }
    }
}

/// ½ A |K − c0 n̂| for a node of area `area`, curvature vector `k` and
/// area-weighted normal `normal` (see [`NodeGeom::helfrich`]).
#[inline]
fn helfrich_with(area: f64, k: &Vec3, normal: &Vec3, c0: f64) -> f64 {
    0.5 * area * (k - unit(normal) * c0).norm_squared()
}

/// `n / |n|`, or zero if `n` is.
#[inline]
fn unit(n: &Vec3) -> Vec3 {
    let len = n.norm();
    if len > 0.0 {
        n / len
    } else {
        Vec3::zeros()
    }
}

/// What every move and flip reads and writes for a node it touches, in one
/// cache line: its [`NodeGeom`] without the normal, its Helfrich term and
/// its spontaneous curvature. (As three arrays these were three cache
/// misses per node; the normal is folded from the slot crosses on demand.)
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub(crate) struct NodeCache {
    /// Mixed-Voronoi area.
    pub(crate) area: f64,
    /// Node share of the enclosed volume.
    pub(crate) volume: f64,
    /// ½ A |K|².
    pub(crate) unit_bending: f64,
    /// ½ A |K − c0 n̂|² ([`NodeGeom::helfrich`]).
    pub(crate) helf: f64,
    /// Spontaneous curvature.
    pub(crate) c0: f64,
    /// Curvature vector.
    pub(crate) curvature: Vec3,
}

impl NodeCache {
    /// Set the Helfrich term of a node with c0 ≠ 0 from its area-weighted
    /// normal `normal`. Out of line: most scenes have c0 = 0 everywhere, and
    /// callers test `c0 != 0.0` before folding the normal.
    #[cold]
    #[inline(never)]
    pub(crate) fn set_spontaneous(&mut self, normal: Vec3) {
        self.helf = helfrich_with(self.area, &self.curvature, &normal, self.c0);
    }

    /// The public geometry, with the area-weighted normal `normal`.
    #[inline]
    pub(crate) fn geometry(&self, normal: Vec3) -> NodeGeom {
        NodeGeom {
            area: self.area,
            volume: self.volume,
            unit_bending: self.unit_bending,
            curvature: self.curvature,
            normal,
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

/// Call `f(corner, cross)` for each of node `i`'s ring slots in order, with
/// node `moved` (if any) at `moved_pos` instead of its stored position.
#[inline(always)]
pub(crate) fn for_each_corner(
    mesh: &Mesh,
    i: usize,
    moved: Option<(usize, &Vec3)>,
    f: impl FnMut(Corner, Cross),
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
    mut f: impl FnMut(Corner, Cross),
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
        let x = triangle_at::<P>(
            mesh,
            [i as u32, a, b],
            [pos_of(i), pos_of(a as usize), pos_of(b as usize)],
            [&mut c, o1, o2],
        );
        f(c, x);
    }
}

/// Node `i`'s area-weighted normal from its positions: each slot's cross
/// product computed as [`triangle_lanes`] does (in the frame of the
/// triangle's smallest id, with the same operations), folded in slot order,
/// so it has the bits of the normal [`node_geometry`] gives.
pub(crate) fn node_normal(mesh: &Mesh, i: usize) -> Vec3 {
    if is_periodic(mesh) {
        node_normal_in::<true>(mesh, i)
    } else {
        node_normal_in::<false>(mesh, i)
    }
}

fn node_normal_in<const P: bool>(mesh: &Mesh, i: usize) -> Vec3 {
    let ring = &mesh.rings[i];
    let v = ring.len();
    let mut n = Vec3::zeros();
    for k in 0..slot_count(mesh, i) {
        let (a, b) = (ring[k], if k + 1 == v { ring[0] } else { ring[k + 1] });
        let pos = &mesh.pos;
        let f = Frame::of::<P>(
            mesh,
            [i as u32, a, b],
            [&pos[i], &pos[a as usize], &pos[b as usize]],
        );
        let x = cross3::<f64>(&f.e_uv.into(), &f.e_uw.into());
        n += Vec3::new(x[0], x[1], x[2]);
    }
    n
}

/// Compute node `i`'s geometry from its ring, with node `moved` (if any)
/// temporarily at `moved_pos` instead of its stored position.
#[inline]
pub fn node_geometry(mesh: &Mesh, i: usize, moved: Option<(usize, &Vec3)>) -> NodeGeom {
    let (mut s, mut normal) = (CornerSum::default(), Vec3::zeros());
    for_each_corner(mesh, i, moved, |c, x| {
        s.add(&c);
        // Lane by lane in slot order, as `fold_crosses`.
        normal += Vec3::new(x[0], x[1], x[2]);
    });
    s.finish(mesh.ring_closed(i), 0.0).geometry(normal)
}
