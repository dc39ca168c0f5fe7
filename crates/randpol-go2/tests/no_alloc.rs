//! Stepping allocates nothing: a counting global allocator (stats_alloc) watches 500
//! steps (with resets, pushes and command resampling) after a warm-up, each
//! followed by draining the logs, as the runner does.
//! Its own test binary, so no other test's allocations are counted.

use stats_alloc::{INSTRUMENTED_SYSTEM, StatsAlloc};
use std::alloc::System;

use randpol_core::env::{EpisodeExtras, VecEnv};
use randpol_go2::{Go2TaskConfig, Go2VecEnv, TaskVariant};

// Counts every thread's allocations (rayon's workers included).
#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Allocations (and reallocations) since the start of the program.
fn allocations() -> usize {
    let s = GLOBAL.stats();
    s.allocations + s.reallocations
}

#[test]
fn stepping_allocates_nothing() {
    let flat = Go2TaskConfig {
        num_envs: 16,
        threads: 2,
        episode_length_s: 0.5,
        ..Default::default()
    };
    count_allocations(flat.clone());
    // The rough variant adds the terrain curriculum to every reset.
    let mut rough = flat;
    rough.variant = TaskVariant::Rough;
    rough.terrain.num_rows = 3;
    rough.terrain.num_cols = 4;
    rough.terrain.border_width = 2.0;
    count_allocations(rough);
}

fn count_allocations(mut cfg: Go2TaskConfig) {
    cfg.commands.resampling_time_s = 0.1;
    cfg.randomization.push_interval_s = [0.04, 0.1];
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(1, true);
    let actions: Vec<f32> = (0..16 * 12).map(|k| (k as f32 * 0.7).sin()).collect();
    // The runner's extras live for an iteration: their keys are added once
    // (here, in the warm-up; every tile kind sees an episode end by then).
    let mut extras = EpisodeExtras::default();
    for _ in 0..60 {
        env.step(&actions);
        env.drain_extras(&mut extras);
    }
    let steps = 500;
    let before = allocations();
    for _ in 0..steps {
        env.step(&actions);
        env.drain_extras(&mut extras);
    }
    let n = allocations() - before;
    println!("{:?}: {n} allocations in {steps} steps", cfg.variant);
    // The one allocation left is not ours: each step enters the rayon pool
    // once, through its injector queue, which links in a new block every 63
    // jobs. Anything per env or per step would show as hundreds here.
    assert!(n <= steps / 63 + 2, "{n} allocations in {steps} steps");
}
