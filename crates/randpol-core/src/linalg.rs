//! Dense matrix products, row-major `f32`, through the `gemm` crate.
//!
//! `gemm` is built with its `x86-v4` feature: on AVX-512 machines it then
//! reaches about 270 GFLOPS on 2 cores for the PPO layer shapes, against about
//! 165 GFLOPS with its AVX2 kernels (measured here with
//! `cargo run --release -p randpol-core --example gemm_probe`).

use std::sync::atomic::{AtomicUsize, Ordering};

static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets the number of threads GEMM may use (0 = rayon's pool size).
pub fn set_threads(n: usize) {
    THREADS.store(n, Ordering::Relaxed);
}

pub fn threads() -> usize {
    match THREADS.load(Ordering::Relaxed) {
        0 => rayon::current_num_threads(),
        n => n,
    }
}

/// How a matrix operand is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// Use the stored row-major matrix as is.
    N,
    /// Use its transpose.
    T,
}

/// `c[m, n] = (accumulate ? c : 0) + op(a)[m, k] * op(b)[k, n]`, all row-major.
///
/// With `Op::N`, `a` is stored `[m, k]`; with `Op::T` it is stored `[k, m]`.
/// Likewise `b` is `[k, n]` or, transposed, `[n, k]`.
pub fn matmul(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    m: usize,
    k: usize,
    n: usize,
    accumulate: bool,
) {
    // Threads cost more than they save on tiny products (the per-step policy
    // pass of a small env batch, the 12-wide readouts of a cache-sized chunk).
    let t = threads();
    let parallel = t > 1 && m * n * k >= 1 << 21;
    matmul_with(
        c,
        a,
        op_a,
        b,
        op_b,
        m,
        k,
        n,
        accumulate,
        parallel.then_some(t),
    );
}

/// [`matmul`] on the calling thread only, for callers that parallelize
/// over row blocks themselves.
pub fn matmul_serial(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    m: usize,
    k: usize,
    n: usize,
    accumulate: bool,
) {
    matmul_with(c, a, op_a, b, op_b, m, k, n, accumulate, None);
}

fn matmul_with(
    c: &mut [f32],
    a: &[f32],
    op_a: Op,
    b: &[f32],
    op_b: Op,
    m: usize,
    k: usize,
    n: usize,
    accumulate: bool,
    threads: Option<usize>,
) {
    assert!(c.len() >= m * n, "matmul: output too small");
    assert!(a.len() >= m * k, "matmul: lhs too small");
    assert!(b.len() >= k * n, "matmul: rhs too small");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    let (a_rs, a_cs) = match op_a {
        Op::N => (k as isize, 1isize),
        Op::T => (1isize, m as isize),
    };
    let (b_rs, b_cs) = match op_b {
        Op::N => (n as isize, 1isize),
        Op::T => (1isize, k as isize),
    };
    let par = match threads {
        Some(t) => gemm::Parallelism::Rayon(t),
        None => gemm::Parallelism::None,
    };
    // SAFETY: the asserts above bound every index the strides can reach.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            par,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], ta: bool, b: &[f32], tb: bool, m: usize, k: usize, n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = 0.0f64;
                for p in 0..k {
                    let av = if ta { a[p * m + i] } else { a[i * k + p] };
                    let bv = if tb { b[j * k + p] } else { b[p * n + j] };
                    s += av as f64 * bv as f64;
                }
                c[i * n + j] = s as f32;
            }
        }
        c
    }

    #[test]
    fn matmul_matches_naive_for_every_transpose() {
        let (m, k, n) = (7, 5, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.91).cos()).collect();
        for &ta in &[false, true] {
            for &tb in &[false, true] {
                let mut c = vec![1.0; m * n];
                matmul(
                    &mut c,
                    &a,
                    if ta { Op::T } else { Op::N },
                    &b,
                    if tb { Op::T } else { Op::N },
                    m,
                    k,
                    n,
                    true,
                );
                let want = naive(&a, ta, &b, tb, m, k, n);
                for (x, y) in c.iter().zip(&want) {
                    assert!((x - 1.0 - y).abs() < 1e-5, "{x} vs {y}");
                }
            }
        }
    }
}
