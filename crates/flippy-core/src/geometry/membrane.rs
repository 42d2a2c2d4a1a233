//! The membrane: a mesh plus its per-node geometry, per-node spontaneous
//! curvature and the global sums, kept consistent through every move and flip
//! by local updates (only the nodes whose 1-ring changed), with exact undo.
//!
//! Each node caches its ring slots' [`Corner`]s (each triangle's contribution
//! to that node). A move re-evaluates only the moved node's triangles (each
//! once, for its three nodes: all of the moved node's corners and two of
//! each neighbour's) and re-folds each touched node's corners in ring order;
//! a flip evaluates its two new triangles. Since a recompute from scratch
//! evaluates the same triangles the same way and folds corners in the same
//! order, the caches stay bit-identical to [`node_geometry`] at every moment.

#[cfg(target_arch = "x86_64")]
use super::node::triangle_quad_at;
use super::node::{
    fold_crosses, for_each_corner, is_periodic, node_geometry, node_normal, slot_count,
    triangle_at, triangle_pair_at, Corner, CornerSum, Cross, NodeCache, NodeGeom,
};
use super::slab::CornerSlab;
use crate::mesh::{FlipRecord, FlipTopology, Mesh, Ring, Vec3};

/// Global sums of node quantities.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Totals {
    /// Total area Σ A_i.
    pub area: f64,
    /// Enclosed volume Σ V_i (closed meshes).
    pub volume: f64,
    /// Unit bending energy Σ ½ A_i |K_i|² (8π for any sphere in the continuum).
    pub unit_bending: f64,
    /// Helfrich sum Σ ½ A_i |K_i − c0_i n̂_i|² (equals `unit_bending` when c0 = 0).
    pub helfrich: f64,
}

impl Totals {
    #[inline(always)]
    fn add_node(&mut self, g: &NodeCache, sign: f64) {
        self.area += sign * g.area;
        self.volume += sign * g.volume;
        self.unit_bending += sign * g.unit_bending;
        self.helfrich += sign * g.helf;
    }

    /// Add the change of one node from `old` to `new` (always in this order,
    /// so every path rounds the same way).
    #[inline(always)]
    fn add_change(&mut self, old: &NodeCache, new: &NodeCache) {
        self.add_node(old, -1.0);
        self.add_node(new, 1.0);
    }

    #[inline(always)]
    fn accumulate(&mut self, d: &Totals) {
        self.area += d.area;
        self.volume += d.volume;
        self.unit_bending += d.unit_bending;
        self.helfrich += d.helfrich;
    }
}

/// The per-node arrays a move reads for each neighbour, all cut to the
/// node count: one bounds check then covers every array (the compiler cannot
/// know that separate `Vec`s have equal lengths).
struct NodeSlices<'a> {
    rings: &'a [Ring],
    frame: &'a [bool],
    corners: &'a CornerSlab,
    cache: &'a [CacheLine],
}

impl<'a> NodeSlices<'a> {
    #[inline(always)]
    fn of(m: &'a Membrane) -> NodeSlices<'a> {
        let n = m.mesh.rings.len();
        NodeSlices {
            rings: &m.mesh.rings[..n],
            frame: &m.mesh.frame[..n],
            corners: &m.corners,
            cache: &m.cache[..n],
        }
    }
}

/// A node's [`NodeCache`] on a cache line of its own (the cache itself is
/// 8-aligned, so that copies of it in previews stay compact).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct CacheLine(NodeCache);

/// Ask the CPU to start loading the cache line of `x` (no effect on results).
#[inline(always)]
pub(super) fn prefetch<T>(x: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint and never faults, whatever the address.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x as *const i8)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Marks a missing slot (an open fan has no slot past its ends).
const NO_SLOT: u32 = u32::MAX;

/// New state of one neighbour of a moved node: its two slots that contain
/// the moved node (their new corners are in [`MovePreview`]'s `before` and
/// `after`), and its re-folded geometry.
#[derive(Debug, Clone, Copy, Default)]
struct NeighbourUpdate {
    node: u32,
    slots: [u32; 2],
    geom: NodeCache,
}

/// A node move computed but not applied ([`Membrane::preview_move`]); what
/// [`Membrane::commit_move`] writes. Reused between attempts, so the hot loop
/// does not allocate.
#[derive(Debug, Clone, Default)]
pub struct MovePreview {
    /// Change of the global sums the move would cause.
    pub delta: Totals,
    node: usize,
    pos: Vec3,
    /// Per slot `k` of the moved node, the new corners of triangle
    /// `(node, ring[k], ring[k + 1])`: the node's own, `ring[k]`'s (its slot
    /// before the node) and `ring[k + 1]`'s (its slot after the node). One
    /// index per triangle, so that two triangles fill two consecutive entries.
    own: Vec<Corner>,
    before: Vec<Corner>,
    after: Vec<Corner>,
    /// Per slot `k`, the new cross of triangle k (shared by its three corners).
    cross: Vec<Cross>,
    n_own: usize,
    own_geom: NodeCache,
    ring: Vec<NeighbourUpdate>,
    n_ring: usize,
}

/// The two new corners of the neighbour at ring index `q` of a moved node of
/// valence `v` (from [`MovePreview`]'s `before` and `after`): its slot before
/// the moved node (triangle q) and after it (triangle q − 1). Stale for a
/// slot an open fan lacks.
#[inline(always)]
fn neighbour_corners<'a>(
    before: &'a [Corner],
    after: &'a [Corner],
    q: usize,
    v: usize,
) -> [&'a Corner; 2] {
    let prev = if q == 0 { v - 1 } else { q - 1 };
    [&before[q], &after[prev]]
}

