//! Discretizations of the Helfrich bending energy: the default Meyer
//! mixed-Voronoi cotangent scheme (cached in [`crate::geometry`]) and three
//! alternatives for the speed-against-accuracy chart and the stability suite.
//!
//! Every scheme is a sum of per-node values that read only the node and its
//! ordered 1-ring, so a move changes the values of the moved node and its ring
//! and a flip those of its four nodes; that is what makes the energy change of
//! an update local for all of them. The alternatives are evaluated on demand
//! from positions (no caches): they exist to be compared, not to be fast.
//!
//! Per unit κ, with A_i the node area, n̂_i the area-weighted vertex normal:
//! - `Meyer`: ½ A_i |K_i − c0 n̂_i|², K_i the cotangent curvature vector over
//!   the mixed area (Meyer et al. 2003).
//! - `Barycentric`: the same cotangent vector over the barycentric area
//!   A_i = Σ_T A_T / 3 (breaks on obtuse triangles, where the cotangent
//!   weights turn negative but the area does not follow).
//! - `Julicher`: the edge-dihedral mean curvature M_i = ¼ Σ_j l_ij θ_ij
//!   (θ_ij the signed angle between the normals of the two triangles at edge
//!   ij, positive where the surface is convex), energy ½ A_i (2 M_i / A_i − c0)²
//!   with barycentric A_i (Jülicher 1996).
//! - `KantorNelson`: λ Σ_edges (1 − n̂_a · n̂_b), each pair of adjacent
//!   triangles counted once, with λ = 2κ/√3: the flat-membrane mapping
//!   κ = √3λ/2 (Gompper & Kroll 1996), which a small sinusoid on a periodic
//!   patch reproduces to 1 %. Orientation-averaged on a regular lattice the
//!   energy is a quadratic form in the curvature tensor, so it reads
//!   (κ/2)(c1 + c2)² + κ_G c1c2; on a sphere (isotropic curvature, where a
//!   triangle's normal is the surface normal at its centroid) the lattice sum
//!   gives (λ/√3) c² per area for c1 = c2 = c, a third of the Helfrich value
//!   2κc², so κ_G = −4κ/3 and a closed genus-0 surface has
//!   E_KN = E_H − (16π/3)κ ([`kantor_nelson_continuum`]). It has no
//!   spontaneous curvature.
//!
//! Rim nodes of a framed patch (open fans) carry no bending energy in any
//! scheme, as in the default one.

use crate::geometry::{node_geometry, Membrane};
use crate::mesh::{Mesh, Vec3};

/// A discretization of the bending energy.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum BendingScheme {
    /// Cotangent curvature over mixed-Voronoi areas (default; cached).
    #[default]
    Meyer,
    /// Cotangent curvature over barycentric areas.
    Barycentric,
    /// Jülicher's edge-dihedral mean curvature over barycentric areas.
    Julicher,
    /// Kantor–Nelson normal–normal energy λ Σ (1 − n̂_a·n̂_b), λ = 2κ/√3.
    KantorNelson,
}

/// λ per unit κ of the Kantor–Nelson energy: 2/√3 (κ = √3λ/2 on flat
/// membranes, pairs counted once).
pub const KANTOR_NELSON_LAMBDA: f64 = 1.154_700_538_379_251_5;

/// The continuum limit of the Kantor–Nelson energy per unit κ of a closed
/// surface with Helfrich energy `helfrich` (per unit κ, c0 = 0) and Euler
/// characteristic `chi`: E_H + κ_G/κ ∫K_G dA with κ_G = −4κ/3 (module doc).
pub fn kantor_nelson_continuum(helfrich: f64, chi: i64) -> f64 {
    helfrich - 4.0 / 3.0 * 2.0 * std::f64::consts::PI * chi as f64
}

impl BendingScheme {
    /// Every scheme, default first.
    pub const ALL: [BendingScheme; 4] = [
        BendingScheme::Meyer,
        BendingScheme::Barycentric,
        BendingScheme::Julicher,
        BendingScheme::KantorNelson,
    ];

