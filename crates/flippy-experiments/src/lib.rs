//! flippy-experiments — experiments that drive the updater and compare with the
//! references: the paper's demo scene, planar runs and their spectra, quenched
//! (frozen) surfaces, the stability suite and the accuracy chart.

#![warn(missing_docs)]

pub mod chart;
pub mod demo;
pub mod planar_run;
pub mod quenched;
pub mod stability;

// The modules were written as parts of one crate (`crate::mesh::…`,
// `crate::analysis::…`); these private aliases keep those paths valid.
use flippy_analysis::{spectrum, stats};
use flippy_core::{energy, geometry, mc, mesh};

mod io {
    pub use flippy_io::*;
    pub use flippy_plot::render;
}

mod analysis {
    pub use crate::{demo, planar_run};
    pub use flippy_analysis::*;
}
