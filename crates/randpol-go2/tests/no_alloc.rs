//! Stepping allocates nothing: a counting global allocator watches 500
//! steps (with resets, pushes and command resampling) after a warm-up.
//! Its own test binary, so no other test's allocations are counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use randpol_core::env::VecEnv;
use randpol_go2::{Go2TaskConfig, Go2VecEnv, TaskVariant};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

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
    for _ in 0..30 {
        env.step(&actions);
    }
    let steps = 500;
    let before = ALLOCS.load(Ordering::Relaxed);
    for _ in 0..steps {
        env.step(&actions);
    }
    let n = ALLOCS.load(Ordering::Relaxed) - before;
    println!("{:?}: {n} allocations in {steps} steps", cfg.variant);
    // The one allocation left is not ours: each step enters the rayon pool
    // once, through its injector queue, which links in a new block every 63
    // jobs. Anything per env or per step would show as hundreds here.
    assert!(n <= steps / 63 + 2, "{n} allocations in {steps} steps");
}
