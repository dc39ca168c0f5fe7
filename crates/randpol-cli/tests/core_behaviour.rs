//! Run-level properties of the learning core on the Pendulum task:
//! frozen features stay frozen, the ridge critic fits better than SGD,
//! runs are deterministic and resume bit-identically, checkpoints refuse
//! files that do not fit.

mod common;

use randpol_core::checkpoint;

#[test]
fn randpol_training_keeps_frozen_layers_bit_identical_and_changes_readouts() {
    let mut r = common::runner("pendulum-randpol", &[]);
    let frozen0 = r.model().frozen().to_vec();
    let params0 = r.model().params().to_vec();
    assert!(!frozen0.is_empty());
    for _ in 0..5 {
        r.run_iteration().unwrap();
    }
    assert!(
        r.model()
            .frozen()
            .iter()
            .zip(&frozen0)
            .all(|(a, b)| a.to_bits() == b.to_bits()),
        "a frozen weight moved"
    );
    let layout = r.model().layout().clone();
    for name in [
        "actor.readout.weight",
        "actor.readout.bias",
        "critic.readout.weight",
        "std",
    ] {
        let rg = layout.get(name).unwrap().range();
        assert!(
            r.model().params()[rg.clone()] != params0[rg],
            "{name} did not train"
        );
    }
}

#[test]
fn same_seed_gives_the_same_run_and_another_seed_does_not() {
    let run = |seed: &str| {
        let mut r = common::runner("pendulum-ppo", &[seed]);
        for _ in 0..3 {
            r.run_iteration().unwrap();
        }
        r.model().params().to_vec()
    };
    let a = run("runner.seed=5");
    let b = run("runner.seed=5");
    let c = run("runner.seed=6");
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(a != c);
}

fn value_mse(r: &mut randpol_core::runner::OnPolicyRunner) -> f64 {
    let n = r.algo.storage.num_samples();
    let idx: Vec<u32> = (0..n as u32).collect();
    let mut v = vec![0.0f32; n];
    r.algo.model.rollout_values(&r.algo.storage, &idx, &mut v);
    v.iter()
        .zip(&r.algo.storage.returns)
        .map(|(a, b)| ((a - b) as f64).powi(2))
        .sum::<f64>()
        / n as f64
}

#[test]
fn ridge_critic_reaches_a_lower_value_loss_than_sgd_on_the_same_batch() {
    let mut sgd = common::runner("pendulum-randpol", &[]);
    let mut ridge = common::runner("pendulum-randpol", &["algorithm.critic_fit=\"ridge\""]);
    // Same seed: both collect the same first rollout and see the same returns.
    sgd.collect().unwrap();
    ridge.collect().unwrap();
    sgd.learn().unwrap();
    ridge.learn().unwrap();
    assert_eq!(sgd.algo.storage.returns, ridge.algo.storage.returns);
    let (e_sgd, e_ridge) = (value_mse(&mut sgd), value_mse(&mut ridge));
    eprintln!("value MSE on the batch: sgd {e_sgd:.4}, ridge {e_ridge:.4}");
    assert!(e_ridge < e_sgd, "ridge {e_ridge} vs sgd {e_sgd}");
}

fn resume_matches(preset: &str, overrides: &[&str]) {
    let n = 3;
    let dir = common::temp_dir(&format!("resume-{preset}-{}", overrides.len()));
    let cfg = common::config(preset, overrides);
    let text = cfg.to_toml();
    let mut straight = common::runner_from(&cfg);
    for _ in 0..2 * n {
        straight.run_iteration().unwrap();
    }
    let mut first = common::runner_from(&cfg);
    for _ in 0..n {
        first.run_iteration().unwrap();
    }
    let path = dir.join("model.safetensors");
    checkpoint::save(&path, &first, &text).unwrap();
    drop(first);
    let mut resumed = common::runner_from(&cfg);
    checkpoint::load(&path, &mut resumed).unwrap();
    assert_eq!(resumed.iteration, n);
    for _ in 0..n {
        resumed.run_iteration().unwrap();
    }
    let bits = |r: &randpol_core::runner::OnPolicyRunner| {
        r.model()
            .params()
            .iter()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        bits(&straight),
        bits(&resumed),
        "{preset}: resumed parameters differ"
    );
    assert_eq!(straight.algo.update.adam, resumed.algo.update.adam);
    assert_eq!(
        straight.algo.update.learning_rate,
        resumed.algo.update.learning_rate
    );
    assert_eq!(
        straight.algo.update.natural_learning_rate,
        resumed.algo.update.natural_learning_rate
    );
    assert_eq!(straight.episodes, resumed.episodes);
    assert_eq!(straight.obs_normalizer, resumed.obs_normalizer);
}

