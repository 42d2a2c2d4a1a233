//! The energy of a scene: native terms composed into one [`Energy`], and the
//! energy change of a local update computed from the change of the global sums
//! and of the moved node's external potential.
//!
//! E = κ Σ ½A_i|K_i − c0_i n̂_i|² + K_A (A − A_t)²/A_t + K_V (V − V_t)²/V_t + σ A − ΔP V + Σ_i U(x_i)
//!     + Σ_springs k/2 (l − l0)² − Σ_particles w Σ_{i in shell} A_i
//!     + 2πᾱκ (M − M₀)²/A₀ (ADE) + Σ_i κ_G,i K_G,i (Gaussian)
//!     + Σ_i (κ_{s_i} − κ) b_i + Σ_i κ_G,{s_i} K_G,i + J·#(unlike bonds) (species)

mod ade;
pub mod adhesion;
mod bending;
mod elastic;
mod external;
mod gaussian;
mod line;
mod species;

pub use ade::{reduced_area_difference, Ade, AdeTarget};
pub use adhesion::{Contact, Particle, ParticleAxes};
pub use bending::{
    bending_energy, kantor_nelson_continuum, local_bending, node_bending, BendingScheme,
    KANTOR_NELSON_LAMBDA,
};
pub use elastic::{Elastic, Spring};
pub use external::External;
pub use gaussian::Gaussian;
pub use line::LineTension;
pub use species::{deficit, Species};

use crate::geometry::{FlipPreview, Membrane, MovePreview, Totals};
use crate::mesh::{FlipTopology, Mesh, Vec3};

/// A quadratic constraint k (X − target)² / target on a global quantity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Constraint {
    /// Stiffness (K_A or K_V).
    pub k: f64,
    /// Target value (A_t or V_t).
    pub target: f64,
}

impl Constraint {
    fn energy(&self, x: f64) -> f64 {
        let d = x - self.target;
        self.k * d * d / self.target
    }
    /// Exact difference E(x + dx) − E(x), written so that it does not lose the
    /// small change to cancellation between two large numbers.
    fn delta(&self, x: f64, dx: f64) -> f64 {
        self.k * dx * (2.0 * (x - self.target) + dx) / self.target
    }
}

/// Which geometric quantities an energy reads; the updater computes only these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Needs {
    /// Curvature and bending energies.
    pub curvature: bool,
    /// Node areas / total area.
    pub area: bool,
    /// Node volumes / total volume.
    pub volume: bool,
    /// Each node's own area (particle adhesion weighs node areas).
    pub node_areas: bool,
}

impl Needs {
    /// Whether anything beyond the total area and volume is read (per-node
    /// areas, curvature): else updates take the area/volume-only path.
    pub fn node_geometry(&self) -> bool {
        self.curvature || self.node_areas
    }
}

/// A composition of native energy terms. Absent terms cost nothing.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energy {
    /// Bending rigidity κ of the Helfrich term.
    pub kappa: Option<f64>,
    /// Discretization of the bending term (default: Meyer, cached).
    #[serde(default)]
    pub scheme: BendingScheme,
    /// Area constraint.
    pub area: Option<Constraint>,
    /// Volume constraint.
    pub volume: Option<Constraint>,
    /// Surface tension σ (energy σ A).
    pub tension: Option<f64>,
    /// Pressure difference ΔP (energy −ΔP V).
    pub pressure: Option<f64>,
    /// External potentials and forces on nodes.
    pub external: Vec<External>,
    /// A purely elastic (non-fluid) region with harmonic springs.
    #[serde(default)]
    pub elastic: Option<Elastic>,
    /// Spherical particles (hard core + adhesion); their centres are state
    /// that particle moves change, so checkpoints carry them here.
    #[serde(default)]
    pub particles: Vec<Particle>,
    /// Line tension of a membrane domain's boundary.
    #[serde(default)]
    pub line: Option<LineTension>,
    /// Area-difference elasticity (its running M is the updater's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ade: Option<Ade>,
    /// Gaussian rigidity per node set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gaussian: Option<Gaussian>,
    /// Per-species κ, c0, κ_G and the unlike-bond coupling J (the species
    /// themselves are the membrane's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub species: Option<Species>,
}

