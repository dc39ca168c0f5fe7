//! Times one policy step under tract, as the runtime makes it (one
//! observation in, 12 actions out), on the calling thread:
//! `cargo run --release -p randpol-deploy --example policy_speed -- EXPORT_DIR [STEPS]`
//! (pin it to one core with `taskset -c 1`).

use randpol_deploy::{OnnxPolicy, Policy};
use randpol_go2_sdk::DeployConfig;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let dir =
        std::path::PathBuf::from(args.next().expect("usage: policy_speed EXPORT_DIR [STEPS]"));
    let steps: usize = args.next().map_or(5000, |s| s.parse().expect("STEPS"));
    let deploy = DeployConfig::load(dir.join("deploy.toml")).unwrap_or_else(|e| panic!("{e}"));
    let mut policy = OnnxPolicy::load(dir.join("policy.onnx"), deploy.observation.dim)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut obs = vec![0.0f32; deploy.observation.dim];
    let mut action = [0.0f32; 12];
    let mut times = Vec::with_capacity(steps);
    for i in 0..steps + 100 {
        let n = obs.len();
        obs[i % n] = (i % 7) as f32 * 0.1;
        let t = Instant::now();
        policy.act(&obs, &mut action).unwrap();
        if i >= 100 {
            times.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    times.sort_by(f64::total_cmp);
    let q = |p: f64| times[((p * times.len() as f64) as usize).min(times.len() - 1)];
    println!(
        "policy step (tract): p50 {:.1} us, p99 {:.1} us, max {:.1} us over {steps} steps ({:.3})",
        q(0.5),
        q(0.99),
        times[times.len() - 1],
        action[0]
    );
}
