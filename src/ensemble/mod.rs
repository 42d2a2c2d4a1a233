//! Ensembles: many runs of one script as one job — parameter grids, seed
//! replicates, their seeds, directories, status files, manifest and summary,
//! and the thread pool that runs them (`flippy ensemble`).
//!
//! A member is the script run with its `--set` values and its seed
//! ([`spec::member_seed`]); it writes into its own directory under `--out`,
//! exactly what `flippy run SCRIPT --set … --seed S --out DIR
//! --checkpoint-every N` writes there, plus `member.json` (status) and
//! `log.txt` (its printed lines). Members run on the threads of one process,
//! or are spread over MPI ranks ([`ranks`]: the protocol; `mpi`, feature
//! `mpi`: its transport).

pub mod exchange;
pub mod manifest;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod ranks;
pub mod runner;
pub mod spec;

/// The git commit the binary was built from (`git rev-parse HEAD` at build
/// time), or "unknown".
pub const GIT_COMMIT: &str = env!("FLIPPY_GIT_COMMIT");
