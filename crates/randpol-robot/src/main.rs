//! `randpol-robot`: `randpol deploy` as a binary of its own, without MuJoCo,
//! for the robot's computer. See the crate docs.

use clap::Parser;

#[derive(Parser)]
#[command(
    name = "randpol-robot",
    version,
    about = "Run an exported randpol policy on a Unitree Go2 over DDS"
)]
struct Cli {
    #[command(flatten)]
    args: randpol_robot::DeployArgs,
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = randpol_robot::deploy(&cli.args) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
