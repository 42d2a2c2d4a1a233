//! flippy-core — the engine of dynamically triangulated membrane Monte Carlo,
//! usable from Rust alone: no file I/O, no scripting, no command line, no plotting.
//!
//! Layers (data flows one way): [`mesh`] (connectivity, flips) → [`geometry`]
//! (discrete geometry kept current) → [`energy`] (native terms, ΔE) → [`mc`]
//! (Metropolis updaters, using [`spatial`] for self-avoidance). The hot loop
//! (one attempted move or flip: mc → energy → geometry) stays inside this crate,
//! so crate boundaries never sit on it. [`self_intersect`] is the whole-mesh
//! self-intersection test, on the same pair predicates as the updater's strict
//! self-avoidance. [`exchange`] runs a ladder of updaters as replica exchange. The state is serde-serializable, for checkpoints.

#![warn(missing_docs)]
// Every `unsafe` block states why it is sound, and so does every unsafe
// operation inside an `unsafe fn` (its body is not one blanket licence).
#![deny(clippy::undocumented_unsafe_blocks)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod energy;
pub mod exchange;
pub mod geometry;
pub mod mc;
pub mod mesh;
pub mod self_intersect;
pub mod spatial;
