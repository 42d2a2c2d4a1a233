//! Gaussian rigidity: E_G = Σ_i κ_G,i K_G,i with the integrated Gaussian
//! curvature by the angle deficit, K_G,i = 2π − Σ (angles of i's triangles at
//! i), and κ_G per node: a value on a node set (one lipid phase) and another
//! on the rest.
//!
//! Discrete Gauss–Bonnet: on any closed triangulated surface Σ_i K_G,i =
//! 2πχ exactly (V − E + F with Σ angles = πF, 3F = 2E), so with one κ_G the
//! term is the constant 4πκ_G on a sphere and 0 on a periodic patch (χ = 0);
//! only a κ_G that differs between phases does work, through the domain's
//! boundary. A framed patch would need the rim's geodesic-curvature term for
//! that identity, so this term refuses framed patches.

use crate::mesh::{Boundary, FlipTopology, Mesh, Vec3};
use std::f64::consts::PI;

/// What a checkpoint stores (the lookup is rebuilt).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct GaussianStored {
    kappa_g: f64,
    kappa_g_other: f64,
    nodes: Option<Vec<u32>>,
}

/// The Gaussian term: κ_G on `nodes` (all nodes if `None`), κ_G,other on the rest.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "GaussianStored", into = "GaussianStored")]
pub struct Gaussian {
    kappa_g: f64,
    kappa_g_other: f64,
    nodes: Option<Vec<u32>>,
    /// `tagged[i]`: node i has κ_G (indexed up to the highest tag).
    tagged: Vec<bool>,
}

impl From<GaussianStored> for Gaussian {
    fn from(s: GaussianStored) -> Gaussian {
        Gaussian::from_parts(s.kappa_g, s.kappa_g_other, s.nodes)
    }
}

impl From<Gaussian> for GaussianStored {
    fn from(g: Gaussian) -> GaussianStored {
        GaussianStored {
            kappa_g: g.kappa_g,
            kappa_g_other: g.kappa_g_other,
            nodes: g.nodes,
        }
    }
}

/// Angle at `a` of the triangle (a, b, c) given the edge vectors from a.
#[inline]
fn angle(u: &Vec3, v: &Vec3) -> f64 {
    u.cross(v).norm().atan2(u.dot(v))
}

impl Gaussian {
    /// κ_G on `nodes` (every node if `None`) and `kappa_g_other` on the rest.
    pub fn new(
        mesh: &Mesh,
        kappa_g: f64,
        nodes: Option<&[u32]>,
        kappa_g_other: f64,
    ) -> Result<Gaussian, String> {
        let n = mesh.n_nodes();
        if let Some(&bad) = nodes.and_then(|s| s.iter().find(|&&i| i as usize >= n)) {
            return Err(format!(
                "gaussian: node {bad} does not exist (the mesh has {n} nodes)"
            ));
        }
        let g = Gaussian::from_parts(kappa_g, kappa_g_other, nodes.map(<[u32]>::to_vec));
        g.validate()?;
        g.check_mesh(mesh)?;
        Ok(g)
    }

    fn from_parts(kappa_g: f64, kappa_g_other: f64, nodes: Option<Vec<u32>>) -> Gaussian {
        let nodes = nodes.map(|mut v| {
            v.sort_unstable();
            v.dedup();
            v
        });
        let mut tagged = Vec::new();
        if let Some(v) = &nodes {
            tagged = vec![false; v.last().map_or(0, |&i| i as usize + 1)];
            for &i in v {
                tagged[i as usize] = true;
            }
        }
        Gaussian {
            kappa_g,
            kappa_g_other,
            nodes,
            tagged,
        }
    }

    /// κ_G of node `i`.
    #[inline]
    pub fn kappa_of(&self, i: usize) -> f64 {
        match &self.nodes {
            None => self.kappa_g,
            Some(_) if self.tagged.get(i).copied().unwrap_or(false) => self.kappa_g,
            Some(_) => self.kappa_g_other,
        }
    }

    /// Whether every node has the same κ_G (then the term is a topological
    /// constant and no move or flip changes it).
    #[inline]
    pub fn uniform(&self) -> bool {
        self.nodes.is_none() || self.kappa_g == self.kappa_g_other
    }

    /// κ_G of the node set (of every node without one).
    pub fn kappa_g(&self) -> f64 {
        self.kappa_g
    }

    /// κ_G of the nodes outside the set.
    pub fn kappa_g_other(&self) -> f64 {
        self.kappa_g_other
    }

