//! The policy's input, built from a [`LowState`] exactly as the deploy file
//! lays it out and as the training env (`randpol-go2`'s `write_obs`)
//! computes it: terms in the file's order, per-joint terms in policy order,
//! each element clipped to `[-clip, clip]` and then scaled.
//!
//! Everything is computed in f64 from the f32 readings and rounded once at
//! the end, as the env rounds its f64 physics state, so the two agree to
//! f32 rounding (a randpol-go2 test feeds both the same simulated state).

use randpol_go2_sdk::deploy_file::{NUM_JOINTS, TermKind};
use randpol_go2_sdk::{DeployConfig, LowState};

use crate::command::VelocityCommand;

/// `(0, 0, -1)` (gravity's direction in the world) in the body frame of the
/// unit quaternion `q = (w, x, y, z)`: `conj(q) * g * q`, that is `R^T g`.
/// `q` is normalized first; a zero quaternion gives NaNs.
pub fn projected_gravity(q: [f32; 4]) -> [f64; 3] {
    let n = q
        .iter()
        .map(|&c| f64::from(c) * f64::from(c))
        .sum::<f64>()
        .sqrt();
    let [w, x, y, z] = q.map(|c| f64::from(c) / n);
    // The third row of R, negated: R^T (0, 0, -1) = -(R[2][0], R[2][1], R[2][2]).
    [
        -2.0 * (x * z - w * y),
        -2.0 * (y * z + w * x),
        -(1.0 - 2.0 * (x * x + y * y)),
    ]
}

/// One term, resolved from the deploy file.
#[derive(Debug, Clone, Copy)]
struct Term {
    kind: TermKind,
    offset: usize,
    scale: f64,
}

/// Builds observations for one deploy file; holds no per-call buffers, so
/// [`ObservationBuilder::build`] allocates nothing.
#[derive(Debug, Clone)]
pub struct ObservationBuilder {
    terms: Vec<Term>,
    dim: usize,
    clip: f64,
    scale_first: bool,
    joint_ids_map: [usize; NUM_JOINTS],
    default_joint_pos: [f64; NUM_JOINTS],
}

impl ObservationBuilder {
    /// Fails (key, problem) on a layout a runtime cannot build; a file that
    /// passed [`DeployConfig::load`] never does.
    pub fn new(deploy: &DeployConfig) -> Result<ObservationBuilder, (String, String)> {
        deploy.validate()?;
        let o = &deploy.observation;
        let terms = o
            .terms
            .iter()
            .map(|t| Term {
                kind: TermKind::from_name(&t.name).expect("validate() checked the term names"),
                offset: t.offset,
                scale: t.scale,
            })
            .collect();
        Ok(ObservationBuilder {
            terms,
            dim: o.dim,
            clip: o.clip,
            scale_first: o.scale_first,
            joint_ids_map: deploy.joint_ids_map,
            default_joint_pos: deploy.default_joint_pos,
        })
    }

