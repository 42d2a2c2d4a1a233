//! Self-avoidance: a cell list over node positions that is updated on every
//! accepted move, so a hard-core query never misses a contact (the C++
//! flippy builds its Verlet list once and never again).
//!
//! The cells form a dense grid over the mesh's bounding box plus a margin,
//! each cell a doubly linked list of its nodes, so a query visits its cells
//! by index arithmetic, with no hashing, no de-duplication and no
//! allocation. Cells are at least twice the query radius wide, so a query
//! ball lies in the 2 × 2 × 2 block of cells nearest its centre: 8 cell
//! heads (4 runs of 2) instead of 27 (9 runs of 3) with cells one radius
//! wide, in a grid of 8 times fewer cells, which stays in cache. Along a
//! periodic axis the grid spans the box and wraps. Along an open axis,
//! coordinates are clamped to the interior cells `1..d − 1`, so the cells of
//! any query exist; a move that takes a node out of the interior rebuilds
//! the grid around the new bounding box.

use crate::mesh::{Boundary, Mesh, Vec3};

/// Marks the end of a cell's list.
const NONE: u32 = u32::MAX;

/// Cells slightly wider than twice the query radius, so that rounding in the
/// cell coordinates can never put a point within the radius of a query
/// outside the query's block of cells.
const WIDEN: f64 = 1.0 + 1e-9;

/// A node's entry: its position (a copy, so that a query touches one cache
/// line per candidate) and its links in its cell's list.
#[derive(Debug, Clone, Copy)]
struct Entry {
    pos: [f64; 3],
    next: u32,
    prev: u32,
}

/// Dense grid of cells at least `2 radius` wide, each a linked list of nodes.
#[derive(Debug, Clone)]
pub struct CellList {
    radius: f64,
    origin: [f64; 3],
    inv_cell: [f64; 3],
    dims: [i64; 3],
    /// Box lengths along x and y of a periodic mesh (`None` on open axes).
    box_len: [Option<f64>; 2],
    head: Vec<u32>,
    entries: Vec<Entry>,
    cell_of: Vec<u32>,
}

/// Free space kept beyond the bounding box of an open axis of length `extent`.
fn margin(cell: f64, extent: f64) -> f64 {
    2.0 * cell + 0.1 * extent
}

impl CellList {
    /// Build the list for all nodes of `mesh`, for queries up to `radius`.
    pub fn new(mesh: &Mesh, radius: f64) -> CellList {
        let mut cl = CellList {
            radius,
            origin: [0.0; 3],
            inv_cell: [1.0; 3],
            dims: [3; 3],
            box_len: [None; 2],
            head: Vec::new(),
            entries: Vec::new(),
            cell_of: Vec::new(),
        };
        cl.rebuild(mesh);
        cl
    }

    /// Lay out the grid around the current positions and fill it.
    fn rebuild(&mut self, mesh: &Mesh) {
        self.layout(mesh);
        let cells = (self.dims[0] * self.dims[1] * self.dims[2]) as usize;
        self.head.clear();
        self.head.resize(cells, NONE);
        self.entries.clear();
        self.entries.extend(mesh.pos.iter().map(|p| Entry {
            pos: [p.x, p.y, p.z],
            next: NONE,
            prev: NONE,
        }));
        self.cell_of.clear();
        self.cell_of.resize(mesh.n_nodes(), 0);
        for i in 0..mesh.n_nodes() {
            let c = self.cell_index(&mesh.pos[i]);
            self.link(i, c);
        }
    }

