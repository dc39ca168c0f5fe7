//! Checkpoints: one safetensors file holding every tensor (trainable and
//! frozen parameters, Adam moments, normalizer statistics) and, in its
//! header metadata, the resolved config and the rest of the run state
//! (iteration, learning rate, RNG states, episode statistics, env state).
//! The runner writes its part (observation normalizers, counters, episode
//! statistics, the env) and its algorithm the rest, through
//! [`CheckpointWriter`] and [`CheckpointReader`]; the file format is one.
//!
//! Files are written atomically: a temporary file in the same folder,
//! flushed to disk, then renamed over the target. A crash leaves either the
//! old file or the new one, never half of one.

use crate::algo::OnPolicyAlgorithm;
use crate::normalizer::EmpiricalNormalizer;
use crate::runner::{EpisodeStats, OnPolicyRunner};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::de::DeserializeOwned;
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

/// The runner's part of the non-tensor state, stored as JSON in the header
/// (the algorithm's entries sit in the same object; each side reads its own
/// keys and ignores the other's).
#[derive(Debug, Deserialize)]
struct RunnerState {
    iteration: usize,
    total_steps: u64,
    episodes: EpisodeStats,
    obs_normalizer_count: Option<u64>,
    critic_normalizer_count: Option<u64>,
    env: serde_json::Value,
    /// The ranks of the data-parallel run that wrote it (absent: one).
    #[serde(default)]
    ranks: Option<usize>,
}

/// The order format 1 has always written the run state's keys in, the
/// runner's and PPO's interleaved. Entries are written in this order
/// whoever writes them, so the bytes of a file do not depend on which side
/// owns a key; keys not listed (another algorithm's) follow in the order
/// written. Readers do not depend on the order.
const STATE_KEY_ORDER: [&str; 13] = [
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
];

fn f32_bytes(x: &[f32]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn f64_bytes(x: &[f64]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A checkpoint being assembled: named tensors, and the entries of the run
/// state (each key's value as JSON). The runner and the algorithm each add
/// theirs; a name or key written twice is refused.
#[derive(Default)]
pub struct CheckpointWriter {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    state: Vec<(String, String)>,
}

impl CheckpointWriter {
    fn tensor(
        &mut self,
        name: String,
        dtype: Dtype,
        shape: &[usize],
        bytes: Vec<u8>,
    ) -> Result<(), String> {
        if self.tensors.iter().any(|t| t.0 == name) {
            return Err(format!("tensor `{name}` written twice"));
        }
        self.tensors.push((name, dtype, shape.to_vec(), bytes));
        Ok(())
    }

    /// An `f32` tensor of `shape` (`data.len()` must be its element count).
    pub fn tensor_f32(
        &mut self,
        name: impl Into<String>,
        shape: &[usize],
        data: &[f32],
    ) -> Result<(), String> {
        self.tensor(name.into(), Dtype::F32, shape, f32_bytes(data))
    }

    /// An `f64` tensor of `shape`.
    pub fn tensor_f64(
        &mut self,
        name: impl Into<String>,
        shape: &[usize],
        data: &[f64],
    ) -> Result<(), String> {
        self.tensor(name.into(), Dtype::F64, shape, f64_bytes(data))
    }

    /// The run-state entry `key`.
    pub fn state<T: Serialize + ?Sized>(&mut self, key: &str, value: &T) -> Result<(), String> {
        if self.state.iter().any(|(k, _)| k == key) {
            return Err(format!("run-state key `{key}` written twice"));
        }
        let json = serde_json::to_string(value)
            .map_err(|e| format!("cannot encode the run state's `{key}`: {e}"))?;
        self.state.push((key.to_string(), json));
        Ok(())
    }

    /// The run state as one JSON object, keys in [`STATE_KEY_ORDER`].
    fn state_json(&self) -> String {
        let rank = |k: &str| {
            STATE_KEY_ORDER
                .iter()
                .position(|o| *o == k)
                .unwrap_or(STATE_KEY_ORDER.len())
        };
        let mut entries: Vec<&(String, String)> = self.state.iter().collect();
        entries.sort_by_key(|(k, _)| rank(k));
        let mut s = String::from("{");
        for (i, (k, v)) in entries.into_iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push_str(&serde_json::to_string(k).expect("a string encodes"));
            s.push(':');
            s.push_str(v);
        }
        s.push('}');
        s
    }
}

/// A checkpoint file opened and checked to read back whole, for the runner
/// and the algorithm to take their parts from.
pub struct CheckpointReader<'a> {
    path: &'a Path,
    tensors: SafeTensors<'a>,
    state: &'a str,
}

