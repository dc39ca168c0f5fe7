//! The controller on a fake clock: each transition, each safety rule, the
//! FixStand poses and the Walk targets, against numbers worked out by hand
//! from the deploy fixture (default pose, action scale 0.25, kp 25, kd 0.5,
//! `joint_ids_map = [3, 0, 9, 6, 4, 1, 10, 7, 5, 2, 11, 8]`).

// The joint ranges are the MJCF's four-decimal numbers, not pi fractions.
#![allow(clippy::approx_constant)]

use super::*;
use crate::command::CommandStep;
use crate::test_support::*;
use randpol_go2_sdk::{Buttons, HEAD, LEVEL_FLAG_LOW};

const NONE: &[InputEvent] = &[];

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

type Script = fn(usize, &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError>;

fn zeros(_: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    Ok([0.0; NUM_JOINTS])
}

fn controller_with(script: Script) -> Controller<crate::test_support::ScriptedPolicy<Script>> {
    Controller::new(
        &go2_deploy(),
        ScriptedPolicy::new(script),
        ControllerConfig::default(),
    )
    .unwrap()
}

fn controller() -> Controller<crate::test_support::ScriptedPolicy<Script>> {
    controller_with(zeros)
}

/// Ticks every millisecond over `from..=to` (ms), each with state `s`.
fn run<P: Policy>(c: &mut Controller<P>, from: u64, to: u64, s: &LowState) {
    for t in from..=to {
        c.tick(ms(t), Some(s), NONE)
            .expect("a command once states arrive");
    }
}

fn transitions<P: Policy>(c: &mut Controller<P>) -> Vec<(Mode, Mode, Cause)> {
    c.drain_events()
        .filter_map(|e| match e {
            Event::Transition(t) => Some((t.from, t.to, t.cause)),
            _ => None,
        })
        .collect()
}

fn refusals<P: Policy>(c: &mut Controller<P>) -> Vec<(Request, Refusal)> {
    c.drain_events()
        .filter_map(|e| match e {
            Event::Refused { request, why, .. } => Some((request, why)),
            _ => None,
        })
        .collect()
}

fn key(r: Request) -> InputEvent {
    InputEvent::Request(r)
}

fn q_sent(cmd: &LowCmd) -> [f32; NUM_JOINTS] {
    std::array::from_fn(|m| cmd.motor_cmd[m].q)
}

fn assert_close(got: &[f32], want: &[f32], what: &str) {
    assert_eq!(got.len(), want.len());
    for (m, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() < 1e-6, "{what}[{m}]: {g} != {w}");
    }
}

/// The standing pose of FixStand, SDK order.
const STANDING: [f32; NUM_JOINTS] = [
    0.0, 0.8, -1.5, 0.0, 0.8, -1.5, 0.0, 0.8, -1.5, 0.0, 0.8, -1.5,
];

/// A controller in Walk since `at` ms, fed the standing pose until then
/// (stand requested at 0 with the keyboard).
fn walking<P: Policy>(c: &mut Controller<P>, at: u64) {
    let s = state_at(STANDING);
    c.tick(ms(0), Some(&s), &[key(Request::Stand)]).unwrap();
    run(c, 1, at - 1, &s);
    c.tick(ms(at), Some(&s), &[key(Request::Walk)]).unwrap();
    assert_eq!(c.mode(), Mode::Walk);
    c.drain_events().for_each(drop);
}

fn assert_damping(cmd: &LowCmd, measured: &[f32; NUM_JOINTS]) {
    for m in 0..NUM_JOINTS {
        let mc = &cmd.motor_cmd[m];
        assert_eq!(
            (mc.kp, mc.kd, mc.dq, mc.tau),
            (0.0, 3.0, 0.0, 0.0),
            "motor {m}"
        );
    }
    assert_close(&q_sent(cmd), measured, "damping q");
}