impl Energy {
    /// Energy without any term.
    pub fn new() -> Energy {
        Energy::default()
    }

    /// Add another energy's terms to this one; a term present in both is an error.
    pub fn combine(mut self, other: Energy) -> Result<Energy, String> {
        fn merge<T>(a: &mut Option<T>, b: Option<T>, name: &str) -> Result<(), String> {
            if b.is_some() {
                if a.is_some() {
                    return Err(format!(
                        "the energy already has a {name} term; add it only once"
                    ));
                }
                *a = b;
            }
            Ok(())
        }
        if other.kappa.is_some() {
            self.scheme = other.scheme;
        }
        merge(&mut self.kappa, other.kappa, "bending (helfrich)")?;
        merge(&mut self.area, other.area, "area constraint")?;
        merge(&mut self.volume, other.volume, "volume constraint")?;
        merge(&mut self.tension, other.tension, "tension")?;
        merge(&mut self.pressure, other.pressure, "pressure")?;
        merge(
            &mut self.elastic,
            other.elastic,
            "elastic region (tag all its nodes in one call)",
        )?;
        merge(
            &mut self.line,
            other.line,
            "line tension (tag the whole domain in one call)",
        )?;
        merge(&mut self.ade, other.ade, "area-difference elasticity (ade)")?;
        merge(
            &mut self.gaussian,
            other.gaussian,
            "Gaussian rigidity (give both phases' κ_G in one call)",
        )?;
        merge(
            &mut self.species,
            other.species,
            "species (give every species' parameters in one call)",
        )?;
        self.external.extend(other.external);
        self.particles.extend(other.particles);
        Ok(self)
    }

    /// The geometric quantities this energy reads.
    pub fn needs(&self) -> Needs {
        Needs {
            curvature: self.kappa.is_some(),
            area: self.area.is_some() || self.tension.is_some() || !self.particles.is_empty(),
            volume: self.volume.is_some() || self.pressure.is_some(),
            node_areas: !self.particles.is_empty(),
        }
    }

    /// Whether the bending term uses a scheme other than the cached default,
    /// so that its change must be evaluated from the touched nodes
    /// ([`local_bending`]) instead of from the global sums.
    #[inline]
    pub fn local_scheme(&self) -> Option<(f64, BendingScheme)> {
        match self.kappa {
            Some(k) if self.scheme != BendingScheme::Meyer => Some((k, self.scheme)),
            _ => None,
        }
    }

    /// Energy from global sums only (no external terms; the bending term only
    /// in the default scheme, whose sum the membrane keeps).
    pub fn global_energy(&self, t: &Totals) -> f64 {
        let mut e = 0.0;
        if let (Some(k), BendingScheme::Meyer) = (self.kappa, self.scheme) {
            e += k * t.helfrich;
        }
        if let Some(c) = &self.area {
            e += c.energy(t.area);
        }
        if let Some(c) = &self.volume {
            e += c.energy(t.volume);
        }
        if let Some(s) = self.tension {
            e += s * t.area;
        }
        if let Some(p) = self.pressure {
            e -= p * t.volume;
        }
        e
    }

    /// Change of the global part when the sums change from `t` by `d`.
    #[inline]
    pub fn delta_global(&self, t: &Totals, d: &Totals) -> f64 {
        let mut e = 0.0;
        if let (Some(k), BendingScheme::Meyer) = (self.kappa, self.scheme) {
            e += k * d.helfrich;
        }
        if let Some(c) = &self.area {
            e += c.delta(t.area, d.area);
        }
        if let Some(c) = &self.volume {
            e += c.delta(t.volume, d.volume);
        }
        if let Some(s) = self.tension {
            e += s * d.area;
        }
        if let Some(p) = self.pressure {
            e -= p * d.volume;
        }
        e
    }

    /// External potential of node `i` at position `p` (+∞ where a hard wall forbids it).
    #[inline]
    pub fn node_potential(&self, i: usize, p: &Vec3) -> f64 {
        let mut u = 0.0;
        for x in &self.external {
            u += x.potential(i, p);
        }
        u
    }

