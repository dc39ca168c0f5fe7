//! A multilayer perceptron over an external flat parameter buffer.
//!
//! Forward and backward run over blocks of rows, each block on one thread
//! with single-threaded GEMMs, so a block's activations and gradients stay in
//! L2 between a product and the elementwise pass that follows it (bias,
//! activation, activation derivative). Weight gradients are accumulated per
//! lane (one lane per worker thread, blocks dealt round-robin) and the lanes
//! are summed in lane order at the end, so a run is bit-identical for a given
//! thread count. Measured on 2 cores for the PPO actor at batch 24,576 this
//! beats whole-batch multi-threaded GEMMs followed by separate elementwise
//! passes (see `cargo run --release -p randpol-core --example mlp_probe`).

use super::Activation;
use crate::linalg::{Op, matmul_serial};
use crate::params::ParamLayout;
use rayon::prelude::*;

/// Rows per block: 256 rows of the widest PPO layer (512) are 512 KB, so a
/// block's input, output and gradient fit a 2 MB L2 together.
pub const BLOCK_ROWS: usize = 256;

/// Rows per forward block for `batch` rows on `threads` workers: at most
/// [`BLOCK_ROWS`], and small enough that every worker gets two blocks. A
/// collection step's batch is one row per env, so at 256 envs whole
/// 256-row blocks left the second of two workers idle through the policy
/// pass. Each row's result does not depend on the blocking.
fn forward_block_rows(batch: usize, threads: usize) -> usize {
    batch
        .div_ceil(2 * threads.max(1))
        .next_multiple_of(8)
        .clamp(8, BLOCK_ROWS)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LayerView {
    in_dim: usize,
    out_dim: usize,
    /// Offset of the `[out, in]` weight (PyTorch layout) in the buffer.
    w: usize,
    /// Offset of the `[out]` bias.
    b: usize,
}

/// Dense layers `dims[0] -> dims[1] -> ... -> dims[L]`; the activation follows
/// every layer except, unless `activate_output`, the last.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mlp {
    layers: Vec<LayerView>,
    pub activation: Activation,
    pub activate_output: bool,
}

/// Per-lane scratch of the backward pass.
#[derive(Debug, Default, Clone)]
struct Lane {
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
    /// This lane's weight and bias gradients over the MLP's parameter range.
    partial: Vec<f32>,
    /// Per layer, the transposed weight gradient `[in, out]` for layers that
    /// accumulate it that way (see [`transposed_weight_grad`]); empty otherwise.
    dw_t: Vec<Vec<f32>>,
}

/// Whether layer `in -> out` accumulates `dW^T = X^T dZ` instead of
/// `dW = dZ^T X`. For the narrow-input first layer (45 -> 512) the `gemm`
/// crate runs the transposed orientation about 1.7x faster (4.6-5.2 ms
/// against 7-10 ms per 24,576 rows on 2 cores, `examples/block_probe.rs`);
/// for the other PPO layers the direct one is faster.
fn transposed_weight_grad(in_dim: usize, out_dim: usize) -> bool {
    in_dim < out_dim
}

/// One layer `y = act(x W^T + b)` of a network as export sees it.
#[derive(Debug, Clone, Copy)]
pub struct DenseLayer<'a> {
    /// `[out_dim, in_dim]`, row-major (PyTorch's `Linear.weight`).
    pub weight: &'a [f32],
    pub bias: &'a [f32],
    pub in_dim: usize,
    pub out_dim: usize,
    pub activation: Option<Activation>,
}

