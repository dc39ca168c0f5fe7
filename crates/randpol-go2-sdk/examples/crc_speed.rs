//! Times the LowCmd and LowState CRC (fill_crc), for the 1 kHz loops'
//! budget: `cargo run --release -p randpol-go2-sdk --example crc_speed`.
use randpol_go2_sdk::{LowCmd, LowState};
use std::time::Instant;

fn main() {
    let n = 20_000;
    let mut cmd = LowCmd::stop();
    let t = Instant::now();
    for i in 0..n {
        cmd.motor_cmd[0].q = i as f32;
        cmd.fill_crc();
    }
    let per_cmd = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    let mut state = LowState::default();
    let t = Instant::now();
    for i in 0..n {
        state.tick = i;
        state.fill_crc();
    }
    let per_state = t.elapsed().as_secs_f64() / n as f64 * 1e6;
    println!(
        "fill_crc: LowCmd {per_cmd:.2} us, LowState {per_state:.2} us ({})",
        cmd.crc ^ state.crc
    );
}
