//! The scripted gamepad against the `wireless_remote` layout, byte for
//! byte: bytes 2-3 the buttons (byte 2: R1 L1 Start Select R2 L2 F1 F2 from
//! bit 0; byte 3: A B X Y Up Right Down Left), then little-endian f32 lx at
//! 4, rx at 8, ry at 12, the analog L2 at 16, ly at 20.

use randpol_go2_sdk::{Buttons, Gamepad};

use crate::GamepadScript;

const SCRIPT: &str = r#"
[[event]]
at = 1.0
press = ["L2", "A"]
hold = 0.2

[[event]]
at = 4.0
ly = 0.5

[[event]]
at = 5.0
press = ["start"]

[[event]]
at = 6.0
lx = -0.25
ly = 0.0
rx = 1.0

[[event]]
at = 6.0
press = ["LT", "b"]
ry = -1.0
"#;

fn script() -> GamepadScript {
    GamepadScript::from_toml_str(SCRIPT).unwrap()
}

#[test]
fn buttons_are_held_from_at_for_hold_then_released() {
    let s = script();
    assert_eq!(s.wireless_remote_at_ms(999), [0; 40]);
    for ms in [1000, 1100, 1199] {
        let b = s.wireless_remote_at_ms(ms);
        // L2 = byte 2 bit 5 (0x20), A = byte 3 bit 0 (0x01); nothing else.
        assert_eq!(&b[2..4], &[0x20, 0x01], "at {ms} ms");
        assert!(
            b.iter()
                .enumerate()
                .all(|(i, &x)| x == 0 || i == 2 || i == 3)
        );
    }
    assert_eq!(s.wireless_remote_at_ms(1200), [0; 40]);
    // A press without `hold` lasts the default 0.1 s; Start is byte 2 bit 2.
    assert_eq!(&s.wireless_remote_at_ms(5000)[2..4], &[0x04, 0x00]);
    assert_eq!(&s.wireless_remote_at_ms(5099)[2..4], &[0x04, 0x00]);
    assert_eq!(&s.wireless_remote_at_ms(5100)[2..4], &[0x00, 0x00]);
    assert_eq!(s.gamepad_at(1.1).buttons, Buttons::L2 | Buttons::A);
}

#[test]
fn sticks_stay_where_the_last_event_put_them() {
    let s = script();
    let b = s.wireless_remote_at_ms(4000);
    // ly = 0.5 = 0x3F000000 at bytes 20..24; lx, rx, ry still 0.
    assert_eq!(&b[20..24], &[0x00, 0x00, 0x00, 0x3F]);
    assert_eq!(&b[4..16], &[0; 12]);
    assert_eq!(
        s.wireless_remote_at_ms(5999)[20..24],
        [0x00, 0x00, 0x00, 0x3F]
    );

    // At 6 s two events: lx -0.25 (0xBE800000), ly back to 0, rx 1.0
    // (0x3F800000); the second adds ry -1.0 (0xBF800000) and L2 + B.
    let b = s.wireless_remote_at_ms(6000);
    assert_eq!(&b[4..8], &[0x00, 0x00, 0x80, 0xBE]);
    assert_eq!(&b[8..12], &[0x00, 0x00, 0x80, 0x3F]);
    assert_eq!(&b[12..16], &[0x00, 0x00, 0x80, 0xBF]);
    assert_eq!(&b[16..20], &[0; 4], "the analog L2 is not scripted");
    assert_eq!(&b[20..24], &[0; 4]);
    assert_eq!(
        &b[2..4],
        &[0x20, 0x02],
        "L2 (byte 2 bit 5) + B (byte 3 bit 1)"
    );
    assert_eq!(&b[24..], &[0; 16]);
    assert_eq!(&b[..2], &[0, 0]);

    // Long after the last event the sticks still hold; the buttons are up.
    let pad = s.gamepad_at_ms(60_000);
    assert_eq!(
        pad,
        Gamepad {
            lx: -0.25,
            ly: 0.0,
            rx: 1.0,
            ry: -1.0,
            ..Gamepad::default()
        }
    );
    assert_eq!(
        Gamepad::from_wireless_remote(&s.wireless_remote_at_ms(6000)).rx,
        1.0
    );
    assert_eq!(s.end_ms(), 6100);
}

#[test]
fn unknown_buttons_and_unordered_times_are_refused_with_their_event() {
    let err = |text: &str| GamepadScript::from_toml_str(text).unwrap_err();

    let e = err("[[event]]\nat = 1.0\npress = [\"L3\"]\n");
    assert!(
        e.contains("event 1 (at = 1)") && e.contains("unknown button 'L3'"),
        "{e}"
    );
    assert!(
        e.contains("Start") && e.contains("LT"),
        "lists the names: {e}"
    );

    let e = err("[[event]]\nat = 4.0\nly = 0.5\n[[event]]\nat = 2.0\nly = 0.0\n");
    assert!(
        e.contains("event 2 (at = 2)") && e.contains("time order"),
        "{e}"
    );

    for (text, why) in [
        ("[[event]]\nat = 1.0\nly = 1.5\n", "outside -1..1"),
        (
            "[[event]]\nat = 1.0\nhold = 0.2\nly = 0.1\n",
            "`hold` without `press`",
        ),
        ("[[event]]\nat = -1.0\nly = 0.1\n", ">= 0"),
        ("[[event]]\nat = 1.0\n", "presses no button"),
        (
            "[[event]]\nat = 1.0\npress = [\"A\"]\nhold = 0.0\n",
            "at least 0.001",
        ),
        ("[[event]]\nat = 1.0\npresss = [\"A\"]\n", "presss"),
        ("[[events]]\nat = 1.0\n", "events"),
    ] {
        let e = err(text);
        assert!(e.contains(why), "{text}: {e}");
    }
}

#[test]
fn an_empty_script_is_a_neutral_pad() {
    let s = GamepadScript::from_toml_str("").unwrap();
    assert_eq!(s.wireless_remote_at_ms(0), [0; 40]);
    assert_eq!(s.end_ms(), 0);
}
