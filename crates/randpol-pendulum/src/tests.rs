use super::*;

fn env_with(num_envs: usize, action_scale: f32) -> PendulumVecEnv {
    PendulumVecEnv::new(&PendulumConfig {
        num_envs,
        action_scale,
    })
}

fn assert_close(got: f32, want: f64, what: &str) {
    assert!(
        (f64::from(got) - want).abs() < 1e-6,
        "{what}: got {got}, want {want}"
    );
}

fn assert_obs(env: &PendulumVecEnv, i: usize, cos: f64, sin: f64, thdot: f64) {
    let b = env.buffers();
    for (buf, name) in [(&b.obs, "obs"), (&b.critic_obs, "critic_obs")] {
        assert_close(buf[i * 3], cos, &format!("{name} cos"));
        assert_close(buf[i * 3 + 1], sin, &format!("{name} sin"));
        assert_close(buf[i * 3 + 2], thdot, &format!("{name} thdot"));
    }
}

#[test]
fn spec_and_config() {
    let env = PendulumVecEnv::new(&PendulumConfig::default());
    assert_eq!(
        env.spec(),
        EnvSpec {
            num_envs: 64,
            obs_dim: 3,
            critic_obs_dim: 3,
            action_dim: 1,
            max_episode_steps: 200,
        }
    );
    let c: PendulumConfig = serde_json::from_str(r#"{"num_envs": 8}"#).unwrap();
    assert_eq!(
        c,
        PendulumConfig {
            num_envs: 8,
            action_scale: 1.0
        }
    );
    assert!(serde_json::from_str::<PendulumConfig>(r#"{"num_env": 8}"#).is_err());
    assert!(
        PendulumConfig {
            num_envs: 0,
            action_scale: 1.0
        }
        .validate()
        .is_err()
    );
}

#[test]
fn angle_normalize_wraps_to_half_open_interval() {
    assert_eq!(angle_normalize(0.0), 0.0);
    assert!((angle_normalize(4.0) - (4.0 - 2.0 * PI)).abs() < 1e-12);
    assert!((angle_normalize(-4.0) - (-4.0 + 2.0 * PI)).abs() < 1e-12);
    assert!((angle_normalize(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    // pi itself maps to -pi: the interval is [-pi, pi).
    assert!((angle_normalize(PI) + PI).abs() < 1e-12);
}

#[test]
fn pinned_step_against_hand_computation() {
    let mut env = env_with(2, 1.0);
    env.set_state(0, 1.0, 0.5);
    env.set_state(1, 1.0, 0.5);
    // set_state rewrites the observation: (cos 1, sin 1, 0.5).
    assert_obs(&env, 0, 0.5403023058681398, 0.8414709848078965, 0.5);

    // Env 0: action 1.5 -> u = 1.5.
    //   cost = 1^2 + 0.1*0.5^2 + 0.001*1.5^2 = 1 + 0.025 + 0.00225 = 1.02725
    //   newthdot = 0.5 + (15*sin 1 + 3*1.5)*0.05
    //            = 0.5 + (12.622064772118448 + 4.5)*0.05 = 1.3561032386059226
    //   newth = 1 + 1.3561032386059226*0.05 = 1.0678051619302962
    //   cos(newth) = 0.48204838409011624, sin(newth) = 0.8761445973103457
    // Env 1: action 5 -> clipped to u = 2.
    //   cost = 1 + 0.025 + 0.001*4 = 1.029
    //   newthdot = 0.5 + (12.622064772118448 + 6)*0.05 = 1.4311032386059224
    //   newth = 1 + 1.4311032386059224*0.05 = 1.071555161930296
    //   cos(newth) = 0.478759460151958, sin(newth) = 0.8779461141294526
    env.step(&[1.5, 5.0]);
    let b = env.buffers();
    assert_close(b.rewards[0], -(1.0 + 0.25 * 0.1 + 0.001 * 2.25), "reward 0");
    assert_close(b.rewards[0], -1.02725, "reward 0 literal");
    assert_close(b.rewards[1], -1.029, "reward 1 (clipped torque)");
    assert_obs(
        &env,
        0,
        0.48204838409011624,
        0.8761445973103457,
        1.3561032386059226,
    );
    assert_obs(
        &env,
        1,
        0.478759460151958,
        0.8779461141294526,
        1.4311032386059224,
    );
    assert!((env.state(0).0 - 1.0678051619302962).abs() < 1e-12);
    assert!((env.state(1).0 - 1.071555161930296).abs() < 1e-12);
    assert_eq!(b.terminated, vec![0, 0]);
    assert_eq!(b.truncated, vec![0, 0]);
}

#[test]
fn action_scale_multiplies_before_clipping() {
    // 0.75 * 2 = 1.5: the same step as the pinned env 0 above.
    let mut env = env_with(2, 2.0);
    env.set_state(0, 1.0, 0.5);
    env.set_state(1, 1.0, 0.5);
    env.step(&[0.75, 1.5]); // env 1: 1.5 * 2 = 3 -> clipped to 2
    assert_close(env.buffers().rewards[0], -1.02725, "scaled reward");
    assert_close(env.buffers().rewards[1], -1.029, "scaled clipped reward");
    assert_obs(
        &env,
        0,
        0.48204838409011624,
        0.8761445973103457,
        1.3561032386059226,
    );
}

#[test]
fn speed_is_clipped() {
    let mut env = env_with(2, 1.0);
    // Env 0: th = pi/2 (sin = 1), thdot = 7.9, u = 2:
    //   newthdot = 7.9 + (15 + 6)*0.05 = 8.95 -> clipped to 8
    //   newth = pi/2 + 8*0.05 = 1.9707963267948965
    //   cos = -0.38941834230865036, sin = 0.9210609940028851
    //   reward = -((pi/2)^2 + 0.1*7.9^2 + 0.001*4) = -8.71240110027234
    // Env 1: the mirror image, clipped to -8.
    env.set_state(0, PI / 2.0, 7.9);
    env.set_state(1, -PI / 2.0, -7.9);
    env.step(&[2.0, -2.0]);
    assert_obs(&env, 0, -0.38941834230865036, 0.9210609940028851, 8.0);
    assert_obs(&env, 1, -0.38941834230865036, -0.9210609940028851, -8.0);
    assert_close(env.buffers().rewards[0], -8.71240110027234, "reward 0");
    assert_close(env.buffers().rewards[1], -8.71240110027234, "reward 1");
    assert_eq!(env.state(0).1, 8.0);
    assert_eq!(env.state(1).1, -8.0);
}

#[test]
fn cost_wraps_the_angle() {
    let mut env = env_with(3, 1.0);
    // th = 4 is normalized to 4 - 2pi = -2.2831853071795862 in the cost:
    //   cost = 2.2831853071795862^2 = 5.212935146920741 (not 16)
    //   newthdot = 15*sin(4)*0.05 = -0.5676018714809462
    //   newth = 4 - 0.5676018714809462*0.05 = 3.9716199064259525 (unwrapped)
    //   cos = -0.6748556490978951, sin = -0.7379497631144404
    env.set_state(0, 4.0, 0.0);
    // -4 and 4 + 2pi are the same physical angles as -(4) and 4.
    env.set_state(1, -4.0, 0.0);
    env.set_state(2, 4.0 + 2.0 * PI, 0.0);
    env.step(&[0.0, 0.0, 0.0]);
    let b = env.buffers();
    assert_close(b.rewards[0], -5.212935146920741, "wrapped cost");
    assert_close(b.rewards[1], -5.212935146920741, "wrapped cost, negative");
    assert_close(b.rewards[2], -5.212935146920741, "wrapped cost, extra turn");
    assert_obs(
        &env,
        0,
        -0.6748556490978951,
        -0.7379497631144404,
        -0.5676018714809462,
    );
    assert_obs(
        &env,
        1,
        -0.6748556490978951,
        0.7379497631144404,
        0.5676018714809462,
    );
    // The state keeps the unwrapped angle, as Gymnasium does.
    assert!((env.state(0).0 - 3.9716199064259525).abs() < 1e-12);
}

#[test]
fn truncates_after_exactly_200_steps_with_auto_reset() {
    let n = 8;
    let mut env = env_with(n, 1.0);
    env.reset(7, false);
    let zeros = vec![0.0f32; n];
    let mut sums = vec![0.0f64; n];
    for _ in 0..199 {
        env.step(&zeros);
        let b = env.buffers();
        assert!(b.truncated.iter().all(|&t| t == 0));
        assert!(b.terminated.iter().all(|&t| t == 0));
        for (s, r) in sums.iter_mut().zip(&b.rewards) {
            *s += f64::from(*r);
        }
    }
    let mut extras = EpisodeExtras::default();
    env.drain_extras(&mut extras);
    assert!(extras.is_empty(), "no episode has ended yet");

    // What the 200th step would produce without a reset.
    let before: Vec<(f64, f64)> = (0..n).map(|i| env.state(i)).collect();
    env.step(&zeros);
    let b = env.buffers().clone();
    assert!(b.truncated.iter().all(|&t| t == 1));
    assert!(b.terminated.iter().all(|&t| t == 0));
    for (i, &(th, thdot)) in before.iter().enumerate() {
        // The reward describes the step that ended ...
        let wrapped = angle_normalize(th);
        let cost = wrapped * wrapped + 0.1 * thdot * thdot;
        assert_close(b.rewards[i], -cost, "last reward");
        sums[i] += f64::from(b.rewards[i]);
        // ... while the observation is the new episode's first one.
        let new_thdot = (thdot + 15.0 * th.sin() * DT).clamp(-8.0, 8.0);
        let new_th = th + new_thdot * DT;
        let no_reset = [new_th.cos() as f32, new_th.sin() as f32, new_thdot as f32];
        assert_ne!(
            &b.obs[i * 3..i * 3 + 3],
            &no_reset[..],
            "env {i} was not reset"
        );
        let (rth, rthdot) = env.state(i);
        assert!((-PI..PI).contains(&rth));
        assert!((-1.0..1.0).contains(&rthdot));
        assert_eq!(
            &b.obs[i * 3..i * 3 + 3],
            &[rth.cos() as f32, rth.sin() as f32, rthdot as f32][..]
        );
        assert_eq!(b.obs[i * 3..i * 3 + 3], b.critic_obs[i * 3..i * 3 + 3]);
        assert_eq!(env.episode_step(i), 0);
    }

    // One extras event per env, each the episode's reward per second.
    env.drain_extras(&mut extras);
    let want = sums.iter().sum::<f64>() / n as f64 / (200.0 * DT);
    let got = extras.mean(EXTRAS_KEY).unwrap();
    assert!((got - want).abs() < 1e-3 * want.abs(), "{got} vs {want}");
    let mut again = EpisodeExtras::default();
    env.drain_extras(&mut again);
    assert!(again.is_empty(), "drain clears the pending extras");

    // The next episode again lasts exactly 200 steps.
    for k in 1..=200 {
        env.step(&zeros);
        let t = env.buffers().truncated[0];
        assert_eq!(t, u8::from(k == 200), "step {k} of the second episode");
        assert!(env.buffers().terminated.iter().all(|&t| t == 0));
    }
}

#[test]
fn random_episode_length_spreads_counters() {
    let n = 64;
    let mut env = env_with(n, 1.0);
    env.reset(3, true);
    let counters: Vec<usize> = (0..n).map(|i| env.episode_step(i)).collect();
    assert!(counters.iter().all(|&c| c < 200));
    let distinct: std::collections::BTreeSet<_> = counters.iter().collect();
    assert!(distinct.len() > 20, "counters barely spread: {counters:?}");

    // Each env truncates after exactly 200 - counter steps.
    let zeros = vec![0.0f32; n];
    let mut first_end = vec![None; n];
    for k in 1..=200 {
        env.step(&zeros);
        for (i, &t) in env.buffers().truncated.iter().enumerate() {
            if t == 1 && first_end[i].is_none() {
                first_end[i] = Some(k);
            }
        }
    }
    for i in 0..n {
        assert_eq!(first_end[i], Some(200 - counters[i]), "env {i}");
    }

    // Without the flag every counter starts at 0.
    env.reset(3, false);
    assert!((0..n).all(|i| env.episode_step(i) == 0));
}

/// Deterministic pseudo-random actions in [-2, 2], independent of the env.
fn actions_for(step: usize, n: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + step as u64);
    (0..n).map(|_| rng.random_range(-2.0f32..=2.0)).collect()
}

/// The step buffers as bit patterns, so that equality is bit-exact.
#[derive(Debug, PartialEq)]
struct Snapshot {
    obs: Vec<u32>,
    critic_obs: Vec<u32>,
    rewards: Vec<u32>,
    terminated: Vec<u8>,
    truncated: Vec<u8>,
}

fn snapshot(env: &PendulumVecEnv) -> Snapshot {
    let b = env.buffers();
    Snapshot {
        obs: b.obs.iter().map(|x| x.to_bits()).collect(),
        critic_obs: b.critic_obs.iter().map(|x| x.to_bits()).collect(),
        rewards: b.rewards.iter().map(|x| x.to_bits()).collect(),
        terminated: b.terminated.clone(),
        truncated: b.truncated.clone(),
    }
}

#[test]
fn same_seed_same_trajectory() {
    let n = 16;
    let mut a = env_with(n, 1.0);
    let mut b = env_with(n, 1.0);
    let mut c = env_with(n, 1.0);
    a.reset(42, true);
    b.reset(42, true);
    c.reset(43, true);
    assert_ne!(snapshot(&a).obs, snapshot(&c).obs, "different seeds differ");
    for k in 0..300 {
        let act = actions_for(k, n);
        a.step(&act);
        b.step(&act);
        assert_eq!(snapshot(&a), snapshot(&b), "step {k}");
    }
    let (mut ea, mut eb) = (EpisodeExtras::default(), EpisodeExtras::default());
    a.drain_extras(&mut ea);
    b.drain_extras(&mut eb);
    assert_eq!(ea, eb);
    assert!(!ea.is_empty());
}

#[test]
fn save_and_load_resume_bit_identically() {
    let n = 16;
    let mut orig = env_with(n, 1.0);
    orig.reset(5, true);
    for k in 0..100 {
        orig.step(&actions_for(k, n));
    }
    // Through text, as a checkpoint on disk would be.
    let text = serde_json::to_string(&orig.save_state()).unwrap();
    let state: serde_json::Value = serde_json::from_str(&text).unwrap();

    let mut resumed = env_with(n, 1.0);
    resumed.reset(999, false);
    resumed.load_state(&state).unwrap();
    assert_eq!(snapshot(&orig), snapshot(&resumed));
    for k in 100..200 {
        let act = actions_for(k, n);
        orig.step(&act);
        resumed.step(&act);
        assert_eq!(snapshot(&orig), snapshot(&resumed), "step {k}");
        for i in 0..n {
            assert_eq!(orig.state(i).0.to_bits(), resumed.state(i).0.to_bits());
            assert_eq!(orig.state(i).1.to_bits(), resumed.state(i).1.to_bits());
            assert_eq!(orig.episode_step(i), resumed.episode_step(i));
        }
    }
    // Pending extras (from before and after the save) match too.
    let (mut eo, mut er) = (EpisodeExtras::default(), EpisodeExtras::default());
    orig.drain_extras(&mut eo);
    resumed.drain_extras(&mut er);
    assert_eq!(eo, er);
    assert!(!eo.is_empty());
    // And a reset draws the same new states.
    assert_eq!(orig.save_state(), resumed.save_state());
}

#[test]
fn load_state_rejects_bad_input() {
    let mut env = env_with(4, 1.0);
    env.reset(1, false);
    let good = env.save_state();
    let before = env.save_state();

    let mut other = env_with(5, 1.0);
    let err = other.load_state(&good).unwrap_err();
    assert!(err.contains("num_envs"), "{err}");

    let err = env
        .load_state(&serde_json::json!({"hello": 1}))
        .unwrap_err();
    assert!(err.contains("malformed"), "{err}");
    let err = env.load_state(&serde_json::json!(3)).unwrap_err();
    assert!(err.contains("malformed"), "{err}");

    let mut short = good.clone();
    short["th_bits"].as_array_mut().unwrap().pop();
    let err = env.load_state(&short).unwrap_err();
    assert!(err.contains("th_bits"), "{err}");

    let mut bad_counter = good.clone();
    bad_counter["elapsed"][0] = serde_json::json!(200);
    let err = env.load_state(&bad_counter).unwrap_err();
    assert!(err.contains("step counter"), "{err}");

    let mut bad_format = good.clone();
    bad_format["format"] = serde_json::json!("something-else");
    let err = env.load_state(&bad_format).unwrap_err();
    assert!(err.contains("format"), "{err}");

    // Rejected states leave the env untouched.
    assert_eq!(env.save_state(), before);
    env.load_state(&good).unwrap();
}

/// Mean undiscounted return of a fixed policy over 5 full episodes of 64 envs.
fn mean_return(seed: u64, uniform_actions: bool) -> f64 {
    let n = 64;
    let mut env = env_with(n, 1.0);
    env.reset(seed, false);
    let mut rng = ChaCha8Rng::seed_from_u64(seed + 1);
    let mut act = vec![0.0f32; n];
    let mut extras = EpisodeExtras::default();
    for _ in 0..5 * 200 {
        if uniform_actions {
            act.iter_mut()
                .for_each(|a| *a = rng.random_range(-2.0f32..=2.0));
        }
        env.step(&act);
    }
    env.drain_extras(&mut extras);
    // The extras hold reward per second; an episode lasts 10 s.
    extras.mean(EXTRAS_KEY).unwrap() * (200.0 * DT)
}

#[test]
fn random_policy_return_matches_gymnasium_scale() {
    let zero = mean_return(11, false);
    let uniform = mean_return(12, true);
    eprintln!("mean return: zero action {zero:.1}, uniform action {uniform:.1}");
    // Gymnasium's random baseline is about -1200; measured here: zero
    // action -1246, uniform action -1240 (320 episodes each, standard error
    // about 20), so this band is wide but still catches a wrong cost scale.
    for r in [zero, uniform] {
        assert!((-1450.0..-1050.0).contains(&r), "mean return {r}");
    }
}
