//! One seed, several independent random streams.
//!
//! Each consumer (feature draw, weight init, action noise, minibatch
//! shuffles, the envs) gets its own ChaCha8 stream of the run's seed, so
//! adding draws in one place never shifts the numbers of another.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The consumers of randomness in a run.
#[derive(Clone, Copy, Debug)]
pub enum Stream {
    FrozenFeatures = 1,
    TrainableInit = 2,
    ActionNoise = 3,
    Shuffle = 4,
    Env = 5,
}

pub fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(which as u64);
    rng
}

/// The seed handed to the envs, derived so it differs from the run seed's other uses.
pub fn env_seed(seed: u64) -> u64 {
    use rand::RngCore;
    stream(seed, Stream::Env).next_u64()
}
