//! Checkpoints: one safetensors file holding every tensor (trainable and
//! frozen parameters, Adam moments, normalizer statistics) and, in its
//! header metadata, the resolved config and the rest of the run state
//! (iteration, learning rate, RNG states, episode statistics, env state).
//!
//! Files are written atomically: a temporary file in the same folder,
//! flushed to disk, then renamed over the target. A crash leaves either the
//! old file or the new one, never half of one.

use crate::normalizer::EmpiricalNormalizer;
use crate::runner::{EpisodeStats, OnPolicyRunner};
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const FORMAT_VERSION: &str = "1";

#[derive(Debug, thiserror::Error)]
#[error("checkpoint {path}: {message}")]
pub struct CheckpointError {
    pub path: PathBuf,
    pub message: String,
}

fn err(path: &Path, message: impl Into<String>) -> CheckpointError {
    CheckpointError {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The non-tensor state, stored as JSON in the header.
#[derive(Debug, Serialize, Deserialize)]
struct RunState {
    iteration: usize,
    total_steps: u64,
    learning_rate: f64,
    /// The natural actor step's size; absent in checkpoints written before it existed.
    #[serde(default)]
    natural_learning_rate: Option<f64>,
    adam_t: u64,
    action_rng: ChaCha8Rng,
    /// The correlated exploration noise in flight (empty for white noise).
    #[serde(default)]
    exploration_noise: Vec<f32>,
    shuffle_rng: ChaCha8Rng,
    episodes: EpisodeStats,
    obs_normalizer_count: Option<u64>,
    critic_normalizer_count: Option<u64>,
    reward_normalizer: Option<crate::normalizer::RewardNormalizer>,
    env: serde_json::Value,
}

fn f32_bytes(x: &[f32]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn f64_bytes(x: &[f64]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("checkpoint");
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)?;
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Saves the whole runner state and `config_toml` (the resolved config) to `path`.
pub fn save(
    path: &Path,
    runner: &OnPolicyRunner,
    config_toml: &str,
) -> Result<(), CheckpointError> {
    let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    let model = runner.model();
    let params = model.params();
    for e in &model.layout().entries {
        let r = e.range();
        owned.push((
            format!("param/{}", e.name),
            Dtype::F32,
            e.shape.clone(),
            f32_bytes(&params[r.clone()]),
        ));
        owned.push((
            format!("adam_m/{}", e.name),
            Dtype::F32,
            e.shape.clone(),
            f32_bytes(&runner.update.adam.m[r.clone()]),
        ));
        owned.push((
            format!("adam_v/{}", e.name),
            Dtype::F32,
            e.shape.clone(),
            f32_bytes(&runner.update.adam.v[r]),
        ));
    }
    let frozen = model.frozen();
    for e in &model.frozen_layout().entries {
        owned.push((
            format!("frozen/{}", e.name),
            Dtype::F32,
            e.shape.clone(),
            f32_bytes(&frozen[e.range()]),
        ));
    }
    for (prefix, norm) in [
        ("obs_normalizer", &runner.obs_normalizer),
        ("critic_normalizer", &runner.critic_normalizer),
    ] {
        if let Some(n) = norm {
            owned.push((
                format!("{prefix}.mean"),
                Dtype::F64,
                vec![n.dim()],
                f64_bytes(&n.mean),
            ));
            owned.push((
                format!("{prefix}.var"),
                Dtype::F64,
                vec![n.dim()],
                f64_bytes(&n.var),
            ));
        }
    }
    let state = RunState {
        iteration: runner.iteration,
        total_steps: runner.total_steps,
        learning_rate: runner.update.learning_rate,
        natural_learning_rate: Some(runner.update.natural_learning_rate),
        adam_t: runner.update.adam.t,
        action_rng: runner.action_rng.clone(),
        exploration_noise: runner.exploration_noise.clone(),
        shuffle_rng: runner.update.shuffle_rng.clone(),
        episodes: runner.episodes.clone(),
        obs_normalizer_count: runner.obs_normalizer.as_ref().map(|n| n.count),
        critic_normalizer_count: runner.critic_normalizer.as_ref().map(|n| n.count),
        reward_normalizer: runner.reward_normalizer.clone(),
        env: runner.env.save_state(),
    };
    let mut meta = HashMap::new();
    meta.insert("randpol.format".to_string(), FORMAT_VERSION.to_string());
    meta.insert("config".to_string(), config_toml.to_string());
    meta.insert(
        "state".to_string(),
        serde_json::to_string(&state)
            .map_err(|e| err(path, format!("cannot encode the run state: {e}")))?,
    );
    let views: Vec<(String, TensorView)> = owned
        .iter()
        .map(|(n, d, s, b)| {
            (
                n.clone(),
                TensorView::new(*d, s.clone(), b).expect("sizes match by construction"),
            )
        })
        .collect();
    let bytes = safetensors::serialize(views, Some(meta))
        .map_err(|e| err(path, format!("cannot serialize: {e}")))?;
    write_atomic(path, &bytes).map_err(|e| err(path, format!("cannot write: {e}")))
}

fn parse(path: &Path, bytes: &[u8]) -> Result<(HashMap<String, String>, usize), CheckpointError> {
    let (n, meta) = SafeTensors::read_metadata(bytes).map_err(|e| {
        err(
            path,
            format!("is not a readable safetensors file ({e:?}); it may be truncated or corrupt"),
        )
    })?;
    let m = meta
        .metadata()
        .clone()
        .ok_or_else(|| err(path, "has no randpol metadata (not a randpol checkpoint)"))?;
    match m.get("randpol.format") {
        Some(v) if v == FORMAT_VERSION => Ok((m, n)),
        Some(v) => Err(err(
            path,
            format!("has format version {v}; this randpol reads version {FORMAT_VERSION}"),
        )),
        None => Err(err(
            path,
            "has no randpol.format entry (not a randpol checkpoint)",
        )),
    }
}

/// The resolved config stored in a checkpoint, to rebuild its runner.
pub fn read_config(path: &Path) -> Result<String, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    let (m, _) = parse(path, &bytes)?;
    m.get("config")
        .cloned()
        .ok_or_else(|| err(path, "has no config entry"))
}

/// Checks the file completely without applying it (header, every tensor's
/// bounds, the state JSON).
pub fn verify(path: &Path) -> Result<(), CheckpointError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    open(path, &bytes).map(|_| ())
}

/// The tensors and the run state of a checkpoint file's bytes, each checked
/// to read back whole.
fn open<'a>(path: &Path, bytes: &'a [u8]) -> Result<(SafeTensors<'a>, RunState), CheckpointError> {
    let (m, _) = parse(path, bytes)?;
    let st = SafeTensors::deserialize(bytes)
        .map_err(|e| err(path, format!("tensor data is truncated or corrupt ({e:?})")))?;
    let state: RunState = serde_json::from_str(
        m.get("state")
            .ok_or_else(|| err(path, "has no state entry"))?,
    )
    .map_err(|e| err(path, format!("run state is unreadable: {e}")))?;
    Ok((st, state))
}

