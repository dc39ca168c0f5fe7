//! RANDPOL's actor-critic: frozen random hidden layers (`RandomFeatures`)
//! under trainable linear readouts and a direct std parameter.
//!
//! The frozen features of every rollout sample are computed once, while
//! acting, and kept; each epoch and minibatch then only runs the readouts.
//! A minibatch is processed in cache-sized chunks that gather their features
//! once and do the readout forward, the loss gradient and the readout
//! backward back to back, so each feature row is read from memory once per
//! gradient step.
//!
//! `model.randpol_critic = "mlp"` swaps the critic for a fully trained MLP
//! (the actor stays RANDPOL's): a diagnostic and an option beyond the paper.

use super::loss::{LossCoefs, LossSums, chunk_loss_grads};
use super::model::{ActorCritic, ModelShape, gather_rows};
use crate::config::{BiasInit, ModelConfig, RandpolCritic, ReadoutInit};
use crate::linalg::{Op, matmul};
use crate::nn::{Mlp, MlpWorkspace, init_uniform_fan_in};
use crate::params::ParamLayout;
use crate::rng::{Stream, stream};
use crate::storage::RolloutStorage;
use rayon::prelude::*;

/// A frozen random network whose last hidden activation is the feature vector.
pub struct RandomFeatures {
    pub net: Mlp,
}

impl RandomFeatures {
    pub fn dim(&self) -> usize {
        self.net.out_dim()
    }
}

/// Rows per chunk of the fused readout pass: 256 rows of 400 features for
/// actor and critic are 800 KB, which stays in a 2 MB L2.
const CHUNK: usize = 256;
/// Fixed number of gradient accumulators: the summation order is then the
/// same whatever the thread count.
const TASKS: usize = 16;

struct TaskScratch {
    phi_a: Vec<f32>,
    phi_c: Vec<f32>,
    mu: Vec<f32>,
    v: Vec<f32>,
    d_mu: Vec<f32>,
    d_v: Vec<f32>,
    /// A trained critic's value-loss gradient for this task's rows (which
    /// are contiguous in the minibatch), in row order.
    d_v_rows: Vec<f32>,
    /// This task's partial gradient over the trainable buffer.
    grad: Vec<f32>,
    d_std: Vec<f64>,
    sums: LossSums,
}

/// RANDPOL's critic.
enum Critic {
    /// The paper's: frozen random features under a linear readout, the
    /// features of every rollout sample kept.
    Features {
        features: RandomFeatures,
        /// Offsets of the readout in `params`.
        w: usize,
        b: usize,
        /// `[S, F]`.
        kept: Vec<f32>,
        act_ws: MlpWorkspace,
    },
    /// Trained end to end on the stored critic observations.
    Trained(TrainedCritic),
}

struct TrainedCritic {
    net: Mlp,
    act_ws: MlpWorkspace,
    mb_ws: MlpWorkspace,
    mb_in: Vec<f32>,
    d_v: Vec<f32>,
}

pub struct RandomFeatureActorCritic {
    shape: ModelShape,
    layout: ParamLayout,
    frozen_layout: ParamLayout,
    params: Vec<f32>,
    grads: Vec<f32>,
    frozen: Vec<f32>,
    pub actor_features: RandomFeatures,
    critic: Critic,
    /// Offsets in `params`.
    actor_w: usize,
    actor_b: usize,
    /// Features kept for every rollout sample, `[S, F]`.
    pub kept_actor: Vec<f32>,
    act_actor_ws: MlpWorkspace,
    scratch: Vec<TaskScratch>,
    natural: super::natural::NaturalPreconditioner,
}

