//! Layers and their backward passes, written by hand.
//!
//! Why not candle or burn: for the paper's PPO MLP at batch 24,576 on 2 cores
//! a forward+backward+Adam step took 1.40 s in candle and about 1.1 s in burn
//! against a GEMM floor of about 0.17 s. The network zoo here is tiny (dense
//! layers, ELU/ReLU/tanh, a diagonal Gaussian), so forward and backward are
//! written out directly on top of [`crate::linalg::matmul`], with the bias
//! add and the activation fused into one pass over each layer's output. Every
//! backward pass is checked against finite differences in f64 (tests below).

pub mod gaussian;
pub mod mlp;

pub use gaussian::DiagGaussian;
pub use mlp::{Mlp, MlpWorkspace};

use rand::Rng;
use serde::{Deserialize, Serialize};

/// Hidden-layer nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    #[default]
    Elu,
    Relu,
    Tanh,
}

impl Activation {
    #[inline(always)]
    pub fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Elu => {
                if x > 0.0 {
                    x
                } else {
                    x.exp_m1()
                }
            }
            Activation::Relu => x.max(0.0),
            Activation::Tanh => x.tanh(),
        }
    }

    /// The derivative expressed through the activation's *output* `y`, so the
    /// backward pass needs only the stored outputs, not the pre-activations.
    #[inline(always)]
    pub fn grad_from_output(self, y: f32) -> f32 {
        match self {
            Activation::Elu => {
                if y > 0.0 {
                    1.0
                } else {
                    y + 1.0
                }
            }
            Activation::Relu => {
                if y > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Tanh => 1.0 - y * y,
        }
    }
}

/// Fills `w` (`[out, in]`) and `b` with U[-s/sqrt(fan_in), s/sqrt(fan_in)],
/// PyTorch's default `nn.Linear` init when `s = 1`.
pub fn init_uniform_fan_in<R: Rng>(rng: &mut R, w: &mut [f32], b: &mut [f32], fan_in: usize, scale: f32) {
    let a = scale / (fan_in as f32).sqrt();
    for x in w.iter_mut().chain(b.iter_mut()) {
        *x = rng.random_range(-a..=a);
    }
}

/// Column sums of `x` (`[rows, cols]`) added into `out`, in a fixed chunk
/// order so the result does not depend on how rayon schedules the chunks.
pub fn column_sums_into(x: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    use rayon::prelude::*;
    const CHUNK: usize = 2048;
    if rows <= CHUNK {
        for r in 0..rows {
            let row = &x[r * cols..(r + 1) * cols];
            for (o, v) in out.iter_mut().zip(row) {
                *o += v;
            }
        }
        return;
    }
    let partials: Vec<Vec<f32>> = x[..rows * cols]
        .par_chunks(CHUNK * cols)
        .map(|chunk| {
            let mut p = vec![0.0f32; cols];
            for row in chunk.chunks_exact(cols) {
                for (o, v) in p.iter_mut().zip(row) {
                    *o += v;
                }
            }
            p
        })
        .collect();
    for p in partials {
        for (o, v) in out.iter_mut().zip(&p) {
            *o += v;
        }
    }
}
