//! Triangulated surface connectivity: node positions, ordered neighbour rings,
//! fixed frame nodes of planar patches and the periodic box, plus builders
//! (icosphere, planar patches), bond flips and `validate()`.
//!
//! A node's ring lists its neighbours counter-clockwise seen from outside (from
//! the side the surface normal points to), so node `i` and two consecutive ring
//! entries `ring[k], ring[k+1]` form an outward-oriented triangle. Frame nodes of
//! a planar patch have an *open* ring (a fan): the first and last entries are not
//! joined by a triangle.

mod builders;
mod flip;
pub mod repair;
mod ring;
mod validate;

pub use builders::{icosphere, icosphere_radius_for_bond, periodic_patch, planar_patch};
pub use flip::{FlipRecord, FlipTopology};
pub(crate) use ring::Ring;
pub(crate) use ring::{shift_in, shift_out};
pub use validate::{check_position, rings_from_triangles, MAX_COORDINATE, MAX_VALENCE};

use nalgebra::Vector3;
use std::fmt;

/// A 3-vector of f64, the coordinate type used throughout.
pub type Vec3 = Vector3<f64>;

/// Error raised when a mesh is malformed; names the first offending node.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshError {
    /// The first node found to be wrong, if the problem is local to one.
    pub node: Option<usize>,
    /// Plain-language description.
    pub message: String,
}

impl MeshError {
    pub(crate) fn at(node: usize, message: impl Into<String>) -> Self {
        MeshError {
            node: Some(node),
            message: message.into(),
        }
    }
    pub(crate) fn global(message: impl Into<String>) -> Self {
        MeshError {
            node: None,
            message: message.into(),
        }
    }
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.node {
            Some(n) => write!(f, "node {n}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for MeshError {}

/// The kind of surface: closed (vesicle), open patch with a fixed frame, or a
/// periodic patch in an `lx × ly` box (bonds use the minimum image in x and y).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Boundary {
    /// Closed surface without boundary (Euler characteristic 2 for a sphere).
    Closed,
    /// Planar patch whose rim nodes are fixed (Euler characteristic 1).
    Frame,
    /// Periodic patch in the box `[0, lx) × [0, ly)` (Euler characteristic 0).
    Periodic {
        /// Box length along x.
        lx: f64,
        /// Box length along y.
        ly: f64,
    },
}

/// Connectivity and positions of a triangulated surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub(crate) pos: Vec<Vec3>,
    pub(crate) rings: Vec<Ring>,
    pub(crate) frame: Vec<bool>,
    pub(crate) boundary: Boundary,
}

impl Mesh {
    /// Build a mesh from positions and ordered neighbour rings, checking that it
    /// is an oriented manifold (see [`Mesh::validate`]). `frame[i]` marks the fixed
    /// rim nodes of a planar patch (their rings are open fans).
    pub fn from_rings(
        pos: Vec<Vec3>,
        rings: Vec<Vec<u32>>,
        frame: Vec<bool>,
        boundary: Boundary,
    ) -> Result<Mesh, MeshError> {
        if pos.len() != rings.len() || pos.len() != frame.len() {
            return Err(MeshError::global(format!(
                "{} positions but {} neighbour rings and {} frame flags",
                pos.len(),
                rings.len(),
                frame.len()
            )));
        }
        let mesh = Mesh {
            pos,
            rings: rings.iter().map(|r| Ring::from_slice(r)).collect(),
            frame,
            boundary,
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.pos.len()
    }

    /// Number of edges (bonds).
    pub fn n_edges(&self) -> usize {
        self.rings.iter().map(|r| r.len()).sum::<usize>() / 2
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles().len()
    }

    /// The surface kind.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Position of node `i`.
    #[inline]
    pub fn position(&self, i: usize) -> Vec3 {
        self.pos[i]
    }

    /// All positions.
    #[inline]
    pub fn positions(&self) -> &[Vec3] {
        &self.pos
    }

    /// Ordered neighbour ring of node `i`.
    #[inline]
    pub fn ring(&self, i: usize) -> &[u32] {
        &self.rings[i]
    }

    /// Whether node `i` is a fixed frame (rim) node.
    #[inline]
    pub fn is_frame(&self, i: usize) -> bool {
        self.frame[i]
    }

    /// Whether node `i`'s ring is closed (true for every node of closed and
    /// periodic meshes, false for frame nodes).
    #[inline]
    pub fn ring_closed(&self, i: usize) -> bool {
        !self.frame[i]
    }

    /// Valence (number of neighbours) of node `i`.
    #[inline(always)]
    pub fn valence(&self, i: usize) -> usize {
        self.rings[i].len()
    }

    /// Whether `i` and `j` are bonded.
    #[inline(always)]
    pub fn bonded(&self, i: usize, j: usize) -> bool {
        // Written out: `contains` may stay a call (it did in the flip check).
        let j = j as u32;
        #[allow(clippy::manual_contains)]
        self.rings[i].iter().any(|&x| x == j)
    }

    /// Vector from node `i` to point `p`, using the minimum image in a periodic box.
    #[inline]
    pub fn delta_to(&self, i: usize, p: &Vec3) -> Vec3 {
        self.min_image(p - self.pos[i])
    }

    /// Vector from node `i` to node `j` (minimum image in a periodic box).
    #[inline]
    pub fn delta(&self, i: usize, j: usize) -> Vec3 {
        self.min_image(self.pos[j] - self.pos[i])
    }

    /// Apply the minimum-image convention to a difference vector.
    #[inline]
    pub fn min_image(&self, mut d: Vec3) -> Vec3 {
        if let Boundary::Periodic { lx, ly } = self.boundary {
            d.x -= lx * (d.x / lx).round();
            d.y -= ly * (d.y / ly).round();
        }
        d
    }

    /// Wrap a position into the periodic box (identity for other meshes).
    #[inline]
    pub fn wrap(&self, mut p: Vec3) -> Vec3 {
        if let Boundary::Periodic { lx, ly } = self.boundary {
            p.x -= lx * (p.x / lx).floor();
            p.y -= ly * (p.y / ly).floor();
        }
        p
    }

    /// Set the position of node `i` (wrapped into the box for periodic meshes).
    /// Geometry kept elsewhere must be recomputed by the caller.
    pub fn set_position(&mut self, i: usize, p: Vec3) {
        self.pos[i] = self.wrap(p);
    }

    /// The oriented triangles, each listed once as `[a, b, c]` with `a` its
    /// smallest node id.
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        let mut tris = Vec::with_capacity(2 * self.n_nodes());
        for i in 0..self.n_nodes() {
            let ring = &self.rings[i];
            let v = ring.len();
            let count = if self.ring_closed(i) {
                v
            } else {
                v.saturating_sub(1)
            };
            for k in 0..count {
                let a = ring[k];
                let b = ring[(k + 1) % v];
                if (i as u32) < a && (i as u32) < b {
                    tris.push([i as u32, a, b]);
                }
            }
        }
        tris
    }