/// Every tensor of `layout`, stored as `<kind>/<name>`, into one flat buffer.
fn read_layout(
    path: &Path,
    st: &SafeTensors,
    kind: &str,
    layout: &crate::params::ParamLayout,
) -> Result<Vec<f32>, CheckpointError> {
    let mut out = vec![0.0f32; layout.total];
    for e in &layout.entries {
        read_f32(
            path,
            st,
            &format!("{kind}/{}", e.name),
            &e.shape,
            &mut out[e.range()],
        )?;
    }
    Ok(out)
}

/// The normalizer stored under `prefix` (mean, var, and its count from the
/// run state), in the shape of `template`.
fn read_normalizer(
    path: &Path,
    st: &SafeTensors,
    prefix: &str,
    template: &EmpiricalNormalizer,
    count: Option<u64>,
) -> Result<EmpiricalNormalizer, CheckpointError> {
    let mut n = template.clone();
    let d = n.dim();
    read_f64(path, st, &format!("{prefix}.mean"), d, &mut n.mean)?;
    read_f64(path, st, &format!("{prefix}.var"), d, &mut n.var)?;
    n.count = count.ok_or_else(|| err(path, format!("has no {prefix} count")))?;
    n.invalidate();
    Ok(n)
}

fn read_f32(
    path: &Path,
    st: &SafeTensors,
    name: &str,
    shape: &[usize],
    out: &mut [f32],
) -> Result<(), CheckpointError> {
    let t = st.tensor(name).map_err(|_| {
        err(
            path,
            format!("has no tensor `{name}` (was it written by another model?)"),
        )
    })?;
    if t.shape() != shape || t.dtype() != Dtype::F32 {
        return Err(err(
            path,
            format!(
                "tensor `{name}` has shape {:?} ({:?}) but this model expects {:?} (F32); the checkpoint belongs to a different configuration",
                t.shape(),
                t.dtype(),
                shape
            ),
        ));
    }
    for (o, c) in out.iter_mut().zip(t.data().chunks_exact(4)) {
        *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
    }
    Ok(())
}

