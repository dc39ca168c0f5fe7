use std::time::Instant;
use randpol_core::linalg::{matmul, Op};
fn main() {
    let b = 24576;
    for &(i, o) in &[(45usize, 512usize), (512, 256), (256, 128), (128, 12)] {
        let x = vec![0.5f32; b * i];
        let w = vec![0.25f32; o * i];
        let mut y = vec![0f32; b * o];
        let dy = vec![0.1f32; b * o];
        let mut dw = vec![0f32; o * i];
        let mut dx = vec![0f32; b * i];
        let it = 5;
        let t = Instant::now();
        for _ in 0..it { matmul(&mut y, &x, Op::N, &w, Op::T, b, i, o, false); }
        let f = t.elapsed().as_secs_f64() / it as f64;
        let t = Instant::now();
        for _ in 0..it { matmul(&mut dw, &dy, Op::T, &x, Op::N, o, b, i, true); }
        let g = t.elapsed().as_secs_f64() / it as f64;
        let t = Instant::now();
        for _ in 0..it { matmul(&mut dx, &dy, Op::N, &w, Op::N, b, o, i, false); }
        let h = t.elapsed().as_secs_f64() / it as f64;
        let fl = 2.0 * (b * i * o) as f64 / 1e9;
        println!("{i}->{o}: fwd {:.1}ms ({:.0} GF/s)  dW {:.1}ms ({:.0})  dX {:.1}ms ({:.0})", f*1e3, fl/f, g*1e3, fl/g, h*1e3, fl/h);
    }
}
