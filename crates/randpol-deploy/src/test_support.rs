//! Shared by the unit tests: the Go2 deploy file, states as a robot would
//! publish them, and policies that do what a test says.

use randpol_go2_sdk::deploy_file::NUM_JOINTS;
use randpol_go2_sdk::{Buttons, DeployConfig, Gamepad, LowState};

use crate::policy::{Policy, PolicyError};

/// The file `randpol export` writes for the default Go2 task (randpol-go2
/// checks the fixture against the exporter).
pub const DEPLOY_TOML: &str = include_str!("../tests/fixtures/deploy.toml");

pub fn go2_deploy() -> DeployConfig {
    DeployConfig::from_toml_str(DEPLOY_TOML, "tests/fixtures/deploy.toml").unwrap()
}

/// An upright robot at rest, SDK joint `m` at `q[m]`, CRC filled.
pub fn state_at(q: [f32; NUM_JOINTS]) -> LowState {
    let mut s = LowState::default();
    s.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
    for (m, &q) in q.iter().enumerate() {
        s.motor_state[m].q = q;
    }
    s.fill_crc();
    s
}

/// A lying robot's pose (SDK order): legs folded, as after power-on.
pub const LYING: [f32; NUM_JOINTS] = [
    -0.1, 1.2, -2.7, 0.1, 1.2, -2.7, -0.1, 1.2, -2.7, 0.1, 1.2, -2.7,
];

/// `s` with the gamepad showing `buttons` and sticks `(lx, ly, rx)`, CRC
/// refilled.
pub fn with_pad(mut s: LowState, buttons: Buttons, lx: f32, ly: f32, rx: f32) -> LowState {
    s.wireless_remote = Gamepad {
        buttons,
        lx,
        ly,
        rx,
        ..Gamepad::default()
    }
    .to_wireless_remote();
    s.fill_crc();
    s
}

/// Answers call `n` with `script(n, obs)`, and remembers every observation.
pub struct ScriptedPolicy<F: FnMut(usize, &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError>> {
    pub script: F,
    pub calls: usize,
    pub seen: Vec<Vec<f32>>,
}

impl<F: FnMut(usize, &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError>> ScriptedPolicy<F> {
    pub fn new(script: F) -> Self {
        ScriptedPolicy {
            script,
            calls: 0,
            seen: Vec::new(),
        }
    }
}

impl<F: FnMut(usize, &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError>> Policy
    for ScriptedPolicy<F>
{
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), PolicyError> {
        self.seen.push(obs.to_vec());
        let a = (self.script)(self.calls, obs)?;
        self.calls += 1;
        action.copy_from_slice(&a);
        Ok(())
    }
}
