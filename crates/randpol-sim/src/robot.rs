//! [`SimRobot`]: the project's Go2 in MuJoCo behind the robot's own
//! low-level interface (a `LowCmd` in, a `LowState` out, 1 ms per step).
//!
//! # When each reading is taken
//! A step runs the motor law on the state at its start, solves and
//! integrates (MuJoCo's `mj_step2`), then computes the positions,
//! velocities and contacts of the new state (`mj_step1`). So after a step:
//! joint q/dq, the IMU orientation and rate and the `SportModeState`
//! position/velocity are the new state's; the torque, the accelerometer and
//! the foot forces are those of the millisecond just simulated (they only
//! exist for an interval). unitree_mujoco reads all its sensors after
//! `mj_step`, i.e. positions one step old; here q and the orientation a
//! controller gets are current.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use randpol_go2::env::{CONTACT_FORCE_THRESHOLD, PdActuator, TILT_LIMIT, rotate_inverse};
use randpol_go2::mujoco_rs::prelude::*;
use randpol_go2::{DEFAULT_POSE, JOINT_IDS_MAP, NUM_JOINTS, NUM_LEGS};
use randpol_go2_sdk::motor::NUM_LEG_MOTORS;
use randpol_go2_sdk::{
    Gamepad, ImuState, LowCmd, LowState, MotorCmd, POS_STOP_F, SportModeState, TimeSpec, VEL_STOP_F,
};

use crate::command_queue::{CommandQueue, LegCommand};
use crate::gamepad_script::GamepadScript;
use crate::model::{self, SensorAdr, SimIds};
use crate::options::{SimOptions, StartPose};

/// The crouch of [`StartPose::Lying`], per leg (hip, thigh, calf).
const LYING_LEG: [f64; 3] = [0.0, 1.36, -2.65];
/// How far the lowest shape starts above the floor in the lying start (m).
const LYING_CLEARANCE: f64 = 0.002;
/// How far the feet start above the ground in the standing start on a
/// user's model (m): the project's `home` keyframe leaves about as much.
const STANDING_CLEARANCE: f64 = 0.002;

/// The model's data, owning its model (one robot, one model).
pub type SimData = MjData<Box<MjModel>>;

/// SDK leg `l` (FR FL RR RL, the order of `foot_force`) is model leg
/// `SDK_LEG_TO_LEG[l]` (FL FR RL RR, [`randpol_go2::LEGS`]).
const SDK_LEG_TO_LEG: [usize; NUM_LEGS] = [1, 0, 3, 2];

/// What the robot has done with the commands it received.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimStats {
    /// Commands given to [`SimRobot::apply_command`].
    pub received: u64,
    /// Of those, dropped because their CRC did not verify.
    pub dropped_crc: u64,
    /// Commands that reached the motors.
    pub applied: u64,
    /// Accepted commands overtaken by a later one due on the same tick,
    /// which therefore never reached the motors.
    pub superseded: u64,
    /// Accepted commands with a non-finite number in a leg motor's
    /// q/dq/tau/kp/kd; that motor applies no torque while it holds one.
    pub nonfinite: u64,
    /// Physics steps taken.
    pub steps: u64,
}

/// Where SDK motor `m` lives in the model.
#[derive(Debug, Clone, Copy)]
struct Motor {
    /// Policy joint index (the index of the limits in randpol-go2).
    joint: usize,
    qpos: usize,
    dof: usize,
    actuator: usize,
}

/// What the robot reports: the readings after noise.
#[derive(Debug, Clone, Copy, Default)]
struct Readings {
    q: [f64; NUM_LEG_MOTORS],
    dq: [f64; NUM_LEG_MOTORS],
    tau: [f64; NUM_LEG_MOTORS],
    quat: [f64; 4],
    gyro: [f64; 3],
    acc: [f64; 3],
    foot: [f64; NUM_LEGS],
}

/// The part of the contact list a reading needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GeomRole {
    Other,
    /// The ground (a collision shape of the world body).
    Ground,
    /// A foot, by SDK leg.
    Foot(usize),
    /// The trunk or a head shape: touching the ground is a fall.
    Base,
}

