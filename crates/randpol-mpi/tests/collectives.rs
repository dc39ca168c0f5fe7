//! Every combination across ranks (sums, byte gathers, the normalizers,
//! the advantage moments, the ridge fit) against one process's over the
//! union of the ranks' data, with the same bits on every rank, under a real
//! `mpirun` (Open MPI). The tests start `mpirun -np N` on this very test
//! binary, asking it to run only `rank_program_under_mpirun`, which does the
//! checks when the launcher's variables say it is a rank (and nothing in an
//! ordinary test run). Built only with the `mpi` feature.
#![cfg(feature = "mpi")]

use std::process::Command;

use randpol_core::algo::ridge::{RidgeOptions, ridge_readout_across, ridge_readout_with};
use randpol_core::comm::{Communicator, Fingerprint};
use randpol_core::config::RidgeScale;
use randpol_core::normalizer::{EmpiricalNormalizer, RewardNormalizer, update_all_across};
use randpol_core::storage::RolloutStorage;

/// A fixed, irregular data set: row `r`, column `j`.
fn value(r: usize, j: usize) -> f32 {
    let x = ((r * 7919 + j * 104_729) % 10_007) as f32 / 10_007.0;
    (j as f32 + 1.0) * (x - 0.3) * (1.0 + (r % 5) as f32)
}

fn fail(comm: &dyn Communicator, what: String) -> ! {
    eprintln!("rank {}: FAILED: {what}", comm.rank());
    comm.abort(1)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-10 * (1.0 + a.abs().max(b.abs()))
}

fn same_everywhere(comm: &dyn Communicator, what: &str, fp: u64) {
    let all = comm.all_gather_bytes(&fp.to_le_bytes());
    if all.iter().any(|b| b[..] != all[0][..]) {
        fail(comm, format!("{what}: the ranks hold different bits"));
    }
}

