//! Strict self-avoidance: an update is rejected when a triangle it moves or
//! creates would meet another triangle anywhere other than at the vertices
//! and edge they share (`McParams::strict_self_avoidance`).
//!
//! Hard beads of diameter l_min keep nodes apart, but two bonds longer than
//! √2 l_min can still pass through each other (docs/stability.md); this
//! check closes that gap. Starting from a surface without intersections, it
//! keeps it so: only the triangles an update changes can start to meet
//! something, and each is tested against every triangle that could reach it.
//! The pair predicate is [`crate::geometry::intersect`], the one the
//! whole-mesh test uses.
//!
//! Which triangles could reach: every point of a triangle whose edges are
//! at most L long lies within L/√3 of one of its corners (the circumradius
//! of an acute triangle is at most L/√3; otherwise the farthest point lies
//! on an edge, within L/2 of an end). So every triangle meeting a changed
//! one has a corner within L/√3 of the changed triangles' bounding box,
//! with L a bound on every bond of the mesh: the cell list finds those
//! corners, their rings give the triangles. The bound L only grows (it is raised by each accepted update
//! and recomputed when the mesh is changed from outside), and any valid
//! bound gives the same decisions, so resumed runs stay bit-identical.

use crate::geometry::intersect::{boxes_overlap, mesh_faces_intersect, triangle_box};
use crate::mesh::{Boundary, FlipTopology, Mesh, Vec3};
use crate::spatial::CellList;

/// Slightly above 1/√3 = 0.57735…: the covering radius of a triangle per
/// unit of its longest edge, with room for rounding.
const COVER: f64 = 0.5774;

/// A triangle: its corners' ids, their positions and its bounding box.
type Face = ([u32; 3], [Vec3; 3], (Vec3, Vec3));

fn face(f: [u32; 3], x: impl Fn(u32) -> Vec3) -> Face {
    let t = f.map(x);
    (f, t, triangle_box(&t))
}

/// Scratch space and the bond-length bound of the strict check.
#[derive(Debug, Clone, Default)]
pub(super) struct Strict {
    /// Upper bound on every bond length of the mesh.
    reach: f64,
    /// Nodes near the centre of the current query.
    near: Vec<u32>,
    /// `stamp[n] == epoch`: node n is in `near`.
    stamp: Vec<u32>,
    epoch: u32,
    /// Triangles that could meet a changed one.
    faces: Vec<Face>,
    /// The triangles the update changes.
    changed: Vec<Face>,
}

/// Refuse strict self-avoidance where it is not implemented.
pub(super) fn check_mesh(mesh: &Mesh) -> Result<(), String> {
    match mesh.boundary() {
        Boundary::Periodic { .. } => Err(
            "strict_self_avoidance: periodic meshes are not supported (their triangles cross the box walls)"
                .into(),
        ),
        _ => Ok(()),
    }
}

impl Strict {
    /// Recompute the bond-length bound from `mesh`.
    pub(super) fn reset(&mut self, mesh: &Mesh) {
        self.reach = mesh.bond_length_range().1;
    }

    /// Whether moving node `i` to `p` keeps the surface free of
    /// intersections (given that it is free now). On success, raises the
    /// bond bound to the moved node's new bonds (the move is then accepted).
    pub(super) fn move_clear(&mut self, mesh: &Mesh, cells: &CellList, i: usize, p: &Vec3) -> bool {
        let me = i as u32;
        let at = |n: u32| {
            if n == me {
                *p
            } else {
                mesh.position(n as usize)
            }
        };
        let ring = mesh.ring(i);
        let v = ring.len();
        let slots = if mesh.ring_closed(i) { v } else { v - 1 };
        self.changed.clear();
        for k in 0..slots {
            self.changed
                .push(face([me, ring[k], ring[(k + 1) % v]], at));
        }
        let star = ring
            .iter()
            .map(|&j| (mesh.position(j as usize) - p).norm())
            .fold(0.0, f64::max);
        // The old star is replaced by the new one: skip every face of i.
        self.gather(mesh, cells, |f| f.contains(&me), at);
        let clear = self.pairs_clear();
        if clear {
            self.reach = self.reach.max(star);
        }
        clear
    }

    /// Whether flip `t` (edge i–j becomes k–l) keeps the surface free of
    /// intersections. On success, raises the bond bound to the new bond.
    pub(super) fn flip_clear(&mut self, mesh: &Mesh, cells: &CellList, t: FlipTopology) -> bool {
        let [i, j, k, l] = [t.i, t.j, t.k, t.l].map(|n| n as u32);
        let at = |n: u32| mesh.position(n as usize);
        self.changed.clear();
        self.changed.push(face([i, l, k], at));
        self.changed.push(face([j, k, l], at));
        let kl = (at(l) - at(k)).norm();
        // The two old faces are the only ones holding both i and j.
        self.gather(mesh, cells, |f| f.contains(&i) && f.contains(&j), at);
        let clear = self.pairs_clear();
        if clear {
            self.reach = self.reach.max(kl);
        }
        clear
    }

