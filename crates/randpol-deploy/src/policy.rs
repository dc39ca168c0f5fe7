//! The policy: observation in, raw action out.
//!
//! [`OnnxPolicy`] runs the exported `policy.onnx` with tract (pure Rust, no
//! ONNX Runtime to install on the robot's computer). The [`Policy`] trait is
//! the seam that lets tests drive the controller with a scripted policy.

use std::fmt;
use std::path::{Path, PathBuf};

use randpol_go2_sdk::deploy_file::NUM_JOINTS;
use tract_onnx::prelude::*;

/// Maps an observation to a raw action (before `action_scale` and the
/// default pose are applied).
pub trait Policy {
    /// Writes the action for `obs` into `action`. An error or a non-finite
    /// action sends the robot to damping; it never panics the runtime.
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), PolicyError>;
}

/// A policy that cannot be loaded or run.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyError {
    /// The ONNX file, when there is one.
    pub path: Option<PathBuf>,
    pub problem: String,
}

impl PolicyError {
    pub fn new(problem: impl Into<String>) -> PolicyError {
        PolicyError {
            path: None,
            problem: problem.into(),
        }
    }
}

impl fmt::Display for PolicyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(p) => write!(f, "{}: {}", p.display(), self.problem),
            None => f.write_str(&self.problem),
        }
    }
}

impl std::error::Error for PolicyError {}

/// `policy.onnx` under tract: one input `[1, obs_dim]`, one output
/// `[1, 12]`, both f32.
pub struct OnnxPolicy {
    path: PathBuf,
    state: TypedSimpleState,
    obs_dim: usize,
}

impl fmt::Debug for OnnxPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OnnxPolicy")
            .field("path", &self.path)
            .field("obs_dim", &self.obs_dim)
            .finish_non_exhaustive()
    }
}

