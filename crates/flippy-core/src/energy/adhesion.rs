//! Spherical particles (colloids): a hard core of radius a that membrane
//! nodes may not enter, and an adhesion energy −w per unit membrane area in
//! a contact shell a ≤ |x − c| < a + shell, counted as −w A_i for each node in
//! the shell (A_i its mixed-Voronoi area). A node move changes the area of the
//! node and of its ring, a flip the areas of its four nodes; the ΔE of either
//! is the change of −w Σ s_i A_i over those nodes only.

use crate::geometry::{FlipPreview, Membrane, MovePreview};
use crate::mesh::{Mesh, Vec3};

/// Which coordinates of a particle's centre its Monte Carlo moves change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ParticleAxes {
    /// Moves in all three directions.
    #[default]
    Xyz,
    /// Moves along z only (stays above a chosen point of a planar patch).
    Z,
}

/// One spherical particle.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particle {
    /// Centre (moves with the particle's Monte Carlo moves).
    pub center: [f64; 3],
    /// Core radius a: nodes stay at distance ≥ a.
    pub radius: f64,
    /// Adhesion energy per unit area w (> 0 attracts).
    pub w: f64,
    /// Width of the contact shell.
    pub shell: f64,
    /// Half-width of the particle's random displacement per move (0 = fixed).
    pub step: f64,
    /// Directions the particle moves in.
    #[serde(default)]
    pub axes: ParticleAxes,
}

/// Where a node is relative to a particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contact {
    /// Inside the hard core (forbidden).
    Core,
    /// In the contact shell (adheres).
    Shell,
    /// Outside.
    Free,
}

impl Particle {
    /// Effective radius a + shell/2 (the radius of the adhered surface).
    pub fn effective_radius(&self) -> f64 {
        self.radius + 0.5 * self.shell
    }

    /// Whether this particle is moved by Monte Carlo.
    pub fn mobile(&self) -> bool {
        self.step > 0.0
    }

    /// Where point `p` is relative to the particle centred at `c`.
    #[inline]
    pub fn contact_at(&self, mesh: &Mesh, c: &Vec3, p: &Vec3) -> Contact {
        let d2 = mesh.min_image(p - c).norm_squared();
        if d2 < self.radius * self.radius {
            Contact::Core
        } else {
            let o = self.radius + self.shell;
            if d2 < o * o {
                Contact::Shell
            } else {
                Contact::Free
            }
        }
    }

    /// Where point `p` is relative to the particle at its current centre.
    #[inline]
    pub fn contact(&self, mesh: &Mesh, p: &Vec3) -> Contact {
        self.contact_at(mesh, &Vec3::from(self.center), p)
    }

    /// Membrane area in the contact shell (nodes' areas summed).
    pub fn adhered_area(&self, m: &Membrane) -> f64 {
        self.adhered_area_at(m, &Vec3::from(self.center))
    }

    /// Adhered area if the particle were centred at `c`.
    pub fn adhered_area_at(&self, m: &Membrane, c: &Vec3) -> f64 {
        let mesh = m.mesh();
        (0..m.n_nodes())
            .filter(|&i| self.contact_at(mesh, c, &mesh.position(i)) == Contact::Shell)
            .map(|i| m.node_area(i))
            .sum()
    }

    /// Adhered area over the area of the effective sphere, 4π (a + shell/2)².
    pub fn wrapped_fraction(&self, m: &Membrane) -> f64 {
        let r = self.effective_radius();
        self.adhered_area(m) / (4.0 * std::f64::consts::PI * r * r)
    }

    /// The first node inside the core if the particle were centred at `c`.
    pub fn first_node_in_core(&self, mesh: &Mesh, c: &Vec3) -> Option<usize> {
        (0..mesh.n_nodes()).find(|&i| self.contact_at(mesh, c, &mesh.position(i)) == Contact::Core)
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        let ok = self.center.iter().all(|x| x.is_finite())
            && self.radius.is_finite()
            && self.radius > 0.0
            && self.w.is_finite()
            && self.shell.is_finite()
            && self.shell > 0.0
            && self.step.is_finite()
            && self.step >= 0.0;
        if ok {
            Ok(())
        } else {
            Err(format!(
                "particle: need a finite centre, radius > 0, finite w, shell > 0 and step ≥ 0, got {self:?}"
            ))
        }
    }
}

/// Adhesion weight of a node at `p`: Σ over particles of −w where `p` is in
/// the shell; `None` if `p` is inside a core.
#[inline]
pub fn adhesion_weight(particles: &[Particle], mesh: &Mesh, p: &Vec3) -> Option<f64> {
    let mut s = 0.0;
    for q in particles {
        match q.contact(mesh, p) {
            Contact::Core => return None,
            Contact::Shell => s -= q.w,
            Contact::Free => {}
        }
    }
    Some(s)
}

/// Adhesion energy of the given nodes in the membrane's current state.
pub fn nodes_energy(
    particles: &[Particle],
    m: &Membrane,
    nodes: impl Iterator<Item = usize>,
) -> f64 {
    let mesh = m.mesh();
    let mut e = 0.0;
    for n in nodes {
        // Nodes never sit inside a core (moves into one are rejected).
        let s = adhesion_weight(particles, mesh, &mesh.position(n)).unwrap_or(0.0);
        e += s * m.node_area(n);
    }
    e
}

/// Adhesion change of a previewed move: the moved node's weight at its new
/// position times its new area, and each ring node's weight times its change
/// of area (a move into a core was rejected before the preview).
#[inline]
pub fn move_delta(particles: &[Particle], m: &Membrane, pv: &MovePreview) -> f64 {
    let mesh = m.mesh();
    let i = pv.node();
    let mut de = 0.0;
    for (n, area) in pv.areas() {
        let (old_w, new_w) = if n == i {
            let old = adhesion_weight(particles, mesh, &mesh.position(n)).unwrap_or(0.0);
            let new = adhesion_weight(particles, mesh, &pv.position()).unwrap_or(0.0);
            (old, new)
        } else {
            let s = adhesion_weight(particles, mesh, &mesh.position(n)).unwrap_or(0.0);
            (s, s)
        };
        de += new_w * area - old_w * m.node_area(n);
    }
    de
}

/// Adhesion change of a previewed flip (no node moves, four areas change).
#[inline]
pub fn flip_delta(particles: &[Particle], m: &Membrane, pv: &FlipPreview) -> f64 {
    let mesh = m.mesh();
    let mut de = 0.0;
    for (n, area) in pv.areas() {
        let s = adhesion_weight(particles, mesh, &mesh.position(n)).unwrap_or(0.0);
        de += s * (area - m.node_area(n));
    }
    de
}