#[test]
fn n_iterations_plus_resume_plus_n_equals_2n_straight() {
    resume_matches("pendulum-ppo", &[]);
    resume_matches("pendulum-randpol", &[]);
    resume_matches("pendulum-randpol", &["algorithm.actor_step=\"natural\""]);
    resume_matches("pendulum-randpol", &["model.randpol_critic=\"mlp\""]);
    resume_matches("pendulum-ppo", &["algorithm.exploration_correlation=0.9"]);
}

#[test]
fn a_checkpoint_of_another_shape_is_refused_naming_the_tensor() {
    let dir = common::temp_dir("shape");
    let cfg = common::config("pendulum-randpol", &[]);
    let r = common::runner_from(&cfg);
    let path = dir.join("model.safetensors");
    checkpoint::save(&path, &r, &cfg.to_toml()).unwrap();
    let mut other = common::runner("pendulum-randpol", &["model.actor_hidden=[300]"]);
    let before = other.model().params().to_vec();
    let e = checkpoint::load(&path, &mut other).unwrap_err().to_string();
    assert!(
        e.contains("actor.readout.weight") && e.contains("[1, 400]") && e.contains("[1, 300]"),
        "{e}"
    );
    assert!(e.contains("model.safetensors"), "{e}");
    assert_eq!(
        other.model().params(),
        &before[..],
        "a refused checkpoint changed the model"
    );
}

#[test]
fn a_truncated_or_corrupt_checkpoint_is_refused_naming_the_file() {
    let dir = common::temp_dir("corrupt");
    let cfg = common::config("pendulum-ppo", &[]);
    let r = common::runner_from(&cfg);
    let path = dir.join("model.safetensors");
    checkpoint::save(&path, &r, &cfg.to_toml()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let mut target = common::runner_from(&cfg);
    let e = checkpoint::load(&cut, &mut target).unwrap_err().to_string();
    assert!(
        e.contains("cut.safetensors") && e.contains("truncated or corrupt"),
        "{e}"
    );
    assert!(checkpoint::verify(&cut).is_err());
    let junk = dir.join("junk.safetensors");
    std::fs::write(&junk, b"not a checkpoint at all").unwrap();
    let e = checkpoint::load(&junk, &mut target)
        .unwrap_err()
        .to_string();
    assert!(e.contains("junk.safetensors"), "{e}");
    checkpoint::verify(&path).unwrap();
}

#[test]
fn inference_policy_reproduces_the_runners_mean_action() {
    for preset in ["pendulum-randpol", "pendulum-ppo"] {
        let cfg = common::config(preset, &[]);
        let mut r = common::runner_from(&cfg);
        for _ in 0..3 {
            r.run_iteration().unwrap();
        }
        let dir = common::temp_dir(&format!("policy-{preset}"));
        let path = dir.join("m.safetensors");
        checkpoint::save(&path, &r, &cfg.to_toml()).unwrap();
        let spec = r.env.spec();
        let n = spec.num_envs;
        let critic_in = r.algo.storage.critic_obs_dim;
        let mut p = checkpoint::load_policy(
            &path,
            &cfg.algorithm,
            &cfg.model,
            spec.obs_dim,
            critic_in,
            spec.action_dim,
            n,
        )
        .unwrap();
        assert_eq!(p.iteration, 3);
        let obs = r.env.buffers().obs.clone();
        let mut got = vec![0.0f32; n * spec.action_dim];
        p.mean_actions(&obs, n, &mut got);
        // The runner's own path: normalize, then the model's mean.
        let mut x = vec![0.0f32; obs.len()];
        r.obs_normalizer.as_mut().unwrap().normalize(&obs, &mut x);
        let mut want = vec![0.0f32; n * spec.action_dim];
        r.algo.model.mean_action(&x, n, &mut want);
        assert!(want.iter().any(|&v| v != 0.0));
        assert_eq!(got, want, "{preset}");
    }
}
