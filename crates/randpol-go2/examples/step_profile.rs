//! Where one `mj_step` of the Go2 spends its time, by MuJoCo's own stage
//! timers, for the shipped model and for edited variants of it.
//!
//! The load is the open-loop trot of `physics_options` (diagonal pairs in
//! antiphase at 2 Hz, amplitude 0.3 rad, the task's PD law), single thread.
//! MuJoCo only times its stages while `mjcb_time` is installed, so this
//! example installs a monotonic clock there; the timers themselves cost a
//! little, so compare the shares, and the steps/s of variants run together.
//!
//! ```text
//! cargo run --release -p randpol-go2 --example step_profile
//! cargo run --release -p randpol-go2 --example step_profile -- 'frictionloss="0.2"=>frictionloss="0"'
//! ```
//! Each argument is one variant: `OLD=>NEW` replaces every `OLD` in the
//! MJCF text (several edits joined by `;;`), or `terrain` for the shipped
//! model on the rough task's heightfield, trotting on its first flat, rough
//! and slope tiles of level 0 (the heightfield's prisms against the plane);
//! `terrain-uncull` the same without the heightfield pair filter
//! (`randpol_go2::env::set_hfield_culling`), `terrain-feet` with only the
//! feet colliding (what the filter could at most save in the narrow phase).

use std::sync::OnceLock;
use std::time::Instant;

use randpol_go2::mujoco_rs::mujoco_c::{self, mjtTimer};
use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{DEFAULT_POSE, GO2_XML, Go2Model};

#[path = "support/trot.rs"]
mod trot;
use trot::{pd_step, trot_target, with_edits};

static CLOCK: OnceLock<Instant> = OnceLock::new();

/// MuJoCo's timer callback: microseconds since the first call.
extern "C" fn now_us() -> f64 {
    CLOCK.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e6
}

const STAGES: [(mjtTimer, &str); 12] = [
    (mjtTimer::mjTIMER_POS_KINEMATICS, "kinematics"),
    (mjtTimer::mjTIMER_POS_INERTIA, "inertia (CRB, factor)"),
    (mjtTimer::mjTIMER_COL_BROAD, "collision broad"),
    (mjtTimer::mjTIMER_COL_NARROW, "collision narrow"),
    (mjtTimer::mjTIMER_POS_MAKE, "make constraints"),
    (mjtTimer::mjTIMER_POS_PROJECT, "project constraints"),
    (mjtTimer::mjTIMER_POSITION, "position (all)"),
    (mjtTimer::mjTIMER_VELOCITY, "velocity"),
    (mjtTimer::mjTIMER_ACTUATION, "actuation"),
    (mjtTimer::mjTIMER_CONSTRAINT, "constraint solver"),
    (mjtTimer::mjTIMER_ADVANCE, "advance (integrator)"),
    (mjtTimer::mjTIMER_STEP, "step (all)"),
];

fn profile(label: &str, xml: &str) {
    let go2 = Go2Model::from_xml_str(xml).unwrap_or_else(|e| panic!("{label}: {e}"));
    profile_model(label, &go2, [0.0; 3]);
}

/// The shipped model on the rough task's terrain, one profile per tile kind
/// at level 0 (the robot starts over that tile's spawn point).
fn profile_terrain(mode: &str) {
    let cfg = randpol_terrain::TerrainConfig::default();
    let map = randpol_terrain::TerrainMap::generate(&cfg).expect("terrain");
    let mut go2 = randpol_go2::env::terrain_model(&map).expect("terrain model");
    // terrain_model installs the filter; `terrain-uncull` times without it.
    randpol_go2::env::set_hfield_culling(mode != "terrain-uncull");
    // `terrain-prisms`: MuJoCo's own sphere-heightfield collider.
    randpol_go2::env::set_hfield_sphere_contacts(mode != "terrain-prisms");
    let feet_only = mode == "terrain-feet";
    if feet_only {
        let feet = go2.ids.foot_geoms;
        let m = &mut go2.model;
        for g in 0..m.geom_conaffinity().len() {
            if !feet.contains(&g) {
                m.geom_conaffinity_mut()[g] = 0;
            }
        }
    }
    let mut seen = Vec::new();
    for tile in map.tiles().iter().filter(|t| t.row == 0) {
        let kind = format!("{:?}", tile.kind);
        if seen.contains(&kind) {
            continue;
        }
        seen.push(kind.clone());
        profile_model(
            &format!(
                "{mode}, {kind} tile (level 0, parameter {:.3})",
                tile.parameter
            ),
            &go2,
            tile.origin,
        );
    }
}

fn profile_model(label: &str, go2: &Go2Model, origin: [f64; 3]) {
    let (m, ids) = (&go2.model, &go2.ids);
    let mut d = MjData::new(m);
    d.reset_keyframe(ids.home_key).unwrap();
    let a = ids.root_qpos_adr;
    for (q, o) in d.qpos_mut()[a..a + 3].iter_mut().zip(origin) {
        *q += o;
    }
    for _ in 0..200 {
        pd_step(&mut d, ids, &DEFAULT_POSE);
    }
    let x0 = d.qpos()[0];
    // Zero the timers after the settling steps.
    unsafe {
        for t in d.ffi_mut().timer.iter_mut() {
            t.duration = 0.0;
            t.number = 0;
        }
    }
    let (steps, mut iters, mut nefc) = (4000usize, 0usize, 0usize);
    let clock = Instant::now();
    for k in 0..steps {
        pd_step(&mut d, ids, &trot_target(k as f64 * 0.005, 2.0, 0.3));
        iters += d.solver_niter()[0] as usize;
        nefc += d.ffi().nefc as usize;
    }
    let wall = clock.elapsed().as_secs_f64();
    let timer = &d.ffi().timer;
    let step_us = timer[mjtTimer::mjTIMER_STEP as usize].duration / steps as f64;
    println!(
        "{label}\n  {:.0} steps/s, {:.2} us per mj_step by its timer, vx {:+.2} m/s, {:.1} solver iterations, {:.1} constraint rows",
        steps as f64 / wall,
        step_us,
        (d.qpos()[0] - x0) / (steps as f64 * 0.005),
        iters as f64 / steps as f64,
        nefc as f64 / steps as f64
    );
    for (stage, name) in STAGES {
        let us = timer[stage as usize].duration / steps as f64;
        println!("  {name:<24} {us:7.2} us  {:5.1}%", 100.0 * us / step_us);
    }
}

fn main() {
    unsafe {
        mujoco_c::mjcb_time = Some(now_us);
    }
    profile("shipped (assets/go2.xml)", GO2_XML);
    for arg in std::env::args().skip(1) {
        if arg.starts_with("terrain") {
            profile_terrain(&arg);
            continue;
        }
        profile(&arg, &with_edits(&arg));
    }
}
