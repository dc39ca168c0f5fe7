use std::time::Instant;
fn mm(c: &mut [f32], a: &[f32], a_cs: isize, a_rs: isize, b: &[f32], b_cs: isize, b_rs: isize, m: usize, k: usize, n: usize, acc: bool, par: gemm::Parallelism) {
    unsafe { gemm::gemm(m, n, k, c.as_mut_ptr(), 1, n as isize, acc, a.as_ptr(), a_cs, a_rs, b.as_ptr(), b_cs, b_rs, 1.0f32, 1.0f32, false, false, false, par); }
}
fn main() {
    let b = 24576;
    for &(i, o) in &[(45usize, 512usize), (512, 256), (256, 128), (128, 12)] {
        let x = vec![0.5f32; b * i];
        let dy = vec![0.1f32; b * o];
        let it = 5;
        let fl = 2.0 * (b * i * o) as f64 / 1e9;
        // split k in two halves, each single-threaded
        let mut p0 = vec![0f32; o * i];
        let mut p1 = vec![0f32; o * i];
        let t = Instant::now();
        let h = b / 2;
        for _ in 0..it {
            rayon::join(
                || mm(&mut p0, &dy, o as isize, 1, &x, 1, i as isize, o, h, i, false, gemm::Parallelism::None),
                || mm(&mut p1, &dy[h * o..], o as isize, 1, &x[h * i..], 1, i as isize, o, h, i, false, gemm::Parallelism::None),
            );
        }
        let g = t.elapsed().as_secs_f64() / it as f64;
        // single thread full
        let t = Instant::now();
        for _ in 0..it { mm(&mut p0, &dy, o as isize, 1, &x, 1, i as isize, o, b, i, false, gemm::Parallelism::None); }
        let s = t.elapsed().as_secs_f64() / it as f64;
        println!("{i}->{o}: split-k 2x1thr {:.1}ms ({:.0})  1thr {:.1}ms ({:.0})", g*1e3, fl/g, s*1e3, fl/s);
    }
}