    /// Total force the harmonic traps exert on the membrane at its current
    /// positions, Σ k (anchor − x) over trapped nodes (what a tweezer reads).
    pub fn trap_force(&self, m: &Membrane) -> Vec3 {
        let mut f = Vec3::zeros();
        for x in &self.external {
            if let External::Trap { nodes, anchors, k } = x {
                for (&i, a) in nodes.iter().zip(anchors) {
                    f += (Vec3::from(*a) - m.mesh().position(i as usize)) * *k;
                }
            }
        }
        f
    }

    /// Translate every trap anchor by `d` (moving a tweezer); returns how
    /// many traps there are.
    pub fn shift_traps(&mut self, d: &Vec3) -> usize {
        let mut n = 0;
        for x in &mut self.external {
            if let External::Trap { anchors, .. } = x {
                n += 1;
                for a in anchors.iter_mut() {
                    for (c, dc) in a.iter_mut().zip(d.iter()) {
                        *c += dc;
                    }
                }
            }
        }
        n
    }

    /// Whether any external term is present.
    pub fn has_external(&self) -> bool {
        !self.external.is_empty()
    }

    /// Whether any term depends on single node positions beyond the
    /// external potentials (springs, particle cores and adhesion).
    #[inline]
    pub fn has_local_terms(&self) -> bool {
        self.elastic.is_some()
            || !self.particles.is_empty()
            || self.line.is_some()
            || self.gaussian.is_some()
            || self
                .species
                .as_ref()
                .is_some_and(Species::has_position_terms)
    }

    /// The species term and the helfrich κ when some species' κ differs
    /// from it (the per-species part of the bending energy).
    #[inline]
    pub fn species_weights(&self) -> Option<(&Species, f64)> {
        let s = self.species.as_ref()?;
        let k = self.kappa?;
        if s.weighted(k) {
            Some((s, k))
        } else {
            None
        }
    }

    /// Per-species κ part of a previewed move (0 without it; Meyer scheme,
    /// other schemes weigh their node values in [`Energy::local_bending`]).
    #[inline]
    pub fn species_move_delta(&self, m: &Membrane, pv: &MovePreview) -> f64 {
        match self.species_weights() {
            Some((s, k)) if self.scheme == BendingScheme::Meyer => s.preview_move_delta(m, k, pv),
            _ => 0.0,
        }
    }

    /// Per-species κ part of a previewed flip (0 without it; Meyer scheme).
    #[inline]
    pub fn species_flip_delta(&self, m: &Membrane, pv: &FlipPreview) -> f64 {
        match self.species_weights() {
            Some((s, k)) if self.scheme == BendingScheme::Meyer => s.preview_flip_delta(m, k, pv),
            _ => 0.0,
        }
    }

    /// Per-species κ part of the listed nodes' Meyer bending in the current
    /// state (0 without it or in another scheme); for updates applied for real.
    pub fn species_bending_of_nodes(&self, m: &Membrane, nodes: &[usize]) -> f64 {
        match self.species_weights() {
            Some((s, k)) if self.scheme == BendingScheme::Meyer => s.cached_bending(m, k, nodes),
            _ => 0.0,
        }
    }

    /// Bending energy of `nodes` in the alternative scheme (κ per node with
    /// species), node `moved` at a trial position if given.
    pub fn local_bending(
        &self,
        m: &Membrane,
        k: f64,
        scheme: BendingScheme,
        nodes: &[usize],
        moved: Option<(usize, &Vec3)>,
    ) -> f64 {
        match self.species_weights() {
            None => k * local_bending(m, scheme, nodes, moved),
            Some((s, _)) => nodes
                .iter()
                .map(|&n| {
                    (k + s.weight(m.species(n), k))
                        * node_bending(m.mesh(), scheme, n, m.c0(n), moved)
                })
                .sum(),
        }
    }

    /// The species term's energy of membrane `m` from scratch (0 without it).
    pub fn species_energy(&self, m: &Membrane) -> f64 {
        let Some(s) = &self.species else { return 0.0 };
        let mut e = s.bond_energy(m) + s.gaussian_energy(m);
        if let Some((s, k)) = self.species_weights() {
            e += (0..m.n_nodes())
                .map(|i| {
                    let b = if self.scheme == BendingScheme::Meyer {
                        m.node_helfrich(i)
                    } else {
                        node_bending(m.mesh(), self.scheme, i, m.c0(i), None)
                    };
                    s.weight(m.species(i), k) * b
                })
                .sum::<f64>();
        }
        e
    }

