//! Line tension of a membrane domain: the energy τ·L of the boundary between
//! the tagged nodes (one lipid phase) and the rest, which keeps a domain
//! together as its nodes diffuse and drives domain-induced budding.
//!
//! The boundary is the dual contour: in a triangle with one node of the other
//! phase, it runs between the midpoints of the two mixed edges, so its length
//! there is half the edge joining the two like nodes. Summed over mixed
//! triangles this gives exactly L for a domain bounded by a straight lattice
//! row, and tends to the boundary's length as the mesh refines. Tags belong to
//! nodes, so flips and moves carry the domain with the material.

use crate::mesh::{FlipTopology, Mesh, Vec3};

/// What a checkpoint stores (the lookup is rebuilt).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct LineStored {
    tau: f64,
    nodes: Vec<u32>,
}

/// A domain with line tension τ: its tagged nodes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "LineStored", into = "LineStored")]
pub struct LineTension {
    tau: f64,
    nodes: Vec<u32>,
    /// `tagged[i]`: node i is in the domain (indexed up to the highest tag).
    tagged: Vec<bool>,
}

impl From<LineStored> for LineTension {
    fn from(s: LineStored) -> LineTension {
        LineTension::from_parts(s.tau, s.nodes)
    }
}

impl From<LineTension> for LineStored {
    fn from(l: LineTension) -> LineStored {
        LineStored {
            tau: l.tau,
            nodes: l.nodes,
        }
    }
}

impl LineTension {
    /// The domain of `nodes` on `mesh` with line tension `tau` (energy per
    /// unit boundary length).
    pub fn new(mesh: &Mesh, tau: f64, nodes: &[u32]) -> Result<LineTension, String> {
        let n = mesh.n_nodes();
        if let Some(&bad) = nodes.iter().find(|&&i| i as usize >= n) {
            return Err(format!(
                "line_tension: node {bad} does not exist (the mesh has {n} nodes)"
            ));
        }
        let l = LineTension::from_parts(tau, nodes.to_vec());
        l.validate()?;
        Ok(l)
    }

    fn from_parts(tau: f64, mut nodes: Vec<u32>) -> LineTension {
        nodes.sort_unstable();
        nodes.dedup();
        let mut tagged = vec![false; nodes.last().map_or(0, |&i| i as usize + 1)];
        for &i in &nodes {
            tagged[i as usize] = true;
        }
        LineTension { tau, nodes, tagged }
    }

    /// Line tension τ.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// Tagged node ids (sorted).
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// Whether node `i` is in the domain.
    #[inline]
    pub fn is_tagged(&self, i: usize) -> bool {
        self.tagged.get(i).copied().unwrap_or(false)
    }

    /// Boundary length inside triangle (a, b, c) with positions `xa, xb, xc`
    /// (already minimum-imaged relative to each other): half the edge between
    /// the two like nodes of a mixed triangle, 0 for a pure one.
    #[inline]
    fn segment(&self, a: usize, b: usize, c: usize, xa: &Vec3, xb: &Vec3, xc: &Vec3) -> f64 {
        let (ta, tb, tc) = (self.is_tagged(a), self.is_tagged(b), self.is_tagged(c));
        if ta == tb && tb == tc {
            0.0
        } else if ta == tb {
            0.5 * (xa - xb).norm()
        } else if tb == tc {
            0.5 * (xb - xc).norm()
        } else {
            0.5 * (xc - xa).norm()
        }
    }

    /// Boundary length in triangle (a, b, c) of `mesh`, node `moved` (if any)
    /// placed at the given position.
    #[inline]
    fn triangle(&self, mesh: &Mesh, [a, b, c]: [usize; 3], moved: Option<(usize, &Vec3)>) -> f64 {
        let at = |i: usize| match moved {
            Some((m, p)) if m == i => *p,
            _ => mesh.position(i),
        };
        // Relative vectors from a (minimum image across a periodic box).
        let xa = at(a);
        let xb = xa + mesh.min_image(at(b) - xa);
        let xc = xa + mesh.min_image(at(c) - xa);
        self.segment(a, b, c, &xa, &xb, &xc)
    }

