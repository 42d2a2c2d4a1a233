//! Membranes of several lipid species: each node is of one species (kept by
//! the [`Membrane`], see [`crate::geometry::species`]), each species has its
//! own bending rigidity κ, spontaneous curvature c0 and Gaussian modulus κ_G,
//! and every bond between unlike nodes costs J (a lattice-gas coupling).
//!
//! E_species = Σ_i (κ_{s_i} − κ) b_i + Σ_i κ_G,{s_i} K_G,i + J · #(unlike bonds),
//!
//! with κ the `helfrich` term's rigidity (which stays the bending of the
//! whole membrane: κ Σ b_i + Σ (κ_s − κ) b_i = Σ κ_{s_i} b_i), b_i node i's
//! bending energy per unit κ in the helfrich term's scheme, and K_G,i the
//! angle deficit (as in [`super::Gaussian`]). Per-species c0 is not a term of
//! its own: it is written into the membrane's per-node c0, so every scheme
//! with c0 uses it as it uses any per-node c0 (swaps rewrite the c0 of the two
//! nodes). The schemes: `meyer` reads b_i from the node cache (a move's new
//! values from its preview); `barycentric` and `julicher` evaluate b_i on
//! the touched nodes from positions, each weighed by its node's κ;
//! `kantor_nelson` is refused with per-species κ or c0 — it is an energy of
//! edges (normal pairs), not of nodes, has no c0, and carries an implicit
//! Gaussian modulus −4κ/3 that a per-node κ would mix with the species' κ_G.
//!
//! J per unlike bond is itself a line tension: a straight boundary along a
//! lattice row of bond length a cuts two bonds per a, so τ = 2J/a
//! (docs/conventions.md); the `line_tension` term (fixed node sets) is
//! refused together with species, whose J already is the line tension and
//! follows the species as they move.

use crate::geometry::{FlipPreview, Membrane, MovePreview};
use crate::mesh::{Boundary, FlipTopology, Mesh, Vec3};
use std::f64::consts::PI;

/// Per-species parameters and the unlike-bond coupling.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Species {
    /// Number of species (≥ 2).
    pub count: usize,
    /// κ per species (`None`: every species has the helfrich term's κ).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<Vec<f64>>,
    /// c0 per species (`None`: c0 stays a property of the node, as set on
    /// the mesh, and does not move with the species).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c0: Option<Vec<f64>>,
    /// κ_G per species (`None`: no Gaussian term).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa_g: Option<Vec<f64>>,
    /// Energy J per bond between unlike nodes.
    pub j: f64,
}

/// Angle at the corner between edge vectors `u` and `v`.
#[inline]
fn angle(u: &Vec3, v: &Vec3) -> f64 {
    u.cross(v).norm().atan2(u.dot(v))
}

/// Angle deficit K_G,i = 2π − Σ (angles at i of its triangles) of a node with
/// a closed ring.
pub fn deficit(mesh: &Mesh, i: usize) -> f64 {
    let ring = mesh.ring(i);
    let v = ring.len();
    let xi = mesh.position(i);
    let mut s = 0.0;
    for k in 0..v {
        let a = mesh.min_image(mesh.position(ring[k] as usize) - xi);
        let b = mesh.min_image(mesh.position(ring[(k + 1) % v] as usize) - xi);
        s += angle(&a, &b);
    }
    2.0 * PI - s
}