    /// Choose origin, cell size and grid dimensions.
    fn layout(&mut self, mesh: &Mesh) {
        let r = 2.0 * self.radius * WIDEN;
        let (mut lo, mut hi) = ([0.0f64; 3], [0.0f64; 3]);
        if let Some(p) = mesh.pos.first() {
            (lo, hi) = ([p.x, p.y, p.z], [p.x, p.y, p.z]);
        }
        for p in &mesh.pos {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        self.box_len = match mesh.boundary() {
            Boundary::Periodic { lx, ly } => [Some(lx), Some(ly)],
            _ => [None; 2],
        };
        // Keep the grid to a few dozen cells per node: a long thin shape (or a
        // node sent far away) gets wider cells, still valid as cells only need
        // to be at least the radius wide. Sized in f64, so nothing overflows.
        let limit = (32 * mesh.n_nodes()).max(1 << 12) as f64;
        let mut cell = r;
        let dims = loop {
            let dims: [f64; 3] =
                std::array::from_fn(|a| match self.box_len.get(a).copied().flatten() {
                    Some(l) => (l / cell).floor().max(1.0),
                    // Room for the shape to grow a little before a rebuild, plus
                    // one layer of border cells that no node is put in.
                    None => {
                        ((hi[a] - lo[a] + 2.0 * margin(cell, hi[a] - lo[a])) / cell)
                            .ceil()
                            .max(1.0)
                            + 2.0
                    }
                });
            let cells = dims[0] * dims[1] * dims[2];
            if cells <= limit {
                break dims;
            }
            cell *= (cells / limit).cbrt() * 1.01;
        };
        for a in 0..3 {
            self.dims[a] = dims[a] as i64;
            if let Some(l) = self.box_len.get(a).copied().flatten() {
                self.origin[a] = 0.0;
                self.inv_cell[a] = dims[a] / l;
            } else {
                self.origin[a] = lo[a] - margin(cell, hi[a] - lo[a]) - cell;
                self.inv_cell[a] = 1.0 / cell;
            }
        }
    }

    /// Cell coordinate along axis `a`: wrapped on periodic axes, clamped to
    /// the interior `1..d − 1` on open ones.
    #[inline(always)]
    fn coord(&self, a: usize, x: f64) -> i64 {
        self.coord_and_half(a, x).0
    }

    /// [`CellList::coord`], and whether `x` lies in the upper half of that
    /// cell (for a point beyond a clamped end: on the side of the end).
    #[inline(always)]
    fn coord_and_half(&self, a: usize, x: f64) -> (i64, bool) {
        let t = (x - self.origin[a]) * self.inv_cell[a];
        // floor without a libm call; `as` saturates, NaN gives 0.
        let c = t as i64;
        let c = if (c as f64) > t { c - 1 } else { c };
        if a < 2 && self.box_len[a].is_some() {
            (c.rem_euclid(self.dims[a]), t - c as f64 >= 0.5)
        } else {
            let k = c.clamp(1, self.dims[a] - 2);
            (k, t - k as f64 >= 0.5)
        }
    }

    /// The first of the two cells along axis `a` that hold every point
    /// within the radius of `x`: the cell of `x` and its neighbour on the
    /// side of `x` within the cell (wrapped on periodic axes). Exact: the
    /// radius is at most half a cell, so from the lower half of cell c a
    /// ball reaches c − 1 at most, from the upper half c + 1 at most; beyond
    /// a clamped end every node lies in the interior, on the end's side.
    #[inline(always)]
    fn first_of_two(&self, a: usize, x: f64) -> i64 {
        let (c, upper) = self.coord_and_half(a, x);
        let first = if upper { c } else { c - 1 };
        if a < 2 && self.box_len[a].is_some() {
            first.rem_euclid(self.dims[a])
        } else {
            first
        }
    }

    #[inline(always)]
    fn cell_index(&self, p: &Vec3) -> u32 {
        let [x, y, z] = [self.coord(0, p.x), self.coord(1, p.y), self.coord(2, p.z)];
        ((x * self.dims[1] + y) * self.dims[2] + z) as u32
    }

    /// Whether `p` lies outside the interior cells along an open axis.
    #[inline(always)]
    fn outside(&self, p: &Vec3) -> bool {
        (0..3).any(|a| {
            let t = (p[a] - self.origin[a]) * self.inv_cell[a];
            (a == 2 || self.box_len[a].is_none()) && !(t >= 1.0 && t < (self.dims[a] - 1) as f64)
        })
    }

    #[inline(always)]
    fn link(&mut self, i: usize, c: u32) {
        let h = self.head[c as usize];
        self.entries[i].next = h;
        self.entries[i].prev = NONE;
        if h != NONE {
            self.entries[h as usize].prev = i as u32;
        }
        self.head[c as usize] = i as u32;
        self.cell_of[i] = c;
    }

    #[inline(always)]
    fn unlink(&mut self, i: usize) {
        let Entry {
            prev: p, next: n, ..
        } = self.entries[i];
        if p == NONE {
            self.head[self.cell_of[i] as usize] = n;
        } else {
            self.entries[p as usize].next = n;
        }
        if n != NONE {
            self.entries[n as usize].prev = p;
        }
    }

    /// Record that node `i` moved (to its current position in `mesh`).
    #[inline]
    pub fn update(&mut self, mesh: &Mesh, i: usize) {
        let p = mesh.pos[i];
        if self.outside(&p) {
            self.rebuild(mesh);
            return;
        }
        self.entries[i].pos = [p.x, p.y, p.z];
        let c = self.cell_index(&p);
        if c != self.cell_of[i] {
            self.unlink(i);
            self.link(i, c);
        }
    }

    /// Whether any node that `skip` does not reject lies closer than √`r2`
    /// to `p` (minimum image in periodic boxes); `r2` must not exceed the
    /// squared radius the list was built for. `skip` is asked only about nodes
    /// within range, so it may be slow. Positions are the list's own copies,
    /// as of the last [`CellList::update`].
    ///
    /// Visits the 2 × 2 × 2 block of cells nearest `p` (per axis, the cell of
    /// `p` and its neighbour on `p`'s side), exact also for a point outside
    /// the grid. (In a periodic box one cell wide a cell is visited twice:
    /// harmless for an `any` query.)
    #[inline]
    pub fn any_within(&self, mesh: &Mesh, p: &Vec3, r2: f64, skip: impl Fn(u32) -> bool) -> bool {
        debug_assert!(r2 <= self.radius * self.radius);
        debug_assert_eq!(self.entries.len(), mesh.n_nodes());
        match self.box_len {
            [Some(lx), Some(ly)] => self.any_within_periodic(p, r2, lx, ly, skip),
            _ => {
                let [x, y, z] = [
                    self.first_of_two(0, p.x),
                    self.first_of_two(1, p.y),
                    self.first_of_two(2, p.z),
                ];
                let (dy, dz) = (self.dims[1], self.dims[2]);
                let first = ((x * dy + y) * dz + z) as usize;
                // Rows (x, y), (x, y + 1), (x + 1, y), (x + 1, y + 1), two
                // consecutive z cells each.
                [0, dz, dy * dz, (dy + 1) * dz].into_iter().any(|off| {
                    let row = first + off as usize;
                    self.cell_has(self.head[row], p, r2, 0.0, 0.0, &skip)
                        || self.cell_has(self.head[row + 1], p, r2, 0.0, 0.0, &skip)
                })
            }
        }
    }

    /// [`CellList::any_within`] with x and y wrapped in an `lx × ly` box.
    fn any_within_periodic(
        &self,
        p: &Vec3,
        r2: f64,
        lx: f64,
        ly: f64,
        skip: impl Fn(u32) -> bool,
    ) -> bool {
        let two = |a: usize, x: f64| {
            let first = self.first_of_two(a, x);
            [first, (first + 1) % self.dims[a]]
        };
        let z = self.first_of_two(2, p.z);
        for x in two(0, p.x) {
            for y in two(1, p.y) {
                let row = (x * self.dims[1] + y) * self.dims[2];
                for z in [z, z + 1] {
                    if self.cell_has(self.head[(row + z) as usize], p, r2, lx, ly, &skip) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Call `f` for every node closer than `r` to the box `[lo, hi]`
    /// (Euclidean distance to the box; 0 inside it), each once, in a fixed
    /// order. Unlike [`CellList::any_within`], `r` may exceed the radius the
    /// list was built for: the query spans as many cells as the box needs.
    /// In a periodic box, x and y distances are taken to the nearest image of
    /// the box (exact while the box plus `r` spans less than half the box
    /// lengths). Positions are the list's own copies. Exact for the same
    /// reason as `any_within`: along an open axis the nodes all lie in the
    /// interior cells, and clamping the query's ends to the interior only
    /// brings them closer to the nodes.
    pub fn for_each_near_box(&self, lo: &Vec3, hi: &Vec3, r: f64, mut f: impl FnMut(u32)) {
        let r2 = r * r;
        let centre = (lo + hi) / 2.0;
        let half = (hi - lo) / 2.0;
        let (lx, ly) = match self.box_len {
            [Some(lx), Some(ly)] => (lx, ly),
            _ => (0.0, 0.0),
        };
        // Cell ranges per axis: (first, count), wrapped on periodic axes.
        let range = |a: usize| -> (i64, i64) {
            let d = self.dims[a];
            let (c0, c1) = (self.coord(a, lo[a] - r), self.coord(a, hi[a] + r));
            if a < 2 && self.box_len[a].is_some() {
                // The extent in cells, from the unwrapped coordinates.
                let span = ((hi[a] - lo[a] + 2.0 * r) * self.inv_cell[a]).ceil() as i64 + 1;
                if span >= d {
                    (0, d)
                } else {
                    (c0, span)
                }
            } else {
                (c0, c1 - c0 + 1)
            }
        };
        let ((x0, nx), (y0, ny), (z0, nz)) = (range(0), range(1), range(2));
        for x in x0..x0 + nx {
            let x = x.rem_euclid(self.dims[0]);
            for y in y0..y0 + ny {
                let y = y.rem_euclid(self.dims[1]);
                let row = (x * self.dims[1] + y) * self.dims[2];
                for z in z0..z0 + nz {
                    let mut j = self.head[(row + z) as usize];
                    while j != NONE {
                        let e = &self.entries[j as usize];
                        let (mut dx, mut dy, dz) = (
                            e.pos[0] - centre.x,
                            e.pos[1] - centre.y,
                            e.pos[2] - centre.z,
                        );
                        if lx > 0.0 {
                            dx -= lx * (dx / lx).round();
                            dy -= ly * (dy / ly).round();
                        }
                        let out = |d: f64, h: f64| (d.abs() - h).max(0.0);
                        let (ox, oy, oz) = (out(dx, half.x), out(dy, half.y), out(dz, half.z));
                        if ox * ox + oy * oy + oz * oz < r2 {
                            f(j);
                        }
                        j = e.next;
                    }
                }
            }
        }
    }

    /// Whether the list starting at `first` holds a node within range of `p`
    /// that `skip` does not reject; `lx`, `ly` > 0 apply the minimum image.
    #[inline(always)]
    fn cell_has(
        &self,
        first: u32,
        p: &Vec3,
        r2: f64,
        lx: f64,
        ly: f64,
        skip: &impl Fn(u32) -> bool,
    ) -> bool {
        let mut j = first;
        while j != NONE {
            let e = &self.entries[j as usize];
            let (mut dx, mut dy, dz) = (e.pos[0] - p.x, e.pos[1] - p.y, e.pos[2] - p.z);
            if lx > 0.0 {
                // The same minimum image as `Mesh::min_image`.
                dx -= lx * (dx / lx).round();
                dy -= ly * (dy / ly).round();
            }
            if dx * dx + dy * dy + dz * dz < r2 && !skip(j) {
                return true;
            }
            j = e.next;
        }
        false
    }
}

/// Brute-force closest non-bonded pair distance (for tests and checks).
pub fn min_nonbonded_distance(mesh: &Mesh) -> f64 {
    let n = mesh.n_nodes();
    let mut best = f64::INFINITY;
    for i in 0..n {
        for j in i + 1..n {
            if mesh.bonded(i, j) {
                continue;
            }
            best = best.min(mesh.delta(i, j).norm());
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch};
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// The grid answers every query like a brute-force scan, also after moves
    /// that leave the grid (rebuild) and for query points far outside it.
    fn matches_brute_force(mut mesh: Mesh, big: f64) {
        let mut cl = CellList::new(&mesh, 1.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let n = mesh.n_nodes();
        let mut hits = 0;
        for step in 0..4000 {
            let i = rng.gen_range(0..n);
            let s = if step % 500 == 0 { big } else { 0.4 };
            let d = Vec3::new(
                rng.gen_range(-s..s),
                rng.gen_range(-s..s),
                rng.gen_range(-s..s),
            );
            let p = mesh.pos[i] + d;
            let brute =
                (0..n).any(|j| j != i && mesh.min_image(mesh.pos[j] - p).norm_squared() < 1.0);
            assert_eq!(
                cl.any_within(&mesh, &p, 1.0, |j| j as usize == i),
                brute,
                "step {step}"
            );
            hits += brute as usize;
            mesh.pos[i] = mesh.wrap(p);
            cl.update(&mesh, i);
        }
        assert!(
            hits > 100 && hits < 3900,
            "{hits} hits: the test tests nothing"
        );
    }

    #[test]
    fn matches_brute_force_on_a_vesicle() {
        let r = icosphere_radius_for_bond(3, 1.0);
        matches_brute_force(icosphere(3, r).unwrap(), 3.0 * r);
    }

    #[test]
    fn matches_brute_force_on_a_patch() {
        matches_brute_force(planar_patch(10, 10, 1.0).unwrap(), 8.0);
    }

    /// A node sent absurdly far away makes wide cells, not a huge grid.
    #[test]
    fn a_far_node_keeps_the_grid_small() {
        let r = icosphere_radius_for_bond(2, 1.0);
        let mut mesh = icosphere(2, r).unwrap();
        mesh.pos[0] = Vec3::new(0.0, 0.0, 1e300);
        let cl = CellList::new(&mesh, 1.0);
        assert!(cl.head.len() <= 1 << 12);
        let p = mesh.pos[5];
        let brute = (0..mesh.n_nodes()).any(|j| j != 5 && (mesh.pos[j] - p).norm_squared() < 1.0);
        assert_eq!(cl.any_within(&mesh, &p, 1.0, |j| j == 5), brute);
    }

    /// `for_each_near_box` with distances beyond the list's radius finds
    /// exactly the nodes a brute-force scan finds, open and periodic, inside
    /// and outside the grid.
    #[test]
    fn wide_queries_match_brute_force() {
        let r = icosphere_radius_for_bond(3, 1.0);
        let meshes = [
            icosphere(3, r).unwrap(),
            planar_patch(10, 10, 1.0).unwrap(),
            periodic_patch(8, 8, 1.0).unwrap(),
            periodic_patch(4, 4, 0.6).unwrap(),
        ];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        for mesh in &meshes {
            let cl = CellList::new(mesh, 1.0);
            for _ in 0..300 {
                let i = rng.gen_range(0..mesh.n_nodes());
                let s = 3.0 * r;
                let p = mesh.pos[i]
                    + Vec3::new(
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                        rng.gen_range(-s..s),
                    );
                let rad = rng.gen_range(0.5..3.0);
                let half = Vec3::new(
                    rng.gen_range(0.0..1.5),
                    rng.gen_range(0.0..1.5),
                    rng.gen_range(0.0..1.5),
                );
                let mut got = Vec::new();
                cl.for_each_near_box(&(p - half), &(p + half), rad, |j| got.push(j));
                got.sort_unstable();
                let brute: Vec<u32> = (0..mesh.n_nodes() as u32)
                    .filter(|&j| {
                        let d = mesh.min_image(mesh.pos[j as usize] - p);
                        let o = d.abs() - half;
                        o.map(|c| c.max(0.0)).norm() < rad
                    })
                    .collect();
                assert_eq!(got, brute);
            }
        }
    }

    #[test]
    fn matches_brute_force_in_a_periodic_box() {
        matches_brute_force(periodic_patch(8, 8, 1.0).unwrap(), 8.0);
        // A box under 3 cells wide visits some cells twice.
        matches_brute_force(periodic_patch(4, 4, 0.6).unwrap(), 3.0);
    }
}