    /// Collect in `faces` every face, but those `skip` names, with a corner
    /// closer than L/√3 to the changed faces' bounding box, each once, and
    /// whose own box meets that box.
    fn gather(
        &mut self,
        mesh: &Mesh,
        cells: &CellList,
        skip: impl Fn(&[u32; 3]) -> bool,
        at: impl Fn(u32) -> Vec3 + Copy,
    ) {
        if self.stamp.len() != mesh.n_nodes() {
            self.stamp = vec![0; mesh.n_nodes()];
            self.epoch = 0;
        }
        if self.epoch == u32::MAX {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.epoch = 0;
        }
        self.epoch += 1;
        let epoch = self.epoch;
        self.near.clear();
        let (mut lo, mut hi) = self.changed[0].2;
        for c in &self.changed[1..] {
            lo = lo.inf(&c.2 .0);
            hi = hi.sup(&c.2 .1);
        }
        let union = (lo, hi);
        let r = COVER * self.reach * (1.0 + 1e-9);
        let near = &mut self.near;
        cells.for_each_near_box(&lo, &hi, r, |n| near.push(n));
        for &n in &self.near {
            self.stamp[n as usize] = epoch;
        }
        self.faces.clear();
        for &n in &self.near {
            let ring = mesh.ring(n as usize);
            let v = ring.len();
            let slots = if mesh.ring_closed(n as usize) {
                v
            } else {
                v - 1
            };
            for s in 0..slots {
                let (a, b) = (ring[s], ring[(s + 1) % v]);
                // Listed from its lowest-numbered near corner only.
                let first = |c: u32| c > n || self.stamp[c as usize] != epoch;
                let f = [n, a, b];
                if first(a) && first(b) && !skip(&f) {
                    let g = face(f, at);
                    if boxes_overlap(&g.2, &union) {
                        self.faces.push(g);
                    }
                }
            }
        }
    }

    /// Whether no changed face meets a gathered face or another changed face.
    fn pairs_clear(&self) -> bool {
        let meet = |a: &Face, b: &Face| {
            boxes_overlap(&a.2, &b.2) && mesh_faces_intersect(a.0, &a.1, b.0, &b.1)
        };
        for (s, c) in self.changed.iter().enumerate() {
            if self.changed[s + 1..].iter().any(|d| meet(c, d)) {
                return false;
            }
            if self.faces.iter().any(|f| meet(c, f)) {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, icosphere_radius_for_bond, planar_patch};
    use crate::self_intersect::self_intersections;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn clean(mesh: &Mesh) -> bool {
        self_intersections(mesh).unwrap().count() == 0
    }

    /// Large random moves (no bond window, no hard core), each decided by
    /// the local check and by the whole-mesh test of the moved mesh: the two
    /// agree on every proposal, and accepted ones crumple the surface.
    fn moves_agree_with_the_whole_mesh_test(mut mesh: Mesh, step: f64, trials: usize) {
        let mut cells = CellList::new(&mesh, 1.0);
        let mut strict = Strict::default();
        strict.reset(&mesh);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let (mut yes, mut no) = (0, 0);
        for trial in 0..trials {
            let i = rng.gen_range(0..mesh.n_nodes());
            if mesh.is_frame(i) {
                continue;
            }
            let d = Vec3::new(
                rng.gen_range(-step..step),
                rng.gen_range(-step..step),
                rng.gen_range(-step..step),
            );
            let old = mesh.position(i);
            let p = old + d;
            let local = strict.move_clear(&mesh, &cells, i, &p);
            mesh.set_position(i, p);
            assert_eq!(local, clean(&mesh), "trial {trial}, node {i}");
            if local {
                cells.update(&mesh, i);
                yes += 1;
            } else {
                mesh.set_position(i, old);
                no += 1;
            }
        }
        assert!(
            yes > trials / 10 && no > trials / 20,
            "{yes} clear, {no} not"
        );
    }

    #[test]
    fn moves_on_a_vesicle() {
        let r = icosphere_radius_for_bond(3, 1.0);
        moves_agree_with_the_whole_mesh_test(icosphere(3, r).unwrap(), 1.2, 1500);
    }

    #[test]
    fn moves_on_a_framed_patch() {
        moves_agree_with_the_whole_mesh_test(planar_patch(8, 8, 1.0).unwrap(), 1.0, 1500);
    }

    /// Flips of random edges of a crumpled vesicle, decided locally and by
    /// the whole-mesh test of the flipped mesh.
    #[test]
    fn flips_agree_with_the_whole_mesh_test() {
        let r = icosphere_radius_for_bond(3, 1.0);
        let mut mesh = icosphere(3, r).unwrap();
        let mut strict = Strict::default();
        // Crumple with clean moves first, so that flips can cross faces.
        let mut cells = CellList::new(&mesh, 1.0);
        strict.reset(&mesh);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for _ in 0..4000 {
            let i = rng.gen_range(0..mesh.n_nodes());
            let d = Vec3::new(
                rng.gen_range(-0.8..0.8),
                rng.gen_range(-0.8..0.8),
                rng.gen_range(-0.8..0.8),
            );
            let p = mesh.position(i) + d;
            if strict.move_clear(&mesh, &cells, i, &p) {
                mesh.set_position(i, p);
                cells.update(&mesh, i);
            }
        }
        assert!(clean(&mesh));
        let (mut yes, mut no) = (0, 0);
        for trial in 0..1500 {
            let i = rng.gen_range(0..mesh.n_nodes());
            let ring = mesh.ring(i);
            let j = ring[rng.gen_range(0..ring.len())] as usize;
            let Some(t) = mesh.flip_topology(i, j) else {
                continue;
            };
            if mesh.bonded(t.k, t.l) || mesh.valence(i) <= 3 || mesh.valence(j) <= 3 {
                continue;
            }
            let local = strict.flip_clear(&mesh, &cells, t);
            let rec = mesh.flip(t);
            assert_eq!(local, clean(&mesh), "trial {trial}, edge {i}–{j}");
            if local {
                yes += 1;
            } else {
                mesh.unflip(&rec);
                no += 1;
            }
        }
        assert!(yes > 100 && no > 20, "{yes} clear, {no} not");
    }

    #[test]
    fn periodic_meshes_are_refused() {
        let m = crate::mesh::periodic_patch(4, 4, 1.0).unwrap();
        assert!(check_mesh(&m).unwrap_err().contains("periodic"));
    }
}
