//! Command-line entry points behind `flippy run | repl | check | bench | render | chart`.

pub mod bench;
pub mod bench_needs;
pub mod chart;
pub mod check;
pub mod render;
pub mod repl;
pub mod run;
pub mod signals;
pub mod stability;
