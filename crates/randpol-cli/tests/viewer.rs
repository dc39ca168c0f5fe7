//! `randpol play --viewer` in a real window on a real X server (Xvfb),
//! driven by synthetic key presses (xdotool, through the XTEST extension,
//! as a keyboard would). Skipped, with the reason printed, where Xvfb or
//! xdotool is missing (`make setup` installs both as root).

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn have(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Holds `key` down for 80 ms (the viewer polls the keyboard once a frame,
/// so a press and release in the same instant would go unseen).
fn press(display: &str, key: &str) {
    for (what, pause) in [("keydown", 80), ("keyup", 120)] {
        let ok = Command::new("xdotool")
            .args([what, key])
            .env("DISPLAY", display)
            .status()
            .unwrap()
            .success();
        assert!(ok, "xdotool {what} {key}");
        std::thread::sleep(Duration::from_millis(pause));
    }
}

#[test]
fn the_viewer_opens_takes_keys_and_a_screenshot_under_xvfb() {
    for p in ["Xvfb", "xdotool"] {
        if !have(p) {
            println!(
                "skipped: no {p} (Debian packages xvfb and xdotool; `make setup` installs them as root)"
            );
            return;
        }
    }
    let n = 40 + std::process::id() % 400;
    let display = format!(":{n}");
    let _xvfb = Killed(
        Command::new("Xvfb")
            .args([
                display.as_str(),
                "-screen",
                "0",
                "800x600x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let socket = format!("/tmp/.X11-unix/X{n}");
    let t0 = Instant::now();
    while !std::path::Path::new(&socket).exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "Xvfb did not start on {display}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }

    let shots = std::env::temp_dir().join(format!("randpol-viewer-{}", std::process::id()));
    let export = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/policies/go2-flat-randpol/exported");
    let mut child = Command::new(env!("CARGO_BIN_EXE_randpol"))
        .args([
            "play",
            export.to_str().unwrap(),
            "--viewer",
            "--width",
            "320",
            "--height",
            "240",
        ])
        .arg("--screenshot-dir")
        .arg(&shots)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let mut viewer = Killed(child);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    let mut wait_for = |want: &str| -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left) {
                Ok(line) => {
                    seen.push(line.clone());
                    if line.contains(want) {
                        return line;
                    }
                }
                Err(_) => panic!("no {want:?} from the viewer; it printed {seen:?}"),
            }
        }
    };
    wait_for("viewer: window open");
    // Focus the window: with no window manager, keys go to the focus.
    let ok = Command::new("xdotool")
        .args([
            "search",
            "--sync",
            "--name",
            "randpol play",
            "windowfocus",
            "--sync",
        ])
        .env("DISPLAY", &display)
        .status()
        .unwrap()
        .success();
    assert!(ok, "xdotool found no viewer window");

    press(&display, "Up");
    let line = wait_for("viewer: command");
    assert!(line.contains("vx +0.10 vy +0.00 wz +0.00"), "{line}");
    press(&display, "Left");
    let line = wait_for("viewer: command");
    assert!(line.contains("wz +0.10"), "{line}");
    press(&display, "space");
    let line = wait_for("viewer: command");
    assert!(line.contains("vx +0.00 vy +0.00 wz +0.00"), "{line}");

    press(&display, "f");
    let line = wait_for("viewer: screenshot");
    let path = line.trim_start_matches("viewer: screenshot ").trim();
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{path} is not a PNG"
    );
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((w, h), (320, 240));

    press(&display, "q");
    wait_for("viewer: quit");
    let t0 = Instant::now();
    loop {
        if let Some(status) = viewer.0.try_wait().unwrap() {
            assert!(status.success(), "the viewer exited with {status}");
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "the viewer did not exit on q"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = std::fs::remove_dir_all(&shots);
}