#[test]
fn nothing_is_sent_before_the_first_valid_state() {
    let mut c = controller();
    assert!(c.tick(ms(0), None, NONE).is_none());
    let mut bad_crc = state_at(LYING);
    bad_crc.crc ^= 1;
    assert!(c.tick(ms(1), Some(&bad_crc), NONE).is_none());
    let mut nan = state_at(LYING);
    nan.motor_state[4].dq = f32::NAN;
    nan.fill_crc();
    assert!(c.tick(ms(2), Some(&nan), NONE).is_none());
    let mut no_imu = state_at(LYING);
    no_imu.imu_state.quaternion = [0.0; 4];
    no_imu.fill_crc();
    assert!(c.tick(ms(3), Some(&no_imu), NONE).is_none());
    assert!(c.tick(ms(4), None, &[key(Request::Stand)]).is_none());
    assert_eq!(
        refusals(&mut c),
        [(Request::Stand, Refusal::NoStateYet)],
        "no pose to stand up from yet"
    );
    let n = c.counters();
    assert_eq!(
        (
            n.bad_crc,
            n.not_finite,
            n.bad_quaternion,
            n.valid_states,
            n.commands
        ),
        (1, 1, 1, 0, 0)
    );

    let cmd = c.tick(ms(5), Some(&state_at(LYING)), NONE).unwrap();
    assert!(cmd.crc_ok());
    assert_eq!((cmd.head, cmd.level_flag), (HEAD, LEVEL_FLAG_LOW));
    assert_eq!(
        c.drain_events().collect::<Vec<_>>(),
        [Event::FirstState { at: ms(5) }]
    );
    assert_eq!(c.mode(), Mode::Passive);
}

#[test]
fn passive_damps_every_motor_at_the_measured_pose() {
    let mut c = controller();
    let cmd = c.tick(ms(0), Some(&state_at(LYING)), NONE).unwrap();
    assert_damping(cmd, &LYING);
    for m in 0..NUM_JOINTS {
        assert_eq!(cmd.motor_cmd[m].mode, MOTOR_MODE_SERVO);
    }
    // The Go2's unused slots keep the stop command: no torque.
    for m in NUM_JOINTS..20 {
        assert_eq!(cmd.motor_cmd[m], MotorCmd::stop(), "slot {m}");
    }
}

#[test]
fn fix_stand_goes_through_the_crouch_to_the_standing_pose() {
    let mut c = controller();
    let lying = state_at(LYING);
    c.tick(ms(0), Some(&lying), NONE).unwrap();
    let stand = with_pad(lying.clone(), Buttons::L2 | Buttons::A, 0.0, 0.0, 0.0);
    c.tick(ms(10), Some(&stand), NONE).unwrap();
    assert_eq!(
        transitions(&mut c),
        [(Mode::Passive, Mode::FixStand, Cause::Gamepad)]
    );
    // The robot does not follow: the pose at entry stays the start.
    run(&mut c, 11, 509, &lying);
    let cmd = c.tick(ms(510), Some(&lying), NONE).unwrap();
    // Halfway from LYING (-0.1 | 0.1, 1.2, -2.7) to the crouch (0, 1.36, -2.65).
    let at_half_s = [
        -0.05, 1.28, -2.675, 0.05, 1.28, -2.675, -0.05, 1.28, -2.675, 0.05, 1.28, -2.675,
    ];
    assert_close(&q_sent(cmd), &at_half_s, "t = 0.5 s");
    for m in 0..NUM_JOINTS {
        let (kp, kd) = [(60.0, 5.0), (80.0, 4.0), (80.0, 4.0)][m % 3];
        assert_eq!((cmd.motor_cmd[m].kp, cmd.motor_cmd[m].kd), (kp, kd));
    }
    run(&mut c, 511, 1509, &lying);
    let cmd = c.tick(ms(1510), Some(&lying), NONE).unwrap();
    // Halfway from the crouch to the standing pose (0, 0.8, -1.5).
    let at_1_5_s = [
        0.0, 1.08, -2.075, 0.0, 1.08, -2.075, 0.0, 1.08, -2.075, 0.0, 1.08, -2.075,
    ];
    assert_close(&q_sent(cmd), &at_1_5_s, "t = 1.5 s");
    run(&mut c, 1511, 2509, &lying);
    let cmd = c.tick(ms(2510), Some(&lying), NONE).unwrap();
    assert_close(&q_sent(cmd), &STANDING, "held after 2 s");
    assert_eq!(c.mode(), Mode::FixStand);
}