    /// The ADE term with its reference area A₀ (its own, else the area
    /// constraint's target); `None` without an ADE term or without an A₀
    /// ([`Energy::validate`] refuses the latter).
    #[inline]
    pub fn ade_with_area(&self) -> Option<(&Ade, f64)> {
        let a = self.ade.as_ref()?;
        let a0 = a.area.or(self.area.map(|c| c.target))?;
        Some((a, a0))
    }

    /// W_ADE of membrane `m` from scratch (0 without the term).
    pub fn ade_energy(&self, m: &Membrane) -> f64 {
        match self.ade_with_area() {
            Some((a, a0)) => a.energy(
                a0,
                crate::geometry::mean_curvature::integrated_mean_curvature(m.mesh()),
            ),
            None => 0.0,
        }
    }

    /// Gaussian energy Σ κ_G,i K_G,i of membrane `m` (0 without the term).
    pub fn gaussian_energy(&self, m: &Membrane) -> f64 {
        self.gaussian.as_ref().map_or(0.0, |g| g.energy(m.mesh()))
    }

    /// Position-only change when node `i` moves from `old` to `p`: the
    /// springs' ΔE, or +∞ if `p` is inside a particle's core.
    #[inline]
    pub fn position_delta(&self, mesh: &Mesh, i: usize, old: &Vec3, p: &Vec3) -> f64 {
        for q in &self.particles {
            if q.contact(mesh, p) == Contact::Core {
                return f64::INFINITY;
            }
        }
        let springs = match &self.elastic {
            Some(e) => e.move_delta(mesh, i, old, p),
            None => 0.0,
        };
        let line = match &self.line {
            Some(l) => springs + l.move_delta(mesh, i, p),
            None => springs,
        };
        match &self.gaussian {
            Some(g) => line + g.move_delta(mesh, i, p),
            None => line,
        }
    }

    /// [`Energy::position_delta`] plus the species' Gaussian part (which
    /// reads the membrane's species).
    #[inline]
    pub fn position_delta_m(&self, m: &Membrane, i: usize, old: &Vec3, p: &Vec3) -> f64 {
        let d = self.position_delta(m.mesh(), i, old, p);
        match &self.species {
            Some(s) if d != f64::INFINITY => d + s.move_delta(m, i, p),
            _ => d,
        }
    }

    /// [`Energy::flip_position_delta`] plus the species' bonds and Gaussian part.
    #[inline]
    pub fn flip_position_delta_m(&self, m: &Membrane, t: &FlipTopology) -> f64 {
        let d = self.flip_position_delta(m.mesh(), t);
        match &self.species {
            Some(s) => d + s.flip_delta(m, t),
            None => d,
        }
    }

    /// Position-only change of a flip of `t` (line tension and Gaussian
    /// rigidity; 0 without them).
    #[inline]
    pub fn flip_position_delta(&self, mesh: &Mesh, t: &FlipTopology) -> f64 {
        let line = match &self.line {
            Some(l) => l.flip_delta(mesh, t),
            None => 0.0,
        };
        match &self.gaussian {
            Some(g) => line + g.flip_delta(mesh, t),
            None => line,
        }
    }

    /// Line energy τ L of the domain boundary (0 without a line tension).
    pub fn line_energy(&self, m: &Membrane) -> f64 {
        self.line.as_ref().map_or(0.0, |l| l.energy(m.mesh()))
    }

    /// Adhesion change of a previewed move (0 without particles).
    #[inline]
    pub fn adhesion_move_delta(&self, m: &Membrane, pv: &MovePreview) -> f64 {
        if self.particles.is_empty() {
            0.0
        } else {
            adhesion::move_delta(&self.particles, m, pv)
        }
    }

    /// Adhesion change of a previewed flip (0 without particles).
    #[inline]
    pub fn adhesion_flip_delta(&self, m: &Membrane, pv: &FlipPreview) -> f64 {
        if self.particles.is_empty() {
            0.0
        } else {
            adhesion::flip_delta(&self.particles, m, pv)
        }
    }

