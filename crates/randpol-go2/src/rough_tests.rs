//! Tests of the rough variant: the heightfield in the model, spawning on
//! tile origins, standing on the terrain, the terrain curriculum in the env,
//! and resume.

#![allow(clippy::needless_range_loop)] // env indices address several arrays at once

use randpol_core::env::{EpisodeExtras, VecEnv};
use randpol_terrain::TerrainConfig;

use crate::config::{Go2TaskConfig, RandomizationConfig, TaskVariant};
use crate::env::*;
use crate::mujoco_rs::prelude::*;

/// A 3 x 4 map with a 2 m apron: small enough to build in milliseconds.
fn small_terrain() -> TerrainConfig {
    TerrainConfig {
        num_rows: 3,
        num_cols: 4,
        border_width: 2.0,
        max_init_level: 2,
        ..Default::default()
    }
}

fn rough(num_envs: usize) -> Go2TaskConfig {
    Go2TaskConfig {
        num_envs,
        threads: 2,
        variant: TaskVariant::Rough,
        observation_noise: false,
        randomization: RandomizationConfig::none(),
        terrain: small_terrain(),
        ..Default::default()
    }
}

#[test]
fn the_floor_is_the_terrain_heightfield() {
    let env = Go2VecEnv::new(&rough(2)).unwrap();
    let m = env.model(0);
    let floor = env.ids().floor_geom;
    assert_eq!(m.geom_type()[floor] as i32, MjtGeom::mjGEOM_HFIELD as i32);
    assert_eq!(m.nhfield(), 1);
    let map = env.terrain().unwrap();
    let hf = map.mujoco_hfield();
    assert_eq!(m.hfield_nrow()[0] as usize, hf.nrow);
    assert_eq!(m.hfield_ncol()[0] as usize, hf.ncol);
    assert_eq!(&m.hfield_data()[..hf.data.len()], &hf.data[..]);
    // The flat variant keeps its plane.
    let flat = Go2VecEnv::new(&Go2TaskConfig {
        variant: TaskVariant::Flat,
        ..rough(1)
    })
    .unwrap();
    assert_eq!(
        flat.model(0).geom_type()[flat.ids().floor_geom] as i32,
        MjtGeom::mjGEOM_PLANE as i32
    );
}

#[test]
fn robots_spawn_on_their_tiles_and_stand() {
    let n = 12;
    let mut env = Go2VecEnv::new(&rough(n)).unwrap();
    env.reset(5, false);
    let map = env.terrain().unwrap().clone();
    let levels = env.terrain_levels().unwrap().to_vec();
    assert!(levels.iter().all(|&l| l <= 2));
    assert!(levels.iter().any(|&l| l != levels[0]), "levels {levels:?}");
    for i in 0..n {
        // Columns in contiguous blocks: env i -> i * num_cols / n.
        let tile = map.tile(levels[i], i * 4 / n);
        assert_eq!(env.origin(i), tile.origin, "env {i}");
        let q = env.data(i).qpos();
        assert!((q[0] - tile.origin[0]).abs() < 1e-9);
        assert!((q[1] - tile.origin[1]).abs() < 1e-9);
    }
    let a = vec![0.0f32; n * ACTION_DIM];
    for step in 0..100 {
        env.step(&a);
        let b = env.buffers();
        assert!(
            b.terminated.iter().chain(&b.truncated).all(|&x| x == 0),
            "an episode ended at step {step}"
        );
    }
    for i in 0..n {
        let h = env.data(i).qpos()[2] - env.origin(i)[2];
        assert!(
            (0.22..=0.34).contains(&h),
            "env {i} height above its origin {h}"
        );
    }
}