impl CheckpointReader<'_> {
    pub fn path(&self) -> &Path {
        self.path
    }

    /// An error naming this checkpoint.
    pub fn error(&self, message: impl Into<String>) -> CheckpointError {
        err(self.path, message)
    }

    /// Deserializes the run-state entries `T` declares (other keys ignored).
    pub fn state<T: DeserializeOwned>(&self) -> Result<T, CheckpointError> {
        serde_json::from_str(self.state)
            .map_err(|e| err(self.path, format!("run state is unreadable: {e}")))
    }

    /// Every tensor of `layout`, stored as `<kind>/<name>`, into one flat buffer.
    pub fn read_layout(
        &self,
        kind: &str,
        layout: &crate::params::ParamLayout,
    ) -> Result<Vec<f32>, CheckpointError> {
        read_layout(self.path, &self.tensors, kind, layout)
    }

    /// The `f32` tensor `name`, which must have `shape`, into `out`.
    pub fn read_f32(
        &self,
        name: &str,
        shape: &[usize],
        out: &mut [f32],
    ) -> Result<(), CheckpointError> {
        read_f32(self.path, &self.tensors, name, shape, out)
    }

    /// The `f64` vector `name`, which must have `dim` entries, into `out`.
    pub fn read_f64(&self, name: &str, dim: usize, out: &mut [f64]) -> Result<(), CheckpointError> {
        read_f64(self.path, &self.tensors, name, dim, out)
    }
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

/// Saves the whole runner state (its own and its algorithm's) and
/// `config_toml` (the resolved config) to `path`.
pub fn save<A: OnPolicyAlgorithm>(
    path: &Path,
    runner: &OnPolicyRunner<A>,
    config_toml: &str,
) -> Result<(), CheckpointError> {
    let bytes = to_bytes(path, runner, config_toml)?;
    write_atomic(path, &bytes).map_err(|e| err(path, format!("cannot write: {e}")))
}

/// The bytes [`save`] writes (`path` names the file in messages): what a
/// rank of a data-parallel run sends to rank 0, which writes every rank's.
pub fn to_bytes<A: OnPolicyAlgorithm>(
    path: &Path,
    runner: &OnPolicyRunner<A>,
    config_toml: &str,
) -> Result<Vec<u8>, CheckpointError> {
    let mut out = CheckpointWriter::default();
    let fail = |e: String| err(path, e);
    runner.algo.save_checkpoint(&mut out).map_err(fail)?;
    for (prefix, norm) in [
        ("obs_normalizer", &runner.obs_normalizer),
        ("critic_normalizer", &runner.critic_normalizer),
    ] {
        if let Some(n) = norm {
            out.tensor_f64(format!("{prefix}.mean"), &[n.dim()], &n.mean)
                .map_err(fail)?;
            out.tensor_f64(format!("{prefix}.var"), &[n.dim()], &n.var)
                .map_err(fail)?;
        }
    }
    out.state("iteration", &runner.iteration).map_err(fail)?;
    out.state("total_steps", &runner.total_steps)
        .map_err(fail)?;
    out.state("episodes", &runner.episodes).map_err(fail)?;
    out.state(
        "obs_normalizer_count",
        &runner.obs_normalizer.as_ref().map(|n| n.count),
    )
    .map_err(fail)?;
    out.state(
        "critic_normalizer_count",
        &runner.critic_normalizer.as_ref().map(|n| n.count),
    )
    .map_err(fail)?;
    out.state("env", &runner.env.save_state()).map_err(fail)?;
    let ranks = runner.communicator().size();
    if ranks > 1 {
        out.state("ranks", &ranks).map_err(fail)?;
    }
    let mut meta = HashMap::new();
    meta.insert("randpol.format".to_string(), FORMAT_VERSION.to_string());
    meta.insert("config".to_string(), config_toml.to_string());
    meta.insert("state".to_string(), out.state_json());
    let views: Vec<(String, TensorView)> = out
        .tensors
        .iter()
        .map(|(n, d, s, b)| {
            (
                n.clone(),
                TensorView::new(*d, s.clone(), b).expect("sizes match by construction"),
            )
        })
        .collect();
    safetensors::serialize(views, Some(meta))
        .map_err(|e| err(path, format!("cannot serialize: {e}")))
}

/// A checkpoint file's bytes, for [`verify_bytes`] and [`load_bytes`].
pub fn read(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))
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
    let bytes = read(path)?;
    let (m, _) = parse(path, &bytes)?;
    m.get("config")
        .cloned()
        .ok_or_else(|| err(path, "has no config entry"))
}