    /// The node set (`None`: all nodes).
    pub fn nodes(&self) -> Option<&[u32]> {
        self.nodes.as_deref()
    }

    /// Σ_v κ_G,v θ_v over the corners of triangle (a, b, c), `moved` placed
    /// at its position.
    #[inline]
    fn weighted_angles(
        &self,
        mesh: &Mesh,
        [a, b, c]: [usize; 3],
        moved: Option<(usize, &Vec3)>,
    ) -> f64 {
        let at = |n: usize| match moved {
            Some((m, p)) if m == n => *p,
            _ => mesh.position(n),
        };
        let xa = at(a);
        let ab = mesh.min_image(at(b) - xa);
        let ac = mesh.min_image(at(c) - xa);
        let bc = ac - ab;
        self.kappa_of(a) * angle(&ab, &ac)
            + self.kappa_of(b) * angle(&bc, &-ab)
            + self.kappa_of(c) * angle(&-ac, &-bc)
    }

    /// Angle deficit K_G,i = 2π − Σ angles at i of every node (integrated
    /// Gaussian curvature; every ring must be closed).
    pub fn deficits(mesh: &Mesh) -> Vec<f64> {
        let mut d = vec![2.0 * PI; mesh.n_nodes()];
        for [a, b, c] in mesh.triangles() {
            let (a, b, c) = (a as usize, b as usize, c as usize);
            let xa = mesh.position(a);
            let ab = mesh.min_image(mesh.position(b) - xa);
            let ac = mesh.min_image(mesh.position(c) - xa);
            let bc = ac - ab;
            d[a] -= angle(&ab, &ac);
            d[b] -= angle(&bc, &-ab);
            d[c] -= angle(&-ac, &-bc);
        }
        d
    }

    /// Total Σ κ_G,i K_G,i from scratch.
    pub fn energy(&self, mesh: &Mesh) -> f64 {
        Gaussian::deficits(mesh)
            .iter()
            .enumerate()
            .map(|(i, d)| self.kappa_of(i) * d)
            .sum()
    }

    /// Change of the energy when node `i` (closed ring) moves to `p`: the
    /// angles of its triangles change, at i and at its neighbours.
    #[inline]
    pub fn move_delta(&self, mesh: &Mesh, i: usize, p: &Vec3) -> f64 {
        if self.uniform() {
            return 0.0;
        }
        let ring = mesh.ring(i);
        let v = ring.len();
        let mut d = 0.0;
        for k in 0..v {
            let t = [
                i,
                ring[k] as usize,
                ring[if k + 1 == v { 0 } else { k + 1 }] as usize,
            ];
            d += self.weighted_angles(mesh, t, Some((i, p))) - self.weighted_angles(mesh, t, None);
        }
        // E = Σ κ_i 2π − Σ_triangles Σ_corners κ θ: angles enter with a minus.
        -d
    }

    /// Change of the energy when edge i–j flips to k–l: triangles (i, j, k),
    /// (i, l, j) become (i, l, k), (j, k, l).
    #[inline]
    pub fn flip_delta(&self, mesh: &Mesh, t: &FlipTopology) -> f64 {
        if self.uniform() {
            return 0.0;
        }
        let w = |a, b, c| self.weighted_angles(mesh, [a, b, c], None);
        let old = w(t.i, t.j, t.k) + w(t.i, t.l, t.j);
        let new = w(t.i, t.l, t.k) + w(t.j, t.k, t.l);
        -(new - old)
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        for (name, x) in [
            ("kappa_g", self.kappa_g),
            ("kappa_g_other", self.kappa_g_other),
        ] {
            if !x.is_finite() {
                return Err(format!("gaussian: {name} must be a finite number, got {x}"));
            }
        }
        Ok(())
    }

    /// Refuse framed patches (their rim would need the geodesic-curvature
    /// term) and node ids the mesh does not have.
    pub fn check_mesh(&self, mesh: &Mesh) -> Result<(), String> {
        if mesh.boundary() == Boundary::Frame {
            return Err(
                "gaussian: a framed patch's rim needs the geodesic-curvature term, \
                        which flippy does not have; use a closed mesh or a periodic patch"
                    .into(),
            );
        }
        let n = mesh.n_nodes();
        match self
            .nodes()
            .and_then(|s| s.iter().find(|&&i| i as usize >= n))
        {
            Some(&bad) => Err(format!(
                "gaussian: node {bad} does not exist (the mesh has {n} nodes)"
            )),
            None => Ok(()),
        }
    }
}
