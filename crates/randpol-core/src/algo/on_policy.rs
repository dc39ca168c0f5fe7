//! The seam between the on-policy runner and a learning algorithm, as
//! rsl_rl splits `OnPolicyRunner` from `algorithms/ppo.py`.

use super::model::ActorCritic;
use super::update::UpdateStats;
use crate::checkpoint::{CheckpointError, CheckpointReader, CheckpointWriter};
use crate::comm::Communicator;
use std::sync::Arc;

/// What [`OnPolicyRunner`](crate::runner::OnPolicyRunner) drives: it owns
/// the env, the observation normalizers, episode statistics, counters and
/// timing, and per iteration calls
///
/// 1. [`act`](Self::act) then, after the env step,
///    [`process_env_step`](Self::process_env_step), for each of
///    `num_steps_per_env` steps;
/// 2. [`compute_returns`](Self::compute_returns) with the critic inputs
///    after the last step;
/// 3. [`update`](Self::update).
///
/// Everything else is the algorithm's: the model, how actions are drawn
/// (and the RNG behind them), what is stored of a rollout, reward
/// normalization, the time-out bootstrap, the optimizer. Observations
/// arrive already normalized; rewards arrive raw, as the env returned them
/// (the runner has checked they are finite). [`Ppo`](super::ppo::Ppo) is
/// the one implementation so far (RANDPOL is a model choice inside it).
///
/// A second algorithm is one new file in `algo/` implementing this trait,
/// built and handed to
/// [`OnPolicyRunner::with_algorithm`](crate::runner::OnPolicyRunner::with_algorithm);
/// the runner, the training loop and the checkpoint file format stay as
/// they are. For example
/// - a ridge-critic variant (a critic fit only by least squares, an actor
///   stepped another way): `act` and `process_env_step` as PPO's (or
///   calling into a [`Ppo`](super::ppo::Ppo) it wraps), its own `update`;
/// - distillation (a student imitating a teacher): `act` returns the
///   teacher's actions (or the student's, DAgger-style) and remembers the
///   teacher's targets, `process_env_step` only notes episode ends,
///   `compute_returns` does nothing, `update` regresses the student onto
///   the targets and reports its loss in [`UpdateStats`];
///
/// each with its own model (what [`model`](Self::model) returns is what
/// evaluation and export use) and its own checkpoint part: the tensors and
/// run-state entries it writes in [`save_checkpoint`](Self::save_checkpoint)
/// and reads back in [`read_checkpoint`](Self::read_checkpoint).
pub trait OnPolicyAlgorithm: Send {
    /// What [`read_checkpoint`](Self::read_checkpoint) read and checked,
    /// for [`apply_checkpoint`](Self::apply_checkpoint) to install.
    type Restored;

    /// The actions to send to the env (`[num_envs, action_dim]`) for rollout
    /// step `step`, from the normalized policy and critic inputs.
    fn act(&mut self, obs: &[f32], critic_obs: &[f32], step: usize) -> &[f32];

    /// Takes the outcome of the env step that followed [`act`](Self::act)
    /// at `step`: raw rewards and the episode ends (`terminated`,
    /// `truncated`, one byte per env).
    fn process_env_step(
        &mut self,
        rewards: &[f32],
        terminated: &[u8],
        truncated: &[u8],
        step: usize,
    );

    /// After the last step of a rollout: bootstraps from the critic inputs
    /// of the envs' current states and computes returns and advantages.
    fn compute_returns(&mut self, critic_obs: &[f32]);

    /// Learns from the collected rollout.
    fn update(&mut self) -> Result<UpdateStats, String>;

    /// The policy (and critic) being trained.
    fn model(&self) -> &dyn ActorCritic;
    fn model_mut(&mut self) -> &mut dyn ActorCritic;

    /// Writes the algorithm's part of a checkpoint: its tensors (the
    /// model's, the optimizer's) and its run-state entries (learning rates,
    /// RNG states, reward normalizer, ...).
    fn save_checkpoint(&self, out: &mut CheckpointWriter) -> Result<(), String>;

    /// Reads and checks the part [`save_checkpoint`](Self::save_checkpoint)
    /// wrote, changing nothing: a refused file leaves the run as it was.
    fn read_checkpoint(
        &self,
        ckpt: &CheckpointReader<'_>,
    ) -> Result<Self::Restored, CheckpointError>;

    /// Installs what [`read_checkpoint`](Self::read_checkpoint) returned.
    fn apply_checkpoint(&mut self, restored: Self::Restored);

    /// Joins a data-parallel run (before the first rollout): from here on
    /// every statistic the algorithm takes over "the batch" is combined
    /// across `comm`'s ranks, and its own randomness (action noise,
    /// shuffles) comes from [`rank_seed`](crate::comm::rank_seed). An
    /// algorithm that cannot refuses a run of more than one rank, which is
    /// what this default does.
    fn set_communicator(&mut self, comm: Arc<dyn Communicator>) -> Result<(), String> {
        if comm.size() > 1 {
            return Err(format!(
                "this algorithm does not support data-parallel runs ({} ranks)",
                comm.size()
            ));
        }
        Ok(())
    }

    /// Draws the algorithm's own randomness (action noise, shuffles) from
    /// `seed` from here on; see
    /// [`OnPolicyRunner::fork_rank_state`](crate::runner::OnPolicyRunner::fork_rank_state).
    fn reseed(&mut self, _seed: u64) {}

    /// A fingerprint of everything every rank must hold identically after an
    /// update (the trainable parameters by default; an algorithm adds its
    /// optimizer and schedule state), compared across ranks after each one.
    fn sync_fingerprint(&self) -> u64 {
        crate::comm::Fingerprint::default()
            .f32s(self.model().params())
            .value()
    }
}