/// Checks the file completely without applying it (header, every tensor's
/// bounds, the state JSON and the runner's entries in it; the algorithm's
/// entries are checked when [`load`] reads them).
pub fn verify(path: &Path) -> Result<(), CheckpointError> {
    verify_bytes(path, &read(path)?).map(|_| ())
}

/// [`verify`] of a checkpoint file's bytes (`path` names it in messages);
/// returns the number of ranks of the run that wrote it (1 for a run of one).
pub fn verify_bytes(path: &Path, bytes: &[u8]) -> Result<usize, CheckpointError> {
    let (m, _) = parse(path, bytes)?;
    let (_, state) = open(path, bytes, &m)?;
    Ok(state.ranks.unwrap_or(1))
}

/// The tensors, the run state's text and the runner's entries of a
/// checkpoint file's bytes, each checked to read back whole.
fn open<'a>(
    path: &'a Path,
    bytes: &'a [u8],
    meta: &'a HashMap<String, String>,
) -> Result<(CheckpointReader<'a>, RunnerState), CheckpointError> {
    let tensors = SafeTensors::deserialize(bytes)
        .map_err(|e| err(path, format!("tensor data is truncated or corrupt ({e:?})")))?;
    let state = meta
        .get("state")
        .ok_or_else(|| err(path, "has no state entry"))?;
    let reader = CheckpointReader {
        path,
        tensors,
        state,
    };
    let runner_state = reader.state()?;
    Ok((reader, runner_state))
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

/// Restores a runner built from the same config. Everything is read and
/// checked (the algorithm's part first, then the runner's, then the env
/// restores itself all-or-nothing) before anything is applied, so a refused
/// file leaves the runner as it was. Returns the number of ranks of the
/// run that wrote it (1 for a run of one).
pub fn load<A: OnPolicyAlgorithm>(
    path: &Path,
    runner: &mut OnPolicyRunner<A>,
) -> Result<usize, CheckpointError> {
    load_bytes(path, &read(path)?, runner)
}

/// [`load`] from a checkpoint file's bytes (`path` names it in messages):
/// how a rank of a data-parallel run restores the part rank 0 read for it.
pub fn load_bytes<A: OnPolicyAlgorithm>(
    path: &Path,
    bytes: &[u8],
    runner: &mut OnPolicyRunner<A>,
) -> Result<usize, CheckpointError> {
    let (m, _) = parse(path, bytes)?;
    let (ckpt, state) = open(path, bytes, &m)?;
    let restored = runner.algo.read_checkpoint(&ckpt)?;
    let st = &ckpt.tensors;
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
                .map(|n| read_normalizer(path, st, prefix, n, count))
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
    // Validate the env state on a scratch copy? Envs restore all-or-nothing themselves.
    runner
        .env
        .load_state(&state.env)
        .map_err(|e| err(path, format!("env state refused: {e}")))?;

    runner.algo.apply_checkpoint(restored);
    runner.episodes = state.episodes;
    runner.iteration = state.iteration;
    runner.total_steps = state.total_steps;
    runner.critic_normalizer = norms.pop().unwrap();
    runner.obs_normalizer = norms.pop().unwrap();
    let ranks = state.ranks.unwrap_or(1);
    runner.restore_observations();
    Ok(ranks)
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
/// Shapes are checked tensor by tensor, as [`load`] does. The model is
/// read from the `param/` and `frozen/` tensors [`Ppo`](crate::algo::Ppo)
/// writes.
pub fn load_policy(
    path: &Path,
    algo: &crate::config::AlgorithmConfig,
    model_cfg: &crate::config::ModelConfig,
    obs_dim: usize,
    critic_in_dim: usize,
    action_dim: usize,
    batch: usize,
) -> Result<InferencePolicy, CheckpointError> {
    let bytes = read(path)?;
    let (m, _) = parse(path, &bytes)?;
    let (ckpt, state) = open(path, &bytes, &m)?;
    let st = &ckpt.tensors;
    let shape = crate::algo::model::ModelShape {
        obs_dim,
        critic_in_dim,
        action_dim,
        rollout_samples: 0,
        act_batch: batch.max(1),
        minibatch: 1,
    };
    let mut model = crate::algo::build_model(algo.kind, model_cfg, shape, 0);
    let params = read_layout(path, st, "param", model.layout())?;
    let frozen = read_layout(path, st, "frozen", model.frozen_layout())?;
    let obs_normalizer = algo
        .obs_normalization
        .then(|| {
            read_normalizer(
                path,
                st,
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