/// Per-layer outputs kept for the backward pass, sized for a maximum batch.
#[derive(Debug, Default, Clone)]
pub struct MlpWorkspace {
    /// `outs[l]` holds layer `l`'s post-activation output `[batch, out_l]`.
    pub outs: Vec<Vec<f32>>,
    lanes: Vec<Lane>,
    /// Each layer's weight transposed to `[in, out]`: with the weight as a
    /// row-major right operand the forward product runs about 15% faster
    /// for the 512 -> 256 layer than through the `[out, in]` layout.
    w_t: Vec<Vec<f32>>,
    /// The `[out, in]` weights `w_t` was transposed from. A forward pass
    /// compares them (a sequential read) before transposing again (a
    /// strided write): a frozen random-feature net never changes, and
    /// between two updates every collection step reuses the same weights,
    /// so the transpose runs once per update instead of once per step.
    w_src: Vec<Vec<f32>>,
    /// The gradient with respect to the MLP input, when requested.
    pub d_input: Vec<f32>,
    /// Where each layer's output starts, for the forward blocks; refilled
    /// every pass (the buffers do not move between passes, but a clone's
    /// do), kept so a pass allocates nothing.
    out_ptrs: Vec<RowsPtr>,
}

/// A raw pointer that may cross threads: each task writes rows no other task touches.
#[derive(Clone, Copy, Debug)]
struct RowsPtr(*mut f32);
unsafe impl Send for RowsPtr {}
unsafe impl Sync for RowsPtr {}

impl RowsPtr {
    /// # Safety
    /// `[lo, hi)` must lie inside the buffer and no other live slice may overlap it.
    #[allow(clippy::mut_from_ref)]
    unsafe fn slice(&self, lo: usize, hi: usize) -> &mut [f32] {
        unsafe { std::slice::from_raw_parts_mut(self.0.add(lo), hi - lo) }
    }
}