fn read_f64(
    path: &Path,
    st: &SafeTensors,
    name: &str,
    dim: usize,
    out: &mut [f64],
) -> Result<(), CheckpointError> {
    let t = st
        .tensor(name)
        .map_err(|_| err(path, format!("has no tensor `{name}`")))?;
    if t.shape() != [dim] || t.dtype() != Dtype::F64 {
        return Err(err(
            path,
            format!(
                "tensor `{name}` has shape {:?} but this model expects [{dim}] (F64)",
                t.shape()
            ),
        ));
    }
    for (o, c) in out.iter_mut().zip(t.data().chunks_exact(8)) {
        *o = f64::from_le_bytes(c.try_into().unwrap());
    }
    Ok(())
}

/// Restores a runner built from the same config. Everything is checked
/// before anything is applied, so a refused file leaves the runner as it was.
pub fn load(path: &Path, runner: &mut OnPolicyRunner) -> Result<(), CheckpointError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    let (st, state) = open(path, &bytes)?;

    let layout = runner.model.layout().clone();
    let params = read_layout(path, &st, "param", &layout)?;
    let adam_m = read_layout(path, &st, "adam_m", &layout)?;
    let adam_v = read_layout(path, &st, "adam_v", &layout)?;
    let frozen = read_layout(path, &st, "frozen", runner.model.frozen_layout())?;
    let mut norms = Vec::new();
    for (prefix, norm, count) in [
        (
            "obs_normalizer",
            &runner.obs_normalizer,
            state.obs_normalizer_count,
        ),
        (
            "critic_normalizer",
            &runner.critic_normalizer,
            state.critic_normalizer_count,
        ),
    ] {
        norms.push(
            norm.as_ref()
                .map(|n| read_normalizer(path, &st, prefix, n, count))
                .transpose()?,
        );
    }
    let num_envs = runner.env.spec().num_envs;
    if state.episodes.current_return.len() != num_envs {
        return Err(err(
            path,
            format!(
                "was written with {} envs; this run has {num_envs}",
                state.episodes.current_return.len()
            ),
        ));
    }
    if state.reward_normalizer.is_some() != runner.reward_normalizer.is_some() {
        return Err(err(
            path,
            "reward normalization setting differs from this config",
        ));
    }
    // Validate the env state on a scratch copy? Envs restore all-or-nothing themselves.
    runner
        .env
        .load_state(&state.env)
        .map_err(|e| err(path, format!("env state refused: {e}")))?;

    let (p, _) = runner.model.params_and_grads();
    p.copy_from_slice(&params);
    runner.model.frozen_mut().copy_from_slice(&frozen);
    runner.update.adam.m = adam_m;
    runner.update.adam.v = adam_v;
    runner.update.adam.t = state.adam_t;
    runner.update.learning_rate = state.learning_rate;
    if let Some(lr) = state.natural_learning_rate {
        runner.update.natural_learning_rate = lr;
    }
    runner.update.shuffle_rng = state.shuffle_rng;
    runner.action_rng = state.action_rng;
    runner.exploration_noise = state.exploration_noise;
    runner.episodes = state.episodes;
    runner.iteration = state.iteration;
    runner.total_steps = state.total_steps;
    runner.reward_normalizer = state.reward_normalizer;
    runner.critic_normalizer = norms.pop().unwrap();
    runner.obs_normalizer = norms.pop().unwrap();
    runner.restore_observations();
    Ok(())
}

