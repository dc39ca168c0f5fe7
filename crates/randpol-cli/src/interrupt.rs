//! Ctrl-C (SIGINT), SIGTERM and SIGHUP during training: the first asks the
//! loop to stop after the iteration in flight, save and exit; a second one
//! while an iteration is still computing quits at once, since nothing is
//! being written then. A second one during the final writes is left to
//! the loop, which is about to exit anyway.

use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

/// The exit status after a stop by signal: 128 + SIGINT, what a shell
/// reports for a program that Ctrl-C killed, so scripts and `make` treat
/// the run as cut short (not finished, not failed). The handler cannot
/// tell SIGINT from SIGTERM, so both report 130.
pub const EXIT_CODE: i32 = 130;

static REQUESTS: AtomicUsize = AtomicUsize::new(0);
static IN_ITERATION: AtomicBool = AtomicBool::new(false);
static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();
/// In a run of several ranks: `None` on ranks other than 0 (which stay
/// quiet), rank 0's note otherwise.
static RUN_NOTE: Mutex<Option<Option<String>>> = Mutex::new(None);

/// Tells the handler about the run: with several ranks, only rank 0 speaks,
/// and it adds that the launcher also signals every rank when one of them
/// has died, and where the intact checkpoints are.
pub fn describe_run(run_dir: &Path, ranks: usize, root: bool) {
    let note = match (ranks > 1, root) {
        (false, _) => None,
        (true, false) => Some(None),
        (true, true) => Some(Some(format!(
            "randpol (rank 0 of {ranks}): the launcher signalled this rank; it does so for Ctrl-C and also when another rank has died, and then the job ends here; every checkpoint in {}/checkpoints is complete (each is written whole or not at all); continue with: mpirun -np {ranks} randpol train --resume {}",
            run_dir.display(),
            run_dir.display()
        ))),
    };
    *RUN_NOTE.lock().unwrap() = note;
}

/// Installs the handler once per process: the `ctrlc` crate refuses a
/// second one, and tests call `train::run` more than once in one process.
/// An error means signals keep their default action (the process dies
/// without a final checkpoint), which training can live with.
pub fn install() -> Result<(), String> {
    INSTALLED
        .get_or_init(|| ctrlc::set_handler(on_signal).map_err(|e| e.to_string()))
        .clone()
}

fn on_signal() {
    let n = REQUESTS.fetch_add(1, Ordering::SeqCst) + 1;
    // Not eprintln!: after a SIGHUP stderr may be gone, and a panic here
    // would end the thread that serves later signals.
    let say = |s: &str| {
        let _ = writeln!(std::io::stderr(), "\n{s}");
    };
    // ctrlc calls this on its own thread, not in signal context: a lock is fine.
    match &*RUN_NOTE.lock().unwrap() {
        Some(None) => {
            // A rank other than 0 of a multi-rank run: rank 0 speaks for it.
            if n > 1 && IN_ITERATION.load(Ordering::SeqCst) {
                std::process::exit(EXIT_CODE);
            }
            return;
        }
        Some(Some(note)) if n == 1 => say(note),
        _ => {}
    }
    if n == 1 {
        say("stopping after this iteration to save a checkpoint (interrupt again to quit at once)");
    } else if IN_ITERATION.load(Ordering::SeqCst) {
        say("quitting without saving this iteration; the last checkpoint stays as it was");
        std::process::exit(EXIT_CODE);
    }
}

/// Forgets signals that arrived before this run started.
pub fn reset() {
    REQUESTS.store(0, Ordering::SeqCst);
}

pub fn requested() -> bool {
    REQUESTS.load(Ordering::SeqCst) > 0
}

/// Marks the span in which a second signal may end the process at once:
/// the iteration computes in memory and writes nothing.
pub fn in_iteration(yes: bool) {
    IN_ITERATION.store(yes, Ordering::SeqCst);
}
