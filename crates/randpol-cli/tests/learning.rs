//! Learning tests: both algorithms (and RANDPOL with its natural actor step, a trained critic or the authors' recipe) must lift the mean Pendulum return from
//! the random policy's (about -1200) above -400 within 1M env steps, for
//! each of three fixed seeds.

mod common;

const BUDGET: u64 = 1_000_000;
const TARGET: f64 = -400.0;

/// Trains until the mean of the last 100 full-length episodes beats the
/// target; returns (steps used, mean return then, first mean seen).
fn steps_to_target(preset: &str, extra: &[&str], seed: u64) -> (u64, f64, f64) {
    let seed_set = format!("runner.seed={seed}");
    let mut overrides = vec![seed_set.as_str(), "runner.max_iterations=1000"];
    overrides.extend(extra);
    let mut r = common::runner(preset, &overrides);
    let mut first = None;
    while r.total_steps < BUDGET {
        let log = r.run_iteration().unwrap();
        // Episodes cut short by the random initial lengths score better than
        // full ones; only judge once the window holds full episodes.
        let full = log.mean_episode_length.is_some_and(|l| l >= 199.99);
        if let (true, Some(m)) = (full, log.mean_reward) {
            first.get_or_insert(m);
            if m > TARGET {
                return (r.total_steps, m, first.unwrap());
            }
        }
    }
    (
        r.total_steps,
        r.episodes.mean_return().unwrap_or(f64::NEG_INFINITY),
        first.unwrap_or(f64::NAN),
    )
}

fn check(preset: &str, extra: &[&str]) {
    for seed in [1, 2, 3] {
        let (steps, reached, first) = steps_to_target(preset, extra, seed);
        eprintln!(
            "{preset} seed {seed}: first full-window mean {first:.1}, reached {reached:.1} after {steps} steps"
        );
        assert!(
            reached > TARGET && steps <= BUDGET,
            "{preset} seed {seed}: mean return {reached:.1} after {steps} env steps (target > {TARGET})"
        );
    }
}

#[test]
fn ppo_learns_pendulum_for_three_seeds() {
    check("pendulum-ppo", &[]);
}

#[test]
fn randpol_learns_pendulum_for_three_seeds() {
    check("pendulum-randpol", &[]);
}

#[test]
fn randpol_with_the_natural_actor_step_learns_pendulum_for_three_seeds() {
    check("pendulum-randpol", &["algorithm.actor_step=\"natural\""]);
}

#[test]
fn randpol_under_a_trained_mlp_critic_learns_pendulum_for_three_seeds() {
    check(
        "pendulum-randpol",
        &[
            "model.randpol_critic=\"mlp\"",
            "model.critic_hidden=[64,64]",
        ],
    );
}

/// The RANDPOL authors' choices (docs/reference-recipe.md) on the
/// pendulum's own scale: a closed-form critic readout with EMA, a linear
/// last feature layer on sqrt(3)-scaled units, zero biases and readouts, a
/// clamped log-std, the capped KL learning rate with early stop, and their
/// normalizers.
#[test]
fn randpol_with_the_authors_recipe_learns_pendulum_for_three_seeds() {
    check(
        "pendulum-randpol",
        &[
            "model.actor_hidden=[400,400]",
            "model.critic_hidden=[400,400]",
            "model.feature_output_activation=false",
            "model.feature_init_scale=1.7320508075688772",
            "model.feature_bias_init=\"zero\"",
            "model.readout_init=\"zero\"",
            "model.std_parametrization=\"log\"",
            "algorithm.critic_fit=\"ridge\"",
            "algorithm.ridge_lambda=1e-2",
            "algorithm.ridge_scale=\"absolute\"",
            "algorithm.ridge_standardize_returns=true",
            "algorithm.critic_ema=0.25",
            "algorithm.schedule=\"kl_capped\"",
            "algorithm.kl_early_stop=true",
            "algorithm.kl_estimator=\"sample\"",
            "algorithm.shuffle=\"every_epoch\"",
            "algorithm.obs_normalizer=\"running_mean_std\"",
            "algorithm.obs_norm_clip=10.0",
            "algorithm.reward_norm_reset_on_done=true",
            "algorithm.reward_norm_clip=10.0",
        ],
    );
}
