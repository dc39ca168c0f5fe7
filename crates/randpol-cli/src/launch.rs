//! How this process takes part in a run: alone, or as one rank of a
//! data-parallel job started by `mpirun` / `srun` (with the `mpi` feature).

use anyhow::Result;
use randpol_core::comm::{Communicator, single_process};
use std::sync::Arc;

/// The communicator of `randpol train`: MPI's world when an MPI launcher
/// started this process, a run of one otherwise (so `randpol train` without
/// `mpirun` is what it always was, whichever way the binary was built).
pub fn communicator() -> Result<Arc<dyn Communicator>> {
    let Some((_, size)) = randpol_mpi::launched_by_mpi() else {
        return Ok(single_process());
    };
    mpi_world(size)
}

#[cfg(feature = "mpi")]
fn mpi_world(_size: usize) -> Result<Arc<dyn Communicator>> {
    let world = randpol_mpi::initialize().map_err(anyhow::Error::msg)?;
    Ok(world)
}

#[cfg(not(feature = "mpi"))]
fn mpi_world(size: usize) -> Result<Arc<dyn Communicator>> {
    if size == 1 {
        return Ok(single_process());
    }
    anyhow::bail!(
        "started by an MPI launcher as one of {size} ranks, but this randpol was built without MPI support; build it with `cargo build --release --features mpi` (needs Debian's libopenmpi-dev and libclang-dev, which `make setup` installs as root)"
    )
}

/// Ends MPI after a normal exit (nothing without the feature).
pub fn finalize() {
    #[cfg(feature = "mpi")]
    randpol_mpi::finalize();
}

/// A warning when the ranks on this machine ask for more worker threads
/// than it has cores. `runner.threads = 0` means every core this rank may
/// run on, which is its share when the launcher binds ranks to cores (Open
/// MPI's default for 2 ranks) and the whole machine when it does not.
pub fn oversubscription_note(threads: usize) -> Option<String> {
    let local: usize = std::env::var("OMPI_COMM_WORLD_LOCAL_SIZE")
        .or_else(|_| std::env::var("MPI_LOCALNRANKS"))
        .or_else(|_| std::env::var("SLURM_NTASKS_PER_NODE"))
        .ok()?
        .parse()
        .ok()?;
    let allowed = std::thread::available_parallelism().map_or(1, |n| n.get());
    let machine = online_cpus().unwrap_or(allowed);
    let per_rank = if threads == 0 { allowed } else { threads };
    let bound = allowed < machine;
    let over = if bound {
        per_rank > allowed
    } else {
        local * per_rank > machine
    };
    over.then(|| {
        let share = (machine / local).max(1);
        format!(
            "{local} ranks on this machine x {per_rank} threads each is more than its {machine} cores; give each rank its share with --set runner.threads={share} (and, for the Go2, --set task.threads={share})"
        )
    })
}

/// The machine's online CPUs (`/sys/devices/system/cpu/online`, e.g. `0-1,4`).
fn online_cpus() -> Option<usize> {
    let text = std::fs::read_to_string("/sys/devices/system/cpu/online").ok()?;
    let mut n = 0;
    for part in text.trim().split(',') {
        n += match part.split_once('-') {
            Some((a, b)) => b.parse::<usize>().ok()? - a.parse::<usize>().ok()? + 1,
            None => {
                part.parse::<usize>().ok()?;
                1
            }
        };
    }
    Some(n)
}
