//! Data-parallel training under a real MPI (`mpirun -np 2` over Open MPI),
//! through the binary built with the `mpi` feature: the ranks stay
//! bit-identical, a 2-rank run learns, a killed run resumes bit-identically,
//! a dead rank ends the job and leaves a valid checkpoint, and a resume
//! with another rank count goes on with a note. Built only with the
//! feature (`make test` runs it when the machine has MPI).
#![cfg(feature = "mpi")]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_randpol");

/// One MPI job at a time: Open MPI's waiting ranks spin on their core, so
/// jobs side by side on a small machine starve each other.
static ONE_JOB: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_job() -> std::sync::MutexGuard<'static, ()> {
    ONE_JOB.lock().unwrap_or_else(|e| e.into_inner())
}

/// `mpirun -np N randpol ARGS`, as root where need be, one slot per rank
/// whatever the core count, and the shared-memory transport without
/// cross-process memory attach (containers often forbid ptrace).
fn mpirun(np: usize, args: &[&str]) -> Command {
    let mut c = Command::new("mpirun");
    c.args(["--oversubscribe", "-np", &np.to_string(), BIN])
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none");
    c
}

fn run(mut c: Command) -> Output {
    c.output()
        .expect("mpirun (Open MPI's openmpi-bin) must be installed")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(o: Output) -> String {
    let t = text(&o);
    assert!(o.status.success(), "mpirun failed ({}):\n{t}", o.status);
    t
}

/// Pendulum RANDPOL, 32 envs per rank (64 in all, the preset's total), one
/// worker thread per rank.
fn train_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "train",
        "--preset",
        "pendulum-randpol",
        "--set",
        "task.num_envs=32",
        "--set",
        "runner.threads=1",
        "--out",
        out,
    ];
    v.extend_from_slice(extra);
    v
}

/// A safetensors file: its tensors' raw bytes by name, and the run state.
struct Ckpt {
    tensors: BTreeMap<String, Vec<u8>>,
    state: serde_json::Map<String, serde_json::Value>,
}

fn read_ckpt(path: &Path) -> Ckpt {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let n = u64::from_le_bytes(b[..8].try_into().unwrap()) as usize;
    let header: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&b[8..8 + n]).unwrap();
    let data = &b[8 + n..];
    let mut tensors = BTreeMap::new();
    let mut state = serde_json::Map::new();
    for (k, v) in header {
        if k == "__metadata__" {
            state = serde_json::from_str(v["state"].as_str().unwrap()).unwrap();
            continue;
        }
        let o = v["data_offsets"].as_array().unwrap();
        let (s, e) = (
            o[0].as_u64().unwrap() as usize,
            o[1].as_u64().unwrap() as usize,
        );
        tensors.insert(k, data[s..e].to_vec());
    }
    Ckpt { tensors, state }
}

fn ckpt(dir: &Path, it: usize, rank: usize) -> PathBuf {
    let stem = format!("model_{it:06}");
    let name = match rank {
        0 => format!("{stem}.safetensors"),
        r => format!("{stem}.rank{r}.safetensors"),
    };
    dir.join("checkpoints").join(name)
}

/// The state every rank must share, out of one rank's checkpoint.
fn shared_state(c: &Ckpt) -> Vec<serde_json::Value> {
    let rn = &c.state["reward_normalizer"];
    vec![
        c.state["learning_rate"].clone(),
        c.state["adam_t"].clone(),
        c.state["iteration"].clone(),
        c.state["total_steps"].clone(),
        c.state["obs_normalizer_count"].clone(),
        c.state["critic_normalizer_count"].clone(),
        rn["stats"].clone(),
    ]
}