/// Where the gamepad bytes come from.
#[derive(Debug, Clone)]
enum GamepadSource {
    Fixed(Gamepad),
    Script(GamepadScript),
}

/// A simulated Go2 speaking the low-level protocol. See the crate docs for
/// the loop that drives it.
pub struct SimRobot {
    data: SimData,
    ids: SimIds,
    sensors: SensorAdr,
    /// With `physics_step_ms` resolved to the step in use.
    opts: SimOptions,
    step_ms: u32,
    notes: Vec<String>,
    motors: [Motor; NUM_LEG_MOTORS],
    foot_geoms: [usize; NUM_LEGS],
    geom_role: Vec<GeomRole>,
    /// Applies the torque limits exactly as training does (its gains are
    /// unused: the motor law is the command's).
    limiter: PdActuator,
    /// The command the motors run now; all zero (no torque) until one
    /// arrives, as motors that have never been commanded.
    held: LegCommand,
    held_finite: [bool; NUM_LEG_MOTORS],
    queue: CommandQueue,
    tick: u64,
    /// The tick the first command arrived at: time 0 of the push (and of
    /// the bridge's gamepad script).
    first_command_tick: Option<u64>,
    pushed: bool,
    stats: SimStats,
    /// Torque applied in the last step (N m), SDK order.
    tau: [f64; NUM_LEG_MOTORS],
    /// Normal force on each foot in the last step (N), SDK leg order.
    foot_force: [f64; NUM_LEGS],
    /// Largest trunk/head ground-contact force in the last step (N).
    base_force: f64,
    /// The accelerometer over the last step.
    acc: [f64; 3],
    readings: Readings,
    rng: ChaCha8Rng,
    gamepad: GamepadSource,
}

impl SimRobot {
    /// The robot of `opts`, at tick 0 in its start pose, motors unpowered.
    pub fn new(mut opts: SimOptions) -> Result<Self, String> {
        let built = model::build(&opts)?;
        opts.physics_step_ms = Some(built.step_ms);
        let ids = built.ids;
        let sensors = built.sensors;
        let motors = std::array::from_fn(|m| {
            let joint = JOINT_IDS_MAP
                .iter()
                .position(|&sdk| sdk == m)
                .expect("JOINT_IDS_MAP is a permutation of the 12 SDK motors");
            Motor {
                joint,
                qpos: ids.joint_qpos_adr[joint],
                dof: ids.joint_dof_adr[joint],
                actuator: ids.actuators[joint],
            }
        });
        let foot_geoms = SDK_LEG_TO_LEG.map(|l| ids.foot_geoms[l]);
        let ngeom = usize::try_from(built.model.ngeom()).map_err(|e| e.to_string())?;
        let mut geom_role = vec![GeomRole::Other; ngeom];
        for &g in &ids.base_geoms {
            geom_role[g] = GeomRole::Base;
        }
        for &g in &ids.ground_geoms {
            geom_role[g] = GeomRole::Ground;
        }
        for (l, &g) in foot_geoms.iter().enumerate() {
            geom_role[g] = GeomRole::Foot(l);
        }
        let data = MjData::new(Box::new(built.model));
        let mut robot = Self {
            data,
            ids,
            sensors,
            step_ms: built.step_ms,
            notes: built.notes,
            motors,
            foot_geoms,
            geom_role,
            limiter: PdActuator {
                kp: 0.0,
                kd: 0.0,
                torque_speed_curve: opts.torque_speed_curve,
            },
            held: [MotorCmd::default(); NUM_LEG_MOTORS],
            held_finite: [true; NUM_LEG_MOTORS],
            queue: CommandQueue::new(opts.latency_ms),
            tick: 0,
            first_command_tick: None,
            pushed: false,
            stats: SimStats::default(),
            tau: [0.0; NUM_LEG_MOTORS],
            foot_force: [0.0; NUM_LEGS],
            base_force: 0.0,
            acc: [0.0; 3],
            readings: Readings::default(),
            rng: ChaCha8Rng::seed_from_u64(opts.seed),
            gamepad: GamepadSource::Fixed(Gamepad::default()),
            opts,
        };
        robot.reset()?;
        Ok(robot)
    }

