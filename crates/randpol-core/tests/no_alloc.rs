//! Collection allocates nothing of ours per step: a global allocator that
//! takes a backtrace of every allocation made during one rollout's
//! collection, after a warm-up, for PPO and RANDPOL. The only allocations
//! allowed are the `gemm` crate's own: it allocates its packing buffers on
//! every product, and a product is the one thing the policy pass is. Its
//! own test binary, so no other test's allocations are seen.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use randpol_core::config::{AlgorithmConfig, AlgorithmKind, ModelConfig};
use randpol_core::runner::{OnPolicyRunner, RunnerConfig};

mod common;
use common::ToyEnv;

static WATCHING: AtomicBool = AtomicBool::new(false);
/// The innermost frames of each allocation that no `gemm` frame made.
static OURS: Mutex<Vec<String>> = Mutex::new(Vec::new());
static GEMM: Mutex<usize> = Mutex::new(0);

thread_local! {
    /// Set while this thread records an allocation, whose own allocations
    /// (the backtrace, the strings) are not watched.
    static RECORDING: Cell<bool> = const { Cell::new(false) };
}

struct Watcher;

// Counts every thread's allocations (rayon's workers included).
unsafe impl GlobalAlloc for Watcher {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // Not while panicking: the panic hook holds the backtrace lock
        // while it writes, and writing allocates.
        if WATCHING.load(Ordering::Relaxed) && !std::thread::panicking() {
            RECORDING.with(|r| {
                if !r.replace(true) {
                    record();
                    r.set(false);
                }
            });
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Watcher = Watcher;

/// A poisoned lock still counts: the allocator must not panic.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn record() {
    let trace = std::backtrace::Backtrace::force_capture().to_string();
    // A function's frame line reads "  N: path::to::function".
    let frames: Vec<&str> = trace
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with("at "))
        .collect();
    if frames.iter().any(|f| f.contains("gemm")) {
        *lock(&GEMM) += 1;
    } else {
        let ours: Vec<&str> = frames
            .iter()
            .copied()
            .filter(|f| f.contains("randpol"))
            .take(4)
            .collect();
        lock(&OURS).push(ours.join(" <- "));
    }
}

/// Our allocations and gemm's during one `collect()` of `steps` steps per
/// env, after two whole iterations have sized every buffer.
fn collect_allocations(kind: AlgorithmKind, steps: usize) -> (Vec<String>, usize) {
    let algo = AlgorithmConfig {
        kind,
        num_steps_per_env: steps,
        num_learning_epochs: 1,
        num_mini_batches: 2,
        reward_normalization: true,
        ..Default::default()
    };
    let model = ModelConfig {
        actor_hidden: vec![32, 16],
        critic_hidden: vec![32, 16],
        ..Default::default()
    };
    let runner = RunnerConfig {
        seed: 5,
        ..Default::default()
    };
    let mut r = OnPolicyRunner::new(algo, model, runner, ToyEnv::boxed()).unwrap();
    for _ in 0..2 {
        r.run_iteration().unwrap();
    }
    lock(&OURS).clear();
    *lock(&GEMM) = 0;
    WATCHING.store(true, Ordering::SeqCst);
    r.collect().unwrap();
    WATCHING.store(false, Ordering::SeqCst);
    let ours = std::mem::take(&mut *lock(&OURS));
    (ours, *lock(&GEMM))
}

#[test]
fn collection_allocates_nothing_of_ours_per_step() {
    for kind in [AlgorithmKind::Ppo, AlgorithmKind::Randpol] {
        let (ours, gemm) = collect_allocations(kind, 16);
        println!(
            "{kind:?}: 16 steps, {} allocations of ours, {gemm} of gemm",
            ours.len()
        );
        assert!(
            ours.is_empty(),
            "{kind:?}: {} allocations in 16 steps outside gemm, e.g. {:#?}",
            ours.len(),
            &ours[..ours.len().min(3)]
        );
        // The watcher sees allocations at all: the policy's products.
        assert!(gemm > 0, "{kind:?}: no allocation seen");
    }
}
