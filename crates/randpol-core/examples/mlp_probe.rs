use randpol_core::nn::{Activation, Mlp};
use randpol_core::params::ParamLayout;
use std::time::Instant;
fn main() {
    let b = 24576;
    let mut layout = ParamLayout::default();
    let mlp = Mlp::register(
        &mut layout,
        "a",
        &[45, 512, 256, 128, 12],
        Activation::Elu,
        false,
    );
    let params: Vec<f32> = (0..layout.total)
        .map(|i| ((i % 97) as f32 - 48.0) * 0.001)
        .collect();
    let mut grads = vec![0.0f32; layout.total];
    let x: Vec<f32> = (0..b * 45).map(|i| ((i % 13) as f32 - 6.0) * 0.1).collect();
    let d: Vec<f32> = (0..b * 12).map(|i| ((i % 7) as f32 - 3.0) * 0.01).collect();
    let mut ws = mlp.workspace(b);
    for _ in 0..2 {
        mlp.forward(&params, &x, b, &mut ws);
    }
    let n = 5;
    let t = Instant::now();
    for _ in 0..n {
        mlp.forward(&params, &x, b, &mut ws);
    }
    let f = t.elapsed().as_secs_f64() / n as f64;
    let t = Instant::now();
    for _ in 0..n {
        mlp.backward(&params, &mut grads, &x, b, &mut ws, &d, false);
    }
    let g = t.elapsed().as_secs_f64() / n as f64;
    println!("forward {:.1} ms, backward {:.1} ms", f * 1e3, g * 1e3);
}
