//! How long the Go2 survives under Gaussian random actions (the untrained
//! policy's behaviour): `cargo run --release -p randpol-go2 --example random_policy -- 1.0`.
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use randpol_core::env::{EpisodeExtras, VecEnv};
use randpol_go2::{Go2TaskConfig, Go2VecEnv};

fn main() {
    let std: f32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.0);
    let cfg = Go2TaskConfig {
        num_envs: 256,
        ..Default::default()
    };
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(7, false);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let noise = Normal::new(0.0, std).unwrap();
    let mut actions = vec![0.0f32; 256 * 12];
    let mut first_end = vec![0usize; 256];
    for t in 1..=500 {
        for a in actions.iter_mut() {
            *a = noise.sample(&mut rng);
        }
        env.step(&actions);
        let b = env.buffers();
        for (e, end) in first_end.iter_mut().enumerate() {
            if *end == 0 && (b.terminated[e] != 0 || b.truncated[e] != 0) {
                *end = t;
            }
        }
    }
    let mut ex = EpisodeExtras::default();
    env.drain_extras(&mut ex);
    let ended: Vec<usize> = first_end.iter().copied().filter(|&t| t > 0).collect();
    let mean = ended.iter().sum::<usize>() as f64 / ended.len().max(1) as f64;
    println!(
        "action std {std}: {} of 256 envs ended within 500 steps, mean first end at step {mean:.1}",
        ended.len()
    );
    for (k, v) in ex
        .means()
        .filter(|(k, _)| k.starts_with("Episode_Termination"))
    {
        println!("  {k} {v:.3}");
    }
}