#[test]
fn the_gamepad_acts_on_rising_edges_and_walks_only_from_fix_stand() {
    let mut c = controller();
    let s = state_at(STANDING);
    let pad = |b: Buttons| with_pad(s.clone(), b, 0.0, 0.0, 0.0);
    c.tick(ms(0), Some(&s), NONE).unwrap();

    c.tick(ms(1), Some(&pad(Buttons::START)), NONE).unwrap();
    assert_eq!(
        refusals(&mut c),
        [(Request::Walk, Refusal::WalkNeedsFixStand)]
    );
    assert_eq!(c.mode(), Mode::Passive);
    // A held button is one press: nothing more.
    c.tick(ms(2), Some(&pad(Buttons::START)), NONE).unwrap();
    assert!(c.drain_events().next().is_none());

    // A without L2, then L2 held while A goes down.
    c.tick(ms(3), Some(&pad(Buttons::A)), NONE).unwrap();
    c.tick(ms(4), Some(&pad(Buttons::NONE)), NONE).unwrap();
    c.tick(ms(5), Some(&pad(Buttons::L2)), NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(6), Some(&pad(Buttons::L2 | Buttons::A)), NONE)
        .unwrap();
    c.tick(ms(7), Some(&pad(Buttons::L2 | Buttons::A)), NONE)
        .unwrap();
    assert_eq!(
        transitions(&mut c),
        [(Mode::Passive, Mode::FixStand, Cause::Gamepad)]
    );

    c.tick(ms(8), Some(&pad(Buttons::NONE)), NONE).unwrap();
    c.tick(ms(9), Some(&pad(Buttons::START)), NONE).unwrap();
    assert_eq!(
        transitions(&mut c),
        [(Mode::FixStand, Mode::Walk, Cause::Gamepad)]
    );
    // From Walk, L2+A stands again and L2+B goes passive.
    c.tick(ms(10), Some(&pad(Buttons::L2 | Buttons::A)), NONE)
        .unwrap();
    c.tick(ms(11), Some(&pad(Buttons::L2)), NONE).unwrap();
    c.tick(ms(12), Some(&pad(Buttons::L2 | Buttons::B)), NONE)
        .unwrap();
    assert_eq!(
        transitions(&mut c),
        [
            (Mode::Walk, Mode::FixStand, Cause::Gamepad),
            (Mode::FixStand, Mode::Passive, Cause::Gamepad)
        ]
    );
}

#[test]
fn the_keyboard_drives_the_same_transitions() {
    let mut c = controller();
    let s = state_at(STANDING);
    c.tick(ms(0), Some(&s), &[key(Request::Walk)]).unwrap();
    c.tick(ms(1), Some(&s), &[key(Request::Stand)]).unwrap();
    c.tick(ms(2), Some(&s), &[key(Request::Walk)]).unwrap();
    c.tick(ms(3), Some(&s), &[key(Request::Passive)]).unwrap();
    let events: Vec<Event> = c.drain_events().skip(1).collect();
    let at = |t: u64, from, to| {
        Event::Transition(Transition {
            at: ms(t),
            from,
            to,
            cause: Cause::Keyboard,
        })
    };
    assert_eq!(
        events,
        [
            Event::Refused {
                at: ms(0),
                request: Request::Walk,
                mode: Mode::Passive,
                why: Refusal::WalkNeedsFixStand
            },
            at(1, Mode::Passive, Mode::FixStand),
            at(2, Mode::FixStand, Mode::Walk),
            at(3, Mode::Walk, Mode::Passive),
        ]
    );
    assert_eq!(
        events[2].to_string(),
        "    0.002 s  FixStand -> Walk (keyboard)"
    );
}

fn spread(_: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    Ok([
        0.4, -0.4, 0.8, -0.8, 0.2, 0.4, -0.4, 0.6, -2.0, 1.0, 0.0, 2.0,
    ])
}

