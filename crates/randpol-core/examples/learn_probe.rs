use randpol_core::bench::bench_learning_phase;
use randpol_core::config::*;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("both".into());
    if which != "randpol" {
        let mut a = AlgorithmConfig::default();
        a.kind = AlgorithmKind::Ppo;
        let mut m = ModelConfig::default();
        m.critic_obs = CriticObs::Policy;
        let r = bench_learning_phase(&a, &m, 4096, 45, 60, 12, 2, 1).unwrap();
        println!("ppo {:?}", r);
    }
    if which != "ppo" {
        let mut a = AlgorithmConfig::default();
        a.kind = AlgorithmKind::Randpol;
        a.num_steps_per_env = 50;
        a.schedule = Schedule::Fixed;
        a.learning_rate = 3e-4;
        a.max_grad_norm = 0.5;
        let mut m = ModelConfig::default();
        m.actor_hidden = vec![500, 400];
        m.critic_hidden = vec![500, 400];
        let r = bench_learning_phase(&a, &m, 4096, 45, 60, 12, 3, 1).unwrap();
        println!("randpol {:?}", r);
    }
}
