//! Collective communication between the processes of a data-parallel run.
//!
//! A run of `N` ranks is `N` copies of the same training, each simulating
//! its own envs; they stay one run by combining, at the few places where a
//! statistic or a gradient covers "the batch", their parts of that batch:
//! the minibatch gradients and losses, the advantage moments, the ridge fit's
//! normal equations, the observation and reward normalizers' batch moments,
//! the episode statistics the logs and the curricula read. Every reduction
//! hands each rank the same bits, so the ranks' parameters never drift apart.
//!
//! The core knows no transport: [`SingleProcess`] (the default, a run of one)
//! makes every collective the identity, and `randpol-mpi` implements
//! [`Communicator`] over MPI. Call sites are collective: every rank must
//! make the same calls in the same order with buffers of the same length,
//! which holds as long as every decision that leads to a call is taken from
//! already-combined numbers.

use std::sync::Arc;

/// Counters of what a communicator moved, summed since it was built.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CommStats {
    /// Wall-clock spent inside collectives (waiting for slower ranks included).
    pub seconds: f64,
    /// Payload bytes this rank contributed to collectives.
    pub bytes: u64,
    /// Collective calls.
    pub calls: u64,
}

impl CommStats {
    /// `self - earlier`, for the part of one iteration.
    pub fn since(&self, earlier: &CommStats) -> CommStats {
        CommStats {
            seconds: self.seconds - earlier.seconds,
            bytes: self.bytes - earlier.bytes,
            calls: self.calls - earlier.calls,
        }
    }
}

/// The collectives a data-parallel run needs. Rank 0 is the root of the
/// rooted ones.
pub trait Communicator: Send + Sync {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;

    /// Element-wise sum over ranks, in place; every rank receives the same bits.
    fn sum_f64(&self, buf: &mut [f64]);
    /// Element-wise sum over ranks, in place; every rank receives the same bits.
    fn sum_f32(&self, buf: &mut [f32]);
    /// Replaces `buf` on every rank by rank 0's (lengths may differ).
    fn broadcast_bytes(&self, buf: &mut Vec<u8>);
    /// Every rank's `mine`, in rank order, on every rank.
    fn all_gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>>;
    /// Every rank's `mine`, in rank order, on rank 0 (other ranks get an
    /// empty list).
    fn gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>>;
    /// Rank 0 passes one part per rank; each rank gets its own part back
    /// (rank 0 its `parts[0]`). Other ranks pass an empty slice.
    fn scatter_bytes(&self, parts: &[Vec<u8>]) -> Vec<u8>;
    /// Ends every rank of the job (after a rank-local error that the
    /// others, waiting in a collective, could never learn of).
    fn abort(&self, code: i32) -> !;
    /// What this communicator has moved so far.
    fn stats(&self) -> CommStats {
        CommStats::default()
    }
    /// The transport, for logs: "single process", "MPI (Open MPI 4.1.4)", ...
    fn describe(&self) -> String;
}

/// A run of one process: every collective is the identity.
#[derive(Debug, Clone, Copy, Default)]
pub struct SingleProcess;

impl Communicator for SingleProcess {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f64(&self, _buf: &mut [f64]) {}
    fn sum_f32(&self, _buf: &mut [f32]) {}
    fn broadcast_bytes(&self, _buf: &mut Vec<u8>) {}
    fn all_gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }
    fn gather_bytes(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }
    fn scatter_bytes(&self, parts: &[Vec<u8>]) -> Vec<u8> {
        parts.first().cloned().unwrap_or_default()
    }
    fn abort(&self, code: i32) -> ! {
        std::process::exit(code)
    }
    fn describe(&self) -> String {
        "single process".into()
    }
}

/// The communicator of a run that was given none.
pub fn single_process() -> Arc<dyn Communicator> {
    Arc::new(SingleProcess)
}

/// The seed of rank `rank`'s own randomness (its envs, its action noise,
/// its minibatch shuffles) in a run seeded `seed`. Rank 0 keeps the run
/// seed, so a run of one is the run it always was.
pub fn rank_seed(seed: u64, rank: usize) -> u64 {
    if rank == 0 {
        return seed;
    }
    // SplitMix64's finalizer on (seed, rank): distinct ranks land far apart.
    let mut z = seed ^ (rank as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An order-sensitive 64-bit fingerprint (FNV-1a over the IEEE bits) of
/// state that every rank must hold identically, to compare across ranks
/// without sending the state itself.
#[derive(Debug, Clone, Copy)]
pub struct Fingerprint(u64);

impl Default for Fingerprint {
    fn default() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
}

impl Fingerprint {
    fn byte_chunk(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    pub fn f32s(&mut self, v: &[f32]) -> &mut Self {
        for x in v {
            self.byte_chunk(&x.to_bits().to_le_bytes());
        }
        self
    }
    pub fn f64s(&mut self, v: &[f64]) -> &mut Self {
        for x in v {
            self.byte_chunk(&x.to_bits().to_le_bytes());
        }
        self
    }
    pub fn u64(&mut self, x: u64) -> &mut Self {
        self.byte_chunk(&x.to_le_bytes());
        self
    }
    pub fn value(&self) -> u64 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_zero_keeps_the_run_seed_and_other_ranks_differ() {
        assert_eq!(rank_seed(7, 0), 7);
        let s: Vec<u64> = (0..64).map(|r| rank_seed(7, r)).collect();
        let mut sorted = s.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 64);
        assert_ne!(rank_seed(7, 1), rank_seed(8, 1));
    }

    #[test]
    fn the_fingerprint_sees_one_flipped_bit_and_the_order() {
        let a = [1.0f32, 2.0, 3.0];
        let mut b = a;
        b[1] = f32::from_bits(b[1].to_bits() ^ 1);
        let fp = |v: &[f32]| Fingerprint::default().f32s(v).value();
        assert_ne!(fp(&a), fp(&b));
        assert_ne!(fp(&a), fp(&[2.0, 1.0, 3.0]));
        assert_eq!(fp(&a), fp(&[1.0, 2.0, 3.0]));
    }

    #[test]
    fn a_single_process_is_the_identity() {
        let c = SingleProcess;
        let mut v = [1.5f64, -2.0];
        c.sum_f64(&mut v);
        assert_eq!(v, [1.5, -2.0]);
        assert_eq!(c.all_gather_bytes(b"ab"), vec![b"ab".to_vec()]);
        assert_eq!(c.scatter_bytes(&[b"x".to_vec()]), b"x".to_vec());
    }
}