#[test]
fn walk_targets_reach_their_motors_through_the_joint_map() {
    let mut c = controller_with(spread);
    walking(&mut c, 100);
    let cmd = c.last_command();
    // target_i = 0.25 a_i + default_i goes to motor joint_ids_map[i]: e.g.
    // policy 0 (FL hip) 0.25 * 0.4 + 0.1 = 0.2 to motor 3, policy 8 (FL
    // calf) 0.25 * -2 - 1.5 = -2.0 to motor 5, policy 11 (RR calf) -1.0 to
    // motor 8.
    let sdk = [
        -0.2, 0.9, -1.25, 0.2, 0.85, -2.0, -0.3, 1.15, -1.0, 0.3, 0.9, -1.5,
    ];
    assert_close(&q_sent(cmd), &sdk, "walk targets");
    for m in 0..NUM_JOINTS {
        let mc = &cmd.motor_cmd[m];
        assert_eq!((mc.kp, mc.kd, mc.dq, mc.tau), (25.0, 0.5, 0.0, 0.0));
    }
    assert!(cmd.crc_ok());
    // The log reads them back in policy order.
    let r = c.log_record(ms(100));
    assert_close(
        &r.target,
        &[
            0.2, -0.2, 0.3, -0.3, 0.85, 0.9, 0.9, 1.15, -2.0, -1.25, -1.5, -1.0,
        ],
        "logged targets",
    );
    assert_eq!(r.action, spread(0, &[]).unwrap());
}

fn counting(n: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    Ok([0.1 * (n as f32 + 1.0); NUM_JOINTS])
}

#[test]
fn the_policy_runs_every_step_dt_and_sees_its_last_action() {
    let mut c = controller_with(counting);
    walking(&mut c, 100);
    let s = state_at(STANDING);
    // Policy steps at 100, 120, 140, 160, 180 ms.
    run(&mut c, 101, 199, &s);
    assert_eq!(c.counters().policy_steps, 5);
    c.tick(ms(200), Some(&s), NONE).unwrap();
    assert_eq!(c.counters().policy_steps, 6);
    let seen = &c.policy.seen;
    assert_eq!(seen.len(), 6);
    for (n, obs) in seen.iter().enumerate() {
        let last = if n == 0 { 0.0 } else { 0.1 * n as f32 };
        assert_close(&obs[33..45], &[last; NUM_JOINTS], "last_action term");
    }
    // The standing pose against the default one, policy order: hips
    // 0 - (+-0.1), front thighs 0.8 - 0.8, rear thighs 0.8 - 1.0, calves 0.
    assert_close(
        &seen[0][9..21],
        &[
            -0.1, 0.1, -0.1, 0.1, 0.0, 0.0, -0.2, -0.2, 0.0, 0.0, 0.0, 0.0,
        ],
        "joint_pos_rel term",
    );
    assert_close(&seen[0][3..6], &[0.0, 0.0, -1.0], "projected gravity");
}

#[test]
fn a_silent_robot_is_damped_50_ms_after_its_last_valid_state() {
    let mut c = controller();
    walking(&mut c, 100);
    let s = state_at(STANDING);
    run(&mut c, 101, 1000, &s);
    c.tick(ms(1010), None, NONE).unwrap();
    c.tick(ms(1049), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Walk);
    let cmd = c.tick(ms(1050), None, NONE).unwrap();
    assert_damping(cmd, &STANDING);
    assert_eq!(
        transitions(&mut c),
        [(
            Mode::Walk,
            Mode::Damping,
            Cause::StateTimeout { silent: ms(50) }
        )]
    );
    // Damping is left only on request, and not into Walk.
    run(&mut c, 1051, 1060, &s);
    assert_eq!(c.mode(), Mode::Damping);
    c.tick(ms(1061), Some(&s), &[key(Request::Walk)]).unwrap();
    assert_eq!(
        refusals(&mut c),
        [(Request::Walk, Refusal::WalkNeedsFixStand)]
    );
    c.tick(ms(1062), Some(&s), &[key(Request::Passive)])
        .unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    // Passive is damped too when the states stop.
    c.tick(ms(1112), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Damping);
    c.tick(ms(1113), Some(&s), &[key(Request::Stand)]).unwrap();
    assert_eq!(c.mode(), Mode::FixStand);
}

