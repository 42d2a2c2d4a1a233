//! Analysis on plain data: statistics of time series, fluctuation spectra,
//! exact reference shapes (spheroids, axisymmetric vesicles), self-intersection,
//! the paper's demo scene and the stability suite.

pub mod axisymmetric;
pub mod demo;
pub mod intersect;
pub mod planar_run;
pub mod quenched;
pub mod shape;
pub mod spectrum;
pub mod spheroid;
pub mod stability;
pub mod stats;
#[cfg(test)]
mod test_rng;