impl Mlp {
    /// Registers the layers' tensors in `layout` under `prefix` (`prefix.0.weight`, ...).
    pub fn register(
        layout: &mut ParamLayout,
        prefix: &str,
        dims: &[usize],
        activation: Activation,
        activate_output: bool,
    ) -> Self {
        assert!(dims.len() >= 2, "an MLP needs an input and an output size");
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(l, d)| {
                let w = layout.push(format!("{prefix}.{l}.weight"), &[d[1], d[0]]);
                let b = layout.push(format!("{prefix}.{l}.bias"), &[d[1]]);
                LayerView {
                    in_dim: d[0],
                    out_dim: d[1],
                    w,
                    b,
                }
            })
            .collect();
        Self {
            layers,
            activation,
            activate_output,
        }
    }

    pub fn in_dim(&self) -> usize {
        self.layers[0].in_dim
    }

    pub fn out_dim(&self) -> usize {
        self.layers.last().unwrap().out_dim
    }

    pub fn num_layers(&self) -> usize {
        self.layers.len()
    }

    /// `(weight range, bias range, in, out)` of layer `l` in the buffer.
    pub fn layer_ranges(
        &self,
        l: usize,
    ) -> (std::ops::Range<usize>, std::ops::Range<usize>, usize, usize) {
        let v = self.layers[l];
        (
            v.w..v.w + v.in_dim * v.out_dim,
            v.b..v.b + v.out_dim,
            v.in_dim,
            v.out_dim,
        )
    }

    /// Draws every layer's weights and biases U[-s/sqrt(fan_in), s/sqrt(fan_in)]
    /// into `params`, layer by layer (weights, then biases).
    pub fn init_uniform_fan_in<R: rand::Rng>(&self, rng: &mut R, params: &mut [f32], scale: f32) {
        for l in 0..self.num_layers() {
            let (wr, br, fan_in, _) = self.layer_ranges(l);
            let (w, b) = params.split_at_mut(br.start);
            super::init_uniform_fan_in(rng, &mut w[wr], &mut b[..br.len()], fan_in, scale);
        }
    }

    /// Sets every layer's bias to zero.
    pub fn zero_biases(&self, params: &mut [f32]) {
        for l in 0..self.num_layers() {
            let (_, br, _, _) = self.layer_ranges(l);
            params[br].fill(0.0);
        }
    }

    /// The layers as plain dense layers over `params`, for export.
    pub fn dense_layers<'a>(&self, params: &'a [f32]) -> Vec<DenseLayer<'a>> {
        (0..self.layers.len())
            .map(|l| {
                let (w, b, in_dim, out_dim) = self.layer_ranges(l);
                DenseLayer {
                    weight: &params[w],
                    bias: &params[b],
                    in_dim,
                    out_dim,
                    activation: self.activated(l).then_some(self.activation),
                }
            })
            .collect()
    }

    /// The span of the parameter buffer this MLP's tensors occupy.
    pub fn param_range(&self) -> std::ops::Range<usize> {
        let lo = self.layers.iter().map(|l| l.w.min(l.b)).min().unwrap();
        let hi = self
            .layers
            .iter()
            .map(|l| (l.w + l.in_dim * l.out_dim).max(l.b + l.out_dim))
            .max()
            .unwrap();
        lo..hi
    }

    pub fn workspace(&self, max_batch: usize) -> MlpWorkspace {
        MlpWorkspace {
            outs: self
                .layers
                .iter()
                .map(|l| vec![0.0; max_batch * l.out_dim])
                .collect(),
            lanes: Vec::new(),
            w_t: self
                .layers
                .iter()
                .map(|l| vec![0.0; l.in_dim * l.out_dim])
                .collect(),
            w_src: vec![Vec::new(); self.layers.len()],
            d_input: Vec::new(),
            out_ptrs: Vec::with_capacity(self.layers.len()),
        }
    }

    fn activated(&self, l: usize) -> bool {
        l + 1 < self.layers.len() || self.activate_output
    }

    /// Runs `batch` rows of `x` through the network; the output is
    /// `ws.outs.last()[..batch * out_dim]`.
    pub fn forward(&self, params: &[f32], x: &[f32], batch: usize, ws: &mut MlpWorkspace) {
        assert!(x.len() >= batch * self.in_dim());
        for (l, v) in self.layers.iter().enumerate() {
            assert!(
                ws.outs[l].len() >= batch * v.out_dim,
                "workspace sized for a smaller batch"
            );
        }
        for ((v, wt), src) in self
            .layers
            .iter()
            .zip(ws.w_t.iter_mut())
            .zip(ws.w_src.iter_mut())
        {
            let w = &params[v.w..v.w + v.in_dim * v.out_dim];
            if src.as_slice() == w {
                continue;
            }
            for o in 0..v.out_dim {
                for i in 0..v.in_dim {
                    wt[i * v.out_dim + o] = w[o * v.in_dim + i];
                }
            }
            src.clear();
            src.extend_from_slice(w);
        }
        let w_t = &ws.w_t;
        ws.out_ptrs.clear();
        ws.out_ptrs
            .extend(ws.outs.iter_mut().map(|o| RowsPtr(o.as_mut_ptr())));
        let outs = &ws.out_ptrs;
        let block = forward_block_rows(batch, rayon::current_num_threads());
        let n_blocks = batch.div_ceil(block);
        (0..n_blocks).into_par_iter().for_each(|blk| {
            let lo = blk * block;
            let hi = (lo + block).min(batch);
            let rows = hi - lo;
            for (l, v) in self.layers.iter().enumerate() {
                // SAFETY: block `blk` alone touches rows [lo, hi) of every layer output.
                let out = unsafe { outs[l].slice(lo * v.out_dim, hi * v.out_dim) };
                let input: &[f32] = if l == 0 {
                    &x[lo * v.in_dim..hi * v.in_dim]
                } else {
                    unsafe { outs[l - 1].slice(lo * v.in_dim, hi * v.in_dim) }
                };
                matmul_serial(
                    out,
                    input,
                    Op::N,
                    &w_t[l],
                    Op::N,
                    rows,
                    v.in_dim,
                    v.out_dim,
                    false,
                );
                let act = self.activated(l).then_some(self.activation);
                bias_activation(out, &params[v.b..v.b + v.out_dim], act);
            }
        });
    }

    /// Back-propagates `d_out` (`[batch, out_dim]`, the loss gradient with
    /// respect to the output) after a [`Mlp::forward`] on the same `x`,
    /// adding the parameter gradients into `grads`. The input gradient goes to
    /// `ws.d_input` only when `need_d_input` (the first layer's is skipped otherwise).
    pub fn backward(
        &self,
        params: &[f32],
        grads: &mut [f32],
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        d_out: &[f32],
        need_d_input: bool,
    ) {
        self.backward_partials(params, x, batch, ws, d_out, need_d_input);
        self.add_gradients(ws, grads);
    }

    /// Adds the gradients left in `ws` by [`Mlp::backward_partials`] into
    /// `grads` (the whole parameter buffer), lane by lane in lane order.
    pub fn add_gradients(&self, ws: &MlpWorkspace, grads: &mut [f32]) {
        let g = &mut grads[self.param_range()];
        for lane in &ws.lanes {
            for (o, p) in g.iter_mut().zip(&lane.partial) {
                *o += p;
            }
        }
    }

    /// The backward pass up to per-lane gradients kept in `ws`; needing no
    /// mutable access to the parameter gradients, two networks' passes can
    /// run side by side.
    pub fn backward_partials(
        &self,
        params: &[f32],
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        d_out: &[f32],
        need_d_input: bool,
    ) {
        let pr = self.param_range();
        let widest = self
            .layers
            .iter()
            .map(|l| l.out_dim.max(l.in_dim))
            .max()
            .unwrap();
        let n_lanes = rayon::current_num_threads().max(1);
        if ws.lanes.len() != n_lanes {
            ws.lanes = vec![Lane::default(); n_lanes];
        }
        for lane in &mut ws.lanes {
            lane.grad_a.resize(BLOCK_ROWS * widest, 0.0);
            lane.grad_b.resize(BLOCK_ROWS * widest, 0.0);
            lane.partial.resize(pr.len(), 0.0);
            lane.dw_t.resize(self.layers.len(), Vec::new());
            for (l, v) in self.layers.iter().enumerate() {
                let n = if transposed_weight_grad(v.in_dim, v.out_dim) {
                    v.in_dim * v.out_dim
                } else {
                    0
                };
                lane.dw_t[l].resize(n, 0.0);
            }
        }
        if need_d_input {
            ws.d_input.resize(batch * self.in_dim(), 0.0);
        }
        let d_input = RowsPtr(ws.d_input.as_mut_ptr());
        let outs = &ws.outs;
        let n_blocks = batch.div_ceil(BLOCK_ROWS);
        let last = self.layers.len() - 1;
        let out_dim = self.out_dim();
        let in_dim = self.in_dim();
        ws.lanes
            .par_iter_mut()
            .enumerate()
            .for_each(|(lane_id, lane)| {
                lane.partial.fill(0.0);
                for d in &mut lane.dw_t {
                    d.fill(0.0);
                }
                for blk in (lane_id..n_blocks).step_by(n_lanes) {
                    let lo = blk * BLOCK_ROWS;
                    let hi = (lo + BLOCK_ROWS).min(batch);
                    let rows = hi - lo;
                    lane.grad_a[..rows * out_dim]
                        .copy_from_slice(&d_out[lo * out_dim..hi * out_dim]);
                    for l in (0..=last).rev() {
                        let v = self.layers[l];
                        let dz = &mut lane.grad_a[..rows * v.out_dim];
                        let bo = v.b - pr.start;
                        let y = self
                            .activated(l)
                            .then(|| &outs[l][lo * v.out_dim..hi * v.out_dim]);
                        activation_grad_and_bias_sum(
                            dz,
                            y,
                            self.activation,
                            &mut lane.partial[bo..bo + v.out_dim],
                        );
                        let input: &[f32] = if l == 0 {
                            &x[lo * v.in_dim..hi * v.in_dim]
                        } else {
                            &outs[l - 1][lo * v.in_dim..hi * v.in_dim]
                        };
                        let wo = v.w - pr.start;
                        if transposed_weight_grad(v.in_dim, v.out_dim) {
                            // dW^T += X^T dZ over this block's rows.
                            matmul_serial(
                                &mut lane.dw_t[l],
                                input,
                                Op::T,
                                dz,
                                Op::N,
                                v.in_dim,
                                rows,
                                v.out_dim,
                                true,
                            );
                        } else {
                            // dW += dZ^T X over this block's rows.
                            matmul_serial(
                                &mut lane.partial[wo..wo + v.in_dim * v.out_dim],
                                dz,
                                Op::T,
                                input,
                                Op::N,
                                v.out_dim,
                                rows,
                                v.in_dim,
                                true,
                            );
                        }
                        if l > 0 || need_d_input {
                            // dX = dZ W
                            let w = &params[v.w..v.w + v.in_dim * v.out_dim];
                            let dx: &mut [f32] = if l == 0 {
                                // SAFETY: this block alone writes rows [lo, hi) of d_input.
                                unsafe { d_input.slice(lo * in_dim, hi * in_dim) }
                            } else {
                                &mut lane.grad_b[..rows * v.in_dim]
                            };
                            matmul_serial(
                                dx,
                                &lane.grad_a[..rows * v.out_dim],
                                Op::N,
                                w,
                                Op::N,
                                rows,
                                v.out_dim,
                                v.in_dim,
                                false,
                            );
                            if l > 0 {
                                std::mem::swap(&mut lane.grad_a, &mut lane.grad_b);
                            }
                        }
                    }
                }
                for (l, v) in self.layers.iter().enumerate() {
                    if transposed_weight_grad(v.in_dim, v.out_dim) {
                        let wo = v.w - pr.start;
                        let dst = &mut lane.partial[wo..wo + v.in_dim * v.out_dim];
                        for i in 0..v.in_dim {
                            for o in 0..v.out_dim {
                                dst[o * v.in_dim + i] += lane.dw_t[l][i * v.out_dim + o];
                            }
                        }
                    }
                }
            });
    }
}

