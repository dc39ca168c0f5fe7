//! The heightfield's collision: the pair filter
//! (`randpol_go2::env::set_hfield_culling`) changes no state, and with the
//! sphere-surface collider (`set_hfield_sphere_contacts`) a flat heightfield
//! holds the robot as the plane does. Their own test binary, because both
//! are global to the process and a test beside them could switch them
//! while the other side runs.

use randpol_core::env::VecEnv;
use randpol_go2::Go2VecEnv;
use randpol_go2::config::{Go2TaskConfig, RandomizationConfig, TaskVariant};
use randpol_go2::env::{
    ACTION_DIM, cull_hfield_pairs, hfield_culling, hfield_sphere_contacts, set_hfield_culling,
};

use randpol_go2::mujoco_rs::mujoco_c::mjPreContact;
use randpol_go2::mujoco_rs::prelude::*;
use randpol_terrain::{TerrainConfig, TerrainProportions};

/// The tests here switch process-wide MuJoCo hooks: one at a time.
static HOOKS: std::sync::Mutex<()> = std::sync::Mutex::new(());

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
    let _one_at_a_time = HOOKS.lock().unwrap_or_else(|e| e.into_inner());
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

/// The robot standing 2 s on `variant` (a plane, or a terrain of flat tiles
/// only): per env, base height over the spawn point, the joint positions,
/// and the feet's contacts (count, normals' z) at the end.
fn stand(variant: TaskVariant, envs: usize) -> Vec<(f64, Vec<f64>, usize, f64)> {
    let mut cfg = rough(envs);
    cfg.variant = variant;
    cfg.terrain.proportions = TerrainProportions {
        flat: 1.0,
        random_rough: 0.0,
        pyramid_slope: 0.0,
        pyramid_slope_inv: 0.0,
    };
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(3, false);
    let zeros = vec![0.0f32; envs * ACTION_DIM];
    for _ in 0..100 {
        env.step(&zeros);
    }
    let ids = env.ids().clone();
    (0..envs)
        .map(|i| {
            let d = env.data(i);
            let z = d.qpos()[ids.root_qpos_adr + 2] - env.origin(i)[2];
            let q = ids.joint_qpos_adr.iter().map(|&a| d.qpos()[a]).collect();
            let feet: Vec<_> = d
                .contact()
                .iter()
                .filter(|c| ids.foot_geoms.contains(&(c.geom1.max(c.geom2) as usize)))
                .collect();
            let min_nz = feet.iter().map(|c| c.frame[2]).fold(1.0, f64::min);
            (z, q, feet.len(), min_nz)
        })
        .collect()
}

#[test]
fn a_flat_heightfield_holds_the_robot_as_the_plane_does() {
    let _one_at_a_time = HOOKS.lock().unwrap_or_else(|e| e.into_inner());
    let envs = 8;
    let plane = stand(TaskVariant::Flat, envs);
    let hfield = stand(TaskVariant::Rough, envs);
    assert!(
        hfield_sphere_contacts(),
        "terrain models install the collider"
    );
    for (i, (p, h)) in plane.iter().zip(&hfield).enumerate() {
        // One contact per foot, straight up, at the plane's depth: the
        // states agree to rounding (MuJoCo's prisms stand the robot 0.05 mm
        // higher, from contacts with the prisms' sides).
        assert_eq!((p.2, h.2), (4, 4), "env {i}: foot contacts");
        assert!(h.3 > 1.0 - 1e-9, "env {i}: a tilted foot normal {}", h.3);
        assert!(
            (p.0 - h.0).abs() < 1e-9,
            "env {i}: base height {} on the plane, {} on the heightfield",
            p.0,
            h.0
        );
        for (a, b) in p.1.iter().zip(&h.1) {
            assert!(
                (a - b).abs() < 1e-9,
                "env {i}: joints {:?} vs {:?}",
                p.1,
                h.1
            );
        }
    }
}

