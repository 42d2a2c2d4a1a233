//! Shape descriptors of a membrane: centroid, principal axes of the node
//! cloud (area-weighted gyration tensor), asphericity.

use flippy_core::geometry::Membrane;
use flippy_core::mesh::Vec3;
use nalgebra::{Matrix3, SymmetricEigen};

/// Principal axes of the area-weighted gyration tensor.
#[derive(Debug, Clone)]
pub struct PrincipalAxes {
    /// Area-weighted centroid.
    pub centroid: Vec3,
    /// Eigenvalues of the gyration tensor, ascending.
    pub moments: [f64; 3],
    /// Unit eigenvectors in the same order (`axes[k]` belongs to `moments[k]`).
    pub axes: [Vec3; 3],
}

impl PrincipalAxes {
    /// Asphericity ((λ3−λ2)² + (λ3−λ1)² + (λ2−λ1)²) / (2 (Σλ)²): 0 for a sphere.
    pub fn asphericity(&self) -> f64 {
        let [a, b, c] = self.moments;
        let s = a + b + c;
        ((c - b).powi(2) + (c - a).powi(2) + (b - a).powi(2)) / (2.0 * s * s)
    }
}

/// Principal axes of the membrane's nodes, weighted by node area. For a
/// discocyte the smallest moment belongs to its symmetry axis (the disc is
/// thin along it); for a prolate shape the largest does.
pub fn principal_axes(m: &Membrane) -> PrincipalAxes {
    let mut c = Vec3::zeros();
    let mut w = 0.0;
    for i in 0..m.n_nodes() {
        let a = m.node(i).area;
        c += m.mesh().position(i) * a;
        w += a;
    }
    let c = if w > 0.0 { c / w } else { c };
    let mut g = Matrix3::zeros();
    for i in 0..m.n_nodes() {
        let d = m.mesh().position(i) - c;
        g += d * d.transpose() * m.node(i).area;
    }
    if w > 0.0 {
        g /= w;
    }
    let eig = SymmetricEigen::new(g);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let col = |k: usize| -> Vec3 { eig.eigenvectors.column(k).into_owned() };
    PrincipalAxes {
        centroid: c,
        moments: [
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ],
        axes: [col(idx[0]), col(idx[1]), col(idx[2])],
    }
}
