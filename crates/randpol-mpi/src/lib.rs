//! randpol-mpi: data-parallel training across processes and machines.
//!
//! [`MpiCommunicator`] implements randpol-core's
//! [`Communicator`](randpol_core::comm::Communicator) over MPI (the `mpi`
//! crate on the system's library; Debian's Open MPI here), for runs started
//! as `mpirun -np N randpol train ...` (or through a hostfile, or Slurm's
//! `srun`). It is behind the `mpi` feature, so a build without an MPI
//! library still works; [`launched_by_mpi`] needs no library and tells a
//! binary built without the feature that it was started by a launcher.
//!
//! Every sum is a reduction to rank 0 followed by a broadcast of its
//! result, not an all-reduce: MPI lets an all-reduce hand different ranks
//! differently rounded sums, and the ranks' parameters must stay
//! bit-identical.

#[cfg(feature = "mpi")]
mod world;
#[cfg(feature = "mpi")]
pub use world::{MpiCommunicator, finalize, initialize};

/// The launcher's rank and size when this process was started by `mpirun`
/// (Open MPI's variables, MPICH's PMI ones) or by `srun` under PMIx (whose
/// rank comes with Slurm's task count), from the variables they set:
/// `None` for a process started on its own. Slurm's own `SLURM_PROCID`
/// alone does not count: a batch script's plain `randpol train` has it too.
pub fn launched_by_mpi() -> Option<(usize, usize)> {
    let pair = |rank: &str, size: &str| {
        let r = std::env::var(rank).ok()?.parse().ok()?;
        let s = std::env::var(size).ok()?.parse().ok()?;
        Some((r, s))
    };
    pair("OMPI_COMM_WORLD_RANK", "OMPI_COMM_WORLD_SIZE")
        .or_else(|| pair("PMI_RANK", "PMI_SIZE"))
        .or_else(|| pair("PMIX_RANK", "SLURM_NTASKS"))
}