impl RandomFeatureActorCritic {
    pub fn new(cfg: &ModelConfig, shape: ModelShape, seed: u64) -> Self {
        let trained_critic = cfg.randpol_critic == RandpolCritic::Mlp;
        let mut frozen_layout = ParamLayout::default();
        let mut adims = vec![shape.obs_dim];
        adims.extend(&cfg.actor_hidden);
        let mut cdims = vec![shape.critic_in_dim];
        cdims.extend(&cfg.critic_hidden);
        let actor_net = Mlp::register(
            &mut frozen_layout,
            "actor_features",
            &adims,
            cfg.activation,
            cfg.feature_output_activation,
        );
        let critic_net = (!trained_critic).then(|| {
            Mlp::register(
                &mut frozen_layout,
                "critic_features",
                &cdims,
                cfg.activation,
                cfg.feature_output_activation,
            )
        });
        let mut frozen = vec![0.0f32; frozen_layout.total];
        let mut rng = stream(seed, Stream::FrozenFeatures);
        let critic_scale = cfg
            .critic_feature_init_scale
            .unwrap_or(cfg.feature_init_scale);
        for (net, scale) in [
            (Some(&actor_net), cfg.feature_init_scale),
            (critic_net.as_ref(), critic_scale),
        ] {
            let Some(net) = net else { continue };
            net.init_uniform_fan_in(&mut rng, &mut frozen, scale as f32);
            if cfg.feature_bias_init == BiasInit::Zero {
                // Drawn and then zeroed, so the weights are the same draw
                // whichever bias init is chosen.
                net.zero_biases(&mut frozen);
            }
        }
        let fa = actor_net.out_dim();
        let a = shape.action_dim;

        let mut layout = ParamLayout::default();
        let actor_w = layout.push("actor.readout.weight", &[a, fa]);
        let actor_b = layout.push("actor.readout.bias", &[a]);
        let (std_name, std_init) = crate::nn::gaussian::std_tensor(cfg);
        let std_off = layout.push(std_name, &[a]);
        let critic = match critic_net {
            Some(net) => {
                let fc = net.out_dim();
                Critic::Features {
                    w: layout.push("critic.readout.weight", &[1, fc]),
                    b: layout.push("critic.readout.bias", &[1]),
                    act_ws: net.workspace(shape.act_batch),
                    kept: vec![0.0; shape.rollout_samples * fc],
                    features: RandomFeatures { net },
                }
            }
            None => {
                cdims.push(1);
                let net = Mlp::register(&mut layout, "critic", &cdims, cfg.activation, false);
                Critic::Trained(TrainedCritic {
                    act_ws: net.workspace(shape.act_batch),
                    mb_ws: net.workspace(shape.minibatch),
                    mb_in: vec![0.0; shape.minibatch * shape.critic_in_dim],
                    d_v: vec![0.0; shape.minibatch],
                    net,
                })
            }
        };
        let mut params = vec![0.0f32; layout.total];
        let mut rng = stream(seed, Stream::TrainableInit);
        {
            let (w, b) = params.split_at_mut(actor_b);
            init_uniform_fan_in(&mut rng, &mut w[actor_w..], &mut b[..a], fa, 1.0);
        }
        if cfg.readout_init == ReadoutInit::Zero {
            params[actor_w..actor_b + a].fill(0.0);
        }
        // Critic features per row in the fused chunks (none for a trained critic).
        let fc = match &critic {
            Critic::Features { features, w, b, .. } => {
                let fc = features.dim();
                let (wp, bp) = params.split_at_mut(*b);
                init_uniform_fan_in(&mut rng, &mut wp[*w..], &mut bp[..1], fc, 1.0);
                if cfg.readout_init == ReadoutInit::Zero {
                    params[*w..*w + fc].fill(0.0);
                    params[*b] = 0.0;
                }
                fc
            }
            Critic::Trained(tc) => {
                tc.net.init_uniform_fan_in(&mut rng, &mut params, 1.0);
                0
            }
        };
        params[std_off..std_off + a].fill(std_init);
        let scratch = (0..TASKS)
            .map(|_| TaskScratch {
                phi_a: vec![0.0; CHUNK * fa],
                phi_c: vec![0.0; CHUNK * fc],
                mu: vec![0.0; CHUNK * a],
                v: vec![0.0; CHUNK],
                d_mu: vec![0.0; CHUNK * a],
                d_v: vec![0.0; CHUNK],
                d_v_rows: Vec::with_capacity(shape.minibatch.div_ceil(TASKS) + CHUNK),
                grad: vec![0.0; layout.total],
                d_std: vec![0.0; a],
                sums: LossSums::default(),
            })
            .collect();
        Self {
            act_actor_ws: actor_net.workspace(shape.act_batch),
            kept_actor: vec![0.0; shape.rollout_samples * fa],
            grads: vec![0.0; layout.total],
            actor_features: RandomFeatures { net: actor_net },
            critic,
            shape,
            layout,
            frozen_layout,
            params,
            frozen,
            actor_w,
            actor_b,
            scratch,
            natural: Default::default(),
        }
    }

