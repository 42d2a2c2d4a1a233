//! Command-line entry points behind `flippy run | ensemble | repl | check | bench | render | chart`.

pub mod bench;
pub mod bench_ensemble;
pub mod bench_needs;
pub mod bench_parallel;
pub use flippy_experiments::chart;
pub mod check;
pub mod ensemble;
pub mod fs_args;
pub mod render;
pub mod repl;
pub mod run;
pub mod signals;
pub mod stability;
