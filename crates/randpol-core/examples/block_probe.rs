//! Single-threaded GEMM speed on row blocks, two threads in parallel (one block stream each).
use std::time::Instant;
fn mm(
    c: &mut [f32],
    a: (&[f32], isize, isize),
    b: (&[f32], isize, isize),
    m: usize,
    k: usize,
    n: usize,
    acc: bool,
) {
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            acc,
            a.0.as_ptr(),
            a.1,
            a.2,
            b.0.as_ptr(),
            b.1,
            b.2,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}
fn main() {
    let rows: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(512);
    let total = 24576;
    let blocks = total / rows;
    for &(i, o) in &[(45usize, 512usize), (512, 256), (256, 128), (128, 12)] {
        let x = vec![0.5f32; total * i];
        let w = vec![0.25f32; o * i];
        let dy = vec![0.1f32; total * o];
        let fl = 2.0 * (total * i * o) as f64 / 1e9;
        let mut res = [0.0f64; 5];
        for (op, r) in res.iter_mut().enumerate() {
            let t = Instant::now();
            for _ in 0..3 {
                rayon::scope(|s| {
                    for lane in 0..2 {
                        let (x, w, dy) = (&x, &w, &dy);
                        s.spawn(move |_| {
                            let mut y = vec![0f32; rows * o];
                            let mut dw = vec![0f32; o * i];
                            let mut dx = vec![0f32; rows * i];
                            for bidx in (lane..blocks).step_by(2) {
                                let xb = &x[bidx * rows * i..];
                                let db = &dy[bidx * rows * o..];
                                match op {
                                    0 => mm(
                                        &mut y,
                                        (xb, 1, i as isize),
                                        (w, i as isize, 1),
                                        rows,
                                        i,
                                        o,
                                        false,
                                    ),
                                    1 => mm(
                                        &mut dw,
                                        (db, o as isize, 1),
                                        (xb, 1, i as isize),
                                        o,
                                        rows,
                                        i,
                                        true,
                                    ),
                                    3 => mm(
                                        &mut y,
                                        (xb, 1, i as isize),
                                        (w, 1, o as isize),
                                        rows,
                                        i,
                                        o,
                                        false,
                                    ),
                                    4 => mm(
                                        &mut dw,
                                        (xb, i as isize, 1),
                                        (db, 1, o as isize),
                                        i,
                                        rows,
                                        o,
                                        true,
                                    ),
                                    _ => mm(
                                        &mut dx,
                                        (db, 1, o as isize),
                                        (w, 1, i as isize),
                                        rows,
                                        o,
                                        i,
                                        false,
                                    ),
                                }
                            }
                        });
                    }
                });
            }
            *r = t.elapsed().as_secs_f64() / 3.0;
        }
        println!(
            "{i}->{o}: fwd {:.1}ms ({:.0})  dW {:.1}ms ({:.0})  dX {:.1}ms ({:.0}) fwd-Wt {:.1}ms ({:.0}) dWt {:.1}ms ({:.0})",
            res[0] * 1e3,
            fl / res[0],
            res[1] * 1e3,
            fl / res[1],
            res[2] * 1e3,
            fl / res[2],
            res[3] * 1e3,
            fl / res[3],
            res[4] * 1e3,
            fl / res[4]
        );
    }
}
