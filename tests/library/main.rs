//! The root package's tests of the library API (through the `flippy`
//! facade, most using several crates at once: the engine with checkpoints,
//! scripts, analysis and the experiments), as one test binary: one link
//! instead of one per file. Each module was a test file of its own; `cargo
//! test --release --test library metropolis::` runs one of them.
//! (`tests/run_options.rs` stays a binary of its own: it raises the
//! process-wide interrupt flag, which would stop scripts that other tests
//! run in the same process.)

#[path = "../common/mod.rs"]
mod common;

mod ade_gaussian;
mod adhesion;
mod api_docs;
mod api_surface;
mod barostat;
mod biconcave;
mod chart;
mod cpp_eggs;
mod crate_graph;
mod determinism;
mod drift;
mod elastic_region;
mod exchange;
mod fuzz_readers;
mod global_terms;
mod line_tension;
mod lowering;
mod metropolis;
mod minimal_geometry;
mod planar_spectrum;
mod properties;
mod repository;
mod schemes;
mod script_errors;
mod scripts_smoke;
mod soak;
mod soundness;
mod species;
mod spheroid;
mod stability;
mod tether;