impl Species {
    /// Check the parameters (the lists' lengths, finite values, κ ≥ 0).
    pub fn validate(&self) -> Result<(), String> {
        if !(2..=255).contains(&self.count) {
            return Err(format!(
                "species: there must be 2 to 255 species, got {}",
                self.count
            ));
        }
        if !self.j.is_finite() {
            return Err(format!(
                "species: j must be a finite number, got {}",
                self.j
            ));
        }
        for (name, v) in [
            ("kappa", &self.kappa),
            ("c0", &self.c0),
            ("kappa_g", &self.kappa_g),
        ] {
            let Some(v) = v else { continue };
            if v.len() != self.count {
                return Err(format!(
                    "species: `{name}` has {} values for {} species",
                    v.len(),
                    self.count
                ));
            }
            if let Some((s, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(format!(
                    "species: `{name}` of species {s} must be a finite number, got {x}"
                ));
            }
            if name == "kappa" {
                if let Some((s, x)) = v.iter().enumerate().find(|(_, &x)| x < 0.0) {
                    return Err(format!(
                        "species: `kappa` of species {s} must be ≥ 0, got {x}"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Extra bending rigidity κ_s − κ of species `s` over the helfrich
    /// term's κ (0 without per-species κ).
    #[inline]
    pub fn weight(&self, s: u8, kappa: f64) -> f64 {
        match &self.kappa {
            Some(k) => k[s as usize] - kappa,
            None => 0.0,
        }
    }

    /// Whether some species' κ differs from the helfrich term's `kappa`.
    pub fn weighted(&self, kappa: f64) -> bool {
        self.kappa
            .as_ref()
            .is_some_and(|k| k.iter().any(|&x| x != kappa))
    }

    /// Whether some species' c0 differs from another's (then swaps change c0).
    pub fn c0_varies(&self) -> bool {
        self.c0
            .as_ref()
            .is_some_and(|c| c.iter().any(|&x| x != c[0]))
    }

    /// c0 of species `s` (`None` if c0 belongs to the nodes).
    #[inline]
    pub fn c0_of(&self, s: u8) -> Option<f64> {
        self.c0.as_ref().map(|c| c[s as usize])
    }

    /// κ_G of species `s` (0 without a Gaussian term).
    #[inline]
    pub fn kappa_g_of(&self, s: u8) -> f64 {
        match &self.kappa_g {
            Some(k) => k[s as usize],
            None => 0.0,
        }
    }

    /// Whether κ_G differs between species (a single κ_G is a topological
    /// constant that no update changes, as for [`super::Gaussian`]).
    #[inline]
    pub fn gaussian_varies(&self) -> bool {
        self.kappa_g
            .as_ref()
            .is_some_and(|k| k.iter().any(|&x| x != k[0]))
    }

    /// Whether moves or flips change a position-only part of this term (the
    /// Gaussian part for moves and flips, the bonds for flips).
    #[inline]
    pub fn has_position_terms(&self) -> bool {
        self.j != 0.0 || self.gaussian_varies()
    }

    /// J · #(unlike bonds) of `m`.
    pub fn bond_energy(&self, m: &Membrane) -> f64 {
        if self.j == 0.0 {
            return 0.0;
        }
        self.j * crate::geometry::species::unlike_bonds(m.mesh(), m.species_all()) as f64
    }

    /// Σ κ_G,{s_i} K_G,i of `m` (0 without a Gaussian term).
    pub fn gaussian_energy(&self, m: &Membrane) -> f64 {
        if self.kappa_g.is_none() {
            return 0.0;
        }
        super::Gaussian::deficits(m.mesh())
            .iter()
            .enumerate()
            .map(|(i, d)| self.kappa_g_of(m.species(i)) * d)
            .sum()
    }

    /// Σ_v κ_G,{s_v} θ_v over the corners of triangle (a, b, c), `moved` at
    /// its position if given.
    #[inline]
    fn weighted_angles(
        &self,
        m: &Membrane,
        [a, b, c]: [usize; 3],
        moved: Option<(usize, &Vec3)>,
    ) -> f64 {
        let mesh = m.mesh();
        let at = |n: usize| match moved {
            Some((k, p)) if k == n => *p,
            _ => mesh.position(n),
        };
        let xa = at(a);
        let ab = mesh.min_image(at(b) - xa);
        let ac = mesh.min_image(at(c) - xa);
        let bc = ac - ab;
        self.kappa_g_of(m.species(a)) * angle(&ab, &ac)
            + self.kappa_g_of(m.species(b)) * angle(&bc, &-ab)
            + self.kappa_g_of(m.species(c)) * angle(&-ac, &-bc)
    }

    /// Position-only change when node `i` moves to `p`: the Gaussian part
    /// (the bonds do not change).
    #[inline]
    pub fn move_delta(&self, m: &Membrane, i: usize, p: &Vec3) -> f64 {
        if !self.gaussian_varies() {
            return 0.0;
        }
        let ring = m.mesh().ring(i);
        let v = ring.len();
        let mut d = 0.0;
        for k in 0..v {
            let t = [
                i,
                ring[k] as usize,
                ring[if k + 1 == v { 0 } else { k + 1 }] as usize,
            ];
            d += self.weighted_angles(m, t, Some((i, p))) - self.weighted_angles(m, t, None);
        }
        -d
    }

    /// Position-only change of the flip of `t`: bond i–j becomes k–l, and
    /// the Gaussian part of the two triangles.
    #[inline]
    pub fn flip_delta(&self, m: &Membrane, t: &FlipTopology) -> f64 {
        let mut d = 0.0;
        if self.j != 0.0 {
            let unlike = |a: usize, b: usize| (m.species(a) != m.species(b)) as i32 as f64;
            d += self.j * (unlike(t.k, t.l) - unlike(t.i, t.j));
        }
        if self.gaussian_varies() {
            let w = |a, b, c| self.weighted_angles(m, [a, b, c], None);
            let old = w(t.i, t.j, t.k) + w(t.i, t.l, t.j);
            let new = w(t.i, t.l, t.k) + w(t.j, t.k, t.l);
            d -= new - old;
        }
        d
    }

    /// Σ (κ_s − κ) ½A|K − c0 n̂|² over `nodes` from the Meyer node caches.
    #[inline]
    pub fn cached_bending(&self, m: &Membrane, kappa: f64, nodes: &[usize]) -> f64 {
        nodes
            .iter()
            .map(|&n| self.weight(m.species(n), kappa) * m.node_helfrich(n))
            .sum()
    }

    /// The per-species κ part of a previewed move (Meyer scheme).
    #[inline]
    pub fn preview_move_delta(&self, m: &Membrane, kappa: f64, pv: &MovePreview) -> f64 {
        pv.helfrichs()
            .map(|(n, h)| self.weight(m.species(n), kappa) * (h - m.node_helfrich(n)))
            .sum()
    }

    /// The per-species κ part of a previewed flip (Meyer scheme).
    #[inline]
    pub fn preview_flip_delta(&self, m: &Membrane, kappa: f64, pv: &FlipPreview) -> f64 {
        pv.helfrichs()
            .map(|(n, h)| self.weight(m.species(n), kappa) * (h - m.node_helfrich(n)))
            .sum()
    }

    /// J times the change of unlike bonds when nodes `i` and `j` exchange
    /// their species (a bond i–j stays unlike).
    pub fn swap_bond_delta(&self, m: &Membrane, i: usize, j: usize) -> f64 {
        if self.j == 0.0 {
            return 0.0;
        }
        let (si, sj) = (m.species(i), m.species(j));
        let mut d = 0i64;
        for (a, from, to) in [(i, si, sj), (j, sj, si)] {
            let other = if a == i { j } else { i };
            for &n in m.mesh().ring(a) {
                let n = n as usize;
                if n == other {
                    continue;
                }
                let sn = m.species(n);
                d += (sn != to) as i64 - (sn != from) as i64;
            }
        }
        self.j * d as f64
    }

    /// J times the change of unlike bonds when node `i` becomes species `to`.
    pub fn change_bond_delta(&self, m: &Membrane, i: usize, to: u8) -> f64 {
        if self.j == 0.0 {
            return 0.0;
        }
        let from = m.species(i);
        let mut d = 0i64;
        for &n in m.mesh().ring(i) {
            let sn = m.species(n as usize);
            d += (sn != to) as i64 - (sn != from) as i64;
        }
        self.j * d as f64
    }

    /// Check the term against membrane `m`: species assigned to every node,
    /// each below the count; with per-species c0, every node's c0 is its
    /// species' (see [`Species::apply_c0`]); no framed patch with κ_G.
    pub fn check_membrane(&self, m: &Membrane) -> Result<(), String> {
        if !m.has_species() {
            return Err(
                "species: the mesh has no species assigned; assign them first \
                 (mesh.set_species(nodes, s), mesh.set_species_random(#{ counts | fractions }))"
                    .into(),
            );
        }
        if let Some(i) = (0..m.n_nodes()).find(|&i| m.species(i) as usize >= self.count) {
            return Err(format!(
                "species: node {i} is of species {} but the energy has {} species (0 … {})",
                m.species(i),
                self.count,
                self.count - 1
            ));
        }
        if let Some(c) = &self.c0 {
            if let Some(i) = (0..m.n_nodes()).find(|&i| m.c0(i) != c[m.species(i) as usize]) {
                return Err(format!(
                    "species: node {i} has c0 = {} but its species {} has c0 = {} \
                     (per-species c0 replaces the mesh's set_c0)",
                    m.c0(i),
                    m.species(i),
                    c[m.species(i) as usize]
                ));
            }
        }
        if self.kappa_g.is_some() && m.mesh().boundary() == Boundary::Frame {
            return Err(
                "species: `kappa_g` on a framed patch: its rim needs the geodesic-curvature \
                 term, which flippy does not have; use a closed mesh or a periodic patch"
                    .into(),
            );
        }
        Ok(())
    }

    /// Write each node's species c0 into the membrane's per-node c0 (no-op
    /// without per-species c0); returns how many nodes changed.
    pub fn apply_c0(&self, m: &mut Membrane) -> usize {
        let Some(c) = &self.c0 else { return 0 };
        let mut n = 0;
        for i in 0..m.n_nodes() {
            let want = c[m.species(i) as usize];
            if m.c0(i) != want {
                m.set_c0(i, want);
                n += 1;
            }
        }
        n
    }
}