    fn readout_actor(&self, phi: &[f32], n: usize, mu: &mut [f32]) {
        let (a, fa) = (self.shape.action_dim, self.actor_features.dim());
        readout(
            &self.params[self.actor_w..self.actor_w + a * fa],
            &self.params[self.actor_b..self.actor_b + a],
            phi,
            n,
            fa,
            mu,
        );
    }

    /// The random-feature critic's readout offsets and feature dimension.
    fn critic_readout(&self) -> Option<(usize, usize, usize)> {
        match &self.critic {
            Critic::Features { features, w, b, .. } => Some((*w, *b, features.dim())),
            Critic::Trained(_) => None,
        }
    }
}

/// Values of `n` rows of critic features under the readout at offsets
/// `w`, `b` of `params` (a free function, so a caller can hold the critic
/// mutably meanwhile).
fn readout_critic(
    params: &[f32],
    (w, b, fc): (usize, usize, usize),
    phi: &[f32],
    n: usize,
    v: &mut [f32],
) {
    readout(&params[w..w + fc], &params[b..b + 1], phi, n, fc, v);
}

/// `out[n, k] = phi[n, f] w[k, f]^T + b`.
fn readout(w: &[f32], b: &[f32], phi: &[f32], n: usize, f: usize, out: &mut [f32]) {
    let k = b.len();
    matmul(out, phi, Op::N, w, Op::T, n, f, k, false);
    for row in out[..n * k].chunks_exact_mut(k) {
        for (o, bb) in row.iter_mut().zip(b) {
            *o += bb;
        }
    }
}

