//! The root package's tests that start the `flippy` binary
//! (`CARGO_BIN_EXE_flippy`: the command line, checkpoints and resume,
//! ensembles, the sandbox, malformed input, the independent readers of its
//! outputs), as one test binary: one link instead of one per file. Each
//! module was a test file of its own; `cargo test --release --test cli
//! resume::` runs one of them.

#[path = "../common/mod.rs"]
mod common;

mod bad_input;
mod cli;
mod ensemble;
mod ensemble_errors;
mod ensemble_mpi;
mod particles;
mod readers;
mod replica_exchange;
mod resume;
mod sandbox;
