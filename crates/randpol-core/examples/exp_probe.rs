use randpol_core::nn::{Activation, fast_exp};
use std::time::Instant;
#[inline(never)]
fn elu_pass(v: &mut [f32]) { for x in v.iter_mut() { *x = Activation::Elu.apply(*x); } }
#[inline(never)]
fn exp_pass(v: &mut [f32]) { for x in v.iter_mut() { *x = fast_exp(*x); } }
#[inline(never)]
fn relu_pass(v: &mut [f32]) { for x in v.iter_mut() { *x = x.max(0.0); } }
fn main() {
    let n = 12_582_912;
    let mut v: Vec<f32> = (0..n).map(|i| ((i % 1000) as f32 - 500.0) * 0.01).collect();
    for (name, f) in [("elu", elu_pass as fn(&mut [f32])), ("exp", exp_pass), ("relu", relu_pass)] {
        let t = Instant::now();
        for _ in 0..5 { f(&mut v); for (i, x) in v.iter_mut().enumerate().step_by(97) { *x = (i % 10) as f32 - 5.0; } }
        println!("{name}: {:.2} ms per pass", t.elapsed().as_secs_f64() * 1e3 / 5.0);
    }
}
