//! `randpol bench scale`: data parallelism measured on this machine (R ranks
//! of one thread under `mpirun` against one rank of R threads, the same
//! envs in all), the communication of one iteration at the paper's shapes,
//! and from both the projected iteration time on larger CPU clusters under
//! a stated all-reduce cost model (docs/scaling.md).

use anyhow::{Context, Result, bail};
use randpol_core::algo::volume::{CommVolume, communication_per_iteration};
use randpol_core::log_keys::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::config::TrainConfig;
use crate::metrics::Metrics;
use crate::tasks::TaskConfig;

/// The paper's batch: 4096 envs in all, however many ranks share them.
pub const PAPER_ENVS: usize = 4096;
/// Core counts of the projection.
pub const PROJECTED_CORES: [usize; 3] = [8, 64, 512];

/// A network of the projection: per-message latency and bandwidth.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Network {
    pub name: &'static str,
    pub latency_s: f64,
    pub bytes_per_s: f64,
}

/// Ethernet over TCP, as MPI sees it: the latencies are typical one-way
/// small-message times for each class (not measured here).
pub const NETWORKS: [Network; 2] = [
    Network {
        name: "1 Gb/s",
        latency_s: 50e-6,
        bytes_per_s: 1e9 / 8.0,
    },
    Network {
        name: "10 Gb/s",
        latency_s: 20e-6,
        bytes_per_s: 10e9 / 8.0,
    },
];

/// One measured layout of one preset.
#[derive(Debug, Clone, Serialize)]
pub struct ScaleRow {
    pub preset: String,
    pub ranks: usize,
    pub threads_per_rank: usize,
    pub envs_per_rank: usize,
    pub env_steps_per_s: f64,
    pub collection_s: f64,
    pub learning_s: f64,
    pub comm_s: f64,
    pub comm_bytes: f64,
    pub run_dir: PathBuf,
}

/// The cost model of one sum (a reduction to rank 0 and a broadcast back):
/// each a tree of depth `ceil(log2 P)` paying the latency per level, and
/// pipelined, so the payload crosses a link about once each way.
pub fn sum_seconds(bytes: u64, ranks: usize, net: &Network) -> f64 {
    if ranks <= 1 {
        return 0.0;
    }
    let depth = (ranks as f64).log2().ceil();
    2.0 * (depth * net.latency_s + bytes as f64 / net.bytes_per_s)
}

/// The communication of one iteration under the cost model.
pub fn iteration_comm_seconds(v: &CommVolume, ranks: usize, net: &Network) -> f64 {
    v.items
        .iter()
        .map(|i| i.calls as f64 * sum_seconds(i.bytes, ranks, net))
        .sum()
}

/// A projected iteration of the paper's batch on `cores` ranks of one core.
#[derive(Debug, Clone, Serialize)]
pub struct Projection {
    pub preset: String,
    pub network: &'static str,
    pub cores: usize,
    pub compute_s: f64,
    pub comm_s: f64,
    pub iteration_s: f64,
    /// One core's iteration time over this one, divided by the cores.
    pub efficiency: f64,
}

/// Per-core rates from a measured run of one thread per rank: the seconds
/// of collection and learning per rollout sample with the time inside
/// collectives taken out (on one machine that is mostly waiting for the
/// other rank), taken to scale with the rank's share of the batch; the
/// cost model's communication is added on top.
pub fn project(
    preset: &str,
    measured: &ScaleRow,
    steps_per_env: usize,
    volume: &CommVolume,
) -> Vec<Projection> {
    let samples_measured = (measured.envs_per_rank * steps_per_env) as f64;
    let per_sample =
        (measured.collection_s + measured.learning_s - measured.comm_s).max(0.0) / samples_measured;
    let one_core = (PAPER_ENVS * steps_per_env) as f64 * per_sample;
    let mut out = Vec::new();
    for net in &NETWORKS {
        for cores in PROJECTED_CORES {
            let samples = (PAPER_ENVS * steps_per_env) as f64 / cores as f64;
            let compute_s = samples * per_sample;
            let comm_s = iteration_comm_seconds(volume, cores, net);
            let iteration_s = compute_s + comm_s;
            out.push(Projection {
                preset: preset.to_string(),
                network: net.name,
                cores,
                compute_s,
                comm_s,
                iteration_s,
                efficiency: one_core / iteration_s / cores as f64,
            });
        }
    }
    out
}

