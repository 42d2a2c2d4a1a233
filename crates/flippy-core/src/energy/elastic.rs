//! Purely elastic (non-fluid) regions: tagged nodes keep their bonds to each
//! other (no flip removes or creates a bond between two tagged nodes) and each
//! such bond carries a harmonic spring k/2 (l − l0)², l0 its length when the
//! region was tagged. Since those bonds never change, the springs are exactly
//! the mesh's bonds between tagged nodes at every moment.

use crate::mesh::{FlipTopology, Mesh, Vec3};

/// One spring: nodes `i < j` and rest length `l0`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spring {
    /// Lower node id.
    pub i: u32,
    /// Higher node id.
    pub j: u32,
    /// Rest length.
    pub l0: f64,
}

/// What a checkpoint stores of an elastic region (the lookups are rebuilt).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct ElasticStored {
    k: f64,
    nodes: Vec<u32>,
    springs: Vec<Spring>,
}

/// An elastic region: its tagged nodes, spring constant and springs, with
/// per-node lookups for the hot path.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "ElasticStored", into = "ElasticStored")]
pub struct Elastic {
    k: f64,
    nodes: Vec<u32>,
    springs: Vec<Spring>,
    /// `tagged[i]`: node i is in the region (indexed up to the highest tagged id).
    tagged: Vec<bool>,
    /// Per node, its springs as (other node, l0): `adj[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    adj: Vec<(u32, f64)>,
}

impl From<ElasticStored> for Elastic {
    fn from(s: ElasticStored) -> Elastic {
        Elastic::from_parts(s.k, s.nodes, s.springs)
    }
}

impl From<Elastic> for ElasticStored {
    fn from(e: Elastic) -> ElasticStored {
        ElasticStored {
            k: e.k,
            nodes: e.nodes,
            springs: e.springs,
        }
    }
}

impl Elastic {
    /// Tag `nodes` of `mesh` as elastic with spring constant `k`; every bond
    /// between two tagged nodes gets a spring whose rest length is its
    /// current length.
    pub fn new(mesh: &Mesh, k: f64, nodes: &[u32]) -> Result<Elastic, String> {
        let n = mesh.n_nodes();
        if let Some(&bad) = nodes.iter().find(|&&i| i as usize >= n) {
            return Err(format!(
                "elastic region: node {bad} does not exist (the mesh has {n} nodes)"
            ));
        }
        let mut nodes = nodes.to_vec();
        nodes.sort_unstable();
        nodes.dedup();
        let mut tagged = vec![false; n];
        for &i in &nodes {
            tagged[i as usize] = true;
        }
        let mut springs = Vec::new();
        for &i in &nodes {
            for &j in mesh.ring(i as usize) {
                if j > i && tagged[j as usize] {
                    let l0 = mesh.delta(i as usize, j as usize).norm();
                    springs.push(Spring { i, j, l0 });
                }
            }
        }
        springs.sort_unstable_by_key(|s| (s.i, s.j));
        let e = Elastic::from_parts(k, nodes, springs);
        e.validate()?;
        Ok(e)
    }

    fn from_parts(k: f64, nodes: Vec<u32>, springs: Vec<Spring>) -> Elastic {
        let len = nodes.last().map_or(0, |&i| i as usize + 1);
        let len = springs
            .iter()
            .map(|s| s.j as usize + 1)
            .max()
            .unwrap_or(0)
            .max(len);
        let mut tagged = vec![false; len];
        for &i in &nodes {
            tagged[i as usize] = true;
        }
        let mut count = vec![0u32; len + 1];
        for s in &springs {
            count[s.i as usize + 1] += 1;
            count[s.j as usize + 1] += 1;
        }
        for i in 0..len {
            count[i + 1] += count[i];
        }
        let start = count.clone();
        let mut fill = count;
        let mut adj = vec![(0u32, 0.0); 2 * springs.len()];
        for s in &springs {
            adj[fill[s.i as usize] as usize] = (s.j, s.l0);
            fill[s.i as usize] += 1;
            adj[fill[s.j as usize] as usize] = (s.i, s.l0);
            fill[s.j as usize] += 1;
        }
        Elastic {
            k,
            nodes,
            springs,
            tagged,
            start,
            adj,
        }
    }

    /// Spring constant.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// Tagged node ids (sorted).
    pub fn nodes(&self) -> &[u32] {
        &self.nodes
    }

    /// The springs, sorted by (i, j).
    pub fn springs(&self) -> &[Spring] {
        &self.springs
    }

    /// Whether node `i` is in the region.
    #[inline]
    pub fn is_tagged(&self, i: usize) -> bool {
        self.tagged.get(i).copied().unwrap_or(false)
    }

    #[inline]
    fn springs_of(&self, i: usize) -> &[(u32, f64)] {
        if i + 1 < self.start.len() {
            &self.adj[self.start[i] as usize..self.start[i + 1] as usize]
        } else {
            &[]
        }
    }

    /// Whether the flip of `t` keeps every bond between tagged nodes: it may
    /// neither remove one (i–j) nor create one (k–l).
    #[inline]
    pub fn flip_allowed(&self, t: &FlipTopology) -> bool {
        let inner = |a: usize, b: usize| self.is_tagged(a) && self.is_tagged(b);
        !inner(t.i, t.j) && !inner(t.k, t.l)
    }

