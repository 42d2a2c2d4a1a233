//! Area/volume-only updates: what a scene whose energy reads no curvature
//! and no node areas (tension, pressure, area and volume constraints,
//! external potentials) needs from a move or a flip.
//!
//! A move changes the area and the cone volume of the moved node's
//! triangles only, so ΔA and ΔV come from those few triangles before and
//! after, with none of the mixed-area shares, cotangents, curvature vectors
//! or neighbour re-folds of the full update. Node caches are left out of date
//! (the membrane is *stale*) until [`Membrane::refresh`], which the script
//! layer calls before anything reads them; the area and volume sums are kept
//! current throughout and are never rewritten by a refresh, so reading a
//! membrane does not change what later updates do.

use super::node::{is_periodic, slot_count};
use super::{Membrane, Totals};
use crate::mesh::{FlipTopology, Mesh, Vec3};

/// A change of area and volume only (the bending sums stay zero).
#[inline(always)]
fn area_volume(da: f64, dv: f64) -> Totals {
    Totals {
        area: da,
        volume: dv,
        ..Totals::default()
    }
}

/// Twice the area and six times the cone volume of the counter-clockwise
/// triangle (u, v, w), from u's position and the edge vectors from u.
#[inline(always)]
fn area_cone(xu: &Vec3, e_uv: &Vec3, e_uw: &Vec3, with_cone: bool) -> (f64, f64) {
    let cross = e_uv.cross(e_uw);
    let cone = if with_cone { xu.dot(&cross) } else { 0.0 };
    (cross.norm(), cone)
}

impl Membrane {
    /// Change of area and volume of moving node `i` to `p` (already wrapped
    /// into a periodic box); the bending fields are zero.
    pub fn light_move_delta(&self, i: usize, p: &Vec3) -> Totals {
        let mesh = &self.mesh;
        let periodic = is_periodic(mesh);
        let old = mesh.position(i);
        let ring = mesh.ring(i);
        let v = ring.len();
        let (mut da2, mut dv6) = (0.0, 0.0);
        for k in 0..slot_count(mesh, i) {
            let (a, b) = (ring[k] as usize, ring[(k + 1) % v] as usize);
            let (xa, xb) = (mesh.position(a), mesh.position(b));
            let (a0, v0) = area_cone(
                &old,
                &mesh.min_image(xa - old),
                &mesh.min_image(xb - old),
                !periodic,
            );
            let (a1, v1) = area_cone(
                p,
                &mesh.min_image(xa - p),
                &mesh.min_image(xb - p),
                !periodic,
            );
            da2 += a1 - a0;
            dv6 += v1 - v0;
        }
        area_volume(0.5 * da2, dv6 / 6.0)
    }

    /// Apply a move whose change is `d` (from [`Membrane::light_move_delta`]).
    pub fn light_commit_move(&mut self, i: usize, p: Vec3, d: &Totals) {
        self.mesh.pos[i] = p;
        self.add_area_volume(d);
    }

    /// Change of area and volume of flipping the edge of `t`: triangles
    /// (i, j, k), (i, l, j) become (i, l, k), (j, k, l).
    pub fn light_flip_delta(&self, t: FlipTopology) -> Totals {
        let mesh = &self.mesh;
        let periodic = is_periodic(mesh);
        let xi = mesh.position(t.i);
        let rel = |n: usize| mesh.min_image(mesh.position(n) - xi);
        let (dj, dk, dl) = (rel(t.j), rel(t.k), rel(t.l));
        let xj = xi + dj;
        let (a1, v1) = area_cone(&xi, &dj, &dk, !periodic);
        let (a2, v2) = area_cone(&xi, &dl, &dj, !periodic);
        let (a3, v3) = area_cone(&xi, &dl, &dk, !periodic);
        let (a4, v4) = area_cone(&xj, &(dk - dj), &(dl - dj), !periodic);
        area_volume(0.5 * ((a3 + a4) - (a1 + a2)), ((v3 + v4) - (v1 + v2)) / 6.0)
    }

    /// Apply a flip whose change is `d` (validity already checked).
    pub fn light_commit_flip(&mut self, t: FlipTopology, d: &Totals) {
        self.mesh.flip(t);
        self.add_area_volume(d);
    }

    fn add_area_volume(&mut self, d: &Totals) {
        self.totals.area += d.area;
        self.totals.volume += d.volume;
        self.mark_stale();
    }

    /// Re-sum area and volume from the triangles (each once, from its
    /// smallest node, in node order: deterministic), removing the round-off
    /// of the incremental sums. The light counterpart of [`Membrane::resum`].
    pub fn resum_light(&mut self) {
        let (a2, v6) = triangle_sums(&self.mesh);
        self.totals.area = 0.5 * a2;
        self.totals.volume = v6 / 6.0;
    }

    fn mark_stale(&mut self) {
        if !self.stale {
            self.stale = true;
            self.totals.unit_bending = f64::NAN;
            self.totals.helfrich = f64::NAN;
        }
        self.generation += 1;
    }
}

/// (2A, 6V) summed over all triangles.
fn triangle_sums(mesh: &Mesh) -> (f64, f64) {
    let periodic = is_periodic(mesh);
    let (mut a2, mut v6) = (0.0, 0.0);
    for i in 0..mesh.n_nodes() {
        let ring = mesh.ring(i);
        let v = ring.len();
        let xi = mesh.position(i);
        for k in 0..slot_count(mesh, i) {
            let (a, b) = (ring[k] as usize, ring[(k + 1) % v] as usize);
            if a < i || b < i {
                continue;
            }
            let (ta, tv) = area_cone(
                &xi,
                &mesh.min_image(mesh.position(a) - xi),
                &mesh.min_image(mesh.position(b) - xi),
                !periodic,
            );
            a2 += ta;
            v6 += tv;
        }
    }
    (a2, v6)
}
