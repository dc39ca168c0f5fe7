//! The runner / algorithm seam on a toy env: PPO behind the runner resumes
//! bit-identically and writes format 1's run-state keys in their order; a
//! second algorithm drives the same runner and checkpoints its own state;
//! a checkpoint of the other algorithm is refused with nothing changed.

use randpol_core::algo::model::ModelShape;
use randpol_core::algo::{ActorCritic, OnPolicyAlgorithm, Ppo, UpdateStats, build_model};
use randpol_core::checkpoint::{self, CheckpointError, CheckpointReader, CheckpointWriter};
use randpol_core::config::{AlgorithmConfig, AlgorithmKind, ModelConfig};
use randpol_core::env::EnvSpec;
use randpol_core::runner::{OnPolicyRunner, RunnerConfig};
use serde::Deserialize;

mod common;
use common::{CRITIC, ENVS, ToyEnv};
use std::path::PathBuf;

fn configs(kind: AlgorithmKind) -> (AlgorithmConfig, ModelConfig, RunnerConfig) {
    let algo = AlgorithmConfig {
        kind,
        num_steps_per_env: 16,
        num_learning_epochs: 2,
        num_mini_batches: 2,
        reward_normalization: true,
        exploration_correlation: 0.5,
        ..Default::default()
    };
    let model = ModelConfig {
        actor_hidden: vec![16],
        critic_hidden: vec![16],
        ..Default::default()
    };
    let runner = RunnerConfig {
        seed: 3,
        ..Default::default()
    };
    (algo, model, runner)
}

fn ppo_runner(kind: AlgorithmKind) -> OnPolicyRunner<Ppo> {
    let (a, m, r) = configs(kind);
    OnPolicyRunner::new(a, m, r, ToyEnv::boxed()).unwrap()
}

fn temp_path(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-core-seam-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// The top-level keys of the checkpoint's run state, in file order.
fn state_keys(path: &std::path::Path) -> Vec<String> {
    struct Keys(Vec<String>);
    impl<'de> Deserialize<'de> for Keys {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> serde::de::Visitor<'de> for V {
                type Value = Keys;
                fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                    f.write_str("an object")
                }
                fn visit_map<M: serde::de::MapAccess<'de>>(
                    self,
                    mut m: M,
                ) -> Result<Keys, M::Error> {
                    let mut keys = Vec::new();
                    while let Some(k) = m.next_key::<String>()? {
                        m.next_value::<serde::de::IgnoredAny>()?;
                        keys.push(k);
                    }
                    Ok(Keys(keys))
                }
            }
            d.deserialize_map(V)
        }
    }
    let bytes = std::fs::read(path).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let state = meta.metadata().as_ref().unwrap()["state"].clone();
    serde_json::from_str::<Keys>(&state).unwrap().0
}

fn bits(m: &dyn ActorCritic) -> Vec<u32> {
    m.params().iter().map(|x| x.to_bits()).collect()
}

#[test]
fn ppo_resumes_bit_identically_and_writes_format_one_keys_in_order() {
    for kind in [AlgorithmKind::Ppo, AlgorithmKind::Randpol] {
        let mut straight = ppo_runner(kind);
        for _ in 0..4 {
            straight.run_iteration().unwrap();
        }
        let mut first = ppo_runner(kind);
        for _ in 0..2 {
            first.run_iteration().unwrap();
        }
        let path = temp_path(&format!("{kind:?}.safetensors"));
        checkpoint::save(&path, &first, "").unwrap();
        checkpoint::verify(&path).unwrap();
        assert_eq!(
            state_keys(&path),
            [
                "iteration",
                "total_steps",
                "learning_rate",
                "natural_learning_rate",
                "adam_t",
                "action_rng",
                "exploration_noise",
                "shuffle_rng",
                "episodes",
                "obs_normalizer_count",
                "critic_normalizer_count",
                "reward_normalizer",
                "env",
            ]
        );
        let mut resumed = ppo_runner(kind);
        checkpoint::load(&path, &mut resumed).unwrap();
        assert_eq!(resumed.iteration, 2);
        for _ in 0..2 {
            resumed.run_iteration().unwrap();
        }
        assert_eq!(bits(straight.model()), bits(resumed.model()), "{kind:?}");
        assert_eq!(straight.algo.update.adam, resumed.algo.update.adam);
        assert_eq!(straight.algo.action_rng, resumed.algo.action_rng);
        assert_eq!(
            straight.algo.exploration_noise,
            resumed.algo.exploration_noise
        );
        assert_eq!(
            straight.algo.reward_normalizer,
            resumed.algo.reward_normalizer
        );
        assert_eq!(straight.episodes, resumed.episodes);
        assert_eq!(straight.obs_normalizer, resumed.obs_normalizer);
        assert_eq!(straight.total_steps, resumed.total_steps);
    }
}

/// A second algorithm, in the shape the trait's docs describe: it acts
/// with the model's mean, learns nothing, and counts what it saw.
struct MeanActor {
    model: Box<dyn ActorCritic>,
    actions: Vec<f32>,
    steps_seen: u64,
    episode_ends: u64,
    returns_computed: u64,
}

#[derive(Deserialize)]
struct MeanActorState {
    mean_actor_steps: u64,
    mean_actor_episode_ends: u64,
}

impl MeanActor {
    fn new(spec: &EnvSpec, model_cfg: &ModelConfig) -> Self {
        let shape = ModelShape {
            obs_dim: spec.obs_dim,
            critic_in_dim: spec.critic_obs_dim,
            action_dim: spec.action_dim,
            rollout_samples: 0,
            act_batch: spec.num_envs,
            minibatch: 1,
        };
        Self {
            model: build_model(AlgorithmKind::Ppo, model_cfg, shape, 9),
            actions: vec![0.0; spec.num_envs * spec.action_dim],
            steps_seen: 0,
            episode_ends: 0,
            returns_computed: 0,
        }
    }
}