fn controller_with_safety(
    safety: SafetyConfig,
) -> Controller<crate::test_support::ScriptedPolicy<Script>> {
    let config = ControllerConfig {
        safety,
        ..ControllerConfig::default()
    };
    Controller::new(&go2_deploy(), ScriptedPolicy::new(zeros as Script), config).unwrap()
}

fn timeouts<P: Policy>(c: &mut Controller<P>) -> Vec<(Mode, Duration)> {
    transitions(c)
        .into_iter()
        .filter_map(|(from, _, cause)| match cause {
            Cause::StateTimeout { silent } => Some((from, silent)),
            _ => None,
        })
        .collect()
}

#[test]
fn a_gap_in_the_first_second_may_last_up_to_the_startup_bound() {
    // Defaults: 50 ms, and 250 ms for a gap that begins less than 1000 ms
    // after the first valid state (0 ms here). Last state at 100 ms: the
    // gap is tolerated through 349 ms (249 ms silent) and damps at 350.
    let mut c = controller();
    let s = state_at(STANDING);
    run(&mut c, 0, 100, &s);
    c.drain_events().for_each(drop);
    c.tick(ms(160), None, NONE).unwrap();
    c.tick(ms(349), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(350), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(250))]);
}

#[test]
fn the_grace_never_covers_walk() {
    // Stand at 0, Walk at 100 ms, well inside the grace (the state machine
    // allows it): a gap from 300 ms damps at 350, the walking bound, not
    // at 550.
    let mut c = controller();
    walking(&mut c, 100);
    let s = state_at(STANDING);
    run(&mut c, 101, 300, &s);
    c.tick(ms(349), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Walk);
    c.tick(ms(350), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Walk, ms(50))]);
}

#[test]
fn a_gap_is_judged_by_when_it_began() {
    // Last state at 999 ms, inside the grace (999 - 0 < 1000): the start-up
    // bound holds, though the grace ends during the gap (1049 would be
    // 50 ms silent). Damping at 999 + 250 = 1249.
    let mut c = controller();
    let s = state_at(STANDING);
    run(&mut c, 0, 999, &s);
    c.tick(ms(1049), None, NONE).unwrap();
    c.tick(ms(1248), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(1249), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(250))]);

    // Last state at 1000 ms: 1000 - 0 is not below 1000, so 50 ms.
    let mut c = controller();
    run(&mut c, 0, 1000, &s);
    c.tick(ms(1049), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(1050), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(50))]);
}

#[test]
fn the_grace_counts_from_the_first_valid_state() {
    // States with a bad CRC from 0 to 499 ms do not start it: the first
    // valid one comes at 500, so the grace lasts until 1500. A gap from
    // 1400 may last until 1649.
    let mut c = controller();
    let good = state_at(STANDING);
    let mut corrupt = good.clone();
    corrupt.crc ^= 1;
    for t in 0..500 {
        assert!(c.tick(ms(t), Some(&corrupt), NONE).is_none());
    }
    run(&mut c, 500, 1400, &good);
    c.tick(ms(1649), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(1650), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(250))]);
}

#[test]
fn the_timeouts_are_settings() {
    // 100 ms, no grace: a gap after the first state at 0 ms damps at
    // 10 + 100 = 110.
    let mut c = controller_with_safety(SafetyConfig {
        state_timeout: ms(100),
        startup_grace: Duration::ZERO,
        ..SafetyConfig::default()
    });
    let s = state_at(STANDING);
    run(&mut c, 0, 10, &s);
    c.tick(ms(109), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(110), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(100))]);

    // 30 ms, with a 2 s grace at 500 ms: a gap from 1900 damps at 2400,
    // one from 2500 (after the grace, at 30 ms) at 2530.
    let mut c = controller_with_safety(SafetyConfig {
        state_timeout: ms(30),
        startup_grace: ms(2000),
        startup_state_timeout: ms(500),
        ..SafetyConfig::default()
    });
    run(&mut c, 0, 1900, &s);
    c.tick(ms(2399), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(2400), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(500))]);
    c.tick(ms(2401), Some(&s), &[key(Request::Passive)])
        .unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    run(&mut c, 2402, 2500, &s);
    c.tick(ms(2529), None, NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive);
    c.tick(ms(2530), None, NONE).unwrap();
    assert_eq!(timeouts(&mut c), [(Mode::Passive, ms(30))]);
}

