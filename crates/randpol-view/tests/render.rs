//! The real renderer on the real model: MuJoCo's offscreen GL over EGL
//! (Mesa's software GL on a machine without a GPU), then the files.

use mujoco_rs::prelude::*;
use randpol_go2::Go2Model;
use randpol_view::{FrameInfo, Go2Renderer, RenderSettings, VideoWriter};
use std::path::PathBuf;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("randpol-view-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Mean RGB of a rectangle of a `w`-wide frame.
fn mean_rgb(
    rgb: &[u8],
    w: usize,
    x: std::ops::Range<usize>,
    y: std::ops::Range<usize>,
) -> [f64; 3] {
    let mut s = [0.0; 3];
    let n = (x.len() * y.len()) as f64;
    for py in y {
        for px in x.clone() {
            for c in 0..3 {
                s[c] += f64::from(rgb[(py * w + px) * 3 + c]);
            }
        }
    }
    s.map(|v| v / n)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Pixels close to `rgba`'s colour (the arrows are lit, so loosely).
fn count_near(rgb: &[u8], target: [f64; 3], tol: f64) -> usize {
    rgb.chunks(3)
        .filter(|p| dist([p[0], p[1], p[2]].map(f64::from), target) < tol)
        .count()
}

#[test]
fn renders_the_go2_with_arrows_and_writes_videos() {
    let go2 = Go2Model::load().unwrap();
    let mut data = MjData::new(&go2.model);
    data.reset_keyframe(go2.ids.home_key).unwrap();
    data.forward();

    let settings = RenderSettings {
        width: 320,
        height: 240,
        ..Default::default()
    };
    let (w, h) = (settings.width, settings.height);
    let mut r = Go2Renderer::new(&go2.model, settings, None).unwrap();
    let info = FrameInfo {
        command: [0.0; 3],
        time_s: 0.0,
        label: None,
    };
    let plain = r.render(&mut data, &info).unwrap().to_vec();
    assert_eq!(plain.len(), w * h * 3);

    // The camera tracks the base: the robot (dark body material) fills the
    // centre, unlike the sky above and the floor at the bottom corners.
    let centre = mean_rgb(&plain, w, w / 2 - 15..w / 2 + 15, h / 2 - 10..h / 2 + 10);
    let sky = mean_rgb(&plain, w, 0..w, 0..8);
    let floor = mean_rgb(&plain, w, 0..20, h - 20..h);
    assert!(
        dist(sky, floor) > 30.0,
        "sky {sky:?} and floor {floor:?} look alike"
    );
    assert!(
        dist(centre, sky) > 60.0,
        "centre {centre:?} looks like the sky {sky:?}"
    );
    assert!(
        dist(centre, floor) > 20.0,
        "centre {centre:?} looks like the floor {floor:?}"
    );
    assert!(
        centre.iter().all(|&c| c < 110.0),
        "the centre {centre:?} is not the dark robot"
    );

    // A forward command draws the green arrow; the robot stands still, so
    // there is no measured (orange) one.
    let green = [25.0, 217.0, 64.0];
    let orange = [255.0, 128.0, 13.0];
    let n_plain = count_near(&plain, green, 90.0);
    let cmd = FrameInfo {
        command: [1.0, 0.0, 0.0],
        ..info.clone()
    };
    let with_arrow = r.render(&mut data, &cmd).unwrap().to_vec();
    let n_arrow = count_near(&with_arrow, green, 90.0);
    assert!(
        n_arrow > n_plain + 100,
        "no command arrow: {n_plain} -> {n_arrow} green pixels"
    );
    assert!(count_near(&with_arrow, orange, 60.0) < 20);

    // Moving the base forward draws the measured arrow too.
    let dof = go2.ids.root_dof_adr;
    data.qvel_mut()[dof] = 0.8;
    data.forward();
    let moving = r.render(&mut data, &cmd).unwrap().to_vec();
    if let Some(d) = std::env::var_os("RANDPOL_VIEW_DUMP") {
        let d = PathBuf::from(d);
        randpol_view::write_png(&d.join("plain.png"), w, h, &plain).unwrap();
        randpol_view::write_png(&d.join("arrow.png"), w, h, &with_arrow).unwrap();
        randpol_view::write_png(&d.join("moving.png"), w, h, &moving).unwrap();
    }
    assert!(
        count_near(&moving, orange, 90.0) > 100,
        "no measured-velocity arrow"
    );

    // The overlay's text is white on a darkened box at the top left.
    let font = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../third_party/fonts/DejaVuSans.ttf"
    ))
    .expect("third_party/fonts/DejaVuSans.ttf (make setup)");
    let hud = randpol_view::Hud::new(font, 14.0).unwrap();
    let mut r2 = Go2Renderer::new(&go2.model, settings, Some(hud)).unwrap();
    let with_hud = r2.render(&mut data, &cmd).unwrap().to_vec();
    let corner = |f: &[u8]| mean_rgb(f, w, 6..200, 6..60);
    assert!(
        corner(&with_hud)[0] < corner(&moving)[0],
        "no dark overlay box"
    );
    let white = count_near(&with_hud[..w * 70 * 3], [255.0; 3], 40.0);
    assert!(white > 200, "no overlay text ({white} white pixels)");

    // Files: a GIF and an MP4 of 10 frames, read back by decoders.
    let dir = temp_dir("render");
    let frames = [plain, with_arrow, moving, with_hud];
    let gif_path = dir.join("clip.gif");
    let mut g = VideoWriter::create(&gif_path, w, h, 50.0).unwrap();
    for k in 0..10 {
        g.push(&frames[k % frames.len()]).unwrap();
    }
    let s = g.finish().unwrap();
    assert_eq!(s.frames, 10);
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut dec = opts
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .unwrap();
    assert_eq!(
        (usize::from(dec.width()), usize::from(dec.height())),
        (w, h)
    );
    let mut n = 0;
    while let Some(f) = dec.read_next_frame().unwrap() {
        // Frame 2 shows the measured arrow, which the first frame (whose
        // colours train the palette) does not: its orange must survive.
        if n == 2 {
            let rgb: Vec<u8> = f
                .buffer
                .chunks(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            let orange_px = count_near(&rgb, orange, 90.0);
            assert!(
                orange_px > 100,
                "the GIF lost the orange arrow ({orange_px} px)"
            );
        }
        n += 1;
    }
    assert_eq!(n, 10);

    let mp4_path = dir.join("clip.mp4");
    let mut v = VideoWriter::create(&mp4_path, w, h, 50.0).unwrap();
    for k in 0..10 {
        v.push(&frames[k % frames.len()]).unwrap();
    }
    let s = v.finish().unwrap();
    assert!(s.bytes > 1000);
    let file = std::fs::File::open(&mp4_path).unwrap();
    let size = file.metadata().unwrap().len();
    let mp4 = mp4::Mp4Reader::read_header(std::io::BufReader::new(file), size).unwrap();
    let track = mp4
        .tracks()
        .values()
        .find(|t| t.track_type().ok() == Some(mp4::TrackType::Video))
        .expect("a video track");
    assert_eq!(
        (usize::from(track.width()), usize::from(track.height())),
        (w, h)
    );
    assert_eq!(track.sample_count(), 10);
    assert!(
        (track.frame_rate() - 50.0).abs() < 0.5,
        "{} fps",
        track.frame_rate()
    );

    let png_path = dir.join("still.png");
    let mut p = VideoWriter::create(&png_path, w, h, 50.0).unwrap();
    p.push(&frames[3]).unwrap();
    p.finish().unwrap();
    let dec = png::Decoder::new(std::fs::File::open(&png_path).unwrap());
    let reader = dec.read_info().unwrap();
    assert_eq!(
        (reader.info().width, reader.info().height),
        (w as u32, h as u32)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_frame_larger_than_the_model_allows_is_refused() {
    let go2 = Go2Model::load().unwrap();
    let settings = RenderSettings {
        width: 4000,
        height: 480,
        ..Default::default()
    };
    let err = Go2Renderer::new(&go2.model, settings, None).err().unwrap();
    assert!(err.0.contains("offscreen size 1280x720"), "{err}");
}

#[test]
fn the_rough_terrain_is_drawn_cropped_around_the_robot() {
    use randpol_core::env::VecEnv;
    use randpol_go2::{Go2TaskConfig, Go2VecEnv, TaskVariant};
    let cfg = Go2TaskConfig {
        variant: TaskVariant::Rough,
        num_envs: 1,
        threads: 1,
        ..Default::default()
    };
    let mut env = Go2VecEnv::new(&cfg).unwrap();
    env.reset(3, false);
    let ids = env.ids().clone();
    let q = env.data(0).qpos().to_vec();
    let xy = [q[ids.root_qpos_adr], q[ids.root_qpos_adr + 1]];
    let full = env.terrain().unwrap().mujoco_hfield();
    let (full_n, full_size) = (full.nrow * full.ncol, full.size);
    let mut crop = randpol_view::CroppedTerrain::new(std::sync::Arc::new(full), xy).unwrap();
    let m = crop.model();
    // About 16 m a side at 0.1 m, not the whole map.
    assert!(
        m.nhfielddata() as usize * 100 < full_n,
        "{} of {full_n}",
        m.nhfielddata()
    );
    assert!(m.hfield_size()[0][0] < full_size[0] / 4.0);

    let settings = RenderSettings {
        width: 320,
        height: 240,
        ..Default::default()
    };
    let mut r = Go2Renderer::new(crop.model(), settings, None).unwrap();
    let info = FrameInfo::default();
    let (w, h) = (settings.width, settings.height);
    let data = crop.track(env.data(0), &mut r).unwrap();
    let frame = r.render(data, &info).unwrap().to_vec();
    // The robot stands in the middle of the frame: not clipped by the
    // near plane (which MuJoCo scales with the model's extent).
    let centre = mean_rgb(&frame, w, w / 2 - 15..w / 2 + 15, h / 2 - 10..h / 2 + 10);
    let sky = mean_rgb(&frame, w, 0..w, 0..8);
    assert!(
        dist(centre, sky) > 60.0,
        "centre {centre:?} looks like the sky {sky:?}"
    );
    assert!(
        centre.iter().all(|&c| c < 110.0),
        "the centre {centre:?} is not the dark robot"
    );

    // Carried 6 m away (past the middle half of the window), the window
    // follows: the robot is still drawn on ground.
    let mut moved = env.data(0).qpos().to_vec();
    moved[ids.root_qpos_adr] += 6.0;
    env.data_mut(0).qpos_mut().copy_from_slice(&moved);
    let data = crop.track(env.data(0), &mut r).unwrap();
    let frame = r.render(data, &info).unwrap().to_vec();
    let centre = mean_rgb(&frame, w, w / 2 - 15..w / 2 + 15, h / 2 - 10..h / 2 + 10);
    assert!(
        centre.iter().all(|&c| c < 110.0),
        "after the move: centre {centre:?}"
    );
    let floor = mean_rgb(&frame, w, 0..20, h - 20..h);
    assert!(
        dist(floor, sky) > 30.0,
        "no ground under the moved robot: {floor:?}"
    );
}