/// A sphere at 300 spots over a random 9 x 9 heightfield (0.1 m cells, up
/// to 4 cm of relief), 1.5 mm into the surface beneath its centre: the
/// deepest contact of MuJoCo's prism collider and of ours agree. On a
/// non-planar cell they would not if the two split it along different
/// diagonals.
#[test]
fn the_deepest_contact_matches_mujocos_prisms() {
    let _one_at_a_time = HOOKS.lock().unwrap_or_else(|e| e.into_inner());
    let mut heights = String::new();
    let mut state = 12345u64;
    for _ in 0..81 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        heights.push_str(&format!("{} ", (state >> 40) as f64 / (1u64 << 24) as f64));
    }
    let xml = format!(
        r#"<mujoco><asset><hfield name="h" nrow="9" ncol="9" size="0.4 0.4 0.04 0.1" elevation="{heights}"/></asset>
        <worldbody><geom name="ground" type="hfield" hfield="h"/>
        <body name="ball" pos="0 0 0.2"><freejoint/><geom name="foot" type="sphere" size="0.022"/></body>
        </worldbody></mujoco>"#
    );
    let model = MjModel::from_xml_string(&xml).unwrap();
    let mut data = MjData::new(&model);
    let (hf, ball) = (0, 1);
    let ours = randpol_go2::env::hfield_sphere;
    let theirs = randpol_go2::env::mujoco_hfield_sphere().expect("MuJoCo has the collider");
    let blank = || mjPreContact {
        dist: 0.0,
        pos: [0.0; 3],
        normal: [0.0; 3],
        tangent: [0.0; 3],
    };
    let (mut a, mut b) = (vec![blank(); 50], vec![blank(); 50]);
    let sample = |r: usize, c: usize| model.hfield_data()[r * 9 + c] as f64 * 0.04;
    let mut compared = 0;
    for k in 0..300 {
        // Spots over the inner cells, the surface height by MuJoCo's split
        // (from (r, c) to (r + 1, c + 1)) under each.
        let (x, y) = (
            -0.25 + 0.5 * ((k * 37) % 300) as f64 / 300.0,
            -0.25 + 0.5 * ((k * 91) % 300) as f64 / 300.0,
        );
        let (u, v) = ((x + 0.4) / 0.1, (y + 0.4) / 0.1);
        let (c, r) = (u.floor() as usize, v.floor() as usize);
        let (u, v) = (u - c as f64, v - r as f64);
        let (h00, h10, h01, h11) = (
            sample(r, c),
            sample(r + 1, c),
            sample(r, c + 1),
            sample(r + 1, c + 1),
        );
        let h = if v >= u {
            h00 + u * (h11 - h10) + v * (h10 - h00)
        } else {
            h00 + u * (h01 - h00) + v * (h11 - h01)
        };
        // Straight above the surface point: the penetration along the
        // normal is smaller than 1.5 mm on a slope, but both measure it.
        data.qpos_mut()[..3].copy_from_slice(&[x, y, h + 0.022 - 0.0015]);
        data.forward();
        let (m, d) = (model.ffi() as *const _, data.ffi() as *const _ as *mut _);
        let na = unsafe { theirs(m, d, a.as_mut_ptr(), hf, ball, 0.0) } as usize;
        let nb = unsafe { ours(m, d, b.as_mut_ptr(), hf, ball, 0.0) } as usize;
        if nb == 0 && na == 0 {
            continue;
        }
        let deepest = |v: &[mjPreContact]| v.iter().map(|c| c.dist).fold(f64::INFINITY, f64::min);
        let (da, db) = (deepest(&a[..na]), deepest(&b[..nb]));
        assert!(
            (da - db).abs() < 2e-5,
            "spot {k} ({x:.3}, {y:.3}): MuJoCo's deepest {da:.6}, ours {db:.6} ({na} / {nb} contacts)"
        );
        assert!(
            nb <= na,
            "spot {k}: {nb} contacts where the prisms made {na}"
        );
        compared += 1;
    }
    assert!(compared > 250, "only {compared} spots touched the surface");
}
