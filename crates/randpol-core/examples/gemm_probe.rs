use std::time::Instant;
fn main() {
    let threads: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(2);
    let par = if threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    for &(m, k, n) in &[
        (24576usize, 512usize, 256usize),
        (24576, 45, 512),
        (24576, 256, 128),
        (256, 24576, 512),
        (24576, 256, 512),
        (24576, 400, 12),
        (12, 24576, 400),
    ] {
        let a = vec![0.5f32; m * k];
        let b = vec![0.25f32; k * n];
        let mut c = vec![0f32; m * n];
        let iters = 10;
        let t = Instant::now();
        for _ in 0..iters {
            unsafe {
                gemm::gemm(
                    m,
                    n,
                    k,
                    c.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    a.as_ptr(),
                    1,
                    k as isize,
                    b.as_ptr(),
                    1,
                    n as isize,
                    0.0f32,
                    1.0f32,
                    false,
                    false,
                    false,
                    par,
                );
            }
        }
        let s = t.elapsed().as_secs_f64() / iters as f64;
        println!(
            "{m}x{k}x{n}: {:.2} ms  {:.1} GFLOPS",
            s * 1e3,
            2.0 * (m * k * n) as f64 / s / 1e9
        );
    }
}
