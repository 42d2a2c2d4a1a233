//! Discrete geometry of the triangulated surface: per-node mixed-Voronoi area,
//! curvature vector, area-weighted normal, node volume and unit bending
//! energy (Meyer et al. 2003, as the C++ flippy), and the [`Membrane`] that keeps
//! these and their global sums consistent while the mesh changes.
//!
//! Sign convention: the curvature vector `K_i = (1/2A_i) Σ_j (cot α + cot β)(x_i − x_j)`
//! points *outward* on a sphere (opposite the C++ flippy's stored vector), and the
//! signed mean curvature is `2H_i = K_i · n̂_i` with the outward normal, so a sphere
//! of radius R has 2H = +2/R.

pub mod intersect;
mod lanes;
mod light;
pub mod mean_curvature;
mod membrane;
mod node;
mod slab;
pub mod species;

pub use membrane::{FlipPreview, Membrane, MovePreview, MoveUndo, Totals};
pub use node::{node_geometry, NodeGeom};
