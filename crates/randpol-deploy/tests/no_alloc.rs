//! A control tick allocates nothing: a counting global allocator (stats_alloc) watches
//! ticks through every mode, the safety rules, the event drain and the log
//! line after a warm-up. Its own test binary, so no other test's
//! allocations are counted.

use stats_alloc::{INSTRUMENTED_SYSTEM, StatsAlloc};
use std::alloc::System;
use std::io;
use std::time::Duration;

use randpol_deploy::{
    Controller, ControllerConfig, CsvLog, InputEvent, Mode, Policy, PolicyError, Request,
};
use randpol_go2_sdk::{Buttons, DeployConfig, Gamepad, LowState};

// Counts every thread's allocations (rayon's workers included).
#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Allocations (and reallocations) since the start of the program.
fn allocations() -> usize {
    let s = GLOBAL.stats();
    s.allocations + s.reallocations
}

/// A policy that allocates nothing either: a fixed function of its input.
struct Sine;

impl Policy for Sine {
    fn act(&mut self, obs: &[f32], action: &mut [f32]) -> Result<(), PolicyError> {
        for (j, a) in action.iter_mut().enumerate() {
            *a = (obs[j] + j as f32).sin() * 0.3;
        }
        Ok(())
    }
}

fn state(t_ms: u64, buttons: Buttons, crc_ok: bool) -> LowState {
    let mut s = LowState::default();
    let phase = t_ms as f32 * 1e-3;
    s.imu_state.quaternion = [1.0, 0.01 * phase.sin(), 0.0, 0.0];
    s.imu_state.gyroscope = [0.1 * phase.cos(), 0.0, 0.2];
    for m in 0..12 {
        s.motor_state[m].q = [0.0, 0.8, -1.5][m % 3] + 0.01 * (phase + m as f32).sin();
        s.motor_state[m].dq = (phase * 3.0 + m as f32).cos();
    }
    s.wireless_remote = Gamepad {
        buttons,
        ly: 0.4,
        ..Gamepad::default()
    }
    .to_wireless_remote();
    s.fill_crc();
    if !crc_ok {
        s.crc ^= 0xff;
    }
    s
}

#[test]
fn a_tick_allocates_nothing() {
    let text = include_str!("fixtures/deploy.toml");
    let deploy = DeployConfig::from_toml_str(text, "fixtures/deploy.toml").unwrap();
    let mut c = Controller::new(&deploy, Sine, ControllerConfig::default()).unwrap();
    let mut log = CsvLog::new(io::sink(), &deploy.policy_joint_names).unwrap();
    // Every state made up front: building them is not the tick's cost.
    let script: Vec<(u64, Option<LowState>, Vec<InputEvent>)> = (0..4000u64)
        .map(|t| {
            let buttons = match t {
                100 => Buttons::L2 | Buttons::A,
                2500 => Buttons::START,
                _ => Buttons::NONE,
            };
            let s = match t {
                3000..3100 => None,
                3100..3110 => Some(state(t, buttons, false)),
                _ => Some(state(t, buttons, true)),
            };
            let inputs = match t {
                3200 => vec![InputEvent::Request(Request::Stand)],
                3300 => vec![InputEvent::Request(Request::Passive)],
                _ => vec![],
            };
            (t, s, inputs)
        })
        .collect();
    let mut modes = Vec::new();
    let mut count = |c: &mut Controller<Sine>, range: std::ops::Range<usize>| {
        let before = allocations();
        let mut events = 0;
        for (t, s, inputs) in &script[range] {
            let now = Duration::from_millis(*t);
            c.tick(now, s.as_ref(), inputs);
            events += c.drain_events().count();
            log.write_if_due(&c.log_record(now)).unwrap();
        }
        (allocations() - before, events)
    };
    let (_, warm_events) = count(&mut c, 0..50);
    modes.push(c.mode());
    let (allocs, events) = count(&mut c, 50..4000);
    modes.push(c.mode());
    assert_eq!(allocs, 0, "ticks allocated {allocs} times");
    // First state; FixStand, Walk, Damping (silence), FixStand, Passive.
    assert_eq!((warm_events, events), (1, 5));
    assert_eq!(modes, [Mode::Passive, Mode::Passive]);
    assert!(c.counters().policy_steps > 20);
    assert_eq!(c.counters().bad_crc, 10);
}
