//! MPI transport for ensembles (feature `mpi`): the [`Peers`] of a process
//! started by an MPI launcher (`mpirun -np N flippy ensemble …`, `srun
//! --mpi=pmix …`), over rsmpi and the system's MPI library.
//!
//! Notes are JSON on one tag of `MPI_COMM_WORLD`, point to point, so their
//! order between two ranks is MPI's non-overtaking order. Only the thread that
//! runs `flippy ensemble` calls MPI (members run on other threads and never
//! do), hence `MPI_THREAD_FUNNELED`.

use super::ranks::{Note, Peers};
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::Threading;

/// The one tag of ensemble notes.
const TAG: i32 = 0x666c;

/// Environment variables an MPI launcher sets in each process it starts
/// (Open MPI's mpirun, PMIx as Slurm's `srun --mpi=pmix` and Open MPI use,
/// and PMI-1/2 as MPICH's hydra and `srun --mpi=pmi2` use).
const LAUNCHER_VARS: [&str; 4] = ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"];

/// A rank of `MPI_COMM_WORLD`.
pub struct MpiPeers {
    // Dropped last: finalizes MPI.
    world: SimpleCommunicator,
    node_ranks: usize,
    _universe: mpi::environment::Universe,
}

impl MpiPeers {
    /// Initialise MPI if this process was started by an MPI launcher;
    /// `None` for a plain `flippy ensemble` (a thread run), so that a build
    /// with the feature behaves as one without it unless launched by MPI.
    pub fn launched() -> Option<MpiPeers> {
        if !LAUNCHER_VARS.iter().any(|v| std::env::var_os(v).is_some()) {
            return None;
        }
        let (universe, _) = mpi::initialize_with_threading(Threading::Funneled)?;
        let world = universe.world();
        // The ranks sharing this node's memory share its cores.
        let node_ranks = world.split_shared(world.rank()).size().max(1) as usize;
        Some(MpiPeers {
            world,
            node_ranks,
            _universe: universe,
        })
    }
}

impl Peers for MpiPeers {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn send(&mut self, to: usize, note: &Note) {
        let bytes = serde_json::to_vec(note).expect("an ensemble note encodes as JSON");
        self.world
            .process_at_rank(to as i32)
            .send_with_tag(&bytes[..], TAG);
    }

    fn poll(&mut self) -> Option<(usize, Note)> {
        let probed = self
            .world
            .any_process()
            .immediate_matched_probe_with_tag(TAG)?;
        let (bytes, status) = probed.matched_receive_vec::<u8>();
        let from = status.source_rank() as usize;
        let note = serde_json::from_slice(&bytes).unwrap_or_else(|e| {
            panic!("a note from rank {from} is not one of this flippy build's ({e}): are all ranks running the same binary?")
        });
        Some((from, note))
    }

    /// The cores this process may use, shared among the ranks on its node
    /// (a launcher that binds each rank to one core gives 1).
    fn default_workers(&self) -> usize {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        (cores / self.node_ranks).max(1)
    }
}