#[test]
fn a_state_with_a_bad_crc_is_dropped_counted_and_never_used() {
    let mut c = controller();
    walking(&mut c, 100);
    let good = state_at(STANDING);
    run(&mut c, 101, 1000, &good);
    let mut corrupt = state_at(STANDING);
    corrupt.fill_crc();
    corrupt.motor_state[1].q = 2.5;
    for t in 1001..=1050 {
        c.tick(ms(t), Some(&corrupt), NONE).unwrap();
    }
    assert_eq!(c.counters().bad_crc, 50);
    // Bad states do not keep the robot alive, and damping holds the last
    // good reading, not the corrupted one.
    assert_eq!(c.mode(), Mode::Damping);
    assert_damping(c.last_command(), &STANDING);
    assert_eq!(
        c.log_record(ms(1050)).q[5],
        0.8,
        "FR thigh as last measured"
    );
}

fn nan_on_third_call(n: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    let mut a = [0.5; NUM_JOINTS];
    if n == 2 {
        a[4] = f32::NAN;
    }
    Ok(a)
}

#[test]
fn a_non_finite_action_damps() {
    let mut c = controller_with(nan_on_third_call);
    walking(&mut c, 100);
    let s = state_at(STANDING);
    run(&mut c, 101, 139, &s);
    assert_eq!(c.mode(), Mode::Walk);
    let cmd = c.tick(ms(140), Some(&s), NONE).unwrap();
    assert_damping(cmd, &STANDING);
    assert_eq!(
        transitions(&mut c),
        [(
            Mode::Walk,
            Mode::Damping,
            Cause::NonFiniteAction { joint: 4 }
        )]
    );
    assert_eq!(c.counters().policy_steps, 2, "the NaN step is not counted");
}

fn failing(n: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    if n == 1 {
        Err(PolicyError::new("tract: out of cheese"))
    } else {
        Ok([0.0; NUM_JOINTS])
    }
}

#[test]
fn a_failing_policy_damps_and_keeps_its_error() {
    let mut c = controller_with(failing);
    walking(&mut c, 100);
    run(&mut c, 101, 120, &state_at(STANDING));
    assert_eq!(
        transitions(&mut c),
        [(Mode::Walk, Mode::Damping, Cause::PolicyFailed)]
    );
    assert_eq!(
        c.last_policy_error().unwrap().to_string(),
        "tract: out of cheese"
    );
}

fn far_up(_: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    Ok([100.0; NUM_JOINTS])
}

fn far_down(_: usize, _: &[f32]) -> Result<[f32; NUM_JOINTS], PolicyError> {
    Ok([-100.0; NUM_JOINTS])
}

#[test]
fn every_target_is_clamped_to_its_joint_range() {
    // SDK order: hip, thigh, calf per leg FR FL RR RL; front thighs reach
    // 3.4907, rear ones 4.5379.
    let hi = [
        1.0472, 3.4907, -0.83776, 1.0472, 3.4907, -0.83776, 1.0472, 4.5379, -0.83776, 1.0472,
        4.5379, -0.83776,
    ];
    let lo = [
        -1.0472, -1.5708, -2.7227, -1.0472, -1.5708, -2.7227, -1.0472, -0.5236, -2.7227, -1.0472,
        -0.5236, -2.7227,
    ];
    let mut c = controller_with(far_up);
    walking(&mut c, 100);
    assert_close(&q_sent(c.last_command()), &hi, "clamped up");
    let mut c = controller_with(far_down);
    walking(&mut c, 100);
    assert_close(&q_sent(c.last_command()), &lo, "clamped down");

    // A passive target is the measured pose, clamped as well.
    let mut c = controller();
    let mut q = LYING;
    q[2] = -3.0;
    let cmd = c.tick(ms(0), Some(&state_at(q)), NONE).unwrap();
    assert_eq!(cmd.motor_cmd[2].q, -2.7227);
}

