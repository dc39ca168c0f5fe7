//! PPO's actor-critic: separate fully trained MLPs and a direct std parameter.

use super::loss::{LossCoefs, LossSums, chunk_loss_grads};
use super::model::{ActorCritic, ModelShape, gather_rows};
use crate::config::ModelConfig;
use crate::nn::{Mlp, MlpWorkspace};
use crate::params::ParamLayout;
use crate::rng::{Stream, stream};
use crate::storage::RolloutStorage;
use rayon::prelude::*;

pub struct MlpActorCritic {
    shape: ModelShape,
    layout: ParamLayout,
    frozen_layout: ParamLayout,
    params: Vec<f32>,
    grads: Vec<f32>,
    actor: Mlp,
    critic: Mlp,
    act_actor_ws: MlpWorkspace,
    act_critic_ws: MlpWorkspace,
    mb_actor_ws: MlpWorkspace,
    mb_critic_ws: MlpWorkspace,
    mb_obs: Vec<f32>,
    mb_critic_in: Vec<f32>,
    d_mu: Vec<f32>,
    d_v: Vec<f32>,
    std_buf: Vec<f32>,
}

/// Rows per loss task: fixed, so the summation order never depends on threads.
const LOSS_CHUNK: usize = 1024;

impl MlpActorCritic {
    pub fn new(cfg: &ModelConfig, shape: ModelShape, seed: u64) -> Self {
        let mut layout = ParamLayout::default();
        let mut dims = vec![shape.obs_dim];
        dims.extend(&cfg.actor_hidden);
        dims.push(shape.action_dim);
        let actor = Mlp::register(&mut layout, "actor", &dims, cfg.activation, false);
        let (std_name, std_init) = crate::nn::gaussian::std_tensor(cfg);
        let std_off = layout.push(std_name, &[shape.action_dim]);
        let mut cdims = vec![shape.critic_in_dim];
        cdims.extend(&cfg.critic_hidden);
        cdims.push(1);
        let critic = Mlp::register(&mut layout, "critic", &cdims, cfg.activation, false);

        let mut params = vec![0.0f32; layout.total];
        let mut rng = stream(seed, Stream::TrainableInit);
        for net in [&actor, &critic] {
            net.init_uniform_fan_in(&mut rng, &mut params, 1.0);
        }
        params[std_off..std_off + shape.action_dim].fill(std_init);
        Self {
            act_actor_ws: actor.workspace(shape.act_batch),
            act_critic_ws: critic.workspace(shape.act_batch),
            mb_actor_ws: actor.workspace(shape.minibatch),
            mb_critic_ws: critic.workspace(shape.minibatch),
            mb_obs: vec![0.0; shape.minibatch * shape.obs_dim],
            mb_critic_in: vec![0.0; shape.minibatch * shape.critic_in_dim],
            d_mu: vec![0.0; shape.minibatch * shape.action_dim],
            d_v: vec![0.0; shape.minibatch],
            std_buf: vec![0.0; shape.action_dim],
            grads: vec![0.0; layout.total],
            frozen_layout: ParamLayout::default(),
            shape,
            layout,
            params,
            actor,
            critic,
        }
    }
}