fn mean_after_first(m: &Metrics, key: &str) -> f64 {
    let s = m.series(key);
    let tail: Vec<f64> = s.iter().skip(1).map(|p| p.1).collect();
    if tail.is_empty() {
        return 0.0;
    }
    tail.iter().sum::<f64>() / tail.len() as f64
}

fn is_root_user() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .map(|u| u.split_whitespace().nth(1) == Some("0"))
        })
        .unwrap_or(false)
}

/// Trains `iterations` of `preset` in `dir` as `ranks` ranks of `threads`
/// threads (`ranks > 1` under mpirun) and reads its per-iteration means.
#[allow(clippy::too_many_arguments)]
fn measure(
    preset: &str,
    cfg: &TrainConfig,
    envs: usize,
    ranks: usize,
    threads: usize,
    iterations: usize,
    overrides: &[String],
    dir: &Path,
) -> Result<ScaleRow> {
    let exe = std::env::current_exe().context("cannot find the randpol binary")?;
    let _ = std::fs::remove_dir_all(dir);
    let per_rank = envs / ranks;
    let mut sets = vec![
        format!("task.num_envs={per_rank}"),
        format!("runner.threads={threads}"),
        format!("runner.max_iterations={iterations}"),
        format!("runner.save_interval={iterations}"),
    ];
    if matches!(cfg.task, TaskConfig::Go2(_)) {
        sets.push(format!("task.threads={threads}"));
    }
    sets.extend(overrides.iter().cloned());
    let mut cmd = if ranks > 1 {
        let mut c = Command::new("mpirun");
        c.args(["--oversubscribe", "-np", &ranks.to_string()])
            .arg(&exe);
        if is_root_user() {
            c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
                .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
        }
        c
    } else {
        Command::new(&exe)
    };
    cmd.args(["train", "--preset", preset, "--out"]).arg(dir);
    for s in &sets {
        cmd.args(["--set", s]);
    }
    let out = cmd
        .output()
        .with_context(|| format!("cannot start {:?} (is Open MPI's mpirun installed?)", cmd))?;
    if !out.status.success() {
        bail!(
            "{preset} as {ranks} rank(s) x {threads} thread(s) failed ({}):\n{}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let m = Metrics::read(&dir.join("metrics.csv"))?;
    let collection_s = mean_after_first(&m, PERF_COLLECTION_TIME);
    let learning_s = mean_after_first(&m, PERF_LEARNING_TIME);
    Ok(ScaleRow {
        preset: preset.to_string(),
        ranks,
        threads_per_rank: threads,
        envs_per_rank: per_rank,
        env_steps_per_s: (envs * cfg.algorithm.num_steps_per_env) as f64
            / (collection_s + learning_s),
        collection_s,
        learning_s,
        comm_s: mean_after_first(&m, PERF_COMM_TIME),
        comm_bytes: mean_after_first(&m, PERF_COMM_BYTES),
        run_dir: dir.to_path_buf(),
    })
}

#[derive(Serialize)]
struct VolumeRow {
    preset: String,
    trainable: usize,
    gradient_floats: usize,
    calls: u64,
    bytes: u64,
    largest_call_bytes: u64,
}

pub fn run(
    presets: &[String],
    ranks: usize,
    envs: usize,
    iterations: usize,
    overrides: &[String],
    out: &Path,
    json: bool,
) -> Result<i32> {
    if !cfg!(feature = "mpi") {
        bail!(
            "bench scale runs `mpirun -np {ranks} randpol train`, which needs a randpol built with `--features mpi` (Debian's libopenmpi-dev and libclang-dev; `make setup` installs them as root)"
        );
    }
    if ranks < 2 || !envs.is_multiple_of(ranks) || iterations < 2 {
        bail!(
            "bench scale needs --ranks >= 2 dividing --envs, and --iterations >= 2 (the first is dropped)"
        );
    }
    let mut measured = Vec::new();
    let mut volumes = Vec::new();
    let mut projections = Vec::new();
    for preset in presets {
        let cfg = TrainConfig::load(Some(preset), None, overrides)?;
        // One rank of R threads, then R ranks of one thread.
        let mut pair = Vec::with_capacity(2);
        for (r, t) in [(1, ranks), (ranks, 1)] {
            let dir = out.join(format!("{preset}-{r}x{t}"));
            pair.push(measure(
                preset, &cfg, envs, r, t, iterations, overrides, &dir,
            )?);
        }
        let spec = cfg.task.spec();
        let v = communication_per_iteration(&cfg.algorithm, &cfg.model, &spec);
        projections.extend(project(
            preset,
            &pair[1],
            cfg.algorithm.num_steps_per_env,
            &v,
        ));
        volumes.push(VolumeRow {
            preset: preset.clone(),
            trainable: cfg.model_size().trainable,
            gradient_floats: v.gradient_floats,
            calls: v.calls(),
            bytes: v.bytes(),
            largest_call_bytes: v.largest(),
        });
        measured.extend(pair);
    }
    if json {
        let j = serde_json::json!({
            "host": crate::bench::host_model(),
            "measured": measured,
            "volume": volumes,
            "networks": NETWORKS,
            "projection": projections,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
        return Ok(0);
    }
    println!(
        "bench scale on {}: {envs} envs in all, {iterations} iterations per layout (the first dropped)",
        crate::bench::host_model()
    );
    println!();
    println!(
        "| preset | layout | envs per rank | env steps/s | collection s/iter | learning s/iter | in collectives s/iter | communication KB/iter |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for r in &measured {
        let (comm_s, comm_kb) = if r.ranks > 1 {
            (
                format!("{:.4} s", r.comm_s),
                format!("{:.1}", r.comm_bytes / 1e3),
            )
        } else {
            ("-".to_string(), "-".to_string())
        };
        println!(
            "| {} | {} rank{} x {} thread{} | {} | {:.0} | {:.3} | {:.4} | {} | {} |",
            r.preset,
            r.ranks,
            if r.ranks == 1 { "" } else { "s" },
            r.threads_per_rank,
            if r.threads_per_rank == 1 { "" } else { "s" },
            r.envs_per_rank,
            r.env_steps_per_s,
            r.collection_s,
            r.learning_s,
            comm_s,
            comm_kb,
        );
    }
    for pair in measured.chunks(2) {
        println!(
            "{}: {} ranks x 1 thread / 1 rank x {} threads, env steps/s: {:.2}",
            pair[0].preset,
            ranks,
            ranks,
            pair[1].env_steps_per_s / pair[0].env_steps_per_s
        );
    }
    println!();
    println!("communication per iteration, at any rank count (every minibatch taken):");
    println!();
    println!(
        "| preset | trainable | floats per minibatch gradient | collectives / iter | MB / iter | largest call |"
    );
    println!("|---|---|---|---|---|---|");
    for v in &volumes {
        println!(
            "| {} | {} | {} | {} | {:.3} | {:.1} KB |",
            v.preset,
            crate::group_thousands(v.trainable),
            crate::group_thousands(v.gradient_floats),
            v.calls,
            v.bytes as f64 / 1e6,
            v.largest_call_bytes as f64 / 1e3
        );
    }
    println!();
    println!(
        "projected iteration of {PAPER_ENVS} envs, one rank per core, from the {ranks}-rank rows' per-core rates (cost model: docs/scaling.md):"
    );
    println!();
    let cores: Vec<String> = PROJECTED_CORES
        .iter()
        .map(|c| format!("{c} cores"))
        .collect();
    println!("| preset | network | {} |", cores.join(" | "));
    println!("|---|---|{}", "---|".repeat(PROJECTED_CORES.len()));
    for chunk in projections.chunks(PROJECTED_CORES.len()) {
        let cells: Vec<String> = chunk
            .iter()
            .map(|p| {
                format!(
                    "{:.3} s (communication {:.3} s, efficiency {:.0}%)",
                    p.iteration_s,
                    p.comm_s,
                    100.0 * p.efficiency
                )
            })
            .collect();
        println!(
            "| {} | {} | {} |",
            chunk[0].preset,
            chunk[0].network,
            cells.join(" | ")
        );
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 4 ranks: a tree of depth 2; 1 MB at 1 Gb/s is 8 ms each way.
    #[test]
    fn the_sum_cost_model_by_hand() {
        let net = NETWORKS[0];
        let t = sum_seconds(1_000_000, 4, &net);
        assert!((t - 2.0 * (2.0 * 50e-6 + 0.008)).abs() < 1e-12, "{t}");
        assert_eq!(sum_seconds(1_000_000, 1, &net), 0.0);
        // 5 ranks need a third level.
        let t5 = sum_seconds(0, 5, &net);
        assert!((t5 - 2.0 * 3.0 * 50e-6).abs() < 1e-15);
    }
}
