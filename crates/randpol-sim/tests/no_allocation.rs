//! The 1 kHz loop allocates nothing: commands in (latency queue), steps,
//! noisy readings, both state messages and the scripted gamepad, counted by
//! a global allocator that notes every allocation of this test process.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

use randpol_go2_sdk::{LowCmd, LowState, SportModeState, motor};
use randpol_sim::{GamepadScript, Payload, Push, SensorNoise, SimOptions, SimRobot};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_bridge_loop_allocates_nothing_per_step() {
    let mut sim = SimRobot::new(SimOptions {
        latency_ms: 7,
        noise: SensorNoise {
            joint_pos: 0.01,
            gyro: 0.02,
            orientation: 0.01,
            foot_force: 1.0,
            ..SensorNoise::default()
        },
        payload: Payload {
            mass: 1.5,
            offset: [0.0; 3],
        },
        kp_scale: 0.8,
        joint_damping: Some(2.0),
        // Lands inside the counted steps (the first command comes at tick 0).
        push: Some(Push {
            at_s: 0.25,
            velocity: [0.0, 0.5, 0.0],
        }),
        ..SimOptions::default()
    })
    .unwrap();
    sim.set_gamepad_script(
        GamepadScript::from_toml_str(
            "[[event]]\nat = 0.1\npress = [\"L2\", \"A\"]\n[[event]]\nat = 0.3\nly = 0.5\n",
        )
        .unwrap(),
    );
    let mut cmd = LowCmd::stop();
    let (mut state, mut sport) = (LowState::default(), SportModeState::default());

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 0..500u32 {
        for m in 0..motor::NUM_LEG_MOTORS {
            let c = &mut cmd.motor_cmd[m];
            c.q = [0.0, 0.8, -1.5][m % 3];
            c.dq = 0.0;
            c.kp = 40.0 + (k % 20) as f32;
            c.kd = 4.0;
        }
        cmd.fill_crc();
        sim.apply_command(&cmd);
        if k % 3 == 0 {
            // A second command within the same millisecond.
            sim.apply_command(&cmd);
        }
        sim.step();
        sim.write_state(&mut state);
        sim.write_sport_state(&mut sport);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert!(sim.pushed(), "the push landed within the counted steps");
    assert_eq!(allocations, 0);
    assert!(state.crc_ok());
    // 7 ms of latency: the last 7 commands are still in flight.
    assert_eq!(sim.stats().applied, 500 - 7);
}