    /// Width of the observation.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Writes the observation for `state` into `out[..dim]`. `last_action`
    /// is the policy's previous raw output (policy order).
    ///
    /// # Panics
    /// If `out` is shorter than [`ObservationBuilder::dim`].
    pub fn build(
        &self,
        state: &LowState,
        command: VelocityCommand,
        last_action: &[f32; NUM_JOINTS],
        out: &mut [f32],
    ) {
        assert!(out.len() >= self.dim, "observation buffer too short");
        let imu = &state.imu_state;
        let motor = |i: usize| &state.motor_state[self.joint_ids_map[i]];
        for t in &self.terms {
            let put = |out: &mut [f32], k: usize, v: f64| {
                let c = self.clip;
                out[t.offset + k] = if self.scale_first {
                    (v * t.scale).clamp(-c, c)
                } else {
                    v.clamp(-c, c) * t.scale
                } as f32;
            };
            match t.kind {
                TermKind::BaseAngVel => {
                    for (k, &g) in imu.gyroscope.iter().enumerate() {
                        put(out, k, f64::from(g));
                    }
                }
                TermKind::ProjectedGravity => {
                    for (k, g) in projected_gravity(imu.quaternion).into_iter().enumerate() {
                        put(out, k, g);
                    }
                }
                TermKind::VelocityCommands => {
                    for (k, c) in command.as_array().into_iter().enumerate() {
                        put(out, k, f64::from(c));
                    }
                }
                TermKind::JointPosRel => {
                    for i in 0..NUM_JOINTS {
                        put(out, i, f64::from(motor(i).q) - self.default_joint_pos[i]);
                    }
                }
                TermKind::JointVelRel => {
                    for i in 0..NUM_JOINTS {
                        put(out, i, f64::from(motor(i).dq));
                    }
                }
                TermKind::LastAction => {
                    for (i, &a) in last_action.iter().enumerate() {
                        put(out, i, f64::from(a));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::go2_deploy;

    fn close(got: &[f32], want: &[f64], what: &str) {
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((f64::from(*g) - w).abs() < 1e-6, "{what}[{k}]: {g} != {w}");
        }
    }

    #[test]
    fn projected_gravity_of_a_pitch_and_of_a_yawed_roll() {
        // Pitched nose-down by 0.3 rad about y: gravity leans to +x.
        let (c, s) = (0.15f32.cos(), 0.15f32.sin());
        let g = projected_gravity([c, 0.0, s, 0.0]);
        let want = [0.3f64.sin(), 0.0, -0.3f64.cos()];
        for k in 0..3 {
            assert!((g[k] - want[k]).abs() < 1e-7, "{g:?}");
        }
        // Yawed 90 deg, then rolled 30 deg about the body x axis:
        // q = q_yaw * q_roll = 0.7071 (c15, s15, s15, c15). A yaw does not
        // move gravity in the body, so it is the roll's: (0, -0.5, -0.8660).
        let (c, s) = (15f32.to_radians().cos(), 15f32.to_radians().sin());
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let q = [h * c, h * s, h * s, h * c];
        let g = projected_gravity(q);
        let want = [0.0, -0.5, -0.866_025_4];
        for k in 0..3 {
            assert!((g[k] - want[k]).abs() < 1e-6, "{g:?}");
        }
        // Not unit length: normalized first.
        let g2 = projected_gravity(q.map(|v| 2.0 * v));
        for k in 0..3 {
            assert!((g2[k] - g[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_observation_of_a_tilted_moving_robot_by_hand() {
        let d = go2_deploy();
        let b = ObservationBuilder::new(&d).unwrap();
        assert_eq!(b.dim(), 45);
        let mut s = LowState::default();
        let (c, sn) = (15f32.to_radians().cos(), 15f32.to_radians().sin());
        let h = std::f32::consts::FRAC_1_SQRT_2;
        s.imu_state.quaternion = [h * c, h * sn, h * sn, h * c];
        s.imu_state.gyroscope = [1.0, -2.0, 0.5];
        // SDK motor m at 0.1 m rad and moving at m rad/s, except motor 11
        // (RL calf), spinning at 5000 rad/s: clipped to 100 before scaling.
        for m in 0..NUM_JOINTS {
            s.motor_state[m].q = 0.1 * m as f32;
            s.motor_state[m].dq = m as f32;
        }
        s.motor_state[11].dq = 5000.0;
        let last: [f32; NUM_JOINTS] = std::array::from_fn(|i| i as f32 - 6.0);
        let command = VelocityCommand {
            vx: 0.5,
            vy: 0.0,
            wz: -0.25,
        };
        let mut obs = [f32::NAN; 45];
        b.build(&s, command, &last, &mut obs);

        close(&obs[0..3], &[0.2, -0.4, 0.1], "gyro x 0.2");
        close(&obs[3..6], &[0.0, -0.5, -0.866_025_4], "gravity");
        close(&obs[6..9], &[0.5, 0.0, -0.25], "command");
        // Policy joint i reads motor joint_ids_map[i] = [3, 0, 9, 6, 4, 1,
        // 10, 7, 5, 2, 11, 8], minus the default pose [0.1, -0.1, 0.1, -0.1,
        // 0.8, 0.8, 1.0, 1.0, -1.5 x 4].
        close(
            &obs[9..21],
            &[
                0.2, 0.1, 0.8, 0.7, -0.4, -0.7, 0.0, -0.3, 2.0, 1.7, 2.6, 2.3,
            ],
            "joint_pos_rel",
        );
        // x 0.05; motor 11 (policy 10) clipped to 100 first: 5.0.
        close(
            &obs[21..33],
            &[
                0.15, 0.0, 0.45, 0.3, 0.2, 0.05, 0.5, 0.35, 0.25, 0.1, 5.0, 0.4,
            ],
            "joint_vel_rel",
        );
        let want_last: Vec<f64> = (0..12).map(|i| i as f64 - 6.0).collect();
        close(&obs[33..45], &want_last, "last_action");
    }

    #[test]
    fn scale_first_scales_before_the_clip() {
        let mut d = go2_deploy();
        let mut s = LowState::default();
        s.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0];
        s.motor_state[3].dq = 5000.0;
        let mut obs = [0.0f32; 45];
        let zero = [0.0; NUM_JOINTS];
        ObservationBuilder::new(&d)
            .unwrap()
            .build(&s, VelocityCommand::ZERO, &zero, &mut obs);
        assert_eq!(obs[21], 5.0, "clip 100, then x 0.05");
        d.observation.scale_first = true;
        ObservationBuilder::new(&d)
            .unwrap()
            .build(&s, VelocityCommand::ZERO, &zero, &mut obs);
        assert_eq!(obs[21], 100.0, "x 0.05 = 250, then clip 100");
    }
}