    /// Canonical edge list: every bond `(i, j)` with `i < j`, in node order.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges = Vec::with_capacity(self.n_edges());
        for (i, ring) in self.rings.iter().enumerate() {
            for &j in ring {
                if (i as u32) < j {
                    edges.push([i as u32, j]);
                }
            }
        }
        edges
    }

    /// Euler characteristic V − E + F.
    pub fn euler_characteristic(&self) -> i64 {
        self.n_nodes() as i64 - self.n_edges() as i64 + self.n_triangles() as i64
    }

    /// Expected Euler characteristic for this kind of surface (genus 0 assumed
    /// for closed meshes).
    pub fn expected_euler_characteristic(&self) -> i64 {
        match self.boundary {
            Boundary::Closed => 2,
            Boundary::Frame => 1,
            Boundary::Periodic { .. } => 0,
        }
    }

    /// Scale all positions component-wise (e.g. `(1, 1, 0.8)` squashes a sphere).
    pub fn scale(&mut self, s: Vec3) {
        for p in &mut self.pos {
            p.component_mul_assign(&s);
        }
    }

    /// Scale a periodic patch's box and its nodes' in-plane coordinates by `s`
    /// (heights unchanged): the trial state of a frame-tension box move.
    /// Errors on a closed or framed mesh, whose extent is not a box.
    pub fn scale_box(&mut self, s: f64) -> Result<(), String> {
        let Boundary::Periodic { lx, ly } = self.boundary else {
            return Err(
                "box moves need a periodic patch (periodic_patch); this mesh has no box".into(),
            );
        };
        if !(s.is_finite() && s > 0.0) {
            return Err(format!(
                "box scale must be a positive finite number, got {s}"
            ));
        }
        self.boundary = Boundary::Periodic {
            lx: lx * s,
            ly: ly * s,
        };
        for p in &mut self.pos {
            p.x *= s;
            p.y *= s;
        }
        Ok(())
    }

    /// Shortest and longest bond length.
    pub fn bond_length_range(&self) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = 0.0f64;
        for [i, j] in self.edges() {
            let l = self.delta(i as usize, j as usize).norm();
            lo = lo.min(l);
            hi = hi.max(l);
        }
        (lo, hi)
    }
}