impl MovePreview {
    /// The moved node.
    pub fn node(&self) -> usize {
        self.node
    }

    /// Target position (wrapped into the box for periodic meshes).
    pub fn position(&self) -> Vec3 {
        self.pos
    }

    /// Ids of the nodes whose geometry the move changes (the node, then its ring).
    pub fn touched(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(self.node).chain(self.ring[..self.n_ring].iter().map(|u| u.node as usize))
    }

    /// New areas of the touched nodes, in the order of [`MovePreview::touched`].
    pub fn areas(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        std::iter::once((self.node, self.own_geom.area)).chain(
            self.ring[..self.n_ring]
                .iter()
                .map(|u| (u.node as usize, u.geom.area)),
        )
    }

    /// New Helfrich terms ½A|K − c0 n̂|² of the touched nodes, in the order
    /// of [`MovePreview::touched`] (what per-species κ weighs).
    pub fn helfrichs(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        std::iter::once((self.node, self.own_geom.helf)).chain(
            self.ring[..self.n_ring]
                .iter()
                .map(|u| (u.node as usize, u.geom.helf)),
        )
    }
}

/// How a flip edits one node's ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum RingEdit {
    /// The ring loses the neighbour at this index; its two slots merge into one.
    #[default]
    Remove,
    /// The ring gains a neighbour at this index; one slot splits into two.
    Insert,
}

/// New state of one of the four nodes of a flip.
#[derive(Debug, Clone, Copy, Default)]
struct FlipNode {
    node: usize,
    edit: RingEdit,
    at: usize,
    /// Remove: `[merged slot, unused]`; Insert: `[slot at - 1, slot at]`.
    corners: [Corner; 2],
    /// The crosses of the same slots.
    crosses: [Cross; 2],
    geom: NodeCache,
}

/// A flip computed but not applied ([`Membrane::preview_flip`]); what
/// [`Membrane::commit_flip`] writes.
#[derive(Debug, Clone, Default)]
pub struct FlipPreview {
    /// Change of the global sums the flip would cause.
    pub delta: Totals,
    topo: Option<FlipTopology>,
    nodes: [FlipNode; 4],
}

impl FlipPreview {
    /// New areas of the flip's four nodes (i, j, k, l).
    pub fn areas(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes.iter().map(|f| (f.node, f.geom.area))
    }

    /// New Helfrich terms of the flip's four nodes (i, j, k, l).
    pub fn helfrichs(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.nodes.iter().map(|f| (f.node, f.geom.helf))
    }
}

/// What a tentative change saved, so it can be reverted exactly.
#[derive(Debug, Clone, Default)]
pub struct MoveUndo {
    moved: Option<(usize, Vec3)>,
    flip: Option<FlipRecord>,
    saved: Vec<(u32, NodeCache)>,
    /// (node, start, length) of each saved corner list in `corner_buf` (and
    /// its crosses in `cross_buf`).
    saved_corners: Vec<(u32, u32, u32)>,
    corner_buf: Vec<Corner>,
    cross_buf: Vec<Cross>,
    move_preview: MovePreview,
    flip_preview: FlipPreview,
    old_totals: Totals,
    /// Change of the global sums caused by the tentative change.
    pub delta: Totals,
}

impl MoveUndo {
    /// Global sums before the change.
    pub fn old_totals(&self) -> &Totals {
        &self.old_totals
    }

    /// Ids of the nodes whose geometry the change touched.
    pub fn touched(&self) -> impl Iterator<Item = usize> + '_ {
        self.saved.iter().map(|s| s.0 as usize)
    }
}

/// A triangulated membrane with its geometry kept current.
#[derive(Debug, Clone)]
pub struct Membrane {
    pub(super) mesh: Mesh,
    /// Per node, what updates read and write (c0 included, a copy of `c0`).
    cache: Vec<CacheLine>,
    c0: Vec<f64>,
    /// Per node, its lipid species (empty: no species; see [`super::species`]).
    pub(super) species: Vec<u8>,
    /// Per node, the corners of its ring slots in ring order.
    corners: CornerSlab,
    pub(super) totals: Totals,
    pub(super) generation: u64,
    /// Positions or rings changed by area/volume-only updates
    /// ([`super::light`]): node caches and bending sums are out of date
    /// until [`Membrane::refresh`].
    pub(super) stale: bool,
}

impl Membrane {
    /// Wrap a mesh and compute all geometry.
    pub fn new(mesh: Mesh) -> Membrane {
        let n = mesh.n_nodes();
        let mut m = Membrane {
            mesh,
            cache: vec![CacheLine::default(); n],
            c0: vec![0.0; n],
            species: Vec::new(),
            corners: CornerSlab::default(),
            totals: Totals::default(),
            generation: 0,
            stale: false,
        };
        m.recompute_all();
        m
    }

