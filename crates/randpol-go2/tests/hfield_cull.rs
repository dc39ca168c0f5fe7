//! The heightfield pair filter (`randpol_go2::env::set_hfield_culling`)
//! changes no state: the rough env steps bit for bit alike with and without
//! it. Its own test binary, because the filter is global to the process and
//! a test beside it could switch it while the other side runs.

use randpol_core::env::VecEnv;
use randpol_go2::Go2VecEnv;
use randpol_go2::config::{Go2TaskConfig, RandomizationConfig, TaskVariant};
use randpol_go2::env::{ACTION_DIM, cull_hfield_pairs, hfield_culling, set_hfield_culling};

use randpol_terrain::TerrainConfig;

fn rough(num_envs: usize) -> Go2TaskConfig {
    Go2TaskConfig {
        num_envs,
        threads: 1,
        variant: TaskVariant::Rough,
        randomization: RandomizationConfig::none(),
        // Every level of a small map, so slopes and rough tiles are walked.
        terrain: TerrainConfig {
            num_rows: 4,
            num_cols: 4,
            border_width: 2.0,
            max_init_level: 3,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Every env's qpos and qvel after `steps` steps of a fixed, leg-swinging
/// action pattern (falls and resets included).
fn trajectory(cull: bool, steps: usize) -> Vec<f64> {
    let n = 12;
    let mut env = Go2VecEnv::new(&rough(n)).unwrap();
    set_hfield_culling(cull);
    assert_eq!(hfield_culling(), cull);
    env.reset(5, true);
    let mut actions = vec![0.0f32; n * ACTION_DIM];
    let mut out = Vec::new();
    for t in 0..steps {
        for (i, a) in actions.iter_mut().enumerate() {
            *a = 0.8 * ((0.3 * t as f32) + i as f32).sin();
        }
        env.step(&actions);
        for i in 0..n {
            out.extend_from_slice(env.data(i).qpos());
            out.extend_from_slice(env.data(i).qvel());
        }
    }
    out
}

#[test]
fn the_hfield_filter_changes_no_state() {
    let without = trajectory(false, 150);
    let with = trajectory(true, 150);
    assert_eq!(without.len(), with.len());
    let first = without
        .iter()
        .zip(&with)
        .position(|(a, b)| a.to_bits() != b.to_bits());
    assert_eq!(first, None, "the states part at entry {first:?}");

    // By hand, on a robot standing on its spawn tile: the trunk is clear of
    // the terrain (dropped), a foot on the ground is not (kept), and a pair
    // MuJoCo's contype/conaffinity rule excludes (two robot geoms) is
    // dropped as MuJoCo would drop it.
    let mut env = Go2VecEnv::new(&rough(1)).unwrap();
    env.reset(1, false);
    let zeros = vec![0.0f32; ACTION_DIM];
    for _ in 0..25 {
        env.step(&zeros);
    }
    let ids = env.ids().clone();
    let (m, d) = (env.model(0).ffi(), env.data(0).ffi());
    let filter = |g1: usize, g2: usize| unsafe {
        cull_hfield_pairs(m as *const _, d as *const _ as *mut _, g1 as i32, g2 as i32)
    };
    assert_eq!(filter(ids.floor_geom, ids.trunk_geom), 1);
    assert_eq!(filter(ids.trunk_geom, ids.floor_geom), 1);
    for foot in ids.foot_geoms {
        assert_eq!(filter(ids.floor_geom, foot), 0, "foot geom {foot}");
    }
    assert_eq!(filter(ids.trunk_geom, ids.foot_geoms[0]), 1);
}
