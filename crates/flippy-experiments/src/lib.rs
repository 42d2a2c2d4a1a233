//! flippy-experiments — experiments that drive the updater and compare with the
//! references: the paper's demo scene, planar runs and their spectra, quenched
//! (frozen) surfaces, the stability suite and the accuracy chart.

#![warn(missing_docs)]

pub mod chart;
pub mod demo;
pub mod planar_run;
pub mod quenched;
pub mod stability;
