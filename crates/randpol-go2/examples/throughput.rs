//! Env steps per second of [`Go2VecEnv`] (flat, zero actions) against the
//! bare physics floor on the same model and threads: `decimation` x
//! `mj_step` per env step and nothing else (no rewards, contacts scan,
//! observations, resets).
//!
//! ```text
//! cargo run --release -p randpol-go2 --example throughput -- [envs] [threads] [steps per block]
//! ```
//! The floor starts from the env's own states after a short settle. Its
//! `ctrl` must still hold the robot up, or the floor would time a collapsed
//! robot with other contacts and solver work: so it runs the same PD law
//! (12 multiply-adds per physics step, against ~15 us of `mj_step`).

use std::time::Instant;

use randpol_core::env::VecEnv;
use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{DEFAULT_POSE, Go2TaskConfig, Go2VecEnv, NUM_JOINTS, TORQUE_LIMITS};
use rayon::prelude::*;

const ROUNDS: usize = 3;

fn main() -> Result<(), String> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().map_err(|e| format!("{a}: {e}")))
        .collect::<Result<_, _>>()?;
    let envs = args.first().copied().unwrap_or(1024);
    let threads = args.get(1).copied().unwrap_or(2);
    let steps = args.get(2).copied().unwrap_or(200);

    let cfg = Go2TaskConfig {
        num_envs: envs,
        threads,
        ..Default::default()
    };
    let mut env = Go2VecEnv::new(&cfg)?;
    env.reset(1, true);
    let actions = vec![0.0f32; envs * 12];
    for _ in 0..25 {
        env.step(&actions);
    }
    let spec = MjtState::mjSTATE_INTEGRATION as u32;
    let mut datas: Vec<_> = (0..envs)
        .map(|i| {
            let src = env.data(i);
            let mut d = MjData::new(env.shared_model(i));
            d.set_state(&src.state(spec), spec).unwrap();
            d
        })
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let dec = cfg.decimation;
    let ids = env.ids().clone();
    let (kp, kd) = (cfg.kp, cfg.kd);
    let mut floor_block = || {
        let t = Instant::now();
        pool.install(|| {
            for _ in 0..steps {
                datas
                    .par_iter_mut()
                    .with_min_len(envs / (4 * threads))
                    .for_each(|d| {
                        for _ in 0..dec {
                            for i in 0..NUM_JOINTS {
                                let q = d.qpos()[ids.joint_qpos_adr[i]];
                                let qd = d.qvel()[ids.joint_dof_adr[i]];
                                let tau = kp * (DEFAULT_POSE[i] - q) - kd * qd;
                                d.ctrl_mut()[ids.actuators[i]] =
                                    tau.clamp(-TORQUE_LIMITS[i], TORQUE_LIMITS[i]);
                            }
                            d.step();
                        }
                    });
            }
        });
        (envs * steps) as f64 / t.elapsed().as_secs_f64()
    };
    // Alternating blocks, best of each: a shared machine's noise hits both.
    let (mut env_rate, mut floor_rate) = (0.0f64, 0.0f64);
    for _ in 0..ROUNDS {
        let t = Instant::now();
        for _ in 0..steps {
            env.step(&actions);
        }
        env_rate = env_rate.max((envs * steps) as f64 / t.elapsed().as_secs_f64());
        floor_rate = floor_rate.max(floor_block());
    }
    // Both should end in the same physical situation for the ratio to mean
    // anything: compare base height, contacts and solver iterations.
    let stats = |ds: &mut dyn Iterator<Item = (f64, i32, i32)>| {
        let (mut h, mut c, mut it, mut k) = (0.0, 0, 0, 0);
        for (a, b, n) in ds {
            h += a;
            c += b;
            it += n;
            k += 1;
        }
        (h / k as f64, c as f64 / k as f64, it as f64 / k as f64)
    };
    let iters = |d: &MjData<_>| d.ffi().solver_niter[0];
    let se = stats(&mut (0..envs).map(|i| {
        let d = env.data(i);
        (d.qpos()[2], d.ncon(), iters(d))
    }));
    let sf = stats(&mut datas.iter().map(|d| (d.qpos()[2], d.ncon(), iters(d))));
    println!("end state (mean base z, contacts, solver iterations): env {se:.3?}, floor {sf:.3?}");
    println!(
        "flat envs {envs} threads {threads}: env {env_rate:.0} env steps/s, floor {floor_rate:.0} \
         env steps/s ({:.0} mj_step/s), ratio {:.3}",
        floor_rate * dec as f64,
        env_rate / floor_rate
    );
    Ok(())
}
