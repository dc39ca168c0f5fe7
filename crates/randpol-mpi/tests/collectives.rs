//! The collectives example under a real `mpirun` (Open MPI): each
//! combination across ranks (sums, byte gathers, the normalizers, the
//! advantage moments, the ridge fit) equals one process's over the union of
//! the ranks' data, with the same bits on every rank. Built only with the
//! `mpi` feature.
#![cfg(feature = "mpi")]

use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>/examples/collectives`, which `cargo test` builds
/// beside this test (`target/<profile>/deps/collectives-<hash>`).
fn example() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile = exe.parent().and_then(|d| d.parent()).unwrap();
    let p = profile.join("examples").join("collectives");
    assert!(
        p.exists(),
        "{} is missing; run through `cargo test`",
        p.display()
    );
    p
}

fn under_mpirun(np: usize) {
    let out = Command::new("mpirun")
        .args(["--oversubscribe", "-np", &np.to_string()])
        .arg(example())
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
        .output()
        .expect("mpirun (Open MPI's openmpi-bin) must be installed");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{np} ranks:\n{text}");
    for check in [
        "sums over",
        "gather, broadcast and scatter",
        "normalizer merged over",
        "two normalizers in one reduction",
        "reward normalizer pooled",
        "advantages normalized",
        "ridge readout from pooled",
    ] {
        assert!(
            text.contains(&format!("ok {check}")),
            "{np} ranks, no `{check}`:\n{text}"
        );
    }
}

#[test]
fn two_ranks_combine_exactly_as_one_process_over_the_union() {
    under_mpirun(2);
}

#[test]
fn three_ranks_combine_exactly_as_one_process_over_the_union() {
    under_mpirun(3);
}