/// The program each rank runs (see the module comment).
fn rank_program() {
    let comm = randpol_mpi::initialize().unwrap_or_else(|e| panic!("{e}"));
    let comm: &dyn Communicator = comm.as_ref();
    let (rank, size) = (comm.rank(), comm.size());
    let say = |s: &str| {
        if rank == 0 {
            println!("ok {s}");
        }
    };

    // Sums: rank r contributes r + 1 and a value no two ranks share.
    let mut v = [rank as f64 + 1.0, 0.1 * (rank as f64 + 1.0)];
    comm.sum_f64(&mut v);
    let n = size as f64;
    if v[0] != n * (n + 1.0) / 2.0 {
        fail(comm, format!("sum_f64 gave {} for {size} ranks", v[0]));
    }
    same_everywhere(comm, "sum_f64", Fingerprint::default().f64s(&v).value());
    let mut w = vec![1.0f32; 5000];
    w[4999] = rank as f32;
    comm.sum_f32(&mut w);
    if w[0] != n as f32 || w[4999] != (n * (n - 1.0) / 2.0) as f32 {
        fail(comm, format!("sum_f32 gave {} / {}", w[0], w[4999]));
    }
    say(&format!("sums over {size} ranks"));

    // Bytes: gather of different lengths, a broadcast, a scatter.
    let mine = vec![rank as u8; rank + 1];
    let all = comm.all_gather_bytes(&mine);
    for (r, b) in all.iter().enumerate() {
        if b != &vec![r as u8; r + 1] {
            fail(comm, format!("all_gather_bytes: rank {r}'s part is {b:?}"));
        }
    }
    let mut text = if rank == 0 {
        b"from rank 0".to_vec()
    } else {
        Vec::new()
    };
    comm.broadcast_bytes(&mut text);
    if text != b"from rank 0" {
        fail(comm, "broadcast_bytes".into());
    }
    let parts: Vec<Vec<u8>> = if rank == 0 {
        (0..size)
            .map(|r| format!("part {r}").into_bytes())
            .collect()
    } else {
        Vec::new()
    };
    if comm.scatter_bytes(&parts) != format!("part {rank}").into_bytes() {
        fail(comm, "scatter_bytes".into());
    }
    let gathered = comm.gather_bytes(format!("from {rank}").as_bytes());
    let want: Vec<Vec<u8>> = if rank == 0 {
        (0..size)
            .map(|r| format!("from {r}").into_bytes())
            .collect()
    } else {
        Vec::new()
    };
    if gathered != want {
        fail(comm, format!("gather_bytes gave {gathered:?}"));
    }
    say("gather, broadcast and scatter of bytes");

    // The observation normalizer: three batches, this rank's rows of each.
    let (d, rows) = (7, 64);
    let mut merged = EmpiricalNormalizer::new(d);
    let mut single = EmpiricalNormalizer::new(d);
    for batch in 0..3 {
        let all: Vec<f32> = (0..rows * size * d)
            .map(|i| value(batch * 1000 + i / d, i % d))
            .collect();
        let part = &all[rank * rows * d..(rank + 1) * rows * d];
        merged.update_across(part, rows, comm);
        single.update(&all, rows * size);
    }
    for j in 0..d {
        if !close(merged.mean[j], single.mean[j]) || !close(merged.var[j], single.var[j]) {
            fail(
                comm,
                format!(
                    "normalizer column {j}: merged mean {} var {}, one process {} {}",
                    merged.mean[j], merged.var[j], single.mean[j], single.var[j]
                ),
            );
        }
    }
    if merged.count != single.count {
        fail(
            comm,
            format!("normalizer count {} != {}", merged.count, single.count),
        );
    }
    same_everywhere(
        comm,
        "normalizer",
        Fingerprint::default()
            .f64s(&merged.mean)
            .f64s(&merged.var)
            .value(),
    );
    say(&format!(
        "normalizer merged over {size} ranks equals one process over the union (count {})",
        merged.count
    ));

    // Two normalizers (the policy's and the critic's) in one reduction.
    let (da, db) = (5, 9);
    let (mut a, mut b) = (EmpiricalNormalizer::new(da), EmpiricalNormalizer::new(db));
    let (mut a1, mut b1) = (EmpiricalNormalizer::new(da), EmpiricalNormalizer::new(db));
    let mut scratch = Vec::new();
    for batch in 0..4 {
        let xa: Vec<f32> = (0..rows * size * da)
            .map(|i| value(batch * 77 + i / da, i % da) + 3.0)
            .collect();
        let xb: Vec<f32> = (0..rows * size * db)
            .map(|i| value(batch * 91 + i / db, 20 + i % db))
            .collect();
        let (pa, pb) = (
            &xa[rank * rows * da..(rank + 1) * rows * da],
            &xb[rank * rows * db..(rank + 1) * rows * db],
        );
        update_all_across(&mut [(&mut a, pa), (&mut b, pb)], rows, comm, &mut scratch);
        a1.update(&xa, rows * size);
        b1.update(&xb, rows * size);
    }
    for (m, one, name) in [(&a, &a1, "policy"), (&b, &b1, "critic")] {
        for j in 0..m.dim() {
            if !close(m.mean[j], one.mean[j])
                || !close(m.var[j], one.var[j])
                || m.count != one.count
            {
                fail(
                    comm,
                    format!("{name} normalizer column {j} in the shared reduction"),
                );
            }
        }
    }
    say("two normalizers in one reduction equal one process over the union");

    // The reward normalizer pools the returns of every rank's envs.
    let envs = 8;
    let mut rn = RewardNormalizer::new(envs, 0.9);
    let mut rn_single = RewardNormalizer::new(envs * size, 0.9);
    for step in 0..20 {
        let all: Vec<f32> = (0..envs * size).map(|e| value(step, e)).collect();
        let mut mine = all[rank * envs..(rank + 1) * envs].to_vec();
        let mut whole = all.clone();
        rn.normalize_step_across(&mut mine, &vec![false; envs], comm);
        rn_single.normalize_step(&mut whole, &vec![false; envs * size]);
        for e in 0..envs {
            let want = whole[rank * envs + e];
            if (mine[e] - want).abs() > 1e-5 * (1.0 + want.abs()) {
                fail(comm, format!("reward normalizer step {step} env {e}"));
            }
        }
    }
    say("reward normalizer pooled over ranks equals one process over all envs");

    // Advantage normalization over the union of the rollouts.
    let (t, ne) = (4, 16);
    let mut st = RolloutStorage::new(ne, t, 1, 1, 1, false);
    let mut whole = RolloutStorage::new(ne * size, t, 1, 1, 1, false);
    for (i, a) in st.advantages.iter_mut().enumerate() {
        *a = value(rank * 10_000 + i, 3);
    }
    for r in 0..size {
        for i in 0..t * ne {
            whole.advantages[r * t * ne + i] = value(r * 10_000 + i, 3);
        }
    }
    st.normalize_advantages_across(comm);
    whole.normalize_advantages();
    for i in 0..t * ne {
        let want = whole.advantages[rank * t * ne + i];
        if (st.advantages[i] - want).abs() > 1e-5 {
            fail(
                comm,
                format!("advantage {i}: {} != {want}", st.advantages[i]),
            );
        }
    }
    say("advantages normalized with the union's mean and std");

    // The ridge fit's normal equations.
    let (s, f) = (200, 6);
    let phi_all: Vec<f32> = (0..s * size * f)
        .map(|i| value(i / f, i % f) * 0.3)
        .collect();
    let y_all: Vec<f32> = (0..s * size)
        .map(|r| phi_all[r * f] - 2.0 * phi_all[r * f + 3] + 0.1 * value(r, 9))
        .collect();
    let opts = RidgeOptions {
        lambda: 1e-2,
        scale: RidgeScale::Absolute,
        standardize: true,
    };
    let mine = ridge_readout_across(
        &phi_all[rank * s * f..(rank + 1) * s * f],
        &y_all[rank * s..(rank + 1) * s],
        s,
        f,
        &opts,
        comm,
    )
    .unwrap_or_else(|e| fail(comm, e));
    let one = ridge_readout_with(&phi_all, &y_all, s * size, f, &opts).unwrap();
    for i in 0..=f {
        if (mine[i] - one[i]).abs() > 1e-4 * (1.0 + one[i].abs()) {
            fail(comm, format!("ridge weight {i}: {} != {}", mine[i], one[i]));
        }
    }
    same_everywhere(
        comm,
        "ridge readout",
        Fingerprint::default().f32s(&mine).value(),
    );
    say("ridge readout from pooled normal equations equals one process's fit");
    randpol_mpi::finalize();
}

/// The rank side: a no-op unless this process is a rank of the job the
/// tests below start.
#[test]
fn rank_program_under_mpirun() {
    if std::env::var("RANDPOL_COLLECTIVES_RANK").is_ok() {
        rank_program();
    }
}

fn under_mpirun(np: usize) {
    let out = Command::new("mpirun")
        .args(["--oversubscribe", "-np", &np.to_string()])
        .arg(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "rank_program_under_mpirun",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("RANDPOL_COLLECTIVES_RANK", "1")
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