    /// Back to tick 0 in the start pose: motors unpowered, no command in
    /// flight, counters and the noise stream restarted. The gamepad source
    /// stays (a script restarts with the clock).
    pub fn reset(&mut self) -> Result<(), String> {
        match (self.ids.home_key, self.opts.start) {
            (Some(key), StartPose::Standing) => self
                .data
                .reset_keyframe(key)
                .map_err(|e| format!("sim: cannot reset to the home keyframe: {e:?}"))?,
            (_, StartPose::Standing) => {
                self.data.reset();
                self.place_on_ground(|m| DEFAULT_POSE[m.joint], STANDING_CLEARANCE);
            }
            (_, StartPose::Lying) => {
                self.data.reset();
                self.place_on_ground(|m| LYING_LEG[JOINT_IDS_MAP[m.joint] % 3], LYING_CLEARANCE);
            }
        }
        self.first_command_tick = None;
        self.pushed = false;
        self.held = [MotorCmd::default(); NUM_LEG_MOTORS];
        self.held_finite = [true; NUM_LEG_MOTORS];
        self.queue.clear();
        self.tick = 0;
        self.stats = SimStats::default();
        self.tau = [0.0; NUM_LEG_MOTORS];
        self.data.ctrl_mut().fill(0.0);
        self.rng = ChaCha8Rng::seed_from_u64(self.opts.seed);
        self.refresh();
        Ok(())
    }