    /// The script name.
    pub fn name(self) -> &'static str {
        match self {
            BendingScheme::Meyer => "meyer",
            BendingScheme::Barycentric => "barycentric",
            BendingScheme::Julicher => "julicher",
            BendingScheme::KantorNelson => "kantor_nelson",
        }
    }

    /// Parse a script name.
    pub fn parse(s: &str) -> Result<BendingScheme, String> {
        match s {
            "meyer" | "mixed" | "cotangent" => Ok(BendingScheme::Meyer),
            "barycentric" => Ok(BendingScheme::Barycentric),
            "julicher" | "jülicher" => Ok(BendingScheme::Julicher),
            "kantor_nelson" | "kantor-nelson" | "dihedral" => Ok(BendingScheme::KantorNelson),
            _ => Err(format!(
                "unknown bending scheme \"{s}\"; valid: \"meyer\" (default), \"barycentric\", \
                 \"julicher\", \"kantor_nelson\""
            )),
        }
    }

    /// Whether the scheme has a spontaneous curvature.
    pub fn supports_c0(self) -> bool {
        self != BendingScheme::KantorNelson
    }
}

/// Bending energy per unit κ of node `i` in `scheme`, with spontaneous
/// curvature `c0` and node `moved` (if any) at a trial position instead of its
/// stored one. Zero for rim nodes.
pub fn node_bending(
    mesh: &Mesh,
    scheme: BendingScheme,
    i: usize,
    c0: f64,
    moved: Option<(usize, &Vec3)>,
) -> f64 {
    if !mesh.ring_closed(i) {
        return 0.0;
    }
    if scheme == BendingScheme::Meyer {
        return node_geometry(mesh, i, moved).helfrich(c0);
    }
    let pos = |n: usize| -> Vec3 {
        match moved {
            Some((m, p)) if m == n => *p,
            _ => mesh.positions()[n],
        }
    };
    let xi = pos(i);
    // Edge vectors from node i (minimum image in periodic boxes).
    let edge = |n: u32| mesh.min_image(pos(n as usize) - xi);
    let ring = mesh.ring(i);
    let v = ring.len();
    match scheme {
        BendingScheme::Barycentric => {
            let (mut two_area, mut lap, mut normal) = (0.0, Vec3::zeros(), Vec3::zeros());
            for k in 0..v {
                let (ea, eb) = (edge(ring[k]), edge(ring[(k + 1) % v]));
                let cross = ea.cross(&eb);
                let c = cross.norm();
                // Cotangents of the angles at a and at b (opposite edges i–b and i–a).
                let cot_a = (-ea).dot(&(eb - ea)) / c;
                let cot_b = (-eb).dot(&(ea - eb)) / c;
                lap -= (ea * cot_b + eb * cot_a) * 0.5;
                two_area += c;
                normal += cross;
            }
            let area = two_area / 6.0;
            let n = normal.norm();
            let nhat = if n > 0.0 { normal / n } else { Vec3::zeros() };
            0.5 * area * (lap / area - nhat * c0).norm_squared()
        }
        BendingScheme::Julicher | BendingScheme::KantorNelson => {
            let (mut two_area, mut m, mut kn) = (0.0, 0.0, 0.0);
            // Each slot's cross product once: its norm is twice the triangle's
            // area, its direction the triangle's normal. `prev` is the normal
            // of slot k − 1, i.e. of triangle (i, ring[k−1], ring[k]).
            let mut e = edge(ring[0]);
            let last = edge(ring[v - 1]).cross(&e);
            let mut prev = last / last.norm();
            for k in 0..v {
                let e_next = edge(ring[(k + 1) % v]);
                let cross = e.cross(&e_next);
                let n = cross.norm();
                let cur = cross / n;
                match scheme {
                    BendingScheme::Julicher => {
                        let l = e.norm();
                        // Convex where the normals turn away from each other
                        // across the edge: (n̂_prev × n̂_cur) · ê < 0.
                        let sin = -prev.cross(&cur).dot(&e) / l;
                        m += 0.25 * l * sin.atan2(prev.dot(&cur));
                        two_area += n;
                    }
                    _ => kn += 1.0 - prev.dot(&cur),
                }
                prev = cur;
                e = e_next;
            }
            if scheme == BendingScheme::KantorNelson {
                // Each edge is shared by its two end nodes: half to each.
                0.5 * KANTOR_NELSON_LAMBDA * kn
            } else {
                let area = two_area / 6.0;
                let h2 = 2.0 * m / area - c0;
                0.5 * area * h2 * h2
            }
        }
        BendingScheme::Meyer => unreachable!("handled above"),
    }
}