impl ActorCritic for RandomFeatureActorCritic {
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
        &self.frozen
    }
    fn frozen_mut(&mut self) -> &mut [f32] {
        &mut self.frozen
    }
    fn policy_layers(&self) -> Vec<crate::nn::DenseLayer<'_>> {
        let (a, fa) = (self.shape.action_dim, self.actor_features.dim());
        let mut layers = self.actor_features.net.dense_layers(&self.frozen);
        layers.push(crate::nn::DenseLayer {
            weight: &self.params[self.actor_w..self.actor_w + a * fa],
            bias: &self.params[self.actor_b..self.actor_b + a],
            in_dim: fa,
            out_dim: a,
            activation: None,
        });
        layers
    }

    fn needs_stored_observations(&self) -> bool {
        matches!(self.critic, Critic::Trained(_))
    }

    fn act(
        &mut self,
        obs: &[f32],
        critic_in: &[f32],
        n: usize,
        mu: &mut [f32],
        values: &mut [f32],
        slot: Option<usize>,
    ) {
        let fa = self.actor_features.dim();
        self.actor_features
            .net
            .forward(&self.frozen, obs, n, &mut self.act_actor_ws);
        let phi_a = &self.act_actor_ws.outs.last().unwrap()[..n * fa];
        self.readout_actor(phi_a, n, mu);
        if let Some(t) = slot {
            let base = t * self.shape.act_batch;
            self.kept_actor[base * fa..(base + n) * fa].copy_from_slice(phi_a);
        }
        self.values(critic_in, n, values);
        if let (
            Some(t),
            Critic::Features {
                features,
                kept,
                act_ws,
                ..
            },
        ) = (slot, &mut self.critic)
        {
            let fc = features.dim();
            let base = t * self.shape.act_batch;
            kept[base * fc..(base + n) * fc]
                .copy_from_slice(&act_ws.outs.last().unwrap()[..n * fc]);
        }
    }

    fn values(&mut self, critic_in: &[f32], n: usize, values: &mut [f32]) {
        match &mut self.critic {
            Critic::Features {
                features,
                act_ws,
                w,
                b,
                ..
            } => {
                let fc = features.dim();
                features.net.forward(&self.frozen, critic_in, n, act_ws);
                let phi_c = &act_ws.outs.last().unwrap()[..n * fc];
                readout_critic(&self.params, (*w, *b, fc), phi_c, n, values);
            }
            Critic::Trained(tc) => {
                tc.net.forward(&self.params, critic_in, n, &mut tc.act_ws);
                values[..n].copy_from_slice(&tc.act_ws.outs.last().unwrap()[..n]);
            }
        }
    }

    fn mean_action(&mut self, obs: &[f32], n: usize, mu: &mut [f32]) {
        let fa = self.actor_features.dim();
        self.actor_features
            .net
            .forward(&self.frozen, obs, n, &mut self.act_actor_ws);
        let phi_a = &self.act_actor_ws.outs.last().unwrap()[..n * fa];
        self.readout_actor(phi_a, n, mu);
    }

    fn rollout_values(&mut self, st: &RolloutStorage, idx: &[u32], out: &mut [f32]) {
        match &mut self.critic {
            Critic::Features {
                features,
                kept,
                w,
                b,
                ..
            } => {
                let fc = features.dim();
                let mut phi = vec![0.0f32; CHUNK * fc];
                for (ix, o) in idx.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
                    for (r, &s) in ix.iter().enumerate() {
                        let s = s as usize;
                        phi[r * fc..(r + 1) * fc].copy_from_slice(&kept[s * fc..(s + 1) * fc]);
                    }
                    readout_critic(&self.params, (*w, *b, fc), &phi, ix.len(), o);
                }
            }
            Critic::Trained(tc) => {
                let cap = self.shape.minibatch;
                for (ix, o) in idx.chunks(cap).zip(out.chunks_mut(cap)) {
                    gather_rows(&st.critic_obs, self.shape.critic_in_dim, ix, &mut tc.mb_in);
                    tc.net
                        .forward(&self.params, &tc.mb_in, ix.len(), &mut tc.mb_ws);
                    o.copy_from_slice(&tc.mb_ws.outs.last().unwrap()[..ix.len()]);
                }
            }
        }
    }

    fn minibatch_gradients(
        &mut self,
        st: &RolloutStorage,
        idx: &[u32],
        coefs: &LossCoefs,
    ) -> LossSums {
        let (a, fa) = (self.shape.action_dim, self.actor_features.dim());
        let mb = idx.len();
        let mut std = vec![0.0f32; a];
        self.effective_std(&mut std);
        // A trained critic runs its forward pass over the whole minibatch
        // first; the fused chunks then read its values.
        if let Critic::Trained(tc) = &mut self.critic {
            gather_rows(&st.critic_obs, self.shape.critic_in_dim, idx, &mut tc.mb_in);
            tc.net.forward(&self.params, &tc.mb_in, mb, &mut tc.mb_ws);
        }
        let n_chunks = mb.div_ceil(CHUNK);
        let per_task = n_chunks.div_ceil(TASKS);
        let mut scratch = std::mem::take(&mut self.scratch);
        let this = &*self;
        let readout_c = this.critic_readout();
        let (aw, ab) = (self.actor_w, self.actor_b);
        scratch.par_iter_mut().enumerate().for_each(|(task, s)| {
            s.grad.fill(0.0);
            s.d_std.fill(0.0);
            s.d_v_rows.clear();
            s.sums = LossSums::default();
            for chunk in task * per_task..((task + 1) * per_task).min(n_chunks) {
                let lo = chunk * CHUNK;
                let hi = (lo + CHUNK).min(mb);
                let ix = &idx[lo..hi];
                let n = ix.len();
                for (r, &smp) in ix.iter().enumerate() {
                    let smp = smp as usize;
                    s.phi_a[r * fa..(r + 1) * fa]
                        .copy_from_slice(&this.kept_actor[smp * fa..(smp + 1) * fa]);
                }
                this.readout_actor(&s.phi_a, n, &mut s.mu);
                match &this.critic {
                    Critic::Features { kept, .. } => {
                        let (cw, cb, fc) =
                            readout_c.expect("a random-feature critic has a readout");
                        for (r, &smp) in ix.iter().enumerate() {
                            let smp = smp as usize;
                            s.phi_c[r * fc..(r + 1) * fc]
                                .copy_from_slice(&kept[smp * fc..(smp + 1) * fc]);
                        }
                        readout_critic(&this.params, (cw, cb, fc), &s.phi_c, n, &mut s.v);
                    }
                    Critic::Trained(tc) => {
                        s.v[..n].copy_from_slice(&tc.mb_ws.outs.last().unwrap()[lo..hi]);
                    }
                }
                let sums = chunk_loss_grads(
                    st,
                    ix,
                    &s.mu,
                    &s.v,
                    &std,
                    coefs,
                    &mut s.d_mu,
                    &mut s.d_v,
                    &mut s.d_std,
                );
                s.sums.add(&sums);
                // dW_actor += dmu^T phi_a ; db_actor += column sums of dmu.
                matmul(
                    &mut s.grad[aw..aw + a * fa],
                    &s.d_mu,
                    Op::T,
                    &s.phi_a,
                    Op::N,
                    a,
                    n,
                    fa,
                    true,
                );
                for row in s.d_mu[..n * a].chunks_exact(a) {
                    for (g, d) in s.grad[ab..ab + a].iter_mut().zip(row) {
                        *g += d;
                    }
                }
                match readout_c {
                    Some((cw, cb, fc)) => {
                        matmul(
                            &mut s.grad[cw..cw + fc],
                            &s.d_v,
                            Op::T,
                            &s.phi_c,
                            Op::N,
                            1,
                            n,
                            fc,
                            true,
                        );
                        s.grad[cb] += s.d_v[..n].iter().sum::<f32>();
                    }
                    None => s.d_v_rows.extend_from_slice(&s.d_v[..n]),
                }
            }
        });
        self.grads.fill(0.0);
        let mut sums = LossSums::default();
        let mut d_std = vec![0.0f64; a];
        for s in &scratch {
            for (g, p) in self.grads.iter_mut().zip(&s.grad) {
                *g += p;
            }
            for (d, p) in d_std.iter_mut().zip(&s.d_std) {
                *d += p;
            }
            sums.add(&s.sums);
        }
        if let Critic::Trained(tc) = &mut self.critic {
            // Tasks cover consecutive row ranges in task order.
            let mut at = 0;
            for s in &scratch {
                tc.d_v[at..at + s.d_v_rows.len()].copy_from_slice(&s.d_v_rows);
                at += s.d_v_rows.len();
            }
            debug_assert_eq!(at, mb);
            tc.net
                .backward_partials(&self.params, &tc.mb_in, mb, &mut tc.mb_ws, &tc.d_v, false);
            tc.net.add_gradients(&tc.mb_ws, &mut self.grads);
        }
        self.scratch = scratch;
        self.set_std_gradient(&d_std);
        sums
    }

    fn prepare_natural_actor(
        &mut self,
        st: &RolloutStorage,
        damping: f64,
        comm: &dyn crate::comm::Communicator,
    ) -> Result<(), String> {
        let fa = self.actor_features.dim();
        self.natural
            .prepare_across(&self.kept_actor, st.num_samples(), fa, damping, comm)
    }

    fn natural_actor_gradient(&mut self, std: &[f32]) -> (std::ops::Range<usize>, f64) {
        let a = self.shape.action_dim;
        let (aw, ab) = (self.actor_w, self.actor_b);
        let (w, b) = self.grads[aw..ab + a].split_at_mut(ab - aw);
        let quad = self.natural.apply(w, b, std);
        (aw..ab + a, quad)
    }

    fn fit_critic_ridge(
        &mut self,
        st: &RolloutStorage,
        opts: &super::ridge::RidgeOptions,
        ema: f64,
        comm: &dyn crate::comm::Communicator,
    ) -> Result<(), String> {
        let Critic::Features {
            features,
            kept,
            w,
            b,
            ..
        } = &self.critic
        else {
            return Err(
                "critic_fit = \"ridge\" needs the random-feature critic (model.randpol_critic = \"random_features\")".into(),
            );
        };
        let fc = features.dim();
        let s = st.num_samples();
        let sol = super::ridge::ridge_readout_across(
            &kept[..s * fc],
            &st.returns[..s],
            s,
            fc,
            opts,
            comm,
        )?;
        let (cw, cb) = (*w, *b);
        // The readout is linear, so blending the weights blends the values.
        let keep = (1.0 - ema) as f32;
        let take = ema as f32;
        for (p, x) in self.params[cw..cw + fc].iter_mut().zip(&sol[..fc]) {
            *p = keep * *p + take * x;
        }
        self.params[cb] = keep * self.params[cb] + take * sol[fc];
        Ok(())
    }
}