impl OnnxPolicy {
    /// Loads `path` and checks it against the deploy file: its input must be
    /// `[1, obs_dim]` (`observation.dim`) and its output `[1, 12]`. It is
    /// run once on a zero observation, so a graph tract cannot execute, or
    /// one that answers with non-finite actions, is refused here rather
    /// than on the robot.
    pub fn load(path: impl AsRef<Path>, obs_dim: usize) -> Result<OnnxPolicy, PolicyError> {
        let path = path.as_ref().to_path_buf();
        let fail = |problem: String| PolicyError {
            path: Some(path.clone()),
            problem,
        };
        let tract = |what: &str, e: TractError| fail(format!("{what}: {e:#}"));
        let model = tract_onnx::onnx()
            .model_for_path(&path)
            .map_err(|e| tract("cannot read the ONNX model", e))?;
        let model = model
            .into_typed()
            .map_err(|e| tract("cannot resolve the graph's types and shapes", e))?;
        let (inputs, outputs) = (
            model.input_outlets().map_err(|e| tract("inputs", e))?.len(),
            model
                .output_outlets()
                .map_err(|e| tract("outputs", e))?
                .len(),
        );
        if inputs != 1 || outputs != 1 {
            return Err(fail(format!(
                "has {inputs} inputs and {outputs} outputs; a randpol policy has one of each \
                 (`obs` and `actions`)"
            )));
        }
        // ONNX value names (`obs`, `actions`) are kept as outlet labels;
        // tract's node names carry the op too (`Gemm:actions`).
        let name = |outlet: OutletId| {
            model
                .outlet_label(outlet)
                .map(str::to_string)
                .unwrap_or_else(|| model.node(outlet.node).name.clone())
        };
        let input_name = name(model.input_outlets().map_err(|e| tract("inputs", e))?[0]);
        let output_name = name(model.output_outlets().map_err(|e| tract("outputs", e))?[0]);
        let shape_of = |fact: &TypedFact| -> Vec<String> {
            fact.shape.dims().iter().map(|d| d.to_string()).collect()
        };
        let check = |what: &str, name: &str, fact: &TypedFact, want: usize, source: &str| {
            let dims = shape_of(fact);
            let concrete = fact.shape.as_concrete();
            if concrete != Some(&[1, want][..]) || fact.datum_type != f32::datum_type() {
                return Err(fail(format!(
                    "{what} `{name}` is {:?} [{}], but {source} needs F32 [1, {want}]",
                    fact.datum_type,
                    dims.join(", ")
                )));
            }
            Ok(())
        };
        check(
            "input",
            &input_name,
            model.input_fact(0).map_err(|e| tract("input", e))?,
            obs_dim,
            "deploy.toml's observation.dim",
        )?;
        check(
            "output",
            &output_name,
            model.output_fact(0).map_err(|e| tract("output", e))?,
            NUM_JOINTS,
            "the Go2's 12 joints",
        )?;
        let plan = model
            .into_optimized()
            .map_err(|e| tract("cannot optimize the graph", e))?
            .into_runnable()
            .map_err(|e| tract("cannot plan the graph", e))?;
        let state = plan
            .spawn()
            .map_err(|e| tract("cannot start the graph", e))?;
        let mut policy = OnnxPolicy {
            path: path.clone(),
            state,
            obs_dim,
        };
        let mut action = [0.0f32; NUM_JOINTS];
        policy.act(&vec![0.0; obs_dim], &mut action)?;
        if let Some(i) = action.iter().position(|a| !a.is_finite()) {
            return Err(fail(format!(
                "answers a zero observation with action[{i}] = {}",
                action[i]
            )));
        }
        Ok(policy)
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
}

impl Policy for OnnxPolicy {
    /// tract allocates its input and output tensors on each call (once per
    /// policy step, 50 Hz); the controller's own tick allocates nothing.
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), PolicyError> {
        let fail = |problem: String| PolicyError {
            path: Some(self.path.clone()),
            problem,
        };
        if obs.len() != self.obs_dim || action.len() != NUM_JOINTS {
            return Err(fail(format!(
                "act() called with {} observations and {} actions, the model takes {} and gives {NUM_JOINTS}",
                obs.len(),
                action.len(),
                self.obs_dim
            )));
        }
        let input = Tensor::from_shape(&[1, self.obs_dim], obs)
            .map_err(|e| fail(format!("cannot make the input tensor: {e:#}")))?;
        let out = self
            .state
            .run(tvec!(input.into()))
            .map_err(|e| fail(format!("inference failed: {e:#}")))?;
        let view = out[0]
            .to_plain_array_view::<f32>()
            .map_err(|e| fail(format!("the output is not f32: {e:#}")))?;
        if view.len() != NUM_JOINTS {
            return Err(fail(format!(
                "gave {} actions, not {NUM_JOINTS}",
                view.len()
            )));
        }
        for (a, &v) in action.iter_mut().zip(view.iter()) {
            *a = v;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use randpol_core::nn::DenseLayer;

    /// A one-layer ONNX policy `actions = W obs + b` in a fresh folder.
    fn onnx_file(name: &str, obs_dim: usize, out_dim: usize, w: &[f32], b: &[f32]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "randpol-deploy-policy-{}-{name}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let layer = DenseLayer {
            weight: w,
            bias: b,
            in_dim: obs_dim,
            out_dim,
            activation: None,
        };
        let bytes = randpol_export::dense_chain_to_onnx(obs_dim, None, None, &[layer], "test");
        let path = dir.join("policy.onnx");
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// `action_j = obs_j + 0.5`.
    fn shifted_identity(name: &str, obs_dim: usize, out_dim: usize) -> PathBuf {
        let mut w = vec![0.0; out_dim * obs_dim];
        for j in 0..out_dim {
            w[j * obs_dim + j] = 1.0;
        }
        onnx_file(name, obs_dim, out_dim, &w, &vec![0.5; out_dim])
    }

    #[test]
    fn an_onnx_policy_computes_its_graph() {
        let path = shifted_identity("ok", 45, 12);
        let mut p = OnnxPolicy::load(&path, 45).unwrap();
        assert_eq!(p.obs_dim(), 45);
        let obs: Vec<f32> = (0..45).map(|k| 0.1 * k as f32).collect();
        let mut a = [0.0f32; 12];
        p.act(&obs, &mut a).unwrap();
        for (j, v) in a.iter().enumerate() {
            assert!((v - (0.1 * j as f32 + 0.5)).abs() < 1e-6, "{j}: {v}");
        }
        let e = p.act(&obs[..44], &mut a).unwrap_err();
        assert!(e.problem.contains("44 observations"), "{e}");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn a_policy_of_the_wrong_width_is_refused_with_both_shapes() {
        let path = shifted_identity("wide", 45, 12);
        let e = OnnxPolicy::load(&path, 48).unwrap_err();
        assert_eq!(e.path.as_deref(), Some(path.as_path()));
        assert_eq!(
            e.problem,
            "input `obs` is F32 [1, 45], but deploy.toml's observation.dim needs F32 [1, 48]"
        );
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();

        let path = shifted_identity("short", 45, 11);
        let e = OnnxPolicy::load(&path, 45).unwrap_err();
        assert_eq!(
            e.problem,
            "output `actions` is F32 [1, 11], but the Go2's 12 joints needs F32 [1, 12]"
        );
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }

    #[test]
    fn a_missing_or_nan_policy_is_refused_at_load() {
        let e = OnnxPolicy::load("/nonexistent/policy.onnx", 45).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/nonexistent/policy.onnx: cannot read the ONNX model"),
            "{e}"
        );
        let mut b = vec![0.0; 12];
        b[3] = f32::NAN;
        let path = onnx_file("nan", 45, 12, &vec![0.0; 12 * 45], &b);
        let e = OnnxPolicy::load(&path, 45).unwrap_err();
        assert_eq!(e.problem, "answers a zero observation with action[3] = NaN");
        std::fs::remove_dir_all(path.parent().unwrap()).unwrap();
    }
}