    /// Sets each leg joint to `pose(motor)`, the base level, and finds the
    /// lowest base height at which nothing touches the ground (bisection on
    /// the contact test), then lifts it by `clearance`.
    fn place_on_ground(&mut self, pose: impl Fn(&Motor) -> f64, clearance: f64) {
        for motor in &self.motors {
            self.data.qpos_mut()[motor.qpos] = pose(motor);
        }
        let a = self.ids.root_qpos_adr;
        self.data.qpos_mut()[a + 3..a + 7].copy_from_slice(&[1.0, 0.0, 0.0, 0.0]);
        let z = a + 2;
        let (mut touching, mut clear) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (touching + clear);
            self.data.qpos_mut()[z] = mid;
            self.data.forward();
            if self.touches_ground() {
                touching = mid;
            } else {
                clear = mid;
            }
        }
        self.data.qpos_mut()[z] = clear + clearance;
    }

    /// Whether any contact of the current state involves the ground (a
    /// user's model may also have contacts between its own shapes).
    fn touches_ground(&self) -> bool {
        self.data.contact().iter().any(|c| {
            self.geom_role[c.geom1 as usize] == GeomRole::Ground
                || self.geom_role[c.geom2 as usize] == GeomRole::Ground
        })
    }

    /// Sets the joints (SDK order) and their velocities, keeping the base
    /// where it is, and recomputes everything derived from them. For tests
    /// and for starting from a pose of one's own.
    pub fn set_joint_state(&mut self, q: &[f64; NUM_LEG_MOTORS], dq: &[f64; NUM_LEG_MOTORS]) {
        for (m, motor) in self.motors.iter().enumerate() {
            self.data.qpos_mut()[motor.qpos] = q[m];
            self.data.qvel_mut()[motor.dof] = dq[m];
        }
        self.refresh();
    }

    /// After the state was set from outside: the whole forward pass (so
    /// that the next step can go straight to `mj_step2`), then the readings.
    fn refresh(&mut self) {
        self.data.forward();
        self.read_interval();
        self.measure();
    }

    /// A command arrives. One whose CRC fails is dropped and counted, as
    /// the robot ignores a corrupted frame; otherwise it takes effect at
    /// the first step `latency_ms` after now (the next step when 0) and
    /// holds until a later one takes effect. Returns whether it was
    /// accepted. Only the 12 leg motors are read.
    pub fn apply_command(&mut self, cmd: &LowCmd) -> bool {
        self.stats.received += 1;
        self.first_command_tick.get_or_insert(self.tick);
        if !cmd.crc_ok() {
            self.stats.dropped_crc += 1;
            return false;
        }
        let mut legs = [MotorCmd::default(); NUM_LEG_MOTORS];
        legs.copy_from_slice(&cmd.motor_cmd[..NUM_LEG_MOTORS]);
        if legs
            .iter()
            .any(|c| ![c.q, c.dq, c.tau, c.kp, c.kd].iter().all(|x| x.is_finite()))
        {
            self.stats.nonfinite += 1;
        }
        let due = self.tick + u64::from(self.opts.latency_ms);
        if self.queue.push(due, &legs) {
            self.stats.superseded += 1;
        }
        true
    }

    /// Advances one physics step (`physics_step_ms`, 1 ms by default): the
    /// motor law on the state now, the step, the readings of the new state.
    pub fn step(&mut self) {
        if let Some(cmd) = self.queue.pop_due(self.tick) {
            self.held = cmd;
            for (ok, c) in self.held_finite.iter_mut().zip(&self.held) {
                *ok = [c.q, c.dq, c.tau, c.kp, c.kd].iter().all(|x| x.is_finite());
            }
            self.stats.applied += 1;
        }
        for (m, motor) in self.motors.iter().enumerate() {
            let q = self.data.qpos()[motor.qpos];
            let dq = self.data.qvel()[motor.dof];
            let tau = if self.held_finite[m] {
                let tau = motor_law(&self.held[m], q, dq, self.opts.kp_scale);
                self.limiter.clip(motor.joint, tau, dq)
            } else {
                0.0
            };
            self.tau[m] = tau;
            self.data.ctrl_mut()[motor.actuator] = tau;
        }
        self.data.step2();
        self.read_interval();
        self.tick += u64::from(self.step_ms);
        self.stats.steps += 1;
        self.maybe_push();
        self.data.step1();
        self.measure();
    }

    /// The push of the options, once, at the first step end at or after
    /// its time: added to the integrated velocity before `mj_step1`
    /// computes anything from it, so the state after the step carries
    /// exactly the set change.
    fn maybe_push(&mut self) {
        let (Some(push), Some(t0)) = (self.opts.push, self.first_command_tick) else {
            return;
        };
        if self.pushed || ((self.tick - t0) as f64) < push.at_s * 1000.0 - 1e-9 {
            return;
        }
        self.pushed = true;
        let dv = rotate(self.base_quat(), push.velocity);
        let v = self.ids.root_dof_adr;
        for (k, d) in dv.iter().enumerate() {
            self.data.qvel_mut()[v + k] += d;
        }
    }

    /// Whether the push of the options has been applied.
    pub fn pushed(&self) -> bool {
        self.pushed
    }

    /// The readings that belong to the step just solved (see the module
    /// docs): accelerometer and contact forces. Must run before `mj_step1`
    /// rebuilds the contact list, while `efc_force` still matches it.
    fn read_interval(&mut self) {
        let acc = self.sensors.acc;
        self.acc
            .copy_from_slice(&self.data.sensordata()[acc..acc + 3]);
        self.foot_force = [0.0; NUM_LEGS];
        self.base_force = 0.0;
        for (i, con) in self.data.contact().iter().enumerate() {
            let (g1, g2) = (con.geom1 as usize, con.geom2 as usize);
            let other = if self.geom_role[g1] == GeomRole::Ground {
                g2
            } else if self.geom_role[g2] == GeomRole::Ground {
                g1
            } else {
                continue;
            };
            match self.geom_role[other] {
                GeomRole::Other | GeomRole::Ground => {}
                GeomRole::Foot(l) => self.foot_force[l] += self.data.contact_force(i)[0],
                GeomRole::Base => {
                    // Training's contact sensor: the force's magnitude.
                    let f = self.data.contact_force(i);
                    let f = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                    self.base_force = self.base_force.max(f);
                }
            }
        }
    }

    /// What the sensors report of the current state, noise included.
    fn measure(&mut self) {
        let d = &self.data;
        let sd = d.sensordata();
        let s = self.sensors;
        let mut r = Readings {
            quat: [sd[s.quat], sd[s.quat + 1], sd[s.quat + 2], sd[s.quat + 3]],
            gyro: [sd[s.gyro], sd[s.gyro + 1], sd[s.gyro + 2]],
            acc: self.acc,
            foot: self.foot_force,
            tau: self.tau,
            ..Readings::default()
        };
        for (m, motor) in self.motors.iter().enumerate() {
            r.q[m] = d.qpos()[motor.qpos];
            r.dq[m] = d.qvel()[motor.dof];
        }
        let n = self.opts.noise;
        if n.any() {
            // One draw per value in a fixed order whatever is switched on,
            // so turning one noise on leaves the others' draws unchanged.
            let rng = &mut self.rng;
            let mut g = |std: f64| std * rng.sample::<f64, _>(StandardNormal);
            for m in 0..NUM_LEG_MOTORS {
                r.q[m] += g(n.joint_pos);
                r.dq[m] += g(n.joint_vel);
                r.tau[m] += g(n.joint_tau);
            }
            for k in 0..3 {
                r.gyro[k] += g(n.gyro);
                r.acc[k] += g(n.accel);
            }
            let turn = [g(n.orientation), g(n.orientation), g(n.orientation)];
            r.quat = turn_by(r.quat, turn);
            for f in &mut r.foot {
                *f += g(n.foot_force);
            }
        }
        self.readings = r;
    }

    /// Fills what the robot reports in `s` (motor q, dq, tau_est in SDK
    /// order; the IMU; foot forces; tick; the gamepad) and then its CRC.
    /// Every other field keeps what `s` held (zero in a default state).
    pub fn write_state(&self, s: &mut LowState) {
        let r = &self.readings;
        for m in 0..NUM_LEG_MOTORS {
            let st = &mut s.motor_state[m];
            st.q = r.q[m] as f32;
            st.dq = r.dq[m] as f32;
            st.tau_est = r.tau[m] as f32;
        }
        s.imu_state = self.imu_state();
        s.foot_force = self.foot_force_i16();
        // u32 milliseconds wrap after 49.7 days, as the field does.
        s.tick = self.tick as u32;
        s.wireless_remote = self.wireless_remote();
        s.fill_crc();
    }

    /// Fills `SportModeState`: `position` and `velocity` of the IMU site in
    /// the world frame (as unitree_mujoco's framepos/framelinvel sensors on
    /// that site), without noise; also `stamp` (sim time), `imu_state` and
    /// `foot_force` as in `LowState`. Every other field keeps what `s` held.
    pub fn write_sport_state(&self, s: &mut SportModeState) {
        let sd = self.data.sensordata();
        let (p, v) = (self.sensors.pos, self.sensors.vel);
        s.stamp = TimeSpec {
            sec: (self.tick / 1000) as i32,
            nanosec: (self.tick % 1000) as u32 * 1_000_000,
        };
        s.imu_state = self.imu_state();
        s.position = [sd[p] as f32, sd[p + 1] as f32, sd[p + 2] as f32];
        s.velocity = [sd[v] as f32, sd[v + 1] as f32, sd[v + 2] as f32];
        s.foot_force = self.foot_force_i16();
    }

    fn imu_state(&self) -> ImuState {
        let r = &self.readings;
        ImuState {
            quaternion: r.quat.map(|x| x as f32),
            gyroscope: r.gyro.map(|x| x as f32),
            accelerometer: r.acc.map(|x| x as f32),
            rpy: rpy(r.quat).map(|x| x as f32),
            temperature: 0,
        }
    }

    /// Newtons, rounded: the robot's unit for this field is not
    /// documented (see the crate docs).
    fn foot_force_i16(&self) -> [i16; NUM_LEGS] {
        self.readings
            .foot
            .map(|f| f.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16)
    }

    /// The gamepad's `wireless_remote` bytes at the current tick.
    pub fn wireless_remote(&self) -> [u8; 40] {
        match &self.gamepad {
            GamepadSource::Fixed(pad) => pad.to_wireless_remote(),
            GamepadSource::Script(script) => script.wireless_remote_at_ms(self.tick),
        }
    }

    /// Drives the gamepad from `script`, on the robot's clock (tick = ms).
    pub fn set_gamepad_script(&mut self, script: GamepadScript) {
        self.gamepad = GamepadSource::Script(script);
    }

    /// Holds the gamepad in `pad` (replacing any script), for a caller that
    /// drives it live.
    pub fn set_gamepad(&mut self, pad: Gamepad) {
        self.gamepad = GamepadSource::Fixed(pad);
    }

    /// Simulated milliseconds since the start: the `LowState` tick (one per
    /// physics step at the default 1 ms step).
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time (s), exact in steps.
    pub fn time(&self) -> f64 {
        self.tick as f64 * 1e-3
    }

    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    pub fn stats(&self) -> SimStats {
        self.stats
    }

    /// Commands accepted but not yet applied (latency in flight).
    pub fn commands_in_flight(&self) -> usize {
        self.queue.len()
    }

    /// The torque each motor applied in the last step (N m, SDK order),
    /// after the limits; what MuJoCo's actuator received.
    pub fn applied_torques(&self) -> [f64; NUM_LEG_MOTORS] {
        self.tau
    }

    /// The motor command held now (SDK order).
    pub fn held_command(&self) -> &LegCommand {
        &self.held
    }

    /// True joint positions (rad) and velocities (rad/s), SDK order.
    pub fn joint_state(&self) -> ([f64; NUM_LEG_MOTORS], [f64; NUM_LEG_MOTORS]) {
        let (qp, qv) = (self.data.qpos(), self.data.qvel());
        (
            self.motors.map(|m| qp[m.qpos]),
            self.motors.map(|m| qv[m.dof]),
        )
    }

    /// Ground normal force on each foot in the last step (N), SDK leg
    /// order (FR FL RR RL), without noise.
    pub fn foot_forces(&self) -> [f64; NUM_LEGS] {
        self.foot_force
    }

    /// Base (trunk) position in the world (m): the base body's origin.
    pub fn base_position(&self) -> [f64; 3] {
        let a = self.ids.root_qpos_adr;
        let qp = self.data.qpos();
        [qp[a], qp[a + 1], qp[a + 2]]
    }

    /// Base orientation, unit quaternion (w, x, y, z).
    pub fn base_quat(&self) -> [f64; 4] {
        let a = self.ids.root_qpos_adr + 3;
        let qp = self.data.qpos();
        let q = [qp[a], qp[a + 1], qp[a + 2], qp[a + 3]];
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        q.map(|x| x / n)
    }

    /// Base linear velocity in the world frame (m/s).
    pub fn base_lin_vel_world(&self) -> [f64; 3] {
        let v = self.ids.root_dof_adr;
        let qv = self.data.qvel();
        [qv[v], qv[v + 1], qv[v + 2]]
    }

    /// Base linear velocity in the base frame (m/s): x forward, y left;
    /// what the training task's commands track.
    pub fn base_lin_vel_body(&self) -> [f64; 3] {
        rotate_inverse(self.base_quat(), self.base_lin_vel_world())
    }

    /// Base angular velocity in the base frame (rad/s).
    pub fn base_ang_vel_body(&self) -> [f64; 3] {
        let v = self.ids.root_dof_adr;
        let qv = self.data.qvel();
        [qv[v + 3], qv[v + 4], qv[v + 5]]
    }

    /// Yaw rate (rad/s): the base-frame z rate, the quantity the training
    /// task's yaw command tracks.
    pub fn yaw_rate(&self) -> f64 {
        self.base_ang_vel_body()[2]
    }

    /// Gravity's direction in the base frame (unit; (0, 0, -1) level).
    pub fn gravity_body(&self) -> [f64; 3] {
        rotate_inverse(self.base_quat(), [0.0, 0.0, -1.0])
    }

    /// Angle between the base's up axis and the world's (rad).
    pub fn tilt(&self) -> f64 {
        (-self.gravity_body()[2]).clamp(-1.0, 1.0).acos()
    }

    /// Fallen, as training's terminations define a failure: the trunk or a
    /// head shape pressed on the ground with more than
    /// [`CONTACT_FORCE_THRESHOLD`] in the last step, or the tilt past
    /// [`TILT_LIMIT`]. (Training has no base-height termination.)
    pub fn fallen(&self) -> bool {
        self.base_force > CONTACT_FORCE_THRESHOLD || self.tilt() > TILT_LIMIT
    }

    /// Total mass of the robot with its payload (kg).
    pub fn total_mass(&self) -> f64 {
        self.data.model().body_subtreemass()[0]
    }

    /// The MuJoCo data (and through it the model), for inspection.
    pub fn data(&self) -> &SimData {
        &self.data
    }

    /// Ids of the elements the robot reads.
    pub fn ids(&self) -> &SimIds {
        &self.ids
    }

    /// The physics step in use (ms).
    pub fn physics_step_ms(&self) -> u32 {
        self.step_ms
    }

    /// What the simulator added to or changed in a user's model file (none
    /// on the project's model), to tell the user.
    pub fn model_notes(&self) -> &[String] {
        &self.notes
    }

    /// Model actuator driven by SDK motor `m`.
    pub fn motor_actuator(&self, m: usize) -> usize {
        self.motors[m].actuator
    }

    /// Foot geoms by SDK leg.
    pub fn foot_geoms(&self) -> [usize; NUM_LEGS] {
        self.foot_geoms
    }
}