/// An upright state rolled by `angle` about the body x axis.
fn rolled(angle: f32) -> LowState {
    let mut s = state_at(STANDING);
    s.imu_state.quaternion = [(angle / 2.0).cos(), (angle / 2.0).sin(), 0.0, 0.0];
    s.fill_crc();
    s
}

#[test]
fn a_tilt_past_the_limit_damps_a_standing_robot() {
    let mut c = controller();
    c.tick(ms(0), Some(&rolled(0.9)), NONE).unwrap();
    assert_eq!(c.mode(), Mode::Passive, "a lying robot may lie tilted");
    c.tick(ms(1), Some(&rolled(0.7)), &[key(Request::Stand)])
        .unwrap();
    assert_eq!(
        c.mode(),
        Mode::FixStand,
        "0.7 rad is within the 0.8 rad limit"
    );
    c.drain_events().for_each(drop);
    c.tick(ms(2), Some(&rolled(0.9)), NONE).unwrap();
    let t = transitions(&mut c);
    assert_eq!(t.len(), 1);
    let Cause::BadOrientation { gravity_z } = t[0].2 else {
        panic!("{t:?}")
    };
    // Rolled by 0.9 rad, gravity's body z is -cos(0.9) = -0.62161.
    assert!((gravity_z + 0.62161).abs() < 1e-4, "{gravity_z}");
    assert_eq!((t[0].0, t[0].1), (Mode::FixStand, Mode::Damping));
}

#[test]
fn quitting_damps_and_stays_damped() {
    let mut c = controller();
    walking(&mut c, 100);
    let s = state_at(STANDING);
    let cmd = c.tick(ms(101), Some(&s), &[InputEvent::Quit]).unwrap();
    assert_damping(cmd, &STANDING);
    assert!(c.quit_requested());
    c.tick(ms(102), Some(&s), &[key(Request::Stand)]).unwrap();
    let events: Vec<Event> = c.drain_events().collect();
    assert_eq!(events.len(), 2);
    assert!(matches!(
        events[0],
        Event::Transition(Transition {
            to: Mode::Damping,
            cause: Cause::Quit,
            ..
        })
    ));
    assert!(matches!(
        events[1],
        Event::Refused {
            why: Refusal::Quitting,
            ..
        }
    ));
    assert_eq!(c.mode(), Mode::Damping);
}

#[test]
fn sticks_and_keys_set_the_observed_command_within_the_trained_ranges() {
    let mut c = controller();
    walking(&mut c, 100);
    // (ly, -lx, -rx) = (0.6, -0.3, 2.0), clamped to vx [0, 1], vy [0, 0],
    // wz [-1, 1].
    let s = with_pad(state_at(STANDING), Buttons::NONE, 0.3, 0.6, -2.0);
    run(&mut c, 101, 120, &s);
    assert_eq!(
        c.velocity_command(),
        VelocityCommand {
            vx: 0.6,
            vy: 0.0,
            wz: 1.0
        }
    );
    assert_close(&c.observation()[6..9], &[0.6, 0.0, 1.0], "command term");
    // Centred sticks stop the robot; a key then steps from there.
    let centred = with_pad(state_at(STANDING), Buttons::NONE, 0.0, 0.02, 0.0);
    run(&mut c, 121, 130, &centred);
    assert_eq!(c.velocity_command(), VelocityCommand::ZERO);
    let w = InputEvent::Command(CommandStep::Faster);
    c.tick(ms(131), Some(&centred), &[w, w]).unwrap();
    run(&mut c, 132, 140, &centred);
    assert_eq!(
        c.velocity_command().vx,
        0.5,
        "centred sticks leave keys alone"
    );
    let events: Vec<String> = c.drain_events().map(|e| e.to_string()).collect();
    assert_eq!(
        events.last().unwrap(),
        "    0.131 s  command vx +0.50 m/s, vy +0.00 m/s, wz +0.00 rad/s"
    );
}
