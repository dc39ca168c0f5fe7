//! Single-threaded GEMM speed of the `gemm` crate (through `linalg::matmul_serial`,
//! as `Mlp` calls it) against faer's matmul
//! (private-gemm-x86 kernels on AVX-512) for the PPO layers' block products,
//! two lanes in parallel as `Mlp` runs them:
//! `cargo run --release -p randpol-core --example faer_probe -- [ROWS]`.
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use randpol_core::linalg::{Op, matmul_serial};
use std::time::Instant;

/// Row-major `[rows, cols]` at `p` (transposed: `[cols, rows]` stored).
fn view<'a>(p: &'a [f32], rows: usize, cols: usize, t: bool) -> MatRef<'a, f32> {
    let (rs, cs) = if t {
        (1, rows as isize)
    } else {
        (cols as isize, 1)
    };
    unsafe { MatRef::from_raw_parts(p.as_ptr(), rows, cols, rs, cs) }
}

fn view_mut<'a>(p: &'a mut [f32], rows: usize, cols: usize) -> MatMut<'a, f32> {
    unsafe { MatMut::from_raw_parts_mut(p.as_mut_ptr(), rows, cols, cols as isize, 1) }
}

/// `c[m,n] (+)= op(a)[m,k] op(b)[k,n]` through one of the two libraries.
#[allow(clippy::too_many_arguments)]
fn mm(
    faer_lib: bool,
    c: &mut [f32],
    a: &[f32],
    ta: bool,
    b: &[f32],
    tb: bool,
    m: usize,
    k: usize,
    n: usize,
    acc: bool,
) {
    if faer_lib {
        matmul(
            view_mut(c, m, n),
            if acc { Accum::Add } else { Accum::Replace },
            view(a, m, k, ta),
            view(b, k, n, tb),
            1.0f32,
            Par::Seq,
        );
    } else {
        let op = |t: bool| if t { Op::T } else { Op::N };
        matmul_serial(c, a, op(ta), b, op(tb), m, k, n, acc);
    }
}

fn main() {
    let rows: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(256);
    let total = 24576;
    let blocks = total / rows;
    println!("blocks of {rows} rows over {total}, two lanes; GFLOPS (gemm / faer)");
    for &(i, o) in &[(45usize, 512usize), (512, 256), (256, 128), (128, 12)] {
        let x: Vec<f32> = (0..total * i).map(|j| (j % 7) as f32 * 0.1).collect();
        let wt: Vec<f32> = (0..o * i).map(|j| (j % 5) as f32 * 0.01).collect();
        // The `[out, in]` weight, as the backward pass multiplies it.
        let w: Vec<f32> = (0..o * i).map(|j| (j % 3) as f32 * 0.01).collect();
        let dy: Vec<f32> = (0..total * o).map(|j| (j % 3) as f32 * 0.1).collect();
        let fl = 2.0 * (total * i * o) as f64 / 1e9;
        let mut line = format!("{i:>4}->{o:<4}");
        // op 0: forward x wt; 1: dW = dy^T x; 2: dW^T = x^T dy; 3: dX = dy w.
        for (op, name) in ["fwd", "dW", "dWt", "dX"].iter().enumerate() {
            let mut res = [0.0f64; 2];
            for (lib, r) in res.iter_mut().enumerate() {
                let run = || {
                    rayon::scope(|s| {
                        for lane in 0..2 {
                            let (x, wt, w, dy) = (&x, &wt, &w, &dy);
                            s.spawn(move |_| {
                                let mut y = vec![0f32; rows * o];
                                let mut dw = vec![0f32; o * i];
                                let mut dx = vec![0f32; rows * i];
                                for b in (lane..blocks).step_by(2) {
                                    let xb = &x[b * rows * i..(b + 1) * rows * i];
                                    let db = &dy[b * rows * o..(b + 1) * rows * o];
                                    let f = lib == 1;
                                    match op {
                                        0 => mm(f, &mut y, xb, false, wt, false, rows, i, o, false),
                                        1 => mm(f, &mut dw, db, true, xb, false, o, rows, i, true),
                                        2 => mm(f, &mut dw, xb, true, db, false, i, rows, o, true),
                                        _ => mm(f, &mut dx, db, false, w, false, rows, o, i, false),
                                    }
                                }
                            });
                        }
                    })
                };
                run();
                let t = Instant::now();
                for _ in 0..5 {
                    run();
                }
                *r = fl / (t.elapsed().as_secs_f64() / 5.0);
            }
            line += &format!("  {name} {:.0}/{:.0}", res[0], res[1]);
        }
        println!("{line}");
    }
}
