//! What a collection step's policy pass costs at RANDPOL's shapes: the
//! frozen feature networks `[45, 500, 400]` (actor) and `[critic_in, 500,
//! 400]` (critic) over one row per env, against the same rows in one batch
//! and against a single-threaded GEMM's peak on this host.
//!
//! ```text
//! cargo run --release -p randpol-core --example act_probe -- [envs] [threads] [critic_in]
//! ```

use randpol_core::linalg::{Op, matmul_serial};
use randpol_core::nn::{Activation, Mlp};
use randpol_core::params::ParamLayout;
use std::time::Instant;

fn time(mut f: impl FnMut(), reps: usize) -> f64 {
    f();
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_secs_f64() / reps as f64
}

fn main() {
    let arg = |i: usize, d: usize| {
        std::env::args()
            .nth(i)
            .map(|s| s.parse().unwrap())
            .unwrap_or(d)
    };
    let (envs, threads, critic_in) = (arg(1, 256), arg(2, 2), arg(3, 48));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut layout = ParamLayout::default();
    let actor = Mlp::register(&mut layout, "a", &[45, 500, 400], Activation::Elu, false);
    let critic = Mlp::register(
        &mut layout,
        "c",
        &[critic_in, 500, 400],
        Activation::Elu,
        false,
    );
    let params: Vec<f32> = (0..layout.total)
        .map(|i| ((i % 97) as f32 - 48.0) * 0.001)
        .collect();
    let flops = |inp: usize, rows: usize| 2.0 * rows as f64 * (inp * 500 + 500 * 400) as f64;
    for rows in [envs, envs * 50] {
        let xa: Vec<f32> = (0..rows * 45)
            .map(|i| ((i % 13) as f32 - 6.0) * 0.1)
            .collect();
        let xc: Vec<f32> = (0..rows * critic_in)
            .map(|i| ((i % 11) as f32 - 5.0) * 0.1)
            .collect();
        let (mut wa, mut wc) = (actor.workspace(rows), critic.workspace(rows));
        let reps = (20 * 256 / rows).max(2);
        let ta = pool.install(|| time(|| actor.forward(&params, &xa, rows, &mut wa), reps));
        let tc = pool.install(|| time(|| critic.forward(&params, &xc, rows, &mut wc), reps));
        println!(
            "{rows:6} rows, {threads} threads: actor {:.3} ms ({:.1} GFLOP/s), critic {:.3} ms ({:.1} GFLOP/s), {:.2} us per row for both",
            ta * 1e3,
            flops(45, rows) / ta * 1e-9,
            tc * 1e3,
            flops(critic_in, rows) / tc * 1e-9,
            (ta + tc) / rows as f64 * 1e6
        );
    }
    // One thread's GEMM at the second layer's shape, one block of rows.
    let (m, k, n) = (envs.div_ceil(2 * threads).next_multiple_of(8), 500, 400);
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0f32; m * n];
    let t = time(
        || matmul_serial(&mut c, &a, Op::N, &b, Op::N, m, k, n, false),
        200,
    );
    println!(
        "single-thread GEMM {m}x{k}x{n}: {:.3} ms, {:.1} GFLOP/s",
        t * 1e3,
        2.0 * (m * k * n) as f64 / t * 1e-9
    );
}