/// `y = act(y + bias)` row by row. The activation is matched once, so each
/// inner loop is a plain vectorizable pass (a per-element `match` kept LLVM
/// from vectorizing and cost more than the GEMM itself).
fn bias_activation(y: &mut [f32], bias: &[f32], act: Option<Activation>) {
    // The build targets x86-64-v3 (8 lanes); on AVX-512 CPUs the same loop
    // compiled 16 wide halves the cost of the ELU's exponential.
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        #[target_feature(enable = "avx512f")]
        unsafe fn wide(y: &mut [f32], bias: &[f32], act: Option<Activation>) {
            bias_activation_body(y, bias, act)
        }
        // SAFETY: AVX-512F was detected just above.
        return unsafe { wide(y, bias, act) };
    }
    bias_activation_body(y, bias, act)
}

#[inline(always)]
fn bias_activation_body(y: &mut [f32], bias: &[f32], act: Option<Activation>) {
    #[inline(always)]
    fn pass(y: &mut [f32], bias: &[f32], f: impl Fn(f32) -> f32) {
        for row in y.chunks_exact_mut(bias.len()) {
            for (v, b) in row.iter_mut().zip(bias) {
                *v = f(*v + b);
            }
        }
    }
    match act {
        Some(Activation::Elu) => pass(y, bias, |x| Activation::Elu.apply(x)),
        Some(Activation::Relu) => pass(y, bias, |x| x.max(0.0)),
        Some(Activation::Tanh) => pass(y, bias, |x| x.tanh()),
        None => pass(y, bias, |x| x),
    }
}