#[test]
fn terrain_levels_follow_the_distance_walked() {
    let n = 16;
    let mut cfg = rough(n);
    cfg.episode_length_s = 0.1; // 5 policy steps
    cfg.commands.standing_fraction = 0.0;
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(8, false);
    let before = env.terrain_levels().unwrap().to_vec();
    // Even envs are carried 4.5 m (past half a tile); odd envs stand still
    // under a 1 m/s command, so they walk less than half of 1 m/s x 0.1 s.
    for i in 0..n {
        if i % 2 == 0 {
            let d = env.data_mut(i);
            d.qpos_mut()[1] += 4.5;
            d.forward();
        } else {
            env.set_command(i, [1.0, 0.0, 0.0]);
        }
    }
    let a = vec![0.0f32; n * ACTION_DIM];
    // A carried robot may land on a slope and fall before its time-out:
    // either way each env ends exactly one episode in these 5 steps.
    let mut ended = vec![0; n];
    let mut fell = vec![false; n];
    for _ in 0..5 {
        env.step(&a);
        let b = env.buffers();
        for i in 0..n {
            ended[i] += b.truncated[i] | b.terminated[i];
            fell[i] |= b.terminated[i] != 0;
        }
    }
    assert!(
        ended.iter().all(|&e| e == 1),
        "episodes ended per env: {ended:?}"
    );
    let after = env.terrain_levels().unwrap().to_vec();
    let map = env.terrain().unwrap().clone();
    for i in 0..n {
        if i % 2 == 0 {
            if before[i] < 2 {
                assert_eq!(after[i], before[i] + 1, "env {i} should be promoted");
            } // at the top row it is re-spread anywhere
        } else {
            assert_eq!(
                after[i],
                before[i].saturating_sub(1),
                "env {i} should be demoted"
            );
        }
        // The new episode spawns on the new tile.
        let tile = map.tile(after[i], i * 4 / n);
        assert_eq!(env.origin(i), tile.origin);
        let q = env.data(i).qpos();
        // (An env that fell early has taken a few steps since its reset.)
        assert!((q[1] - tile.origin[1]).abs() < 0.2, "env {i} y {}", q[1]);
    }
    let mut x = EpisodeExtras::default();
    env.drain_extras(&mut x);
    let mean = after.iter().sum::<usize>() as f64 / n as f64;
    assert_eq!(x.mean("Curriculum/terrain_levels"), Some(mean));
    // Per tile kind: the falls and the levels the episodes were played on.
    for kind in randpol_terrain::TileKind::ALL {
        let played: Vec<usize> = (0..n)
            .filter(|&i| map.tile(before[i], i * 4 / n).kind == kind)
            .collect();
        let falls = x.mean(&format!("Terrain/falls_{}", kind.name()));
        let level = x.mean(&format!("Terrain/level_{}", kind.name()));
        if played.is_empty() {
            assert_eq!((falls, level), (None, None), "{kind:?}");
            continue;
        }
        let k = played.len() as f64;
        let want_falls = played.iter().filter(|&&i| fell[i]).count() as f64 / k;
        let want_level = played.iter().map(|&i| before[i]).sum::<usize>() as f64 / k;
        assert_eq!(falls, Some(want_falls), "{kind:?}");
        assert_eq!(level, Some(want_level), "{kind:?}");
    }
}

#[test]
fn rough_state_resumes_bit_identically_and_checks_the_layout() {
    let cfg = Go2TaskConfig {
        num_envs: 4,
        threads: 2,
        variant: TaskVariant::Rough,
        terrain: small_terrain(),
        ..Default::default()
    };
    let roll = |env: &mut Go2VecEnv| {
        let mut out = Vec::new();
        for k in 0..40 {
            let a: Vec<f32> = (0..4 * ACTION_DIM)
                .map(|j| ((j * 7 + k * 3) % 11) as f32 / 11.0 - 0.5)
                .collect();
            env.step(&a);
            out.extend(env.buffers().obs.iter().map(|x| x.to_bits()));
        }
        out
    };
    let mut a = Go2VecEnv::new(&cfg).unwrap();
    a.reset(3, true);
    roll(&mut a);
    let text = serde_json::to_string(&a.save_state()).unwrap();
    let after_a = roll(&mut a);
    let mut b = Go2VecEnv::new(&cfg).unwrap();
    b.load_state(&serde_json::from_str(&text).unwrap()).unwrap();
    assert_eq!(a.terrain_levels(), b.terrain_levels());
    assert!(roll(&mut b) == after_a, "resumed rough run differs");

    let mut other = cfg.clone();
    other.terrain.num_cols = 5;
    let mut c = Go2VecEnv::new(&other).unwrap();
    let err = c
        .load_state(&serde_json::from_str(&text).unwrap())
        .unwrap_err();
    assert!(err.contains("terrain"), "{err}");
    let mut flat = Go2VecEnv::new(&Go2TaskConfig {
        variant: TaskVariant::Flat,
        ..cfg
    })
    .unwrap();
    let err = flat
        .load_state(&serde_json::from_str(&text).unwrap())
        .unwrap_err();
    assert!(err.contains("rough"), "{err}");
}