    /// Total boundary length L of the domain on `mesh`.
    pub fn length(&self, mesh: &Mesh) -> f64 {
        mesh.triangles()
            .into_iter()
            .map(|[a, b, c]| self.triangle(mesh, [a as usize, b as usize, c as usize], None))
            .sum()
    }

    /// Line energy τ L.
    pub fn energy(&self, mesh: &Mesh) -> f64 {
        self.tau * self.length(mesh)
    }

    /// Change of τ L when node `i` (with a closed ring) moves from its
    /// position to `p`: only the triangles around `i` change.
    #[inline]
    pub fn move_delta(&self, mesh: &Mesh, i: usize, p: &Vec3) -> f64 {
        let ring = mesh.ring(i);
        let mut d = 0.0;
        for k in 0..ring.len() {
            let t = [i, ring[k] as usize, ring[(k + 1) % ring.len()] as usize];
            d += self.triangle(mesh, t, Some((i, p))) - self.triangle(mesh, t, None);
        }
        self.tau * d
    }

    /// Change of τ L when edge i–j flips to k–l: the two old triangles
    /// (i, j, k), (j, i, l) become (k, l, j), (l, k, i).
    #[inline]
    pub fn flip_delta(&self, mesh: &Mesh, t: &FlipTopology) -> f64 {
        let tri = |a, b, c| self.triangle(mesh, [a, b, c], None);
        let old = tri(t.i, t.j, t.k) + tri(t.j, t.i, t.l);
        let new = tri(t.k, t.l, t.j) + tri(t.l, t.k, t.i);
        self.tau * (new - old)
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        if !self.tau.is_finite() {
            return Err(format!(
                "line_tension: tau must be a finite number, got {}",
                self.tau
            ));
        }
        Ok(())
    }

    /// Check that every tagged node exists on `mesh`.
    pub fn check_mesh(&self, mesh: &Mesh) -> Result<(), String> {
        let n = mesh.n_nodes();
        match self.nodes.iter().find(|&&i| i as usize >= n) {
            Some(&bad) => Err(format!(
                "line_tension: node {bad} does not exist (the mesh has {n} nodes)"
            )),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::periodic_patch;

    /// A domain made of whole lattice rows of a periodic patch has two straight
    /// boundaries, each exactly the box width long.
    #[test]
    fn straight_boundary_has_the_box_length() {
        let mesh = periodic_patch(12, 12, 1.0).unwrap();
        let crate::mesh::Boundary::Periodic { lx, ly } = mesh.boundary() else {
            unreachable!()
        };
        let nodes: Vec<u32> = (0..mesh.n_nodes() as u32)
            .filter(|&i| {
                let y = mesh.position(i as usize).y;
                y > 0.3 * ly && y < 0.7 * ly
            })
            .collect();
        let l = LineTension::new(&mesh, 2.0, &nodes).unwrap();
        assert!(
            (l.length(&mesh) - 2.0 * lx).abs() < 1e-9 * lx,
            "{}",
            l.length(&mesh)
        );
        assert!((l.energy(&mesh) - 4.0 * lx).abs() < 1e-9 * lx);
    }

    /// A round domain of radius r on a flat lattice: the dual contour is a
    /// lattice polygon around the circle, within 10 % of 2πr at r = 6 bonds
    /// (the lattice boundary zig-zags; the excess falls as r grows).
    #[test]
    fn round_domain_has_about_its_perimeter() {
        let mesh = periodic_patch(30, 30, 1.0).unwrap();
        let crate::mesh::Boundary::Periodic { lx, ly } = mesh.boundary() else {
            unreachable!()
        };
        let c = Vec3::new(0.5 * lx, 0.5 * ly, 0.0);
        let r = 6.0;
        let nodes: Vec<u32> = (0..mesh.n_nodes() as u32)
            .filter(|&i| (mesh.position(i as usize) - c).norm() < r)
            .collect();
        let l = LineTension::new(&mesh, 1.0, &nodes).unwrap();
        let ratio = l.length(&mesh) / (2.0 * std::f64::consts::PI * r);
        assert!((0.95..1.10).contains(&ratio), "{ratio}");
    }
}