#[test]
fn both_ranks_hold_bit_identical_parameters_optimizer_and_normalizers_after_every_update() {
    let _job = one_job();
    let dir = common::temp_dir("mpi-sync");
    let out = dir.to_str().unwrap();
    let log = ok(run(mpirun(
        2,
        &train_args(
            out,
            &[
                "--set",
                "runner.max_iterations=6",
                "--set",
                "runner.save_interval=1",
            ],
        ),
    )));
    assert!(log.contains("data-parallel run: MPI, 2 ranks"), "{log}");
    for it in 1..=6 {
        let (a, b) = (read_ckpt(&ckpt(&dir, it, 0)), read_ckpt(&ckpt(&dir, it, 1)));
        // Every tensor: parameters, frozen features, Adam's moments, the
        // observation normalizers.
        assert_eq!(
            a.tensors.keys().collect::<Vec<_>>(),
            b.tensors.keys().collect::<Vec<_>>()
        );
        assert!(a.tensors.keys().any(|k| k.starts_with("adam_m/")));
        assert!(a.tensors.keys().any(|k| k.starts_with("obs_normalizer")));
        for (k, v) in &a.tensors {
            assert!(
                v == &b.tensors[k],
                "iteration {it}: tensor {k} differs between the ranks"
            );
        }
        assert_eq!(shared_state(&a), shared_state(&b), "iteration {it}");
        assert_eq!(a.state["ranks"], 2);
        // ... while each rank simulated envs of its own.
        assert_ne!(
            a.state["env"], b.state["env"],
            "iteration {it}: the ranks' envs are the same"
        );
        assert_ne!(a.state["action_rng"], b.state["action_rng"]);
        // The global step count covers both ranks' envs.
        assert_eq!(a.state["total_steps"], (it * 64 * 64) as u64);
    }
    let metrics = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let header = metrics.lines().next().unwrap();
    assert!(
        header.contains("Perf/comm_time") && header.contains("Perf/ranks"),
        "{header}"
    );
    // Only rank 0 writes: one metrics file, no second run directory.
    assert_eq!(metrics.lines().count(), 7);
    // What the communicator counted is what bench scale's volume model
    // says, plus the episode-log gather (JSON, a few hundred bytes) and
    // less the two agreements the training loop makes outside the iteration.
    let cfg = common::config("pendulum-randpol", &["task.num_envs=32"]);
    let v = randpol_core::algo::volume::communication_per_iteration(
        &cfg.algorithm,
        &cfg.model,
        &cfg.task.spec(),
    );
    let m = randpol::metrics::Metrics::read(&dir.join("metrics.csv")).unwrap();
    let counted = m.series("Perf/comm_bytes");
    assert_eq!(counted.len(), 6);
    for (it, bytes) in counted {
        let extra = bytes - (v.bytes() as f64 - 16.0);
        assert!(
            (0.0..4096.0).contains(&extra),
            "iteration {it}: {bytes} bytes counted, the model says {} (+ the log gather)",
            v.bytes()
        );
    }
}

/// The single-process learning test's bar (learning.rs): the mean return of
/// the last 100 full-length episodes above -400 within 1M env steps, here
/// with the preset's 64 envs split over two ranks, for three seeds.
#[test]
fn a_two_rank_pendulum_run_learns_for_three_seeds() {
    let _job = one_job();
    for seed in ["1", "2", "3"] {
        let dir = common::temp_dir(&format!("mpi-learn-{seed}"));
        let out = dir.to_str().unwrap();
        ok(run(mpirun(
            2,
            &train_args(out, &["--seed", seed, "--set", "runner.max_iterations=245"]),
        )));
        let m = randpol::metrics::Metrics::read(&dir.join("metrics.csv")).unwrap();
        let steps = m.series("total_steps");
        let reward = m.series("Train/mean_reward");
        let length = m.series("Train/mean_episode_length");
        let hit = reward
            .iter()
            .zip(&length)
            .zip(&steps)
            .find(|((r, l), _)| l.1 >= 199.99 && r.1 > -400.0);
        let last = reward.last().map_or(f64::NAN, |r| r.1);
        let ((r, _), s) = hit.unwrap_or_else(|| {
            panic!("seed {seed}: the 2-rank run never beat -400 (last mean {last:.1})")
        });
        eprintln!(
            "2 ranks, seed {seed}: mean return {:.1} after {} env steps",
            r.1, s.1
        );
        assert!(s.1 <= 1_000_000.0, "seed {seed}: needed {} env steps", s.1);
    }
}

/// Pids of this test's rank processes (their command line names `out`),
/// with the rank each one has.
fn rank_pids(out: &str) -> Vec<(u32, usize)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
        let cmd = String::from_utf8_lossy(&cmd);
        if !cmd.starts_with(BIN) || !cmd.contains(out) {
            continue;
        }
        let env = std::fs::read(e.path().join("environ")).unwrap_or_default();
        let env = String::from_utf8_lossy(&env);
        if let Some(r) = env
            .split('\0')
            .find_map(|kv| kv.strip_prefix("OMPI_COMM_WORLD_RANK="))
        {
            v.push((pid, r.parse().unwrap()));
        }
    }
    v
}

fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn kill(pid: u32, signal: &str) {
    let s = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(s.success());
}