    /// The mesh (connectivity and positions).
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.mesh.n_nodes()
    }

    /// Geometry of node `i` (its normal folded from the slot crosses, with
    /// the bits a recompute gives). Panics if area/volume-only updates left
    /// the caches out of date: call [`Membrane::refresh`] first.
    pub fn node(&self, i: usize) -> NodeGeom {
        self.assert_fresh();
        self.cache[i].0.geometry(self.normal_of(i))
    }

    /// All node geometry, in node order (see [`Membrane::node`] on staleness).
    pub fn nodes(&self) -> Vec<NodeGeom> {
        (0..self.n_nodes()).map(|i| self.node(i)).collect()
    }

    /// Mixed-Voronoi area of node `i` (what [`Membrane::node`] gives, without
    /// folding the normal; see there on staleness).
    #[inline]
    pub fn node_area(&self, i: usize) -> f64 {
        self.assert_fresh();
        self.cache[i].0.area
    }

    /// Node `i`'s area-weighted normal: from the cached slot crosses if
    /// they are kept (some c0 ≠ 0), else recomputed (the same bits).
    #[inline]
    fn normal_of(&self, i: usize) -> Vec3 {
        if self.corners.has_crosses() {
            fold_crosses(self.corners.crosses(i))
        } else {
            node_normal(&self.mesh, i)
        }
    }

    #[inline]
    fn assert_fresh(&self) {
        assert!(
            !self.stale,
            "node geometry is out of date after area/volume-only updates: call Membrane::refresh()"
        );
    }

    /// Spontaneous curvature of node `i`.
    pub fn c0(&self, i: usize) -> f64 {
        self.c0[i]
    }

    /// All spontaneous curvatures.
    pub fn c0_all(&self) -> &[f64] {
        &self.c0
    }

    /// Helfrich energy density sum term of node `i` (per unit κ).
    pub fn node_helfrich(&self, i: usize) -> f64 {
        self.assert_fresh();
        self.cache[i].0.helf
    }

    /// Global sums, kept current incrementally. After area/volume-only
    /// updates the bending sums are NaN until [`Membrane::refresh`].
    pub fn totals(&self) -> &Totals {
        &self.totals
    }

    /// Total area.
    pub fn area(&self) -> f64 {
        self.totals.area
    }

    /// Enclosed volume.
    pub fn volume(&self) -> f64 {
        self.totals.volume
    }

    /// Unit bending energy Σ ½ A |K|².
    pub fn unit_bending_energy(&self) -> f64 {
        self.totals.unit_bending
    }

    /// Reduced volume v = 6√π V / A^{3/2} (1 for a sphere).
    pub fn reduced_volume(&self) -> f64 {
        6.0 * std::f64::consts::PI.sqrt() * self.totals.volume / self.totals.area.powf(1.5)
    }

    /// A counter that changes whenever the membrane changes; updaters use it
    /// to notice edits made behind their back (and rebuild their cell lists).
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Set the spontaneous curvature of node `i` (updates energies and sums).
    pub fn set_c0(&mut self, i: usize, c0: f64) {
        self.refresh();
        let old = self.cache[i].0.helf;
        self.c0[i] = c0;
        if c0 != 0.0 && !self.corners.has_crosses() {
            // From now on updates read normals: keep the slot crosses.
            self.recompute_nodes();
        }
        let h = self.node(i).helfrich(c0);
        let g = &mut self.cache[i].0;
        self.totals.helfrich += h - old;
        g.helf = h;
        g.c0 = c0;
        self.generation += 1;
    }

    /// Move node `i` to `p` outside any updater (recomputes its 1-ring).
    pub fn set_position(&mut self, i: usize, p: Vec3) {
        let mut undo = MoveUndo::default();
        self.apply_move(i, p, &mut undo);
    }

    /// Replace all positions (same connectivity) and recompute everything.
    pub fn set_positions(&mut self, pos: Vec<Vec3>) {
        assert_eq!(pos.len(), self.n_nodes());
        for (i, p) in pos.into_iter().enumerate() {
            self.mesh.set_position(i, p);
        }
        self.recompute_all();
    }

    /// Scale all positions component-wise and recompute.
    pub fn scale(&mut self, s: Vec3) {
        self.mesh.scale(s);
        self.recompute_all();
    }

    /// Recompute every node's geometry and re-sum the totals from scratch.
    pub fn recompute_all(&mut self) {
        self.recompute_nodes();
        self.resum();
        self.generation += 1;
    }

    /// Recompute every node's corners, geometry and Helfrich term.
    fn recompute_nodes(&mut self) {
        self.stale = false;
        let mesh = &self.mesh;
        // Only Helfrich terms with c0 ≠ 0 read normals during updates.
        let keep_crosses = self.c0.iter().any(|&c| c != 0.0);
        self.corners.lay_out(
            (0..mesh.n_nodes()).map(|i| slot_count(mesh, i)),
            keep_crosses,
        );
        for i in 0..self.n_nodes() {
            let mut s = CornerSum::default();
            let (mut k, corners) = (0, &mut self.corners);
            for_each_corner(&self.mesh, i, None, |c, x| {
                s.add(&c);
                corners.set(i, k, c, x);
                k += 1;
            });
            let g = &mut self.cache[i].0;
            *g = s.finish(self.mesh.ring_closed(i), self.c0[i]);
            if g.c0 != 0.0 {
                g.set_spontaneous(fold_crosses(self.corners.crosses(i)));
            }
        }
    }

    /// Bring node caches and bending sums up to date after area/volume-only
    /// updates, keeping the area and volume sums as they are (so reading a
    /// stale membrane never changes what later updates do). No-op if fresh.
    pub fn refresh(&mut self) {
        if !self.stale {
            return;
        }
        self.recompute_nodes();
        let t = self.node_sums();
        self.totals.unit_bending = t.unit_bending;
        self.totals.helfrich = t.helfrich;
    }

    /// Whether area/volume-only updates left node caches out of date.
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    /// Re-sum the totals from the node caches (removes round-off drift of the
    /// incremental sums; deterministic: always the same order).
    pub fn resum(&mut self) {
        self.refresh();
        self.totals = self.node_sums();
    }

    /// The sums of the node caches, always in node order.
    fn node_sums(&self) -> Totals {
        let mut t = Totals::default();
        for g in &self.cache {
            t.add_node(&g.0, 1.0);
        }
        t
    }

    /// Totals computed from scratch, without touching the caches (for tests
    /// and drift checks).
    pub fn totals_from_scratch(&self) -> Totals {
        let mut t = Totals::default();
        for i in 0..self.n_nodes() {
            let g = node_geometry(&self.mesh, i, None);
            let c = NodeCache {
                area: g.area,
                volume: g.volume,
                unit_bending: g.unit_bending,
                helf: g.helfrich(self.c0[i]),
                c0: self.c0[i],
                curvature: g.curvature,
            };
            t.add_node(&c, 1.0);
        }
        t
    }

    /// Whether every cached corner, node geometry and Helfrich term is
    /// bit-identical to a recompute from scratch (for tests).
    pub fn caches_match_scratch(&self) -> bool {
        (0..self.n_nodes()).all(|i| {
            let (mut fresh, mut fresh_x) = (Vec::new(), Vec::new());
            for_each_corner(&self.mesh, i, None, |c, x| {
                fresh.push(c);
                fresh_x.push(x);
            });
            let g = node_geometry(&self.mesh, i, None);
            let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
            let same_v = |a: &Vec3, b: &Vec3| (0..3).all(|k| same(a[k], b[k]));
            let cached = self.corners.node(i);
            let corners_same = fresh.len() == cached.len()
                && fresh.iter().zip(cached).all(|(a, b)| {
                    a.0.iter()
                        .flatten()
                        .zip(b.0.iter().flatten())
                        .all(|(&x, &y)| same(x, y))
                })
                && (!self.corners.has_crosses()
                    || fresh_x
                        .iter()
                        .flatten()
                        .zip(self.corners.crosses(i).iter().flatten())
                        .all(|(&x, &y)| same(x, y)));
            let c = &self.cache[i].0;
            let n = self.node(i);
            corners_same
                && same(g.area, c.area)
                && same(g.volume, c.volume)
                && same(g.unit_bending, c.unit_bending)
                && same_v(&g.curvature, &c.curvature)
                && same_v(&g.normal, &n.normal)
                && same(g.helfrich(self.c0[i]), c.helf)
                && same(self.c0[i], c.c0)
        })
    }

    fn begin(&mut self, undo: &mut MoveUndo) {
        undo.moved = None;
        undo.flip = None;
        undo.saved.clear();
        undo.saved_corners.clear();
        undo.corner_buf.clear();
        undo.cross_buf.clear();
        undo.old_totals = self.totals;
        undo.delta = Totals::default();
    }

    /// Save node `n`'s geometry and corners for [`Membrane::revert`].
    fn save_node(&self, n: usize, undo: &mut MoveUndo) {
        undo.saved.push((n as u32, self.cache[n].0));
        let cs = self.corners.node(n);
        undo.saved_corners
            .push((n as u32, undo.corner_buf.len() as u32, cs.len() as u32));
        undo.corner_buf.extend_from_slice(cs);
        if self.corners.has_crosses() {
            undo.cross_buf.extend_from_slice(self.corners.crosses(n));
        }
    }

    /// Tentatively move node `i` to `p`: updates the node, its ring and the
    /// totals, recording what is needed to [`Membrane::revert`].
    pub fn apply_move(&mut self, i: usize, p: Vec3, undo: &mut MoveUndo) {
        self.refresh();
        self.begin(undo);
        let mut pv = std::mem::take(&mut undo.move_preview);
        self.preview_move(i, &p, &mut pv);
        undo.moved = Some((i, self.mesh.pos[i]));
        self.save_node(i, undo);
        for k in 0..self.mesh.rings[i].len() {
            self.save_node(self.mesh.rings[i][k] as usize, undo);
        }
        undo.delta = pv.delta;
        self.commit_move(&pv);
        undo.move_preview = pv;
    }

    /// Start loading what previewing a move of node `i` reads about its
    /// neighbours (rings, caches, corner spans): their misses then overlap
    /// instead of waiting one neighbour at a time. (Prefetching the corners
    /// themselves as well was slower: too many loads in flight.)
    #[inline(always)]
    fn prefetch_move(&self, i: usize) {
        for &j in self.mesh.rings[i].iter() {
            let j = j as usize;
            prefetch(&self.mesh.rings[j]);
            prefetch(&self.cache[j]);
            self.corners.prefetch_span(j);
        }
    }

    /// Start loading node `i`'s ring and position (for the next node of a
    /// sweep: its loads then overlap the current node's update). A hint
    /// only: nothing changes.
    #[inline(always)]
    pub fn prefetch_node(&self, i: usize) {
        prefetch(&self.mesh.rings[i]);
        prefetch(&self.mesh.pos[i]);
    }

    /// Start loading what previewing flip `t` reads about its four nodes
    /// (a hint only).
    #[inline(always)]
    pub fn prefetch_flip(&self, t: &FlipTopology) {
        for n in [t.k, t.l] {
            prefetch(&self.mesh.rings[n]);
        }
        for n in [t.i, t.j, t.k, t.l] {
            prefetch(&self.cache[n]);
            self.corners.prefetch_span(n);
        }
    }

    /// Compute what moving node `i` to `p` would change, without changing
    /// anything: the change of the global sums (`pv.delta`) and everything
    /// [`Membrane::commit_move`] needs. Used by the native hot path.
    pub fn preview_move(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.assert_fresh();
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above).
            unsafe { self.preview_move_avx(i, p, pv) };
            return;
        }
        self.preview_move_plain(i, p, pv);
    }

    /// [`Membrane::preview_move`] compiled for AVX: the same operations in
    /// three-operand encoding, so fewer register copies and the same bits
    /// (AVX alone enables no fused multiply-add).
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn preview_move_avx(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.preview_move_lanes::<true>(i, p, pv);
    }

    #[inline(always)]
    fn preview_move_plain(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        self.preview_move_lanes::<false>(i, p, pv);
    }

    /// `QUAD`: evaluate triangles four at a time in `F4` lanes (only
    /// from [`Membrane::preview_move_avx`]).
    #[inline(always)]
    fn preview_move_lanes<const QUAD: bool>(&self, i: usize, p: &Vec3, pv: &mut MovePreview) {
        if is_periodic(&self.mesh) {
            self.preview_move_in::<true, QUAD>(i, p, pv);
        } else {
            self.preview_move_in::<false, QUAD>(i, p, pv);
        }
    }

    #[inline(always)]
    fn preview_move_in<const P: bool, const QUAD: bool>(
        &self,
        i: usize,
        p: &Vec3,
        pv: &mut MovePreview,
    ) {
        let mesh = &self.mesh;
        // Compute with the position that will be stored, so the caches match
        // a recompute bit for bit also when the move crosses a periodic wall.
        let x = mesh.wrap(*p);
        pv.node = i;
        pv.pos = x;
        pv.delta = Totals::default();
        let ring = &mesh.rings[i];
        let v = ring.len();
        // Filled in place (no push of a large struct); entries past the
        // valence are stale and ignored.
        if pv.ring.len() < v {
            pv.ring.resize(v, NeighbourUpdate::default());
            for cs in [&mut pv.own, &mut pv.before, &mut pv.after] {
                cs.resize(v, Corner::default());
            }
            pv.cross.resize(v, Cross::default());
        }
        pv.n_ring = v;
        self.prefetch_move(i);
        // Each of i's triangles once: i's corner, and the corners of its other
        // two nodes, which are the slots of those neighbours next to i.
        let count = slot_count(mesh, i);
        pv.n_own = count;
        let crosses = self.corners.has_crosses();
        let tri = |k: usize| {
            let k1 = if k + 1 == v { 0 } else { k + 1 };
            let (a, b) = (ring[k], ring[k1]);
            (
                [i as u32, a, b],
                [&x, &mesh.pos[a as usize], &mesh.pos[b as usize]],
            )
        };
        // On AVX four triangles at a time, then two at a time (one per
        // lane), then the odd one: the same bits whichever way (see `lanes`).
        let quads = if QUAD { count / 4 } else { 0 };
        #[cfg(target_arch = "x86_64")]
        {
            let (own4, before4, after4, cross4) = (
                pv.own[..4 * quads].chunks_exact_mut(4),
                pv.before[..4 * quads].chunks_exact_mut(4),
                pv.after[..4 * quads].chunks_exact_mut(4),
                pv.cross[..4 * quads].chunks_exact_mut(4),
            );
            for (q, (((o, b), a), xc)) in own4.zip(before4).zip(after4).zip(cross4).enumerate() {
                // Only the last entry can wrap (four slots fit in the ring).
                let fan = std::array::from_fn(|t| {
                    let k = 4 * q + t;
                    ring[if k == v { 0 } else { k }]
                });
                let o: &mut [Corner; 4] = o.try_into().expect("chunks of four");
                let b: &mut [Corner; 4] = b.try_into().expect("chunks of four");
                let a: &mut [Corner; 4] = a.try_into().expect("chunks of four");
                let xc: &mut [Cross; 4] = xc.try_into().expect("chunks of four");
                // SAFETY: QUAD is true only in the instantiation that
                // `preview_move_avx` calls (these helpers are private and no
                // other caller passes true), and that is called only after
                // `is_x86_feature_detected!("avx")`: the CPU has AVX.
                // Crosses are read only where they are kept (some c0 ≠ 0).
                unsafe {
                    triangle_quad_at::<P>(
                        mesh,
                        i as u32,
                        &x,
                        fan,
                        o,
                        b,
                        a,
                        if crosses { Some(xc) } else { None },
                    )
                };
            }
        }
        let k0 = 4 * quads;
        let pairs = (count - k0) / 2;
        let end = k0 + 2 * pairs;
        let (own2, before2, after2, cross2) = (
            pv.own[k0..end].chunks_exact_mut(2),
            pv.before[k0..end].chunks_exact_mut(2),
            pv.after[k0..end].chunks_exact_mut(2),
            pv.cross[k0..end].chunks_exact_mut(2),
        );
        for (p, (((o, b), a), x)) in own2.zip(before2).zip(after2).zip(cross2).enumerate() {
            let ((ids0, pos0), (ids1, pos1)) = (tri(k0 + 2 * p), tri(k0 + 2 * p + 1));
            let ([o0, o1], [b0, b1], [a0, a1]) = (o, b, a) else {
                unreachable!("chunks of two")
            };
            let xs = triangle_pair_at::<P>(
                mesh,
                [ids0, ids1],
                [pos0, pos1],
                [[o0, b0, a0], [o1, b1, a1]],
            );
            if crosses {
                x.copy_from_slice(&xs);
            }
        }
        if end < count {
            let k = count - 1;
            let (ids, pos) = tri(k);
            let x = triangle_at::<P>(
                mesh,
                ids,
                pos,
                [&mut pv.own[k], &mut pv.before[k], &mut pv.after[k]],
            );
            if crosses {
                pv.cross[k] = x;
            }
        }
        let mut s = CornerSum::default();
        s.add_all(&pv.own[..count]);
        pv.own_geom = s.finish(mesh.ring_closed(i), self.cache[i].0.c0);
        if pv.own_geom.c0 != 0.0 {
            pv.own_geom
                .set_spontaneous(fold_crosses(&pv.cross[..count]));
        }
        pv.delta.add_change(&self.cache[i].0, &pv.own_geom);
        let nodes = NodeSlices::of(self);
        let (before, after) = (&pv.before[..v], &pv.after[..v]);
        let cross = &pv.cross[..v];
        for (q, (&j, u)) in ring.iter().zip(pv.ring.iter_mut()).enumerate() {
            let j = j as usize;
            let new = neighbour_corners(before, after, q, v);
            Self::neighbour_after_move(&nodes, j, i, new, cross, q, u);
            pv.delta.add_change(&nodes.cache[j].0, &u.geom);
        }
    }

    /// Neighbour `j` (at index `q` of i's ring) and its new geometry when
    /// its neighbour `i` moves, from its two new corners `new` (before and
    /// after i) and the moved node's new triangle crosses `cross`.
    #[inline(always)]
    fn neighbour_after_move(
        nodes: &NodeSlices,
        j: usize,
        i: usize,
        new: [&Corner; 2],
        cross: &[Cross],
        q_in_i: usize,
        u: &mut NeighbourUpdate,
    ) {
        let rj = &nodes.rings[j];
        let vj = rj.len();
        let closed = !nodes.frame[j];
        let q = rj
            .iter()
            .position(|&n| n as usize == i)
            .expect("rings are symmetric");
        let old = nodes.corners.node(j);
        u.node = j as u32;
        // Slot before i: (rj[q − 1], i); slot after i: (i, rj[q + 1]). An open
        // fan has no slot before its first or after its last neighbour.
        let s0 = if closed || q > 0 {
            if q == 0 {
                vj - 1
            } else {
                q - 1
            }
        } else {
            NO_SLOT as usize
        };
        let s1 = if q < old.len() { q } else { NO_SLOT as usize };
        u.slots = [s0 as u32, s1 as u32];
        // One pass in ring order, picking the new corner at the two slots
        // (a select, not a split loop whose trip counts vary with q).
        let mut sum = CornerSum::default();
        for (k, c) in old.iter().enumerate() {
            let c = if k == s0 {
                new[0]
            } else if k == s1 {
                new[1]
            } else {
                c
            };
            sum.add(c);
        }
        u.geom = sum.finish(closed, nodes.cache[j].0.c0);
        if u.geom.c0 != 0.0 {
            // The same substitution for the crosses, whose new values are
            // those of triangles q and q − 1 of i's ring.
            let v = cross.len();
            let new = [
                &cross[q_in_i],
                &cross[if q_in_i == 0 { v - 1 } else { q_in_i - 1 }],
            ];
            let old = nodes.corners.crosses(j);
            u.geom
                .set_spontaneous(fold_crosses(old.iter().enumerate().map(|(k, x)| {
                    if k == s0 {
                        new[0]
                    } else if k == s1 {
                        new[1]
                    } else {
                        x
                    }
                })));
        }
    }

    /// Commit a previewed move (the membrane must not have changed since the preview).
    pub fn commit_move(&mut self, pv: &MovePreview) {
        let i = pv.node;
        self.mesh.pos[i] = pv.pos;
        let crosses = self.corners.has_crosses();
        self.corners
            .node_mut(i)
            .copy_from_slice(&pv.own[..pv.n_own]);
        if crosses {
            self.corners
                .crosses_mut(i)
                .copy_from_slice(&pv.cross[..pv.n_own]);
        }
        self.cache[i].0 = pv.own_geom;
        let v = pv.n_ring;
        for (q, u) in pv.ring[..v].iter().enumerate() {
            let n = u.node as usize;
            let cs = self.corners.node_mut(n);
            let new = neighbour_corners(&pv.before, &pv.after, q, v);
            for (&s, c) in u.slots.iter().zip(new) {
                if s != NO_SLOT {
                    cs[s as usize] = *c;
                }
            }
            if crosses {
                // Slot before i: triangle q of i's ring; after i: triangle q − 1.
                let xs = self.corners.crosses_mut(n);
                let new_x = [&pv.cross[q], &pv.cross[if q == 0 { v - 1 } else { q - 1 }]];
                for (&s, x) in u.slots.iter().zip(new_x) {
                    if s != NO_SLOT {
                        xs[s as usize] = *x;
                    }
                }
            }
            self.cache[n].0 = u.geom;
        }
        self.totals.accumulate(&pv.delta);
        self.generation += 1;
    }

    /// Compute what flipping the edge described by `t` would change (validity
    /// already checked), without changing anything.
    pub fn preview_flip(&self, t: FlipTopology, pv: &mut FlipPreview) {
        self.assert_fresh();
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above).
            unsafe { self.preview_flip_avx(t, pv) };
            return;
        }
        self.preview_flip_plain(t, pv);
    }

    /// [`Membrane::preview_flip`] compiled for AVX (see `preview_move_avx`).
    ///
    /// # Safety
    /// The CPU must support AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn preview_flip_avx(&self, t: FlipTopology, pv: &mut FlipPreview) {
        self.preview_flip_plain(t, pv);
    }

    #[inline(always)]
    fn preview_flip_plain(&self, t: FlipTopology, pv: &mut FlipPreview) {
        if is_periodic(&self.mesh) {
            self.preview_flip_in::<true>(t, pv);
        } else {
            self.preview_flip_in::<false>(t, pv);
        }
    }

    #[inline(always)]
    fn preview_flip_in<const P: bool>(&self, t: FlipTopology, pv: &mut FlipPreview) {
        let FlipTopology { i, j, k, l } = t;
        debug_assert!(k != l, "degenerate flip");
        let mesh = &self.mesh;
        let rings = &mesh.rings;
        let pos_in = |n: usize, x: usize| {
            rings[n]
                .iter()
                .position(|&y| y as usize == x)
                .expect("flip quadrilateral")
        };
        pv.topo = Some(t);
        pv.delta = Totals::default();
        // The two new triangles, each evaluated once for its three nodes.
        let [mut ti, mut tl1, mut tk1, mut tj, mut tk2, mut tl2] = [Corner::default(); 6];
        let pos = &mesh.pos;
        let [x1, x2] = triangle_pair_at::<P>(
            mesh,
            [
                [i as u32, l as u32, k as u32],
                [j as u32, k as u32, l as u32],
            ],
            [[&pos[i], &pos[l], &pos[k]], [&pos[j], &pos[k], &pos[l]]],
            [[&mut ti, &mut tl1, &mut tk1], [&mut tj, &mut tk2, &mut tl2]],
        );
        // The same ring edits as `Mesh::flip`: i and j lose each other, l is
        // inserted after i in k's ring (slots (k, i, l), (k, l, j)), k after j
        // in l's ring (slots (l, j, k), (l, k, i)).
        let [fi, fj, fk, fl] = &mut pv.nodes;
        self.flip_remove(i, pos_in(i, j), (ti, x1), fi);
        self.flip_remove(j, pos_in(j, i), (tj, x2), fj);
        self.flip_insert(k, pos_in(k, i) + 1, [tk1, tk2], [x1, x2], fk);
        self.flip_insert(l, pos_in(l, j) + 1, [tl2, tl1], [x2, x1], fl);
        for f in &pv.nodes {
            pv.delta.add_change(&self.cache[f.node].0, &f.geom);
        }
    }

    /// Node `n` after the neighbour at ring index `p` is removed: slots
    /// p − 1 and p merge into one, with corner and cross `merged`.
    #[inline(always)]
    fn flip_remove(&self, n: usize, p: usize, merged: (Corner, Cross), f: &mut FlipNode) {
        let (merged, merged_x) = merged;
        let mesh = &self.mesh;
        debug_assert!(
            mesh.ring_closed(n) || (p > 0 && p + 1 < mesh.rings[n].len()),
            "flip of a rim edge"
        );
        let old = self.corners.node(n);
        // In the new ring the merged slot sits at p − 1, or last when p = 0
        // (slots v − 1 and 0 merge).
        let mut s = CornerSum::default();
        if p == 0 {
            s.add_all(&old[1..old.len() - 1]);
            s.add(&merged);
        } else {
            s.add_all(&old[..p - 1]);
            s.add(&merged);
            s.add_all(&old[p + 1..]);
        }
        f.node = n;
        f.edit = RingEdit::Remove;
        f.at = p;
        f.corners[0] = merged;
        f.crosses[0] = merged_x;
        f.geom = s.finish(mesh.ring_closed(n), self.cache[n].0.c0);
        if f.geom.c0 != 0.0 {
            let old = self.corners.crosses(n);
            f.geom.set_spontaneous(if p == 0 {
                fold_crosses(old[1..old.len() - 1].iter().chain([&merged_x]))
            } else {
                fold_crosses(old[..p - 1].iter().chain([&merged_x]).chain(&old[p + 1..]))
            });
        }
    }

    /// Node `n` after a neighbour is inserted at ring index `q` (1 ≤ q ≤
    /// valence): slot q − 1 splits into two, with corners `split`.
    #[inline(always)]
    fn flip_insert(
        &self,
        n: usize,
        q: usize,
        split: [Corner; 2],
        split_x: [Cross; 2],
        f: &mut FlipNode,
    ) {
        let old = self.corners.node(n);
        let mut s = CornerSum::default();
        s.add_all(&old[..q - 1]);
        s.add(&split[0]);
        s.add(&split[1]);
        s.add_all(&old[q..]);
        f.node = n;
        f.edit = RingEdit::Insert;
        f.at = q;
        f.corners = split;
        f.crosses = split_x;
        f.geom = s.finish(self.mesh.ring_closed(n), self.cache[n].0.c0);
        if f.geom.c0 != 0.0 {
            let old = self.corners.crosses(n);
            f.geom.set_spontaneous(fold_crosses(
                old[..q - 1].iter().chain(&split_x).chain(&old[q..]),
            ));
        }
    }

    /// Commit a previewed flip (the membrane must not have changed since the
    /// preview); returns the record that [`Mesh::unflip`] needs.
    pub fn commit_flip(&mut self, pv: &FlipPreview) -> FlipRecord {
        // The preview found the ring indices (nodes i, j, k, l in order).
        let at = pv.nodes.map(|f| f.at);
        let rec = self.mesh.flip_at(pv.topo.expect("a previewed flip"), at);
        for f in &pv.nodes {
            let (n, cs) = (f.node, &mut self.corners);
            match f.edit {
                RingEdit::Remove => {
                    cs.remove(n, f.at);
                    let len = cs.node(n).len();
                    let merged = if f.at == 0 { len - 1 } else { f.at - 1 };
                    cs.set(n, merged, f.corners[0], f.crosses[0]);
                }
                RingEdit::Insert => {
                    cs.insert(n, f.at, f.corners[1], f.crosses[1]);
                    cs.set(n, f.at - 1, f.corners[0], f.crosses[0]);
                }
            }
            self.cache[f.node].0 = f.geom;
        }
        self.totals.accumulate(&pv.delta);
        self.generation += 1;
        rec
    }

    /// Tentatively flip the edge described by `t` (validity already checked).
    pub fn apply_flip(&mut self, t: FlipTopology, undo: &mut MoveUndo) {
        self.refresh();
        self.begin(undo);
        for n in [t.i, t.j, t.k, t.l] {
            self.save_node(n, undo);
        }
        let mut pv = std::mem::take(&mut undo.flip_preview);
        self.preview_flip(t, &mut pv);
        undo.delta = pv.delta;
        undo.flip = Some(self.commit_flip(&pv));
        undo.flip_preview = pv;
    }

    /// Undo the last tentative move or flip exactly.
    pub fn revert(&mut self, undo: &MoveUndo) {
        if let Some((i, old)) = undo.moved {
            self.mesh.pos[i] = old;
        }
        if let Some(rec) = &undo.flip {
            self.mesh.unflip(rec);
        }
        for &(n, g) in undo.saved.iter().rev() {
            self.cache[n as usize].0 = g;
        }
        for &(n, start, len) in &undo.saved_corners {
            let range = start as usize..(start + len) as usize;
            let xs = if self.corners.has_crosses() {
                &undo.cross_buf[range.clone()]
            } else {
                &[]
            };
            self.corners
                .replace(n as usize, &undo.corner_buf[range], xs);
        }
        self.totals = undo.old_totals;
        self.generation += 1;
    }

    /// Mutable access to the mesh for whole-mesh edits; geometry is recomputed.
    pub fn edit_mesh<R>(&mut self, f: impl FnOnce(&mut Mesh) -> R) -> R {
        // Rings may have changed while stale: recompute_all rebuilds all caches.
        let r = f(&mut self.mesh);
        // The edit may have added or removed nodes.
        let n = self.mesh.n_nodes();
        self.cache.resize(n, CacheLine::default());
        self.c0.resize(n, 0.0);
        if !self.species.is_empty() {
            self.species.resize(n, 0);
        }
        self.recompute_all();
        r
    }

    /// Build a membrane from a mesh and per-node spontaneous curvature.
    pub fn with_c0(mesh: Mesh, c0: Vec<f64>) -> Membrane {
        let mut m = Membrane::new(mesh);
        assert_eq!(c0.len(), m.n_nodes());
        m.c0 = c0;
        m.recompute_all();
        m
    }

    /// Restore the totals exactly (checkpoint resume: the running sums carry
    /// round-off that a re-sum would not reproduce bit for bit).
    pub fn restore_totals(&mut self, t: Totals) {
        self.totals = t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Random moves and flips, each committed or applied and reverted, keep
    /// every cache bit-identical to a recompute from scratch. With
    /// `spontaneous`, every fourth node has c0 ≠ 0 from the start (slot
    /// crosses kept); else c0 = 0 (normals recomputed on demand) until one
    /// node gets c0 ≠ 0 halfway.
    fn caches_stay_bit_identical(mesh: Mesh, step_size: f64, spontaneous: bool) {
        let c0 = (0..mesh.n_nodes())
            .map(|i| if spontaneous && i % 4 == 0 { 0.2 } else { 0.0 })
            .collect();
        let mut m = Membrane::with_c0(mesh, c0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let (mut pv, mut fp, mut undo) = (
            MovePreview::default(),
            FlipPreview::default(),
            MoveUndo::default(),
        );
        let n = m.n_nodes();
        let mut flips = 0;
        for step in 0..3000 {
            if step == 1500 && !spontaneous {
                // (Re-summed first: the running sums of this test's wild
                // moves may have gone through degenerate triangles.)
                m.resum();
                m.set_c0(n / 2, 0.3);
                let (kept, fresh) = (m.totals().helfrich, m.totals_from_scratch().helfrich);
                assert!((kept - fresh).abs() <= 1e-9 * fresh.abs().max(1.0));
            }
            let i = rng.gen_range(0..n);
            if m.mesh().is_frame(i) {
                continue;
            }
            if step % 2 == 0 {
                let s = step_size;
                let p = m.mesh().position(i)
                    + Vec3::new(
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                    );
                m.preview_move(i, &p, &mut pv);
                let x = m.mesh().wrap(p);
                assert_eq!(
                    pv.areas().next().unwrap().1.to_bits(),
                    node_geometry(m.mesh(), i, Some((i, &x))).area.to_bits()
                );
                if step % 3 == 0 {
                    m.apply_move(i, p, &mut undo);
                    m.revert(&undo);
                } else {
                    m.commit_move(&pv);
                }
            } else {
                let ring = m.mesh().ring(i);
                let j = ring[rng.gen_range(0..ring.len())] as usize;
                let Some(t) = m.mesh().flip_topology(i, j) else {
                    continue;
                };
                if m.mesh().bonded(t.k, t.l) || m.mesh().valence(i) <= 4 || m.mesh().valence(j) <= 4
                {
                    continue;
                }
                if step % 3 == 0 {
                    m.apply_flip(t, &mut undo);
                    m.revert(&undo);
                } else {
                    m.preview_flip(t, &mut fp);
                    m.commit_flip(&fp);
                }
                flips += 1;
            }
            assert!(m.caches_match_scratch(), "step {step}");
        }
        assert!(flips > 100);
    }

    #[test]
    fn caches_stay_bit_identical_on_a_vesicle() {
        let r = icosphere_radius_for_bond(3, 1.0);
        let mut mesh = icosphere(3, r).unwrap();
        mesh.scale(Vec3::new(1.0, 1.0, 0.8));
        for spontaneous in [true, false] {
            caches_stay_bit_identical(mesh.clone(), 0.2, spontaneous);
        }
    }

    #[test]
    fn caches_stay_bit_identical_on_a_framed_patch() {
        for spontaneous in [true, false] {
            caches_stay_bit_identical(planar_patch(12, 12, 1.0).unwrap(), 0.2, spontaneous);
        }
    }

    #[test]
    fn caches_stay_bit_identical_in_a_periodic_box() {
        // Large steps, so that moves cross the periodic walls.
        for spontaneous in [true, false] {
            caches_stay_bit_identical(periodic_patch(8, 8, 1.0).unwrap(), 0.6, spontaneous);
        }
    }
}
