//! Learning-phase timing of one paper-shaped algorithm, for profiling:
//! `cargo run --release -p randpol-core --example learn_probe -- randpol 3`.
use randpol_core::bench::bench_learning_phase;
use randpol_core::config::*;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "randpol".into());
    let iters: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let (algo, model) = if which == "ppo" {
        let model = ModelConfig {
            critic_obs: CriticObs::Policy,
            ..Default::default()
        };
        (AlgorithmConfig::default(), model)
    } else {
        let algo = AlgorithmConfig {
            kind: AlgorithmKind::Randpol,
            num_steps_per_env: 50,
            schedule: Schedule::Fixed,
            learning_rate: 3e-4,
            max_grad_norm: 0.5,
            ..Default::default()
        };
        let model = ModelConfig {
            actor_hidden: vec![500, 400],
            critic_hidden: vec![500, 400],
            ..Default::default()
        };
        (algo, model)
    };
    let r = bench_learning_phase(&algo, &model, 4096, 45, 60, 12, iters, 1).unwrap();
    println!(
        "{which}: {:.3} s/iter, {:.2} us/sample",
        r.seconds_per_iter, r.us_per_sample
    );
}