    /// Adhesion energy of the listed nodes in the membrane's current state
    /// (0 without particles); for updates applied for real.
    pub fn adhesion_of_nodes(&self, m: &Membrane, nodes: &[usize]) -> f64 {
        if self.particles.is_empty() {
            0.0
        } else {
            adhesion::nodes_energy(&self.particles, m, nodes.iter().copied())
        }
    }

    /// Whether the flip of `t` keeps the elastic region's bonds.
    #[inline]
    pub fn flip_allowed(&self, t: &FlipTopology) -> bool {
        match &self.elastic {
            Some(e) => e.flip_allowed(t),
            None => true,
        }
    }

    /// Total spring energy of the elastic region (0 without one).
    pub fn spring_energy(&self, m: &Membrane) -> f64 {
        self.elastic.as_ref().map_or(0.0, |e| e.energy(m.mesh()))
    }

    /// Total adhesion energy of all particles.
    pub fn adhesion_energy(&self, m: &Membrane) -> f64 {
        if self.particles.is_empty() {
            0.0
        } else {
            adhesion::nodes_energy(&self.particles, m, 0..m.n_nodes())
        }
    }

    /// Check that the position-dependent terms fit membrane `m`: the elastic
    /// region's springs are its bonds, no node starts inside a particle's
    /// core and no two cores overlap.
    pub fn check_membrane(&self, m: &Membrane) -> Result<(), String> {
        if let Some(e) = &self.elastic {
            e.check_mesh(m.mesh())?;
        }
        if let Some(l) = &self.line {
            l.check_mesh(m.mesh())?;
        }
        if let Some(g) = &self.gaussian {
            g.check_mesh(m.mesh())?;
        }
        if let Some(s) = &self.species {
            s.check_membrane(m)?;
        }
        if self.ade.is_some() && m.mesh().boundary() != crate::mesh::Boundary::Closed {
            return Err(
                "ade: area-difference elasticity needs a closed mesh (a vesicle); \
                 this one is a patch"
                    .into(),
            );
        }
        let mesh = m.mesh();
        for (k, q) in self.particles.iter().enumerate() {
            let c = Vec3::from(q.center);
            if let Some(i) = q.first_node_in_core(mesh, &c) {
                return Err(format!(
                    "particle {k}: node {i} is inside its core (distance {:.4} < radius {}); place the particle away from the membrane",
                    mesh.min_image(mesh.position(i) - c).norm(),
                    q.radius
                ));
            }
            if let crate::mesh::Boundary::Periodic { lx, ly } = mesh.boundary() {
                let reach = 2.0 * (q.radius + q.shell);
                if reach >= lx || reach >= ly {
                    return Err(format!(
                        "particle {k}: its shell (diameter {reach}) does not fit the periodic box {lx} × {ly}"
                    ));
                }
            }
            for (k2, q2) in self.particles.iter().enumerate().skip(k + 1) {
                let d = mesh.min_image(Vec3::from(q2.center) - c).norm();
                if d < q.radius + q2.radius {
                    return Err(format!(
                        "particles {k} and {k2} overlap (centres {d:.4} apart, radii {} and {})",
                        q.radius, q2.radius
                    ));
                }
            }
        }
        Ok(())
    }

    /// Total energy of a membrane.
    pub fn total(&self, m: &Membrane) -> f64 {
        let mut e = self.global_energy(m.totals());
        if let Some((k, scheme)) = self.local_scheme() {
            e += k * bending_energy(m, scheme);
        }
        if self.has_external() {
            for i in 0..m.n_nodes() {
                e += self.node_potential(i, &m.mesh().position(i));
            }
        }
        if self.has_local_terms() {
            e += self.spring_energy(m)
                + self.adhesion_energy(m)
                + self.line_energy(m)
                + self.gaussian_energy(m);
        }
        if self.species.is_some() {
            e += self.species_energy(m);
        }
        if self.ade.is_some() {
            e += self.ade_energy(m);
        }
        e
    }

