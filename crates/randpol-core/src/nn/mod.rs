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
pub use mlp::{DenseLayer, Mlp, MlpWorkspace};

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
                // Branch-free so the loop vectorizes; exp is evaluated on
                // min(x, 0) so the unused lane never overflows.
                let e = fast_exp(x.min(0.0)) - 1.0;
                if x > 0.0 { x } else { e }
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

/// `exp(x)` for `x` in about [-87, 88], to about 2 ulp, in straight-line
/// code that LLVM vectorizes. libm's scalar `expm1f` took a third of the PPO
/// learning phase in a profile; this brings ELU down to memory speed.
/// Range reduction `x = n ln2 + r` with a two-part ln2, then Cephes' degree-6
/// polynomial for `exp(r)` on `|r| <= ln2 / 2`, then the exponent `n` added
/// into the float's bits.
#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * LOG2E + 0.5).floor();
    let r = (-n).mul_add(LN2_LO, (-n).mul_add(LN2_HI, x));
    let mut p = 1.987_569_1e-4f32;
    p = p.mul_add(r, 1.398_199_9e-3);
    p = p.mul_add(r, 8.333_452e-3);
    p = p.mul_add(r, 4.166_579_6e-2);
    p = p.mul_add(r, 1.666_666_5e-1);
    p = p.mul_add(r, 0.5);
    let e = (p * r).mul_add(r, r) + 1.0;
    // SAFETY: x is clamped, so n lies in [-126, 128] and fits an i32. The
    // unchecked conversion vectorizes; `as` (saturating) is scalarized.
    let ni: i32 = unsafe { n.to_int_unchecked() };
    let bits = ((ni + 127) as u32) << 23;
    e * f32::from_bits(bits)
}

/// Fills `w` (`[out, in]`) and `b` with U[-s/sqrt(fan_in), s/sqrt(fan_in)],
/// PyTorch's default `nn.Linear` init when `s = 1`.
pub fn init_uniform_fan_in<R: Rng>(
    rng: &mut R,
    w: &mut [f32],
    b: &mut [f32],
    fan_in: usize,
    scale: f32,
) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_f64_exp() {
        let mut worst = 0.0f64;
        for i in 0..=20000 {
            let x = -87.0 + i as f64 * (87.0 + 10.0) / 20000.0;
            let xf = x as f32;
            let want = (xf as f64).exp();
            let got = fast_exp(xf) as f64;
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
        // ELU near zero: absolute error well below f32 resolution of typical activations.
        for i in 0..1000 {
            let x = -(i as f32) * 1e-3;
            let err = (Activation::Elu.apply(x) as f64 - (x as f64).exp_m1()).abs();
            assert!(err < 2e-7, "x {x}: {err}");
        }
        assert_eq!(Activation::Elu.apply(2.5), 2.5);
    }
}
