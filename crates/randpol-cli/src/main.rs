//! `randpol`: train RANDPOL and PPO, count parameters, benchmark the learning
//! phase, report tables and figures over runs.
//!
//! The binary only wires the crates together: the learning core
//! (`randpol-core`), the tasks (`randpol-pendulum`, ...), and the robot
//! side (`randpol-robot`, `randpol-sim`).

use anyhow::Result;
use clap::{Parser, Subcommand};
use randpol::{bench, eval, export, group_thousands, play, report, sim, sim2sim, sweep, train};

#[derive(Parser)]
#[command(
    name = "randpol",
    version,
    about = "Randomized policy learning (RANDPOL) and PPO for legged locomotion"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy; writes a run directory with the config, metrics and checkpoints.
    Train(train::TrainArgs),
    /// Evaluate the deterministic policy of a run (or checkpoint) on the fixed
    /// protocol; prints Table I's metrics and writes eval.json.
    Eval(eval::EvalArgs),
    /// Watch the deterministic policy walk: a command timeline, headless
    /// video (MP4, GIF, PNG) with velocity arrows and an overlay.
    Play(play::PlayArgs),
    /// Write the deterministic policy as ONNX (and, for the Go2, its deploy file).
    Export(export::ExportArgs),
    /// Print trainable and total parameter counts of a preset or config.
    Params(train::ConfigSource),
    /// Tables I and II (mean ± std across seeds) and learning-curve figures over run directories.
    Report(report::ReportArgs),
    /// Train N seeds of a preset one after another (skipping finished ones,
    /// resuming an interrupted one), evaluate each, and report.
    Sweep(sweep::SweepArgs),
    /// Run an exported policy on a Go2 (or on `randpol sim`) over its DDS
    /// protocol: stand, walk and stop from the gamepad or the keyboard.
    Deploy(randpol_robot::DeployArgs),
    /// A simulated Go2 (MuJoCo, 1 kHz) that speaks the robot's DDS protocol.
    Sim(sim::SimArgs),
    /// Prove an export in simulation first: `sim` and `deploy` as two
    /// processes on loopback DDS, the hardware test protocol, its table.
    Sim2sim(sim2sim::Sim2SimArgs),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: bench::BenchCommand,
    },
}

fn main() {
    // `--preset help` (train, sweep, params) is an answer, not an error.
    let argv: Vec<String> = std::env::args().collect();
    if argv
        .windows(2)
        .any(|w| w[0] == "--preset" && w[1] == "help")
        || argv.iter().any(|a| a == "--preset=help")
    {
        // A closed pipe (`| head`) is not an error worth a panic.
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), "{}", randpol::config::presets_help());
        return;
    }
    let cli = Cli::parse();
    let result: Result<i32> = match cli.command {
        Command::Train(args) => return train_main(args),
        Command::Eval(args) => eval::run(args).map(|_| 0),
        Command::Export(args) => export::run(args).map(|_| 0),
        Command::Play(args) => play::run(args).map(|_| 0),
        Command::Params(source) => params(&source).map(|()| 0),
        Command::Report(args) => report::run(args).map(|()| 0),
        Command::Sweep(args) => sweep::run(args),
        Command::Deploy(args) => randpol_robot::deploy(&args).map(|_| 0),
        Command::Sim(args) => sim::run(args).map(|_| 0),
        Command::Sim2sim(args) => sim2sim::run(args).map(|()| 0),
        Command::Bench { what } => bench::run(what),
    };
    match result {
        Ok(0) => {}
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

/// `randpol train`, alone or as one rank of an MPI job. A rank that fails
/// ends the whole job (MPI_Abort): the others are waiting for it in a
/// collective and would never learn of the error otherwise.
fn train_main(args: train::TrainArgs) {
    let comm = match randpol::launch::communicator() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    };
    let (rank, size) = (comm.rank(), comm.size());
    match train::run_across(args, comm.clone()) {
        Ok(outcome) => {
            drop(comm);
            randpol::launch::finalize();
            std::process::exit(outcome.exit_code());
        }
        Err(e) if size > 1 => {
            eprintln!("error (rank {rank} of {size}): {e:#}");
            comm.abort(1);
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

fn params(source: &train::ConfigSource) -> Result<()> {
    let cfg = source.load(&[])?;
    let size = cfg.model_size();
    let name = source.name().unwrap_or_else(|| "the default config".into());
    println!(
        "{name} ({:?}, obs {} / critic {} / actions {})",
        cfg.algorithm.kind, size.obs_dim, size.critic_in_dim, size.action_dim
    );
    println!("trainable parameters: {}", group_thousands(size.trainable));
    println!("total parameters:     {}", group_thousands(size.total));
    Ok(())
}