impl ActorCritic for MlpActorCritic {
    fn layout(&self) -> &ParamLayout {
        &self.layout
    }
    fn params(&self) -> &[f32] {
        &self.params
    }
    fn params_and_grads(&mut self) -> (&mut [f32], &mut [f32]) {
        (&mut self.params, &mut self.grads)
    }
    fn frozen_layout(&self) -> &ParamLayout {
        &self.frozen_layout
    }
    fn frozen(&self) -> &[f32] {
        &[]
    }
    fn frozen_mut(&mut self) -> &mut [f32] {
        &mut []
    }
    fn policy_layers(&self) -> Vec<crate::nn::DenseLayer<'_>> {
        self.actor.dense_layers(&self.params)
    }

    fn needs_stored_observations(&self) -> bool {
        true
    }

    fn act(
        &mut self,
        obs: &[f32],
        critic_in: &[f32],
        n: usize,
        mu: &mut [f32],
        values: &mut [f32],
        _slot: Option<usize>,
    ) {
        self.mean_action(obs, n, mu);
        self.values(critic_in, n, values);
    }

    fn values(&mut self, critic_in: &[f32], n: usize, values: &mut [f32]) {
        self.critic
            .forward(&self.params, critic_in, n, &mut self.act_critic_ws);
        values[..n].copy_from_slice(&self.act_critic_ws.outs.last().unwrap()[..n]);
    }

    fn mean_action(&mut self, obs: &[f32], n: usize, mu: &mut [f32]) {
        let a = self.shape.action_dim;
        self.actor
            .forward(&self.params, obs, n, &mut self.act_actor_ws);
        mu[..n * a].copy_from_slice(&self.act_actor_ws.outs.last().unwrap()[..n * a]);
    }

    fn rollout_values(&mut self, st: &RolloutStorage, idx: &[u32], out: &mut [f32]) {
        let cap = self.shape.minibatch;
        for (ix, o) in idx.chunks(cap).zip(out.chunks_mut(cap)) {
            gather_rows(
                &st.critic_obs,
                self.shape.critic_in_dim,
                ix,
                &mut self.mb_critic_in,
            );
            self.critic.forward(
                &self.params,
                &self.mb_critic_in,
                ix.len(),
                &mut self.mb_critic_ws,
            );
            o.copy_from_slice(&self.mb_critic_ws.outs.last().unwrap()[..ix.len()]);
        }
    }

    fn minibatch_gradients(
        &mut self,
        st: &RolloutStorage,
        idx: &[u32],
        coefs: &LossCoefs,
    ) -> LossSums {
        let mb = idx.len();
        let a = self.shape.action_dim;
        gather_rows(&st.obs, self.shape.obs_dim, idx, &mut self.mb_obs);
        gather_rows(
            &st.critic_obs,
            self.shape.critic_in_dim,
            idx,
            &mut self.mb_critic_in,
        );
        // Actor and critic side by side: the pool then never idles at the
        // tail of one network's last row block.
        rayon::join(
            || {
                self.actor
                    .forward(&self.params, &self.mb_obs, mb, &mut self.mb_actor_ws)
            },
            || {
                self.critic
                    .forward(&self.params, &self.mb_critic_in, mb, &mut self.mb_critic_ws)
            },
        );
        let mut std_buf = std::mem::take(&mut self.std_buf);
        self.effective_std(&mut std_buf);
        self.std_buf = std_buf;

        let mu = &self.mb_actor_ws.outs.last().unwrap()[..mb * a];
        let v = &self.mb_critic_ws.outs.last().unwrap()[..mb];
        let std = &self.std_buf;
        let parts: Vec<(LossSums, Vec<f64>)> = self.d_mu[..mb * a]
            .par_chunks_mut(LOSS_CHUNK * a)
            .zip(self.d_v[..mb].par_chunks_mut(LOSS_CHUNK))
            .enumerate()
            .map(|(k, (dmu, dv))| {
                let lo = k * LOSS_CHUNK;
                let hi = (lo + LOSS_CHUNK).min(mb);
                let mut dstd = vec![0.0f64; a];
                let s = chunk_loss_grads(
                    st,
                    &idx[lo..hi],
                    &mu[lo * a..hi * a],
                    &v[lo..hi],
                    std,
                    coefs,
                    dmu,
                    dv,
                    &mut dstd,
                );
                (s, dstd)
            })
            .collect();
        let mut sums = LossSums::default();
        let mut dstd = vec![0.0f64; a];
        for (s, d) in &parts {
            sums.add(s);
            for (o, x) in dstd.iter_mut().zip(d) {
                *o += x;
            }
        }

        rayon::join(
            || {
                self.actor.backward_partials(
                    &self.params,
                    &self.mb_obs,
                    mb,
                    &mut self.mb_actor_ws,
                    &self.d_mu,
                    false,
                )
            },
            || {
                self.critic.backward_partials(
                    &self.params,
                    &self.mb_critic_in,
                    mb,
                    &mut self.mb_critic_ws,
                    &self.d_v,
                    false,
                )
            },
        );
        self.grads.fill(0.0);
        self.actor.add_gradients(&self.mb_actor_ws, &mut self.grads);
        self.critic
            .add_gradients(&self.mb_critic_ws, &mut self.grads);
        self.set_std_gradient(&dstd);
        sums
    }
}