/// `g *= act'(y)` (the activation's derivative through its output, when
/// the layer has one), then the column sums of `g` (the bias gradient)
/// added into `db`: one pass over the block instead of two.
fn activation_grad_and_bias_sum(g: &mut [f32], y: Option<&[f32]>, act: Activation, db: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx512f") {
        #[target_feature(enable = "avx512f")]
        unsafe fn wide(g: &mut [f32], y: Option<&[f32]>, act: Activation, db: &mut [f32]) {
            activation_grad_body(g, y, act, db)
        }
        // SAFETY: AVX-512F was detected just above.
        return unsafe { wide(g, y, act, db) };
    }
    activation_grad_body(g, y, act, db)
}

#[inline(always)]
fn activation_grad_body(g: &mut [f32], y: Option<&[f32]>, act: Activation, db: &mut [f32]) {
    #[inline(always)]
    fn pass(g: &mut [f32], y: &[f32], db: &mut [f32], f: impl Fn(f32) -> f32) {
        let cols = db.len();
        for (gr, yr) in g.chunks_exact_mut(cols).zip(y.chunks_exact(cols)) {
            for ((g, y), d) in gr.iter_mut().zip(yr).zip(db.iter_mut()) {
                *g *= f(*y);
                *d += *g;
            }
        }
    }
    match y {
        None => {
            let cols = db.len();
            for gr in g.chunks_exact(cols) {
                for (d, v) in db.iter_mut().zip(gr) {
                    *d += v;
                }
            }
        }
        Some(y) => match act {
            Activation::Elu => pass(g, y, db, |y| Activation::Elu.grad_from_output(y)),
            Activation::Relu => pass(g, y, db, |y| Activation::Relu.grad_from_output(y)),
            Activation::Tanh => pass(g, y, db, |y| Activation::Tanh.grad_from_output(y)),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::init_uniform_fan_in;
    use rand::SeedableRng;

    /// f64 reference forward pass of the same network.
    fn forward_f64(mlp: &Mlp, p: &[f64], x: &[f64], batch: usize) -> Vec<f64> {
        let mut cur = x.to_vec();
        for l in 0..mlp.num_layers() {
            let (wr, br, i, o) = mlp.layer_ranges(l);
            let mut next = vec![0.0; batch * o];
            for r in 0..batch {
                for j in 0..o {
                    let mut s = p[br.start + j];
                    for k in 0..i {
                        s += p[wr.start + j * i + k] * cur[r * i + k];
                    }
                    next[r * o + j] = if mlp.activated(l) {
                        match mlp.activation {
                            Activation::Elu => {
                                if s > 0.0 {
                                    s
                                } else {
                                    s.exp_m1()
                                }
                            }
                            Activation::Relu => s.max(0.0),
                            Activation::Tanh => s.tanh(),
                        }
                    } else {
                        s
                    };
                }
            }
            cur = next;
        }
        cur
    }

    fn check_backward(act: Activation, activate_output: bool) {
        let dims = [5, 7, 6, 3];
        let batch = 4;
        let mut layout = ParamLayout::default();
        let mlp = Mlp::register(&mut layout, "net", &dims, act, activate_output);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut params = vec![0.0f32; layout.total];
        for l in 0..mlp.num_layers() {
            let (wr, br, i, _) = mlp.layer_ranges(l);
            let (w, b) = params.split_at_mut(br.start);
            init_uniform_fan_in(&mut rng, &mut w[wr], &mut b[..br.len()], i, 1.0);
        }
        let x: Vec<f32> = (0..batch * 5)
            .map(|i| ((i * 7 % 11) as f32 - 5.0) * 0.3)
            .collect();
        // Loss = sum(out * c) with fixed c, so d_out = c.
        let c: Vec<f32> = (0..batch * 3).map(|i| (i as f32 * 0.7).sin()).collect();
        let mut ws = mlp.workspace(batch);
        mlp.forward(&params, &x, batch, &mut ws);
        let mut grads = vec![0.0f32; layout.total];
        mlp.backward(&params, &mut grads, &x, batch, &mut ws, &c, true);

        let p64: Vec<f64> = params.iter().map(|&v| v as f64).collect();
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let c64: Vec<f64> = c.iter().map(|&v| v as f64).collect();
        let loss = |p: &[f64], x: &[f64]| -> f64 {
            forward_f64(&mlp, p, x, batch)
                .iter()
                .zip(&c64)
                .map(|(a, b)| a * b)
                .sum()
        };
        let h = 1e-6;
        for i in 0..layout.total {
            let mut pp = p64.clone();
            pp[i] += h;
            let mut pm = p64.clone();
            pm[i] -= h;
            let fd = (loss(&pp, &x64) - loss(&pm, &x64)) / (2.0 * h);
            assert!(
                (fd - grads[i] as f64).abs() < 1e-3 * (1.0 + fd.abs()),
                "param {i}: finite difference {fd}, backward {}",
                grads[i]
            );
        }
        for i in 0..x.len() {
            let mut xp = x64.clone();
            xp[i] += h;
            let mut xm = x64.clone();
            xm[i] -= h;
            let fd = (loss(&p64, &xp) - loss(&p64, &xm)) / (2.0 * h);
            assert!(
                (fd - ws.d_input[i] as f64).abs() < 1e-3 * (1.0 + fd.abs()),
                "input {i}"
            );
        }
    }

    #[test]
    fn elu_mlp_backward_matches_finite_differences() {
        check_backward(Activation::Elu, false);
        check_backward(Activation::Elu, true);
    }

    #[test]
    fn relu_and_tanh_backward_match_finite_differences() {
        check_backward(Activation::Relu, false);
        check_backward(Activation::Tanh, true);
    }

    /// f64 reference backward: parameter gradients of sum(out * c).
    fn backward_f64(
        mlp: &Mlp,
        p: &[f64],
        x: &[f64],
        c: &[f64],
        batch: usize,
        total: usize,
    ) -> Vec<f64> {
        let mut acts = vec![x.to_vec()];
        for l in 0..mlp.num_layers() {
            let prev = acts.last().unwrap().clone();
            let (wr, br, i, o) = mlp.layer_ranges(l);
            let mut next = vec![0.0; batch * o];
            for r in 0..batch {
                for j in 0..o {
                    let mut s = p[br.start + j];
                    for k in 0..i {
                        s += p[wr.start + j * i + k] * prev[r * i + k];
                    }
                    next[r * o + j] = if mlp.activated(l) {
                        if s > 0.0 { s } else { s.exp_m1() }
                    } else {
                        s
                    };
                }
            }
            acts.push(next);
        }
        let mut g = vec![0.0; total];
        let mut d = c.to_vec();
        for l in (0..mlp.num_layers()).rev() {
            let (wr, br, i, o) = mlp.layer_ranges(l);
            if mlp.activated(l) {
                for (dv, y) in d.iter_mut().zip(&acts[l + 1]) {
                    *dv *= if *y > 0.0 { 1.0 } else { y + 1.0 };
                }
            }
            let mut dx = vec![0.0; batch * i];
            for r in 0..batch {
                for j in 0..o {
                    let dz = d[r * o + j];
                    g[br.start + j] += dz;
                    for k in 0..i {
                        g[wr.start + j * i + k] += dz * acts[l][r * i + k];
                        dx[r * i + k] += dz * p[wr.start + j * i + k];
                    }
                }
            }
            d = dx;
        }
        g
    }

    #[test]
    fn blocked_backward_matches_f64_reference_across_many_blocks() {
        // 1000 rows = several row blocks dealt over the lanes.
        let dims = [9, 33, 17, 5];
        let batch = 1000;
        let mut layout = ParamLayout::default();
        let mlp = Mlp::register(&mut layout, "net", &dims, Activation::Elu, false);
        let params: Vec<f32> = (0..layout.total)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.004)
            .collect();
        let x: Vec<f32> = (0..batch * 9)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) * 0.1)
            .collect();
        let c: Vec<f32> = (0..batch * 5)
            .map(|i| ((i * 7 % 19) as f32 - 9.0) * 0.01)
            .collect();
        let mut ws = mlp.workspace(batch);
        mlp.forward(&params, &x, batch, &mut ws);
        let mut grads = vec![0.0f32; layout.total];
        mlp.backward(&params, &mut grads, &x, batch, &mut ws, &c, false);
        let f = |v: &[f32]| v.iter().map(|&a| a as f64).collect::<Vec<f64>>();
        let want = backward_f64(&mlp, &f(&params), &f(&x), &f(&c), batch, layout.total);
        for (i, (g, w)) in grads.iter().zip(&want).enumerate() {
            assert!(
                (*g as f64 - w).abs() < 1e-3 * (1.0 + w.abs()),
                "param {i}: {g} vs {w}"
            );
        }
    }

    #[test]
    fn forward_matches_f64_reference_at_a_large_batch() {
        // Crosses the chunking thresholds of the parallel bias/activation pass.
        let dims = [45, 64, 12];
        let batch = 3000;
        let mut layout = ParamLayout::default();
        let mlp = Mlp::register(&mut layout, "net", &dims, Activation::Elu, false);
        let params: Vec<f32> = (0..layout.total)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.002)
            .collect();
        let x: Vec<f32> = (0..batch * 45)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) * 0.1)
            .collect();
        let mut ws = mlp.workspace(batch);
        mlp.forward(&params, &x, batch, &mut ws);
        let p64: Vec<f64> = params.iter().map(|&v| v as f64).collect();
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let want = forward_f64(&mlp, &p64, &x64, batch);
        for (a, b) in ws.outs[1][..batch * 12].iter().zip(&want) {
            assert!((*a as f64 - b).abs() < 1e-4);
        }
    }

    #[test]
    fn forward_blocks_give_every_worker_two() {
        assert_eq!(forward_block_rows(256, 2), 64);
        assert_eq!(forward_block_rows(1024, 2), 256);
        assert_eq!(forward_block_rows(4096, 2), 256);
        assert_eq!(forward_block_rows(100, 1), 56);
        assert_eq!(forward_block_rows(3, 2), 8);
        assert_eq!(forward_block_rows(0, 2), 8);
    }

    /// The cached transpose follows new weights, and the outputs do not
    /// depend on the thread count (the blocking follows it).
    #[test]
    fn forward_sees_new_weights_and_ignores_the_thread_count() {
        let dims = [45, 64, 12];
        let batch = 256;
        let mut layout = ParamLayout::default();
        let mlp = Mlp::register(&mut layout, "net", &dims, Activation::Elu, false);
        let mut params: Vec<f32> = (0..layout.total)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) * 0.002)
            .collect();
        let x: Vec<f32> = (0..batch * 45)
            .map(|i| ((i * 13 % 17) as f32 - 8.0) * 0.1)
            .collect();
        let run = |threads: usize, params: &[f32], ws: &mut MlpWorkspace| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| mlp.forward(params, &x, batch, ws));
            ws.outs[1][..batch * 12].to_vec()
        };
        let mut ws = mlp.workspace(batch);
        let one = run(1, &params, &mut ws);
        assert_eq!(run(2, &params, &mut ws), one);
        for p in params.iter_mut() {
            *p *= -1.5;
        }
        let changed = run(2, &params, &mut ws);
        let p64: Vec<f64> = params.iter().map(|&v| v as f64).collect();
        let x64: Vec<f64> = x.iter().map(|&v| v as f64).collect();
        let want = forward_f64(&mlp, &p64, &x64, batch);
        for (a, b) in changed.iter().zip(&want) {
            assert!((*a as f64 - b).abs() < 1e-4, "{a} vs {b}");
        }
        assert_eq!(run(1, &params, &mut mlp.workspace(batch)), changed);
    }
}