impl OnPolicyAlgorithm for MeanActor {
    type Restored = (Vec<f32>, MeanActorState);

    fn act(&mut self, obs: &[f32], _critic_obs: &[f32], _step: usize) -> &[f32] {
        self.model.mean_action(obs, ENVS, &mut self.actions);
        &self.actions
    }

    fn process_env_step(&mut self, _r: &[f32], terminated: &[u8], truncated: &[u8], _t: usize) {
        self.steps_seen += 1;
        self.episode_ends += terminated
            .iter()
            .zip(truncated)
            .filter(|(a, b)| **a != 0 || **b != 0)
            .count() as u64;
    }

    fn compute_returns(&mut self, critic_obs: &[f32]) {
        assert_eq!(critic_obs.len(), ENVS * CRITIC);
        self.returns_computed += 1;
    }

    fn update(&mut self) -> Result<UpdateStats, String> {
        Ok(UpdateStats {
            gradient_steps: 0,
            ..Default::default()
        })
    }

    fn model(&self) -> &dyn ActorCritic {
        self.model.as_ref()
    }

    fn model_mut(&mut self) -> &mut dyn ActorCritic {
        self.model.as_mut()
    }

    fn save_checkpoint(&self, out: &mut CheckpointWriter) -> Result<(), String> {
        let m = self.model.as_ref();
        for e in &m.layout().entries {
            out.tensor_f32(
                format!("param/{}", e.name),
                &e.shape,
                &m.params()[e.range()],
            )?;
        }
        out.state("mean_actor_steps", &self.steps_seen)?;
        out.state("mean_actor_episode_ends", &self.episode_ends)
    }

    fn read_checkpoint(
        &self,
        ckpt: &CheckpointReader<'_>,
    ) -> Result<Self::Restored, CheckpointError> {
        Ok((
            ckpt.read_layout("param", self.model.layout())?,
            ckpt.state()?,
        ))
    }

    fn apply_checkpoint(&mut self, (params, state): Self::Restored) {
        self.model.params_and_grads().0.copy_from_slice(&params);
        self.steps_seen = state.mean_actor_steps;
        self.episode_ends = state.mean_actor_episode_ends;
    }
}

fn mean_actor_runner() -> OnPolicyRunner<MeanActor> {
    let (a, m, r) = configs(AlgorithmKind::Ppo);
    let env = ToyEnv::boxed();
    let algo = MeanActor::new(&env.spec(), &m);
    OnPolicyRunner::with_algorithm(a, m, r, env, algo).unwrap()
}

#[test]
fn a_second_algorithm_drives_the_runner_and_checkpoints_its_own_state() {
    let mut r = mean_actor_runner();
    for _ in 0..3 {
        r.run_iteration().unwrap();
    }
    assert_eq!(r.algo.steps_seen, 3 * 16);
    assert_eq!(r.algo.returns_computed, 3);
    assert_eq!(r.algo.episode_ends, r.episodes.finished);
    assert_eq!(r.total_steps, 3 * 16 * ENVS as u64);

    let path = temp_path("mean-actor.safetensors");
    checkpoint::save(&path, &r, "").unwrap();
    let keys = state_keys(&path);
    assert_eq!(
        keys,
        [
            "iteration",
            "total_steps",
            "episodes",
            "obs_normalizer_count",
            "critic_normalizer_count",
            "env",
            "mean_actor_steps",
            "mean_actor_episode_ends",
        ]
    );
    let mut back = mean_actor_runner();
    checkpoint::load(&path, &mut back).unwrap();
    assert_eq!(back.iteration, 3);
    assert_eq!(back.algo.steps_seen, r.algo.steps_seen);
    assert_eq!(back.episodes, r.episodes);
    assert_eq!(bits(back.model()), bits(r.model()));

    // PPO cannot read it (no optimizer state), and is left as it was.
    let mut ppo = ppo_runner(AlgorithmKind::Ppo);
    let before = bits(ppo.model());
    let e = checkpoint::load(&path, &mut ppo).unwrap_err().to_string();
    assert!(e.contains("adam_m/"), "{e}");
    assert_eq!(bits(ppo.model()), before);
    assert_eq!(ppo.iteration, 0);
}

#[test]
fn a_checkpoint_of_another_algorithm_is_refused_with_nothing_changed() {
    let mut ppo = ppo_runner(AlgorithmKind::Ppo);
    ppo.run_iteration().unwrap();
    let path = temp_path("ppo-for-mean-actor.safetensors");
    checkpoint::save(&path, &ppo, "").unwrap();
    let mut r = mean_actor_runner();
    let before = bits(r.model());
    let env_before = r.env.save_state();
    let e = checkpoint::load(&path, &mut r).unwrap_err().to_string();
    assert!(e.contains("run state is unreadable"), "{e}");
    assert!(e.contains("mean_actor_steps"), "{e}");
    assert_eq!(bits(r.model()), before);
    assert_eq!(r.env.save_state(), env_before);
    assert_eq!(r.iteration, 0);
}

#[test]
fn a_key_written_twice_is_refused() {
    let mut w = CheckpointWriter::default();
    w.state("iteration", &1u64).unwrap();
    assert!(w.state("iteration", &2u64).unwrap_err().contains("twice"));
    w.tensor_f32("t", &[1], &[0.0]).unwrap();
    assert!(w.tensor_f32("t", &[1], &[0.0]).is_err());
}
