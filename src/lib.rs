//! flippy — dynamically triangulated membrane Monte Carlo driven by Rhai scripts.
//!
//! Layers (data flows one way): [`mesh`] (connectivity, flips) → [`geometry`]
//! (discrete geometry kept current) → [`energy`] (native terms, ΔE) → [`mc`]
//! (Metropolis updaters, using [`spatial`] for self-avoidance); [`io`] and
//! [`analysis`] read and write; [`script`] exposes all of it to Rhai and
//! [`cli`] to the command line; [`ensemble`] runs many scripts at once.

pub mod analysis;
pub mod cli;
pub mod energy;
pub mod ensemble;
pub mod geometry;
pub mod io;
pub mod mc;
pub mod mesh;
pub mod script;
pub mod spatial;
