//! flippy — dynamically triangulated membrane Monte Carlo driven by Rhai scripts.
//!
//! This crate is the command line ([`cli`]) and a facade that re-exports the
//! workspace's library crates under their historical paths:
//! [`mesh`], [`geometry`], [`energy`], [`mc`], [`spatial`] (flippy-core, the
//! engine); [`io`] (flippy-io, plus flippy-plot's `render`); [`analysis`]
//! (flippy-analysis, plus flippy-experiments); [`script`] (flippy-script).
//! [`ensemble`] runs many members of a script at once (parameter sweeps,
//! seed ensembles) and holds replica exchange.
//! docs/ARCHITECTURE.md draws the crate graph.

#![warn(missing_docs)]
// Every `unsafe` block states why it is sound, and so does every unsafe
// operation inside an `unsafe fn` (its body is not one blanket licence).
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod cli;
pub mod ensemble;

pub use flippy_core::{energy, geometry, mc, mesh, spatial};
pub use flippy_script as script;

/// File formats (flippy-io) and pictures (flippy-plot's [`render`](flippy_plot::render)).
pub mod io {
    pub use flippy_io::*;
    pub use flippy_plot::render;
}

/// Analysis (flippy-analysis) and the experiments that drive the updater
/// (flippy-experiments).
pub mod analysis {
    pub use flippy_analysis::*;
    pub use flippy_experiments::{demo, planar_run, quenched, stability};
}