/// A trained policy for inference: the actor's deterministic action (the
/// Gaussian's mean) behind the observation normalizer it was trained with.
/// What evaluation and export need, without optimizer state or an env.
pub struct InferencePolicy {
    model: Box<dyn crate::algo::ActorCritic>,
    obs_normalizer: Option<EmpiricalNormalizer>,
    /// The training iteration the checkpoint was written at.
    pub iteration: usize,
    /// Env steps trained on.
    pub total_steps: u64,
    obs_dim: usize,
    action_dim: usize,
    batch: usize,
    scratch: Vec<f32>,
}

impl InferencePolicy {
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Mean actions of `n` rows of raw observations (`[n, obs_dim]`);
    /// `n` at most the batch the policy was loaded for.
    pub fn mean_actions(&mut self, obs: &[f32], n: usize, out: &mut [f32]) {
        assert!(
            n <= self.batch,
            "{n} rows exceed the loaded batch {}",
            self.batch
        );
        let x = &obs[..n * self.obs_dim];
        let input = match &mut self.obs_normalizer {
            Some(norm) => {
                norm.normalize(x, &mut self.scratch[..n * self.obs_dim]);
                &self.scratch[..n * self.obs_dim]
            }
            None => x,
        };
        self.model
            .mean_action(input, n, &mut out[..n * self.action_dim]);
    }

    /// Whether observations pass through a normalizer, and its statistics
    /// (mean, variance, eps) for export.
    pub fn normalizer(&self) -> Option<&EmpiricalNormalizer> {
        self.obs_normalizer.as_ref()
    }

    pub fn model(&self) -> &dyn crate::algo::ActorCritic {
        self.model.as_ref()
    }
}

/// Reads the policy of a checkpoint written by a runner of `algo`/`model`
/// with these observation and action sizes, for `batch` rows at a time.
/// Shapes are checked tensor by tensor, as [`load`] does.
pub fn load_policy(
    path: &Path,
    algo: &crate::config::AlgorithmConfig,
    model_cfg: &crate::config::ModelConfig,
    obs_dim: usize,
    critic_in_dim: usize,
    action_dim: usize,
    batch: usize,
) -> Result<InferencePolicy, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    let (st, state) = open(path, &bytes)?;
    let shape = crate::algo::model::ModelShape {
        obs_dim,
        critic_in_dim,
        action_dim,
        rollout_samples: 0,
        act_batch: batch.max(1),
        minibatch: 1,
    };
    let mut model = crate::algo::build_model(algo.kind, model_cfg, shape, 0);
    let params = read_layout(path, &st, "param", model.layout())?;
    let frozen = read_layout(path, &st, "frozen", model.frozen_layout())?;
    let obs_normalizer = algo
        .obs_normalization
        .then(|| {
            read_normalizer(
                path,
                &st,
                "obs_normalizer",
                &EmpiricalNormalizer::with_style(obs_dim, algo.obs_normalizer, algo.obs_norm_clip),
                state.obs_normalizer_count,
            )
        })
        .transpose()?;
    model.params_and_grads().0.copy_from_slice(&params);
    model.frozen_mut().copy_from_slice(&frozen);
    Ok(InferencePolicy {
        model,
        obs_normalizer,
        iteration: state.iteration,
        total_steps: state.total_steps,
        obs_dim,
        action_dim,
        batch: batch.max(1),
        scratch: vec![0.0; batch.max(1) * obs_dim],
    })
}
