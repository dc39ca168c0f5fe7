//! Compares MuJoCo solver options on the Go2, the evidence behind the
//! `<option>` line of `assets/go2.xml`.
//!
//! For each option set it reports: the standing test (5 s of the task's PD
//! law at the default pose: base height, pitch, per-foot normal force and
//! how far the feet crept), an open-loop trot sweep (forward speed over 4 s
//! for three step frequencies and two amplitudes, a crude check that a gait
//! behaves the same), the solver's mean / max iterations, and single-thread
//! `mj_step`s per second in the trot (wall clock: noisy on a busy machine,
//! compare runs made together).
//!
//! ```text
//! cargo run --release -p randpol-go2 --example physics_options
//! cargo run --release -p randpol-go2 --example physics_options -- 'cone="elliptic" impratio="100"'
//! ```
//! Each argument is a set of `<option>` attributes (timestep 0.005 is
//! always added), or text edits of the shipped MJCF as `OLD=>NEW` (several
//! joined by `;;`); without arguments a fixed list is compared.

use std::time::Instant;

use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{DEFAULT_POSE, GO2_XML, Go2Model, LEGS, NUM_LEGS};

#[path = "support/trot.rs"]
mod trot;
use trot::{pd_step, trot_target, with_edits};

fn with_options(attrs: &str) -> String {
    let start = GO2_XML.find("<option ").expect("an <option> element");
    let end = start + GO2_XML[start..].find("/>").expect("a closed <option>") + 2;
    format!(
        "{}<option timestep=\"0.005\" {attrs}/>{}",
        &GO2_XML[..start],
        &GO2_XML[end..]
    )
}

fn report(label: &str, xml: &str) {
    let go2 = Go2Model::from_xml_str(xml).unwrap_or_else(|e| panic!("{label}: {e}"));
    let (m, ids) = (&go2.model, &go2.ids);
    let mut d = MjData::new(m);

    // Standing.
    d.reset_keyframe(ids.home_key).unwrap();
    let mut feet_at_start = [[0.0; 3]; NUM_LEGS];
    for k in 0..1000 {
        pd_step(&mut d, ids, &DEFAULT_POSE);
        if k == 100 {
            feet_at_start = ids.foot_geoms.map(|g| d.geom_xpos()[g]);
        }
    }
    let creep = ids
        .foot_geoms
        .iter()
        .zip(&feet_at_start)
        .map(|(&g, a)| (d.geom_xpos()[g][0] - a[0]).hypot(d.geom_xpos()[g][1] - a[1]))
        .fold(0.0, f64::max);
    let mut force = [0.0; NUM_LEGS];
    let mut other = 0;
    for (c, con) in d.contact().iter().enumerate() {
        let g = if con.geom1 as usize == ids.floor_geom {
            con.geom2
        } else {
            con.geom1
        };
        match ids.foot_geoms.iter().position(|&f| f == g as usize) {
            Some(leg) => force[leg] += d.contact_force(c)[0],
            None => other += 1,
        }
    }
    let q = &d.qpos()[3..7];
    let pitch = (2.0 * (q[0] * q[2] - q[3] * q[1])).asin();
    println!("{label}");
    println!(
        "  stand: z {:.4} m, pitch {pitch:+.3} rad, foot N ({}) {:.1?}, other contacts {other}, creep {:.1} mm",
        d.qpos()[2],
        LEGS.join(" "),
        force,
        creep * 1e3
    );

    // Trot sweep.
    let (mut steps, mut iters, mut iters_max, mut seconds) = (0usize, 0usize, 0, 0.0);
    let mut speeds = Vec::new();
    for freq in [1.5, 2.0, 2.5] {
        for amp in [0.2, 0.3] {
            d.reset_keyframe(ids.home_key).unwrap();
            for _ in 0..200 {
                pd_step(&mut d, ids, &DEFAULT_POSE);
            }
            let x0 = d.qpos()[0];
            let clock = Instant::now();
            for k in 0..800 {
                pd_step(&mut d, ids, &trot_target(k as f64 * 0.005, freq, amp));
                let n = d.solver_niter()[0];
                iters += n as usize;
                iters_max = iters_max.max(n);
            }
            seconds += clock.elapsed().as_secs_f64();
            steps += 800;
            speeds.push(format!("{:+.2}", (d.qpos()[0] - x0) / 4.0));
        }
    }
    println!(
        "  trot vx m/s (f 1.5/2/2.5 Hz x amp 0.2/0.3): {}; solver iters {:.1} mean, {iters_max} max; {:.0} steps/s",
        speeds.join(" "),
        iters as f64 / steps as f64,
        steps as f64 / seconds
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        report("shipped (assets/go2.xml)", GO2_XML);
        for attrs in [
            "",
            r#"integrator="implicitfast""#,
            r#"integrator="implicitfast" impratio="10""#,
            r#"integrator="implicitfast" cone="elliptic" impratio="100""#,
            r#"integrator="implicitfast" solver="PGS" iterations="20" impratio="10""#,
        ] {
            let label = if attrs.is_empty() {
                "MuJoCo defaults"
            } else {
                attrs
            };
            report(label, &with_options(attrs));
        }
    } else {
        for attrs in &args {
            if attrs.contains("=>") {
                report(attrs, &with_edits(attrs));
                continue;
            }
            let label = if attrs.is_empty() {
                "MuJoCo defaults"
            } else {
                attrs
            };
            report(label, &with_options(attrs));
        }
    }
}