const _: () = assert!(NUM_JOINTS == NUM_LEG_MOTORS);

/// The motor's law on command `c` at position `q`, velocity `dq`:
/// `tau + s kp (q* - q) + kd (dq* - dq)`, `s` the options' `kp_scale` (1
/// on the nominal robot). A stop sentinel as target
/// ([`POS_STOP_F`], [`VEL_STOP_F`]) turns its term off, which is what the
/// SDK names them for; unitree_mujoco does not special-case them, so there
/// a sentinel with a non-zero gain saturates the motor.
fn motor_law(c: &MotorCmd, q: f64, dq: f64, kp_scale: f64) -> f64 {
    let mut tau = f64::from(c.tau);
    if c.q != POS_STOP_F {
        tau += kp_scale * f64::from(c.kp) * (f64::from(c.q) - q);
    }
    if c.dq != VEL_STOP_F {
        tau += f64::from(c.kd) * (f64::from(c.dq) - dq);
    }
    tau
}

/// `v` turned by the unit quaternion `q` (w, x, y, z): base frame to world.
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // v + 2 w (u x v) + 2 u x (u x v), u the vector part.
    let c = [
        y * v[2] - z * v[1],
        z * v[0] - x * v[2],
        x * v[1] - y * v[0],
    ];
    let cc = [
        y * c[2] - z * c[1],
        z * c[0] - x * c[2],
        x * c[1] - y * c[0],
    ];
    [0, 1, 2].map(|k| v[k] + 2.0 * (w * c[k] + cc[k]))
}

/// Roll, pitch, yaw of a unit quaternion (w, x, y, z), Z-Y-X, as
/// unitree_mujoco computes `imu_state.rpy`.
pub fn rpy(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
    ]
}

/// `q` turned by the rotation vector `v` (rad) in its own frame:
/// `q * exp(v / 2)`, normalized.
fn turn_by(q: [f64; 4], v: [f64; 3]) -> [f64; 4] {
    let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if angle == 0.0 {
        return q;
    }
    let (s, c) = (0.5 * angle).sin_cos();
    let k = s / angle;
    let d = [c, v[0] * k, v[1] * k, v[2] * k];
    let [w1, x1, y1, z1] = q;
    let [w2, x2, y2, z2] = d;
    let out = [
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ];
    let n = out.iter().map(|x| x * x).sum::<f64>().sqrt();
    out.map(|x| x / n)
}
