//! flippy-analysis — analysis on plain data: statistics of time series,
//! fluctuation spectra, exact reference shapes (spheroids, axisymmetric
//! vesicles), principal axes, MBAR reweighting of energy samples across
//! temperatures (`reweight`), and (re-exported from flippy-core) the
//! self-intersection test. What drives the updater lives in flippy-experiments.

#![warn(missing_docs)]

pub mod axisymmetric;
pub use flippy_core::self_intersect as intersect;
pub mod reweight;
pub mod shape;
pub mod spectrum;
pub mod spheroid;
pub mod stats;
#[cfg(test)]
mod test_rng;