/// Total bending energy per unit κ of a membrane in `scheme` (the cached
/// Helfrich sum for the default scheme, a fresh sum otherwise).
pub fn bending_energy(m: &Membrane, scheme: BendingScheme) -> f64 {
    if scheme == BendingScheme::Meyer {
        return m.totals().helfrich;
    }
    (0..m.n_nodes())
        .map(|i| node_bending(m.mesh(), scheme, i, m.c0(i), None))
        .sum()
}

/// Sum of the node values of `nodes` in `scheme` (node `moved` at a trial
/// position if given): the local part of an update's energy change.
pub fn local_bending(
    m: &Membrane,
    scheme: BendingScheme,
    nodes: &[usize],
    moved: Option<(usize, &Vec3)>,
) -> f64 {
    nodes
        .iter()
        .map(|&n| node_bending(m.mesh(), scheme, n, m.c0(n), moved))
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere;

    fn sphere(n: usize) -> Membrane {
        Membrane::new(icosphere(n, 3.0).unwrap())
    }

    #[test]
    fn meyer_matches_the_cache() {
        let m = sphere(3);
        let direct: f64 = (0..m.n_nodes())
            .map(|i| node_bending(m.mesh(), BendingScheme::Meyer, i, 0.0, None))
            .sum();
        assert!((direct - m.totals().helfrich).abs() < 1e-12 * direct);
    }

    #[test]
    fn sphere_energies_approach_their_continuum_values() {
        // 2562 nodes: cotangent schemes and Jülicher within 1% of 8π; the
        // Kantor–Nelson energy within 5% of its lattice value 8π/3 (the
        // icosphere's lattice is not perfect: five-fold nodes, unequal bonds).
        let m = sphere(15);
        let eight_pi = 8.0 * std::f64::consts::PI;
        for (s, want) in [
            (BendingScheme::Barycentric, eight_pi),
            (BendingScheme::Julicher, eight_pi),
            (
                BendingScheme::KantorNelson,
                kantor_nelson_continuum(eight_pi, 2),
            ),
        ] {
            let e = bending_energy(&m, s);
            let tol = if s == BendingScheme::KantorNelson {
                0.05
            } else {
                0.01
            };
            assert!((e / want - 1.0).abs() < tol, "{}: {e} vs {want}", s.name());
        }
    }

    #[test]
    fn a_small_sinusoid_has_the_continuum_energy_in_every_scheme() {
        // h = a cos(q x) on a periodic patch: ½∫(∇²h)² dA = ¼ a² q⁴ Lx Ly;
        // c1c2 = 0, so Kantor–Nelson's Gaussian term does not enter.
        use crate::mesh::{periodic_patch, Boundary};
        let mut m = Membrane::new(periodic_patch(48, 48, 1.0).unwrap());
        let Boundary::Periodic { lx, ly } = m.mesh().boundary() else {
            unreachable!()
        };
        let (q, a) = (4.0 * std::f64::consts::PI / lx, 0.3);
        let pos = m
            .mesh()
            .positions()
            .iter()
            .map(|p| Vec3::new(p.x, p.y, a * (q * p.x).cos()))
            .collect();
        m.set_positions(pos);
        let exact = 0.25 * a * a * q.powi(4) * lx * ly;
        for s in BendingScheme::ALL {
            let r = bending_energy(&m, s) / exact;
            assert!((r - 1.0).abs() < 0.03, "{}: ratio {r}", s.name());
        }
    }

    #[test]
    fn c0_two_over_r_cancels_the_sphere_energy() {
        let mut m = sphere(7);
        let r = 3.0;
        for i in 0..m.n_nodes() {
            m.set_c0(i, 2.0 / r);
        }
        for s in [BendingScheme::Barycentric, BendingScheme::Julicher] {
            let e = bending_energy(&m, s);
            assert!(e < 0.01 * 8.0 * std::f64::consts::PI, "{}: {e}", s.name());
        }
    }

    #[test]
    fn names_round_trip_and_unknown_names_are_errors() {
        for s in BendingScheme::ALL {
            assert_eq!(BendingScheme::parse(s.name()).unwrap(), s);
        }
        let e = BendingScheme::parse("voronoi").unwrap_err();
        assert!(e.contains("voronoi") && e.contains("julicher"), "{e}");
    }
}
