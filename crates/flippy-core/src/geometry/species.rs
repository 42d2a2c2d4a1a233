//! Node species (lipid components) of a membrane: which component each node
//! is, and the analysis of their arrangement (unlike bonds, domains, the
//! length of the boundary between components).
//!
//! The species belong to the membrane like its per-node c0 (they are state
//! that swap moves change, carried by checkpoints with the membrane); what
//! each species costs is the energy's [`crate::energy::Species`] term. An
//! empty list means the membrane has no species (every node reads species 0).

use super::Membrane;
use crate::mesh::Mesh;

impl Membrane {
    /// Whether species were assigned.
    #[inline]
    pub fn has_species(&self) -> bool {
        !self.species.is_empty()
    }

    /// Species of node `i` (0 when none were assigned).
    #[inline]
    pub fn species(&self, i: usize) -> u8 {
        match self.species.get(i) {
            Some(&s) => s,
            None => 0,
        }
    }

    /// Every node's species (empty when none were assigned).
    pub fn species_all(&self) -> &[u8] {
        &self.species
    }

    /// Assign every node's species (an empty list removes them). Geometry
    /// does not depend on species, so the generation stays.
    pub fn set_species_all(&mut self, s: Vec<u8>) -> Result<(), String> {
        if !s.is_empty() && s.len() != self.n_nodes() {
            return Err(format!(
                "{} species for a mesh of {} nodes",
                s.len(),
                self.n_nodes()
            ));
        }
        self.species = s;
        Ok(())
    }

    /// Set node `i`'s species (assigning species 0 to all others first if
    /// the membrane had none).
    pub fn set_species(&mut self, i: usize, s: u8) {
        if self.species.is_empty() {
            self.species = vec![0; self.n_nodes()];
        }
        self.species[i] = s;
    }

    /// Exchange the species of nodes `i` and `j` (a swap move).
    #[inline]
    pub fn swap_species(&mut self, i: usize, j: usize) {
        self.species.swap(i, j);
    }
}

/// Number of bonds whose two nodes have different species.
pub fn unlike_bonds(mesh: &Mesh, species: &[u8]) -> usize {
    if species.is_empty() {
        return 0;
    }
    (0..mesh.n_nodes())
        .map(|i| {
            mesh.ring(i)
                .iter()
                .filter(|&&j| (j as usize) > i && species[j as usize] != species[i])
                .count()
        })
        .sum()
}

/// Number of domains of species `s`: connected sets of nodes of species `s`
/// (connected through bonds between two nodes of `s`).
pub fn domains(mesh: &Mesh, species: &[u8], s: u8) -> usize {
    let n = mesh.n_nodes();
    let of = |i: usize| species.get(i).copied().unwrap_or(0);
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    let mut count = 0;
    for start in 0..n {
        if seen[start] || of(start) != s {
            continue;
        }
        count += 1;
        seen[start] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            for &j in mesh.ring(i) {
                let j = j as usize;
                if !seen[j] && of(j) == s {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    count
}

/// Length of the boundary between species, along the dual contour the
/// `line_tension` term uses: a triangle with two like nodes and one unlike
/// contributes the segment joining the midpoints of its two unlike edges
/// (half the like edge); a triangle of three different species the three
/// segments from its edge midpoints to its centroid (a third of each median).
pub fn boundary_length(mesh: &Mesh, species: &[u8]) -> f64 {
    if species.is_empty() {
        return 0.0;
    }
    let mut l = 0.0;
    for [a, b, c] in mesh.triangles() {
        let (a, b, c) = (a as usize, b as usize, c as usize);
        let (sa, sb, sc) = (species[a], species[b], species[c]);
        if sa == sb && sb == sc {
            continue;
        }
        let xa = mesh.position(a);
        let ab = mesh.min_image(mesh.position(b) - xa);
        let ac = mesh.min_image(mesh.position(c) - xa);
        let bc = ac - ab;
        l += if sa == sb {
            0.5 * ab.norm()
        } else if sb == sc {
            0.5 * bc.norm()
        } else if sc == sa {
            0.5 * ac.norm()
        } else {
            // Medians from a, b, c: to the midpoints of bc, ca, ab.
            let ma = (ab + ac) * 0.5;
            let mb = (ac * 0.5) - ab;
            let mc = (ab * 0.5) - ac;
            (ma.norm() + mb.norm() + mc.norm()) / 3.0
        };
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{periodic_patch, Boundary};

    /// A band of whole lattice rows on a periodic patch: two straight
    /// boundaries of the box width each, 2 unlike bonds per bond length of
    /// boundary (so J per unlike bond is a line tension 2J/a along rows),
    /// one domain of each species.
    #[test]
    fn a_band_has_two_straight_boundaries() {
        let mesh = periodic_patch(12, 12, 1.0).unwrap();
        let Boundary::Periodic { lx, ly } = mesh.boundary() else {
            unreachable!()
        };
        let s: Vec<u8> = (0..mesh.n_nodes())
            .map(|i| {
                let y = mesh.position(i).y;
                (y > 0.3 * ly && y < 0.7 * ly) as u8
            })
            .collect();
        assert!((boundary_length(&mesh, &s) - 2.0 * lx).abs() < 1e-9 * lx);
        assert_eq!(unlike_bonds(&mesh, &s), 2 * 2 * 12);
        assert_eq!(domains(&mesh, &s, 0), 1);
        assert_eq!(domains(&mesh, &s, 1), 1);
    }

    /// Two separate single nodes of species 1 are two domains with 6 unlike
    /// bonds each; the empty list has none.
    #[test]
    fn isolated_nodes_are_domains() {
        let mesh = periodic_patch(8, 8, 1.0).unwrap();
        let mut s = vec![0u8; mesh.n_nodes()];
        s[0] = 1;
        s[36] = 1;
        assert!(!mesh.bonded(0, 36));
        assert_eq!(domains(&mesh, &s, 1), 2);
        assert_eq!(unlike_bonds(&mesh, &s), 12);
        assert_eq!(unlike_bonds(&mesh, &[]), 0);
        assert_eq!(boundary_length(&mesh, &[]), 0.0);
    }
}
