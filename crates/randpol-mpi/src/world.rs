//! The MPI world as a [`Collectives`] (randpol-core's `Communicator`).

use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::environment::{Threading, Universe};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use randpol_core::comm::{CommStats, Communicator as Collectives};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// MPI's world communicator. Calls are serialized through a lock: the
/// env's serial pass may run on a pool worker, and MPI is initialized for
/// calls from any one thread at a time (`MPI_THREAD_SERIALIZED`).
pub struct MpiCommunicator {
    inner: Mutex<Inner>,
    rank: usize,
    size: usize,
    version: String,
}

struct Inner {
    world: SimpleCommunicator,
    scratch_f64: Vec<f64>,
    scratch_f32: Vec<f32>,
    stats: CommStats,
}

// SAFETY: the communicator handle is only used under `inner`'s lock, and
// MPI was initialized with (at least) MPI_THREAD_SERIALIZED, which allows
// calls from any thread as long as no two overlap.
unsafe impl Send for Inner {}

/// The universe lives until [`finalize`]: dropping it calls `MPI_Finalize`,
/// which must come after the last collective and before the process exits.
struct HeldUniverse(#[allow(dead_code)] Universe);
// SAFETY: only moved into and out of the static below, never used between.
unsafe impl Send for HeldUniverse {}
static UNIVERSE: Mutex<Option<HeldUniverse>> = Mutex::new(None);

/// Initializes MPI (once per process) and returns the world.
pub fn initialize() -> Result<Arc<MpiCommunicator>, String> {
    let (universe, threading) = mpi::initialize_with_threading(Threading::Serialized)
        .ok_or("MPI was already initialized in this process")?;
    if threading < Threading::Serialized {
        return Err(format!(
            "the MPI library offers thread level {threading:?}; randpol needs MPI_THREAD_SERIALIZED"
        ));
    }
    let world = universe.world();
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    let version = mpi::environment::library_version()
        .map(|v| v.lines().next().unwrap_or("").trim().to_string())
        .unwrap_or_default();
    *UNIVERSE.lock().unwrap() = Some(HeldUniverse(universe));
    Ok(Arc::new(MpiCommunicator {
        inner: Mutex::new(Inner {
            world,
            scratch_f64: Vec::new(),
            scratch_f32: Vec::new(),
            stats: CommStats::default(),
        }),
        rank,
        size,
        version,
    }))
}

/// Calls `MPI_Finalize` (if [`initialize`] ran): the last thing a rank does
/// before it exits normally.
pub fn finalize() {
    drop(UNIVERSE.lock().unwrap().take());
}

impl MpiCommunicator {
    fn with<T>(&self, bytes: usize, f: impl FnOnce(&mut Inner) -> T) -> T {
        let mut inner = self.inner.lock().unwrap();
        let t0 = Instant::now();
        let out = f(&mut inner);
        inner.stats.seconds += t0.elapsed().as_secs_f64();
        inner.stats.bytes += bytes as u64;
        inner.stats.calls += 1;
        out
    }
}

/// A sum over ranks with the same bits on every rank: a reduction into
/// rank 0's `scratch`, then a broadcast of rank 0's result.
fn reduce_and_broadcast<T: Equivalence + Copy + Default>(
    world: &SimpleCommunicator,
    root: bool,
    buf: &mut [T],
    scratch: &mut Vec<T>,
) {
    let root_process = world.process_at_rank(0);
    if root {
        scratch.clear();
        scratch.resize(buf.len(), T::default());
        root_process.reduce_into_root(&buf[..], &mut scratch[..], SystemOperation::sum());
        buf.copy_from_slice(scratch);
    } else {
        root_process.reduce_into(&buf[..], SystemOperation::sum());
    }
    root_process.broadcast_into(buf);
}

impl Collectives for MpiCommunicator {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.size
    }

    fn sum_f64(&self, buf: &mut [f64]) {
        let root = self.rank == 0;
        self.with(buf.len() * 8, |inner| {
            reduce_and_broadcast(&inner.world, root, buf, &mut inner.scratch_f64)
        })
    }

    fn sum_f32(&self, buf: &mut [f32]) {
        let root = self.rank == 0;
        self.with(buf.len() * 4, |inner| {
            reduce_and_broadcast(&inner.world, root, buf, &mut inner.scratch_f32)
        })
    }

    fn broadcast_bytes(&self, buf: &mut Vec<u8>) {
        self.with(buf.len(), |inner| {
            let root_process = inner.world.process_at_rank(0);
            let mut len = buf.len() as u64;
            root_process.broadcast_into(&mut len);
            buf.resize(len as usize, 0);
            root_process.broadcast_into(&mut buf[..]);
        })
    }

    fn all_gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let size = self.size;
        self.with(mine.len(), |inner| {
            let mut counts = vec![0i32; size];
            inner
                .world
                .all_gather_into(&(mine.len() as i32), &mut counts[..]);
            let displs: Vec<i32> = counts
                .iter()
                .scan(0i32, |at, &c| {
                    let d = *at;
                    *at += c;
                    Some(d)
                })
                .collect();
            let total: i32 = counts.iter().sum();
            let mut all = vec![0u8; total as usize];
            {
                let mut part = PartitionMut::new(&mut all[..], &counts[..], &displs[..]);
                inner.world.all_gather_varcount_into(mine, &mut part);
            }
            (0..size)
                .map(|r| {
                    let d = displs[r] as usize;
                    all[d..d + counts[r] as usize].to_vec()
                })
                .collect()
        })
    }

    fn gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        let (rank, size) = (self.rank, self.size);
        self.with(mine.len(), |inner| {
            if rank == 0 {
                let mut all = vec![mine.to_vec()];
                for r in 1..size {
                    all.push(inner.world.process_at_rank(r as i32).receive_vec::<u8>().0);
                }
                all
            } else {
                inner.world.process_at_rank(0).send(mine);
                Vec::new()
            }
        })
    }

    fn scatter_bytes(&self, parts: &[Vec<u8>]) -> Vec<u8> {
        let (rank, size) = (self.rank, self.size);
        let bytes = parts.iter().map(Vec::len).sum();
        self.with(bytes, |inner| {
            if rank == 0 {
                assert_eq!(parts.len(), size, "scatter_bytes: one part per rank");
                for (r, p) in parts.iter().enumerate().skip(1) {
                    inner.world.process_at_rank(r as i32).send(&p[..]);
                }
                parts[0].clone()
            } else {
                inner.world.process_at_rank(0).receive_vec::<u8>().0
            }
        })
    }

    fn abort(&self, code: i32) -> ! {
        // Not through the lock: another thread may hold it, waiting in a
        // collective that this abort is meant to end.
        let world = SimpleCommunicator::world();
        world.abort(code)
    }

    fn stats(&self) -> CommStats {
        self.inner.lock().unwrap().stats
    }

    fn describe(&self) -> String {
        format!("MPI, {} ranks ({})", self.size, self.version)
    }
}
