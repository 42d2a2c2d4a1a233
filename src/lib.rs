//! flippy — dynamically triangulated membrane Monte Carlo driven by Rhai scripts.
//!
//! Layers (data flows one way): [`mesh`] (connectivity, flips) → [`geometry`]
//! (discrete geometry kept current) → [`energy`] (native terms, ΔE) → [`mc`]
//! (Metropolis updaters, using [`spatial`] for self-avoidance); [`io`] and
//! [`analysis`] read and write; [`script`] exposes all of it to Rhai and
//! [`cli`] to the command line.

// Every `unsafe` block states why it is sound, and so does every unsafe
// operation inside an `unsafe fn` (its body is not one blanket licence).
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod analysis;
pub mod cli;
pub mod energy;
pub mod geometry;
pub mod io;
pub mod mc;
pub mod mesh;
pub mod script;
pub mod spatial;
