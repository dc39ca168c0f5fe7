//! The `randpol` run layer: configs and presets, the task registry, the
//! training loop around the core's runner, the benchmarks and the report.
//! `main.rs` only parses the command line and calls into here.

pub mod bench;
pub mod bench_scale;
pub mod config;
pub mod console;
pub mod eval;
pub mod export;
pub mod interrupt;
pub mod launch;
pub mod metrics;
pub mod play;
pub mod report;
pub mod sim;
pub mod sim2sim;
pub mod sweep;
pub mod tasks;
pub mod tensorboard;
pub mod train;

/// `1234567` -> `"1,234,567"`.
pub fn group_thousands(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}