    /// Change of the spring energy when node `i` moves from `old` to `new`
    /// (only positions enter; exact difference of the touched springs).
    #[inline]
    pub fn move_delta(&self, mesh: &Mesh, i: usize, old: &Vec3, new: &Vec3) -> f64 {
        let mut de = 0.0;
        for &(j, l0) in self.springs_of(i) {
            let xj = mesh.position(j as usize);
            let ln = mesh.min_image(xj - new).norm() - l0;
            let lo = mesh.min_image(xj - old).norm() - l0;
            de += ln * ln - lo * lo;
        }
        0.5 * self.k * de
    }

    /// Total spring energy Σ k/2 (l − l0)².
    pub fn energy(&self, mesh: &Mesh) -> f64 {
        let mut e = 0.0;
        for s in &self.springs {
            let d = mesh.delta(s.i as usize, s.j as usize).norm() - s.l0;
            e += d * d;
        }
        0.5 * self.k * e
    }

    /// Check the parameters.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.k.is_finite() && self.k >= 0.0) {
            return Err(format!(
                "elastic region: k must be a finite number ≥ 0, got {}",
                self.k
            ));
        }
        if let Some(s) = self
            .springs
            .iter()
            .find(|s| !(s.l0.is_finite() && s.l0 > 0.0))
        {
            return Err(format!(
                "elastic region: spring {}–{} has an invalid rest length {}",
                s.i, s.j, s.l0
            ));
        }
        Ok(())
    }

    /// Check that the springs are exactly the bonds of `mesh` between tagged
    /// nodes (the region was made for this mesh).
    pub fn check_mesh(&self, mesh: &Mesh) -> Result<(), String> {
        let n = mesh.n_nodes();
        if let Some(&bad) = self.nodes.iter().find(|&&i| i as usize >= n) {
            return Err(format!(
                "elastic region: node {bad} does not exist (the mesh has {n} nodes)"
            ));
        }
        for s in &self.springs {
            if s.j as usize >= n || !mesh.bonded(s.i as usize, s.j as usize) {
                return Err(format!(
                    "elastic region: spring {}–{} is not a bond of this mesh (was the region tagged on another mesh?)",
                    s.i, s.j
                ));
            }
        }
        let bonds = self
            .nodes
            .iter()
            .map(|&i| {
                mesh.ring(i as usize)
                    .iter()
                    .filter(|&&j| j > i && self.is_tagged(j as usize))
                    .count()
            })
            .sum::<usize>();
        if bonds != self.springs.len() {
            return Err(format!(
                "elastic region: the mesh has {bonds} bonds between tagged nodes but the region has {} springs (was it tagged on another mesh?)",
                self.springs.len()
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{icosphere, icosphere_radius_for_bond};

    fn sphere(level: usize) -> Mesh {
        icosphere(level, icosphere_radius_for_bond(level, 1.0)).unwrap()
    }

    #[test]
    fn bad_parameters_are_named() {
        let m = sphere(1);
        let e = Elastic::new(&m, 1.0, &[0, 42]).unwrap_err();
        assert_eq!(
            e,
            "elastic region: node 42 does not exist (the mesh has 42 nodes)"
        );
        for k in [-1.0, f64::NAN] {
            let e = Elastic::new(&m, k, &[0, 1]).unwrap_err();
            assert!(e.contains("k must be a finite number ≥ 0"), "{e}");
        }
        // A stored region (as in a checkpoint) with an impossible rest length.
        let r = Elastic::new(&m, 1.0, m.ring(0)).unwrap();
        let mut json = serde_json::to_value(&r).unwrap();
        json["springs"][0]["l0"] = serde_json::json!(-0.5);
        let bad: Elastic = serde_json::from_value(json).unwrap();
        let e = bad.validate().unwrap_err();
        assert!(e.contains("has an invalid rest length -0.5"), "{e}");
    }

    #[test]
    fn a_region_tagged_on_another_mesh_is_refused() {
        let big = sphere(3);
        let r = Elastic::new(&big, 1.0, &[0, 100, 150]).unwrap();
        let e = r.check_mesh(&sphere(1)).unwrap_err();
        assert!(
            e.contains("node 100 does not exist (the mesh has 42 nodes)"),
            "{e}"
        );
        // Same size, but one of the springs' bonds flipped away.
        let m = sphere(1);
        let ring: Vec<u32> = m.ring(0).to_vec();
        let r = Elastic::new(&m, 1.0, &[0, ring[0]]).unwrap();
        assert!(r.check_mesh(&m).is_ok());
        let mut flipped = m.clone();
        let t = flipped.flip_topology(0, ring[0] as usize).unwrap();
        flipped.flip(t);
        let e = r.check_mesh(&flipped).unwrap_err();
        assert!(
            e.contains(&format!("spring 0–{} is not a bond of this mesh", ring[0])),
            "{e}"
        );
        // A flip that creates a bond between two tagged nodes the region has no spring for.
        let (k, l) = (t.k as u32, t.l as u32);
        let r = Elastic::new(&m, 1.0, &[k, l]).unwrap();
        assert!(r.check_mesh(&m).is_ok());
        let e = r.check_mesh(&flipped).unwrap_err();
        assert!(
            e.contains("has 1 bonds between tagged nodes but the region has 0 springs"),
            "{e}"
        );
    }
}