    /// Whether `other` describes the same scene as `self` up to the particle
    /// centres (which particle moves change): what a resumed run checks
    /// before it takes the checkpoint's centres.
    pub fn same_up_to_particle_centers(&self, other: &Energy) -> bool {
        let strip = |e: &Energy| {
            let mut e = e.clone();
            for q in &mut e.particles {
                if q.mobile() {
                    q.center = [0.0; 3];
                }
            }
            e
        };
        strip(self) == strip(other)
    }

    /// Check that the energy can be used on membrane `m` (a scheme without
    /// spontaneous curvature on a membrane that has some is an error).
    pub fn validate_for(&self, m: &Membrane) -> Result<(), String> {
        self.validate()?;
        if self.kappa.is_some() && !self.scheme.supports_c0() {
            if let Some(i) = m.c0_all().iter().position(|&c| c != 0.0) {
                return Err(format!(
                    "the {} bending scheme has no spontaneous curvature, but node {i} has \
                     c0 = {}; use the \"meyer\", \"barycentric\" or \"julicher\" scheme",
                    self.scheme.name(),
                    m.c0(i)
                ));
            }
        }
        Ok(())
    }

    /// Check parameters: finite, positive where a negative value is impossible.
    pub fn validate(&self) -> Result<(), String> {
        let finite = |x: f64, name: &str| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(format!("{name} must be a finite number, got {x}"))
            }
        };
        if let Some(k) = self.kappa {
            finite(k, "kappa")?;
            if k < 0.0 {
                return Err(format!("kappa must be ≥ 0, got {k}"));
            }
        }
        for (c, name) in [
            (&self.area, "area constraint"),
            (&self.volume, "volume constraint"),
        ] {
            if let Some(c) = c {
                finite(c.k, &format!("{name} k"))?;
                finite(c.target, &format!("{name} target"))?;
                if c.k < 0.0 || c.target <= 0.0 {
                    return Err(format!(
                        "{name}: k must be ≥ 0 and target > 0, got k = {}, target = {}",
                        c.k, c.target
                    ));
                }
            }
        }
        if let Some(s) = self.tension {
            finite(s, "tension sigma")?;
        }
        if let Some(p) = self.pressure {
            finite(p, "pressure")?;
        }
        for x in &self.external {
            x.validate()?;
        }
        if let Some(e) = &self.elastic {
            e.validate()?;
        }
        if let Some(l) = &self.line {
            l.validate()?;
        }
        if let Some(a) = &self.ade {
            a.validate()?;
            if self.ade_with_area().is_none() {
                return Err("ade: no reference area A₀: give `area`, or add an \
                            area_constraint (its target is then A₀)"
                    .into());
            }
        }
        if let Some(g) = &self.gaussian {
            g.validate()?;
        }
        if let Some(s) = &self.species {
            s.validate()?;
            if (s.kappa.is_some() || s.c0.is_some()) && self.kappa.is_none() {
                return Err(
                    "species: per-species `kappa` or `c0` needs a helfrich term \
                            (its κ is the reference the species' κ replace)"
                        .into(),
                );
            }
            if self.scheme == BendingScheme::KantorNelson
                && (s.weighted(self.kappa.unwrap_or(0.0)) || s.c0.is_some())
            {
                return Err("species: per-species `kappa` or `c0` cannot use the \
                            kantor_nelson scheme: it is an energy of edges (normal pairs), \
                            not of nodes, has no c0, and its implicit Gaussian modulus \
                            −4κ/3 would mix with the species' κ_G; use \"meyer\", \
                            \"barycentric\" or \"julicher\""
                    .into());
            }
            if self.line.is_some() {
                return Err(
                    "species: cannot be combined with line_tension: the species' \
                            `j` (energy per unlike bond) is the line tension of their \
                            boundaries, τ ≈ 2J/a, and it follows the species as they move, \
                            while line_tension's domain is a fixed node set"
                        .into(),
                );
            }
            if self.gaussian.is_some() && s.kappa_g.is_some() {
                return Err("species: give κ_G either per species (`kappa_g`) or with \
                            gaussian(…), not both"
                    .into());
            }
        }
        for q in &self.particles {
            q.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, icosphere_radius_for_bond, periodic_patch};

    fn particle(center: [f64; 3], radius: f64, shell: f64) -> Particle {
        Particle {
            center,
            radius,
            w: 1.0,
            shell,
            step: 0.0,
            axes: ParticleAxes::Xyz,
        }
    }

    /// `a` equals the hand value `b` to rounding.
    fn close(a: f64, b: f64, what: &str) {
        assert!(
            (a - b).abs() <= 1e-12 * b.abs().max(1.0),
            "{what}: {a}, by hand {b}"
        );
    }

    /// k (X − t)² / t and its exact change, by hand, above and below the
    /// target: k = 3, t = 2.5; X = 3.2 gives 3·0.7²/2.5 = 0.588, X = 1.9
    /// gives 3·0.6²/2.5 = 0.432; from X = 3.2, dX = +0.3 (to 3.5: 1.2) is
    /// +0.612 and dX = −0.9 (to 2.3: 0.048) is −0.54. The numbers are
    /// chosen so that no arithmetic slip (a sign, /t dropped or applied as
    /// ·t or mod t, a product made a sum) gives the same value.
    #[test]
    fn constraint_energy_and_change_by_hand() {
        let c = Constraint {
            k: 3.0,
            target: 2.5,
        };
        close(c.energy(3.2), 0.588, "E(3.2)");
        close(c.energy(1.9), 0.432, "E(1.9)");
        close(c.energy(2.5), 0.0, "E(t)");
        close(c.delta(3.2, 0.3), 0.612, "E(3.5) − E(3.2)");
        close(c.delta(3.2, -0.9), -0.54, "E(2.3) − E(3.2)");
        close(c.delta(1.9, 0.6), -0.432, "E(2.5) − E(1.9)");
    }

    /// Hand-made sums: A = 3.2, V = 1.2, Helfrich sum 10.
    fn sums() -> Totals {
        Totals {
            area: 3.2,
            volume: 1.2,
            unit_bending: 9.0,
            helfrich: 10.0,
        }
    }

    /// Every global term: κ = 2, K_A = 3 (A_t = 2.5), K_V = 5 (V_t = 1.5),
    /// σ = 0.7, ΔP = 0.4.
    fn all_terms() -> Energy {
        Energy {
            kappa: Some(2.0),
            area: Some(Constraint {
                k: 3.0,
                target: 2.5,
            }),
            volume: Some(Constraint {
                k: 5.0,
                target: 1.5,
            }),
            tension: Some(0.7),
            pressure: Some(0.4),
            ..Energy::default()
        }
    }

    /// The global energy term by term and summed, by hand: κ·Σ½A|K − c0n̂|² =
    /// 2·10 = 20 (the Helfrich sum, not the unit bending), K_A(A − A_t)²/A_t
    /// = 0.588, K_V(V − V_t)²/V_t = 5·0.09/1.5 = 0.3, σA = 2.24, −ΔP V =
    /// −0.48; together 22.648. A non-default bending scheme is evaluated
    /// from the nodes, so the global part then leaves bending out.
    #[test]
    fn global_energy_by_hand() {
        let t = sums();
        let only = |f: &dyn Fn(&mut Energy)| {
            let mut e = Energy::new();
            f(&mut e);
            e.global_energy(&t)
        };
        close(only(&|e| e.kappa = Some(2.0)), 20.0, "bending");
        close(only(&|e| e.area = all_terms().area), 0.588, "area");
        close(only(&|e| e.volume = all_terms().volume), 0.3, "volume");
        close(only(&|e| e.tension = Some(0.7)), 2.24, "tension σA");
        close(only(&|e| e.pressure = Some(0.4)), -0.48, "pressure −ΔP V");
        close(all_terms().global_energy(&t), 22.648, "all terms");
        let mut e = all_terms();
        e.scheme = BendingScheme::Julicher;
        close(e.global_energy(&t), 2.648, "all but bending (Jülicher)");
    }

    /// The change of the global energy when the sums move by dA = −0.3,
    /// dV = 0.45, dHelfrich = 0.25 from those above, by hand: bending 0.5,
    /// area 3·(−0.3)(1.4 − 0.3)/2.5 = −0.396, volume 5·0.45(−0.6 + 0.45)/1.5
    /// = −0.225, tension −0.21, pressure −0.18; together −0.511. It must
    /// also equal the difference of two global energies (to rounding).
    #[test]
    fn delta_global_by_hand() {
        let t = sums();
        let d = Totals {
            area: -0.3,
            volume: 0.45,
            unit_bending: 0.1,
            helfrich: 0.25,
        };
        let only = |f: &dyn Fn(&mut Energy)| {
            let mut e = Energy::new();
            f(&mut e);
            e.delta_global(&t, &d)
        };
        close(only(&|e| e.kappa = Some(2.0)), 0.5, "bending");
        close(only(&|e| e.area = all_terms().area), -0.396, "area");
        close(only(&|e| e.volume = all_terms().volume), -0.225, "volume");
        close(only(&|e| e.tension = Some(0.7)), -0.21, "tension");
        close(only(&|e| e.pressure = Some(0.4)), -0.18, "pressure");
        let e = all_terms();
        close(e.delta_global(&t, &d), -0.511, "all terms");
        let after = Totals {
            area: t.area + d.area,
            volume: t.volume + d.volume,
            unit_bending: t.unit_bending + d.unit_bending,
            helfrich: t.helfrich + d.helfrich,
        };
        close(
            e.delta_global(&t, &d),
            e.global_energy(&after) - e.global_energy(&t),
            "ΔE = E(after) − E(before)",
        );
        let mut j = all_terms();
        j.scheme = BendingScheme::Julicher;
        close(j.delta_global(&t, &d), -1.011, "all but bending (Jülicher)");
    }

    #[test]
    fn impossible_parameters_are_named() {
        let with = |f: &dyn Fn(&mut Energy)| {
            let mut e = Energy::new();
            f(&mut e);
            e.validate().unwrap_err()
        };
        assert_eq!(with(&|e| e.kappa = Some(-1.0)), "kappa must be ≥ 0, got -1");
        assert_eq!(
            with(&|e| e.kappa = Some(f64::NAN)),
            "kappa must be a finite number, got NaN"
        );
        assert_eq!(
            with(&|e| e.area = Some(Constraint {
                k: 1.0,
                target: 0.0
            })),
            "area constraint: k must be ≥ 0 and target > 0, got k = 1, target = 0"
        );
        assert_eq!(
            with(&|e| e.volume = Some(Constraint {
                k: -2.0,
                target: 1.0
            })),
            "volume constraint: k must be ≥ 0 and target > 0, got k = -2, target = 1"
        );
        assert_eq!(
            with(&|e| e.volume = Some(Constraint {
                k: 1.0,
                target: f64::INFINITY
            })),
            "volume constraint target must be a finite number, got inf"
        );
        assert_eq!(
            with(&|e| e.tension = Some(f64::NAN)),
            "tension sigma must be a finite number, got NaN"
        );
        assert_eq!(
            with(&|e| e.pressure = Some(f64::NEG_INFINITY)),
            "pressure must be a finite number, got -inf"
        );
    }

    #[test]
    fn particles_that_cannot_fit_are_named() {
        let r = icosphere_radius_for_bond(3, 1.0);
        let sphere = Membrane::new(icosphere(3, r).unwrap());
        let mut e = Energy::new();
        e.particles = vec![
            particle([0.0, 0.0, r + 3.0], 1.0, 0.3),
            particle([0.0, 0.0, r + 4.5], 1.0, 0.3),
        ];
        let msg = e.check_membrane(&sphere).unwrap_err();
        assert!(
            msg.starts_with("particles 0 and 1 overlap (centres 1.5000 apart, radii 1 and 1)"),
            "{msg}"
        );
        // A 10 × 10 periodic patch (box 10 × 8.66): a shell 9 wide does not fit.
        let patch = Membrane::new(periodic_patch(10, 10, 1.0).unwrap());
        e.particles = vec![particle([0.0, 0.0, 6.0], 4.0, 0.5)];
        let msg = e.check_membrane(&patch).unwrap_err();
        assert!(
            msg.starts_with("particle 0: its shell (diameter 9) does not fit the periodic box"),
            "{msg}"
        );
        e.particles = vec![particle([0.0, 0.0, 6.0], 1.0, 0.5)];
        assert!(e.check_membrane(&patch).is_ok());
    }
}