#[test]
fn a_killed_two_rank_run_resumes_bit_identical_to_an_uninterrupted_one() {
    let _job = one_job();
    let budget = [
        "--set",
        "runner.max_iterations=150",
        "--set",
        "runner.save_interval=10",
    ];
    let whole = common::temp_dir("mpi-whole");
    ok(run(mpirun(
        2,
        &train_args(whole.to_str().unwrap(), &budget),
    )));

    let cut = common::temp_dir("mpi-cut");
    let out = cut.to_str().unwrap();
    let mut child = mpirun(2, &train_args(out, &budget))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for("a checkpoint", || {
        cut.join("checkpoints/model_000020.safetensors").exists()
    });
    // Every process at once, as a machine that loses power: no rank saves.
    for (pid, _) in rank_pids(out) {
        kill(pid, "-KILL");
    }
    let _ = child.kill();
    let _ = child.wait();
    let log = ok(run(mpirun(2, &["train", "--resume", out])));
    assert!(log.contains("written by 2 ranks"), "{log}");
    for rank in 0..2 {
        let (a, b) = (
            read_ckpt(&ckpt(&whole, 150, rank)),
            read_ckpt(&ckpt(&cut, 150, rank)),
        );
        assert!(
            a.tensors == b.tensors,
            "rank {rank}: tensors differ after the resume"
        );
        assert!(
            a.state == b.state,
            "rank {rank}: run state differs after the resume"
        );
    }
    let rows = |d: &Path| {
        let m = randpol::metrics::Metrics::read(&d.join("metrics.csv")).unwrap();
        m.series("Train/mean_reward")
    };
    assert_eq!(rows(&whole), rows(&cut));
}

#[test]
fn a_rank_that_dies_ends_the_job_with_a_message_and_a_checkpoint_that_resumes() {
    let _job = one_job();
    let dir = common::temp_dir("mpi-dead");
    let out = dir.to_str().unwrap();
    let child = mpirun(
        2,
        &train_args(
            out,
            &[
                "--set",
                "runner.max_iterations=100000",
                "--set",
                "runner.save_interval=5",
            ],
        ),
    )
    .stdout(Stdio::piped())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for("a checkpoint", || {
        dir.join("checkpoints/model_000010.safetensors").exists()
    });
    let pids = rank_pids(out);
    let (victim, _) = pids
        .iter()
        .find(|(_, r)| *r == 1)
        .expect("rank 1's process");
    kill(*victim, "-KILL");
    let t0 = Instant::now();
    let o = child.wait_with_output().unwrap();
    let log = text(&o);
    assert!(
        !o.status.success(),
        "the job went on without rank 1:\n{log}"
    );
    assert!(t0.elapsed() < Duration::from_secs(60));
    assert!(
        log.contains("randpol (rank 0 of 2)"),
        "rank 0 said nothing:\n{log}"
    );
    assert!(log.contains("every checkpoint in"), "{log}");
    assert!(
        log.contains("rank 1"),
        "the launcher did not name the dead rank:\n{log}"
    );
    // The newest checkpoint reads back whole and the run goes on from it.
    let log = ok(run(mpirun(
        2,
        &[
            "train",
            "--resume",
            out,
            "--set",
            "runner.max_iterations=100001",
            "--stop-after",
            "1",
        ],
    )));
    assert!(log.contains("resuming"), "{log}");
}

#[test]
fn a_resume_with_another_rank_count_goes_on_with_a_note() {
    let _job = one_job();
    let dir = common::temp_dir("mpi-regrid");
    let out = dir.to_str().unwrap();
    ok(run(mpirun(
        2,
        &train_args(
            out,
            &[
                "--set",
                "runner.max_iterations=4",
                "--set",
                "runner.save_interval=2",
            ],
        ),
    )));
    let log = ok(run(mpirun(
        3,
        &["train", "--resume", out, "--set", "runner.max_iterations=6"],
    )));
    assert!(
        log.contains("written by 2 ranks and this run has 3"),
        "{log}"
    );
    assert!(log.contains("rank 2 start"), "{log}");
    let c = read_ckpt(&ckpt(&dir, 6, 2));
    assert_eq!(c.state["ranks"], 3);
    // 4 iterations of 2 x 32 envs, then 2 of 3 x 32, 64 steps each.
    assert_eq!(c.state["total_steps"], (4 * 64 * 64 + 2 * 96 * 64) as u64);
    // Alone again: no launcher, no MPI.
    let o = Command::new(BIN)
        .args(["train", "--resume", out, "--set", "runner.max_iterations=7"])
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("written by 3 ranks and this run has 1"), "{t}");
}
