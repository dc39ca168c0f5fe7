//! A multilayer perceptron over an external flat parameter buffer.

use super::Activation;
use crate::linalg::{Op, matmul};
use crate::params::ParamLayout;
use rayon::prelude::*;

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

/// Per-layer outputs kept for the backward pass, sized for a maximum batch.
#[derive(Debug, Default, Clone)]
pub struct MlpWorkspace {
    /// `outs[l]` holds layer `l`'s post-activation output `[batch, out_l]`.
    pub outs: Vec<Vec<f32>>,
    /// Gradient scratch, two buffers ping-ponged across layers.
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
    /// The gradient with respect to the MLP input, when requested.
    pub d_input: Vec<f32>,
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

    pub fn workspace(&self, max_batch: usize) -> MlpWorkspace {
        let widest = self
            .layers
            .iter()
            .map(|l| l.out_dim.max(l.in_dim))
            .max()
            .unwrap();
        MlpWorkspace {
            outs: self
                .layers
                .iter()
                .map(|l| vec![0.0; max_batch * l.out_dim])
                .collect(),
            grad_a: vec![0.0; max_batch * widest],
            grad_b: vec![0.0; max_batch * widest],
            d_input: Vec::new(),
        }
    }

    fn activated(&self, l: usize) -> bool {
        l + 1 < self.layers.len() || self.activate_output
    }

    /// Runs `batch` rows of `x` through the network; the output is
    /// `ws.outs.last()[..batch * out_dim]`.
    pub fn forward(&self, params: &[f32], x: &[f32], batch: usize, ws: &mut MlpWorkspace) {
        assert!(x.len() >= batch * self.in_dim());
        for l in 0..self.layers.len() {
            let v = self.layers[l];
            let (prev, rest) = ws.outs.split_at_mut(l);
            let input: &[f32] = if l == 0 { x } else { &prev[l - 1] };
            let out = &mut rest[0];
            assert!(
                out.len() >= batch * v.out_dim,
                "workspace sized for a smaller batch"
            );
            let w = &params[v.w..v.w + v.in_dim * v.out_dim];
            matmul(
                out,
                input,
                Op::N,
                w,
                Op::T,
                batch,
                v.in_dim,
                v.out_dim,
                false,
            );
            let bias = &params[v.b..v.b + v.out_dim];
            let act = if self.activated(l) {
                Some(self.activation)
            } else {
                None
            };
            bias_activation(&mut out[..batch * v.out_dim], bias, act);
        }
    }

    /// Back-propagates `d_out` (`[batch, out_dim]`, the loss gradient with
    /// respect to the output) after a [`Mlp::forward`] on the same `x`,
    /// adding the parameter gradients into `grads`. The input gradient goes to
    /// `ws.d_input` only when `need_d_input` (the first layer's is skipped otherwise).
    #[allow(clippy::too_many_arguments)]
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
        let last = self.layers.len() - 1;
        let out_dim = self.out_dim();
        ws.grad_a[..batch * out_dim].copy_from_slice(&d_out[..batch * out_dim]);
        for l in (0..=last).rev() {
            let v = self.layers[l];
            let n_out = batch * v.out_dim;
            // dZ = dY * act'(Y), in place in grad_a.
            if self.activated(l) {
                scale_by_activation_grad(
                    &mut ws.grad_a[..n_out],
                    &ws.outs[l][..n_out],
                    self.activation,
                );
            }
            let input: &[f32] = if l == 0 { x } else { &ws.outs[l - 1] };
            // dW += dZ^T X
            matmul(
                &mut grads[v.w..v.w + v.in_dim * v.out_dim],
                &ws.grad_a,
                Op::T,
                input,
                Op::N,
                v.out_dim,
                batch,
                v.in_dim,
                true,
            );
            super::column_sums_into(
                &ws.grad_a,
                batch,
                v.out_dim,
                &mut grads[v.b..v.b + v.out_dim],
            );
            if l > 0 || need_d_input {
                // dX = dZ W
                let w = &params[v.w..v.w + v.in_dim * v.out_dim];
                matmul(
                    &mut ws.grad_b,
                    &ws.grad_a,
                    Op::N,
                    w,
                    Op::N,
                    batch,
                    v.out_dim,
                    v.in_dim,
                    false,
                );
                std::mem::swap(&mut ws.grad_a, &mut ws.grad_b);
            }
        }
        if need_d_input {
            let n = batch * self.in_dim();
            ws.d_input.resize(n, 0.0);
            ws.d_input.copy_from_slice(&ws.grad_a[..n]);
        }
    }
}

/// `y = act(y + bias)` row by row, in parallel over row blocks. The
/// activation is matched once per block, so each inner loop is a plain
/// vectorizable pass (a per-element `match` kept LLVM from vectorizing and
/// cost more than the GEMM itself).
fn bias_activation(y: &mut [f32], bias: &[f32], act: Option<Activation>) {
    #[inline(always)]
    fn pass(block: &mut [f32], bias: &[f32], f: impl Fn(f32) -> f32) {
        for row in block.chunks_exact_mut(bias.len()) {
            for (v, b) in row.iter_mut().zip(bias) {
                *v = f(*v + b);
            }
        }
    }
    let cols = bias.len();
    let rows_per_task = (16384 / cols).max(1);
    y.par_chunks_mut(rows_per_task * cols)
        .for_each(|block| match act {
            Some(Activation::Elu) => pass(block, bias, |x| Activation::Elu.apply(x)),
            Some(Activation::Relu) => pass(block, bias, |x| x.max(0.0)),
            Some(Activation::Tanh) => pass(block, bias, |x| x.tanh()),
            None => pass(block, bias, |x| x),
        });
}

/// `g *= act'(y)`, the activation's derivative through its output.
fn scale_by_activation_grad(g: &mut [f32], y: &[f32], act: Activation) {
    #[inline(always)]
    fn pass(g: &mut [f32], y: &[f32], f: impl Fn(f32) -> f32) {
        for (g, y) in g.iter_mut().zip(y) {
            *g *= f(*y);
        }
    }
    g.par_chunks_mut(16384)
        .zip(y.par_chunks(16384))
        .for_each(|(g, y)| match act {
            Activation::Elu => pass(g, y, |y| Activation::Elu.grad_from_output(y)),
            Activation::Relu => pass(g, y, |y| Activation::Relu.grad_from_output(y)),
            Activation::Tanh => pass(g, y, |y| Activation::Tanh.grad_from_output(y)),
        });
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
}
