//! `randpol play TARGET...`: the deterministic policy (the Gaussian's mean)
//! walking the Go2 task on a command timeline, filmed.
//!
//! - TARGET is a run directory (its newest complete checkpoint), a
//!   checkpoint file, or an export folder (`policy.onnx` + `deploy.toml`,
//!   played on the default Go2 task, which its deploy file must describe).
//! - `--video FILE` (repeatable): `.mp4` (H.264 via ffmpeg), `.gif`, or
//!   `.png` (the first frame), rendered headless by MuJoCo's offscreen
//!   renderer with a camera that follows the base, the commanded (green)
//!   and measured (orange) base velocity as arrows, and a text overlay.
//! - `--commands T:VX,VY,WZ;...`: the timeline; default the paper's
//!   hardware protocol (0.25 to 1.0 m/s forward, then turns at 0.5 m/s).
//! - Several targets, or `--envs N`, put several robots side by side
//!   (`--grid`), each tile labelled.
//! - Without `--video` it only prints the per-command table: mean measured
//!   velocity against the command, and falls.
//!
//! The env is the task of the checkpoint's own config with the curriculum
//! off, the command held by the timeline (no resampling, no standing envs),
//! one episode as long as the timeline, randomization as trained unless
//! `--no-randomization`. A fall resets the robot, as in training.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use randpol_core::checkpoint::InferencePolicy;
use randpol_core::env::VecEnv;
use randpol_go2::{Go2TaskConfig, Go2VecEnv, TaskVariant};
use randpol_view::MujocoHfield;
use randpol_view::{
    CommandTimeline, FrameInfo, Go2Renderer, Hud, RenderSettings, TileGrid, VideoFormat,
    VideoWriter,
};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::eval::{checkpoint_config, checkpoint_policy, resolve};
use crate::tasks::TaskConfig;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Terrain {
    Flat,
    Rough,
}

impl From<Terrain> for TaskVariant {
    fn from(t: Terrain) -> Self {
        match t {
            Terrain::Flat => TaskVariant::Flat,
            Terrain::Rough => TaskVariant::Rough,
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct PlayArgs {
    /// Run directories, checkpoint files or export folders; several are
    /// filmed side by side (with --grid).
    #[arg(required = true)]
    pub targets: Vec<PathBuf>,
    /// Write the clip to FILE: .mp4, .gif, or .png (the first frame).
    /// Repeatable. A GIF of a frame wider than 480 px is written at half
    /// the size (a 640x480 GIF at 50 fps takes about 2 MB a second).
    #[arg(long)]
    pub video: Vec<PathBuf>,
    /// The command timeline, `TIME:VX,VY,WZ;...` (s; m/s, m/s, rad/s in
    /// the base frame), e.g. `0:0.5,0,0;5:1.0,0,0.5`. Default: the
    /// hardware protocol (0.25, 0.5, 0.75, 1.0 m/s forward, then 0.5 m/s
    /// turning at +0.5 and -0.5 rad/s).
    #[arg(long)]
    pub commands: Option<String>,
    /// Seconds per command of the hardware protocol, and how long a
    /// --commands timeline's last command holds.
    #[arg(long, default_value_t = 8.0)]
    pub segment_s: f64,
    /// The terrain (default: the one the policy was trained on).
    #[arg(long, value_enum)]
    pub terrain: Option<Terrain>,
    /// Switch off every randomization and the observation noise.
    #[arg(long)]
    pub no_randomization: bool,
    /// Robots per target (different reset and randomization draws).
    #[arg(long, default_value_t = 1)]
    pub envs: usize,
    /// Lay several robots out side by side, one tile each.
    #[arg(long)]
    pub grid: bool,
    #[arg(long, default_value_t = 1000)]
    pub seed: u64,
    /// Frame size in pixels (per tile with --grid).
    #[arg(long, default_value_t = 640)]
    pub width: usize,
    #[arg(long, default_value_t = 480)]
    pub height: usize,
    /// Frames per second: the policy's 50 Hz divided by a whole number.
    #[arg(long, default_value_t = 50.0)]
    pub fps: f64,
    /// An interactive window instead of files: the arrow keys steer the
    /// command (Up/Down forward velocity, Left/Right yaw rate), Space
    /// stops, R resets, P pauses, M toggles slow motion (1/4), F saves a
    /// screenshot, Q or Esc quits. Needs a display (X11 or Wayland).
    #[arg(long)]
    pub viewer: bool,
    /// Where the viewer's screenshots go.
    #[arg(long, default_value = ".")]
    pub screenshot_dir: PathBuf,
    /// When a .png still is taken (simulated s; default the first frame).
    #[arg(long, default_value_t = 0.0)]
    pub still_at: f64,
    /// The camera, turning with the robot: follow (from behind its right
    /// shoulder), side (its right), front, top.
    #[arg(long, default_value = "follow")]
    pub camera: String,
}

/// A camera preset: azimuth and elevation (deg) and distance (m).
pub fn camera_settings(name: &str, width: usize, height: usize) -> Result<RenderSettings> {
    // Azimuths relative to the heading: 0 looks along the robot's facing
    // direction (from behind), 90 from its right side.
    let (azimuth, elevation, distance) = match name {
        "follow" => (60.0, -20.0, 1.7),
        "side" => (90.0, -10.0, 1.8),
        "front" => (180.0, -15.0, 1.6),
        "top" => (0.0, -89.0, 2.2),
        other => bail!("--camera: unknown camera {other:?} (allowed: follow, side, front, top)"),
    };
    Ok(RenderSettings {
        width,
        height,
        azimuth,
        elevation,
        distance,
        follow_heading: true,
        ..Default::default()
    })
}

/// The policy of one target.
enum PlayPolicy {
    Checkpoint(Box<InferencePolicy>),
    Exported(Box<crate::bench::ExportedPolicy>),
}

impl PlayPolicy {
    fn act(&mut self, obs: &[f32], n: usize, actions: &mut [f32]) -> Result<()> {
        match self {
            PlayPolicy::Checkpoint(p) => p.mean_actions(obs, n, actions),
            PlayPolicy::Exported(p) => p
                .act(obs, actions)
                .map_err(|e| anyhow::anyhow!("policy.onnx: {e}"))?,
        }
        Ok(())
    }
}

/// One target: its name, task and policy.
struct Loaded {
    name: String,
    task: Go2TaskConfig,
    policy: PlayPolicy,
}

/// The export folder `dir` holds (itself or its `exported/`), if any.
fn export_folder(dir: &Path) -> Option<PathBuf> {
    [dir.to_path_buf(), dir.join("exported")]
        .into_iter()
        .find(|d| d.join("policy.onnx").is_file() && d.join("deploy.toml").is_file())
}

fn load_target(target: &Path, n: usize) -> Result<Loaded> {
    let name = target
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| target.display().to_string());
    if target.is_dir() && !target.join("checkpoints").is_dir() {
        return match export_folder(target) {
            Some(dir) => load_export(&dir, name),
            None => bail!(
                "{}: neither a run directory (no checkpoints/) nor an export folder (no \
                 policy.onnx and deploy.toml); play takes those or a checkpoint file",
                target.display()
            ),
        };
    }
    let (ckpt, _) = resolve(target)?;
    let cfg = checkpoint_config(&ckpt)?;
    let TaskConfig::Go2(task) = &cfg.task else {
        bail!(
            "{}: a checkpoint of another task (not the Go2); randpol play shows the Go2 task only",
            ckpt.display()
        );
    };
    let policy = checkpoint_policy(&ckpt, &cfg, n)?;
    let name = format!("{name} (iteration {})", policy.iteration);
    Ok(Loaded {
        name,
        task: (**task).clone(),
        policy: PlayPolicy::Checkpoint(Box::new(policy)),
    })
}

/// An export is played on the default Go2 task with its command limits; its
/// deploy file must describe that task (gains, action scale, observation).
fn load_export(dir: &Path, name: String) -> Result<Loaded> {
    let deploy = randpol_go2_sdk::deploy_file::DeployConfig::load(dir.join("deploy.toml"))
        .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    let mut task = Go2TaskConfig::default();
    task.commands.lin_vel_x_limit = deploy.lin_vel_x;
    task.commands.ang_vel_z_limit = deploy.ang_vel_z;
    let expected = randpol_go2::deploy::deploy_config(&task, deploy.observation.normalizer_in_onnx);
    if expected != deploy {
        bail!(
            "{}: its deploy.toml does not describe the default Go2 task (gains, action scale or \
             observation differ), so play cannot rebuild the task it was trained on; play the run \
             directory or checkpoint it was exported from",
            dir.display()
        );
    }
    let onnx =
        randpol_deploy::policy::OnnxPolicy::load(dir.join("policy.onnx"), deploy.observation.dim)
            .map_err(|e| anyhow::anyhow!("{}: {e}", dir.display()))?;
    Ok(Loaded {
        name: format!("{name} (export)"),
        task,
        policy: PlayPolicy::Exported(Box::new(crate::bench::ExportedPolicy::new(onnx))),
    })
}

/// The play env: `task` with the curriculum off, commands held by the
/// caller, one episode as long as `duration_s`.
pub fn play_env(
    task: &Go2TaskConfig,
    n: usize,
    seed: u64,
    no_randomization: bool,
    terrain: Option<Terrain>,
    duration_s: f64,
) -> Result<Go2VecEnv> {
    let mut t = task.clone();
    t.threads = t.threads.min(n).max(1);
    if let Some(v) = terrain {
        t.variant = v.into();
    }
    t.episode_length_s = duration_s + 1.0;
    let t = crate::eval::held_command_task(&t, n, no_randomization);
    let mut env = Go2VecEnv::new(&t).map_err(|e| anyhow::anyhow!("Go2 task: {e}"))?;
    env.reset(seed, false);
    Ok(env)
}

/// Per command of the timeline: what the robots did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SegmentResult {
    pub start_s: f64,
    pub command: [f64; 3],
    pub mean_vx: f64,
    pub mean_vy: f64,
    pub mean_wz: f64,
    pub falls: usize,
}

/// What a play measured.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct PlayResult {
    pub segments: Vec<Vec<SegmentResult>>,
    pub names: Vec<String>,
    pub frames: usize,
    pub simulate_s: f64,
    pub render_s: f64,
    pub encode_s: f64,
    pub sim_time_s: f64,
}

/// The overlay's font file (the figures' DejaVu Sans), read.
fn overlay_font() -> Result<Vec<u8>> {
    let path = crate::report::font_file().map_err(anyhow::Error::msg)?;
    std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))
}

/// The overlay for frames `height` pixels high: text a 26th of that.
fn hud(font: &[u8], height: usize) -> Result<Hud> {
    Hud::new(font.to_vec(), (height as f32 / 26.0).clamp(10.0, 28.0)).map_err(anyhow::Error::msg)
}

/// The rough terrain's whole heightfield, for the tiles' crops.
fn ground_of(env: &Go2VecEnv) -> Option<Arc<MujocoHfield>> {
    env.terrain().map(|m| Arc::new(m.mujoco_hfield()))
}

/// One robot's camera: the renderer and, on the rough terrain, the cropped
/// copy of the ground it draws instead of the whole map.
struct Tile {
    renderer: Go2Renderer,
    crop: Option<randpol_view::CroppedTerrain>,
}

impl Tile {
    /// `ground` is [`ground_of`] `env`, made once for all its tiles.
    fn new(
        env: &Go2VecEnv,
        i: usize,
        settings: RenderSettings,
        hud: Hud,
        ground: Option<&Arc<MujocoHfield>>,
    ) -> Result<Self> {
        let crop = match ground {
            Some(full) => {
                let q = env.data(i).qpos();
                let a = env.ids().root_qpos_adr;
                Some(randpol_view::CroppedTerrain::new(
                    full.clone(),
                    [q[a], q[a + 1]],
                )?)
            }
            None => None,
        };
        let renderer = match &crop {
            Some(c) => Go2Renderer::new(c.model(), settings, Some(hud))?,
            None => Go2Renderer::new(env.data(i).model(), settings, Some(hud))?,
        };
        Ok(Self { renderer, crop })
    }

    fn render(&mut self, env: &mut Go2VecEnv, i: usize, info: &FrameInfo) -> Result<&[u8]> {
        Ok(match self.crop.as_mut() {
            Some(c) => {
                let data = c.track(env.data(i), &mut self.renderer)?;
                self.renderer.render(data, info)?
            }
            None => self.renderer.render(env.data_mut(i), info)?,
        })
    }
}

struct Robot {
    name: String,
    env: Go2VecEnv,
    policy: PlayPolicy,
    actions: Vec<f32>,
    /// One per env when filming.
    tiles: Vec<Tile>,
    /// Per segment and env: sums of vx, vy, wz and the step count.
    sums: Vec<Vec<[f64; 4]>>,
    falls: Vec<usize>,
}

pub fn run(args: PlayArgs) -> Result<PlayResult> {
    if args.envs == 0 {
        bail!("--envs must be at least 1");
    }
    if !(args.segment_s.is_finite() && args.segment_s > 0.0) {
        bail!("--segment-s must be positive, not {}", args.segment_s);
    }
    let timeline = match &args.commands {
        Some(text) => CommandTimeline::parse(text, args.segment_s)?,
        None => CommandTimeline::hardware(args.segment_s),
    };
    let tiles = args.targets.len() * args.envs;
    if tiles > 1 && !args.grid && !args.video.is_empty() {
        bail!(
            "{tiles} robots ({} targets x --envs {}): add --grid to film them side by side",
            args.targets.len(),
            args.envs
        );
    }
    let settings = camera_settings(&args.camera, args.width, args.height)?;
    if args.viewer && (tiles > 1 || !args.video.is_empty()) {
        bail!("--viewer shows one robot live: leave out --video, --envs and further targets");
    }
    // The names before any work: a wrong extension fails now.
    let formats = args
        .video
        .iter()
        .map(|v| VideoFormat::from_path(v))
        .collect::<Result<Vec<_>, _>>()?;
    if formats.contains(&VideoFormat::Png)
        && !(args.still_at >= 0.0 && args.still_at < timeline.duration_s())
    {
        bail!(
            "--still-at {}: must lie within the timeline's {} s",
            args.still_at,
            timeline.duration_s()
        );
    }
    // The viewer runs until it is closed: no time-out inside it.
    let episode_s = if args.viewer {
        1e5
    } else {
        timeline.duration_s()
    };
    let mut robots = Vec::new();
    for t in &args.targets {
        let l = load_target(t, args.envs)?;
        let env = play_env(
            &l.task,
            args.envs,
            args.seed,
            args.no_randomization,
            args.terrain,
            episode_s,
        )?;
        robots.push(Robot {
            name: l.name,
            actions: vec![0.0; args.envs * randpol_go2::NUM_JOINTS],
            env,
            policy: l.policy,
            tiles: Vec::new(),
            sums: vec![vec![[0.0; 4]; args.envs]; timeline.entries().len()],
            falls: vec![0; timeline.entries().len()],
        });
    }
    let step_dt = robots[0].env.step_dt();
    if robots
        .iter()
        .any(|r| (r.env.step_dt() - step_dt).abs() > 1e-12)
    {
        bail!("the targets' policies run at different rates; play them one at a time");
    }
    let policy_hz = 1.0 / step_dt;
    if !(args.fps.is_finite() && args.fps > 0.0 && args.fps <= policy_hz * 1.01) {
        bail!(
            "--fps {}: must be above 0 and at most the policy's {policy_hz:.0} Hz",
            args.fps
        );
    }
    let every = (policy_hz / args.fps).round().max(1.0) as usize;
    let fps = policy_hz / every as f64;
    if (fps - args.fps).abs() > 0.01 * fps {
        bail!(
            "--fps {}: frames come at the policy's {policy_hz:.0} Hz divided by a whole number (e.g. {policy_hz:.0}, {:.0}, {:.1})",
            args.fps,
            policy_hz / 2.0,
            policy_hz / 3.0
        );
    }

    if args.viewer {
        let r = robots.pop().expect("one robot");
        return run_viewer(&args, r, settings);
    }
    let filming = !args.video.is_empty();
    let mut grid = TileGrid::for_count(tiles, args.width, args.height);
    let mut writers = Vec::new();
    if filming {
        let font = overlay_font()?;
        for r in &mut robots {
            let ground = ground_of(&r.env);
            for i in 0..args.envs {
                let hud = hud(&font, args.height)?;
                r.tiles
                    .push(Tile::new(&r.env, i, settings, hud, ground.as_ref())?);
            }
        }
        let (w, h) = (grid.width(), grid.height());
        for (v, &format) in args.video.iter().zip(&formats) {
            let half = format == VideoFormat::Gif && w > 480;
            let (vw, vh) = if half { (w / 2, h / 2) } else { (w, h) };
            let still = format == VideoFormat::Png;
            writers.push((VideoWriter::create(v, vw, vh, fps)?, half, still));
        }
    }

    let steps = (timeline.duration_s() / step_dt).round() as usize;
    let mut result = PlayResult {
        names: robots.iter().map(|r| r.name.clone()).collect(),
        ..Default::default()
    };
    let mut small = Vec::new();
    for step in 0..steps {
        let t = step as f64 * step_dt;
        let cmd = timeline.command_at(t);
        let seg = timeline.segment_at(t);
        if filming && step % every == 0 {
            let t0 = Instant::now();
            let mut k = 0;
            for r in &mut robots {
                for i in 0..args.envs {
                    let label = if tiles > 1 {
                        format!("{}  env {i}", r.name)
                    } else {
                        r.name.clone()
                    };
                    let info = FrameInfo {
                        command: cmd,
                        time_s: t,
                        label: Some(label),
                    };
                    let rgb = r.tiles[i].render(&mut r.env, i, &info)?;
                    grid.place(k, rgb);
                    k += 1;
                }
            }
            result.render_s += t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let (image, iw, ih) = (grid.image(), grid.width(), grid.height());
            if writers.iter().any(|(_, half, _)| *half) {
                randpol_view::downscale_half(image, iw, ih, &mut small);
            }
            for (w, half, still) in &mut writers {
                // A still keeps the first frame it is given.
                if *still && t + 1e-9 < args.still_at {
                    continue;
                }
                w.push(if *half { &small } else { image })?;
            }
            result.encode_s += t1.elapsed().as_secs_f64();
            result.frames += 1;
        }
        let t0 = Instant::now();
        for r in &mut robots {
            let mut changed = false;
            for i in 0..args.envs {
                if r.env.command(i) != cmd {
                    r.env.set_command(i, cmd);
                    changed = true;
                }
            }
            if changed {
                r.env.refresh_observations();
            }
            let obs = &r.env.buffers().obs;
            r.policy.act(obs, args.envs, &mut r.actions)?;
            r.env.step(&r.actions);
            for i in 0..args.envs {
                let [vx, vy, wz] = randpol_view::base_velocity(r.env.data(i), r.env.ids());
                let s = &mut r.sums[seg][i];
                *s = [s[0] + vx, s[1] + vy, s[2] + wz, s[3] + 1.0];
                if r.env.buffers().terminated[i] != 0 {
                    r.falls[seg] += 1;
                }
            }
        }
        result.simulate_s += t0.elapsed().as_secs_f64();
    }
    result.sim_time_s = steps as f64 * step_dt;
    for r in &robots {
        let segs = timeline
            .entries()
            .iter()
            .enumerate()
            .map(|(k, &(start_s, command))| {
                let tot = r.sums[k].iter().fold([0.0; 4], |a, s| {
                    [a[0] + s[0], a[1] + s[1], a[2] + s[2], a[3] + s[3]]
                });
                let n = tot[3].max(1.0);
                SegmentResult {
                    start_s,
                    command,
                    mean_vx: tot[0] / n,
                    mean_vy: tot[1] / n,
                    mean_wz: tot[2] / n,
                    falls: r.falls[k],
                }
            })
            .collect();
        result.segments.push(segs);
    }
    print_result(&result, args.envs);
    // Every writer finishes, whatever another's error: dropping an
    // unfinished one would delete its complete partial file.
    let mut errors = Vec::new();
    for (w, _, _) in writers {
        match w.finish() {
            Ok(s) => println!(
                "wrote {} ({} frames, {}x{}, {:.0} fps, {:.1} MB)",
                s.path.display(),
                s.frames,
                s.width,
                s.height,
                s.fps,
                s.bytes as f64 / 1e6
            ),
            Err(e) => errors.push(e.to_string()),
        }
    }
    if !errors.is_empty() {
        bail!("{}", errors.join("; "));
    }
    Ok(result)
}

/// The viewer: one robot, live, steered from the keyboard, at real time
/// (or a quarter of it) as far as rendering keeps up.
fn run_viewer(args: &PlayArgs, mut r: Robot, settings: RenderSettings) -> Result<PlayResult> {
    use randpol_view::{KeyboardCommand, ViewerAction, ViewerWindow};
    let hud = hud(&overlay_font()?, args.height)?;
    let mut tile = Tile::new(&r.env, 0, settings, hud, ground_of(&r.env).as_ref())?;
    let c = &r.env.config().commands;
    let mut keys = KeyboardCommand::new(c.lin_vel_x_limit, c.ang_vel_z_limit);
    let mut window = ViewerWindow::open("randpol play", args.width, args.height)?;
    println!(
        "viewer: window open ({}x{}); {}",
        args.width,
        args.height,
        randpol_view::KEY_HELP
    );
    let dt = r.env.step_dt();
    let (mut t, mut paused, mut slow, mut shots, mut resets) = (0.0, false, false, 0usize, 0u64);
    let mut result = PlayResult {
        names: vec![r.name.clone()],
        ..Default::default()
    };
    let say = |line: String| {
        use std::io::Write as _;
        let mut out = std::io::stdout();
        let _ = writeln!(out, "{line}");
        let _ = out.flush();
    };
    while window.is_open() {
        let tick = Instant::now();
        if !paused {
            if r.env.command(0) != keys.command {
                r.env.set_command(0, keys.command);
                r.env.refresh_observations();
            }
            r.policy.act(&r.env.buffers().obs, 1, &mut r.actions)?;
            r.env.step(&r.actions);
            t += dt;
            result.frames += 1;
            if r.env.buffers().terminated[0] != 0 {
                t = 0.0;
                say("viewer: reset (the robot fell)".into());
            }
        }
        let state = match (paused, slow) {
            (true, _) => "  [paused]",
            (false, true) => "  [slow motion 1/4]",
            _ => "",
        };
        let info = FrameInfo {
            command: keys.command,
            time_s: t,
            label: Some(format!("{}{state}", r.name)),
        };
        let frame = tile.render(&mut r.env, 0, &info)?;
        let actions = window.show(frame)?;
        for a in actions {
            match a {
                ViewerAction::Quit => {
                    say("viewer: quit".into());
                    result.sim_time_s = t;
                    return Ok(result);
                }
                ViewerAction::Pause => paused = !paused,
                ViewerAction::SlowMotion => slow = !slow,
                ViewerAction::Reset => {
                    resets += 1;
                    r.env.reset(args.seed + resets, false);
                    t = 0.0;
                    say("viewer: reset".into());
                }
                ViewerAction::Screenshot => {
                    std::fs::create_dir_all(&args.screenshot_dir).with_context(|| {
                        format!("cannot create {}", args.screenshot_dir.display())
                    })?;
                    // The next free name: earlier sessions' shots stay.
                    let path = loop {
                        shots += 1;
                        let p = args
                            .screenshot_dir
                            .join(format!("randpol-screenshot-{shots}.png"));
                        if !p.exists() {
                            break p;
                        }
                    };
                    let shown = tile.renderer.frame();
                    randpol_view::write_png(&path, args.width, args.height, shown)?;
                    say(format!("viewer: screenshot {}", path.display()));
                }
                other => {
                    if keys.apply(other) {
                        let [vx, vy, wz] = keys.command;
                        say(format!(
                            "viewer: command vx {vx:+.2} vy {vy:+.2} wz {wz:+.2}"
                        ));
                    }
                }
            }
        }
        let period = if slow { 4.0 * dt } else { dt };
        if let Some(rest) = std::time::Duration::from_secs_f64(period).checked_sub(tick.elapsed()) {
            std::thread::sleep(rest);
        }
    }
    result.sim_time_s = t;
    say("viewer: window closed".into());
    Ok(result)
}

fn print_result(r: &PlayResult, envs: usize) {
    for (name, segs) in r.names.iter().zip(&r.segments) {
        println!("{name}: mean over {envs} robot(s) per command");
        println!(
            "| from s | command vx, vy, wz | measured vx | measured vy | measured wz | falls |"
        );
        println!("|---|---|---|---|---|---|");
        for s in segs {
            let [cx, cy, cw] = s.command;
            println!(
                "| {:.1} | {cx:.2}, {cy:.2}, {cw:.2} | {:.3} | {:.3} | {:.3} | {} |",
                s.start_s, s.mean_vx, s.mean_vy, s.mean_wz, s.falls
            );
        }
    }
    if r.frames > 0 {
        println!(
            "{} frames for {:.1} s simulated: simulate {:.2} s, render {:.2} s ({:.1} ms a frame), encode {:.2} s",
            r.frames,
            r.sim_time_s,
            r.simulate_s,
            r.render_s,
            1e3 * r.render_s / r.frames as f64,
            r.encode_s
        );
    }
}

/// One size of `randpol bench render`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RenderRow {
    pub terrain: String,
    pub width: usize,
    pub height: usize,
    pub frames: usize,
    pub sim_seconds: f64,
    /// Rendering alone (scene update, GL draw, read-back, overlay).
    pub render_s: f64,
    pub ms_per_frame: f64,
    /// Simulated seconds rendered per wall-clock second at 50 frames a
    /// simulated second: 1 is real time.
    pub realtime_factor: f64,
    /// The env's own steps (policy, 4 mj_step each) over the same seconds.
    pub simulate_s: f64,
    /// Bare `mj_step` of the same simulated seconds (200 Hz, the default
    /// pose's joint targets held by the task's PD law).
    pub mj_step_s: f64,
}

/// Renders `seconds` of `policy_dir`'s export walking forward at 0.5 m/s,
/// at each size, against the physics of the same seconds.
pub fn bench_render(
    policy_dir: &Path,
    terrains: &[Terrain],
    sizes: &[(usize, usize)],
    seconds: f64,
) -> Result<Vec<RenderRow>> {
    let dir = export_folder(policy_dir)
        .with_context(|| format!("{}: no policy.onnx and deploy.toml", policy_dir.display()))?;
    let font = overlay_font()?;
    if seconds < 0.1 {
        bail!("--seconds {seconds}: at least 0.1 (5 frames)");
    }
    let timeline = CommandTimeline::new(vec![(0.0, [0.5, 0.0, 0.0])], seconds)?;
    let mut rows = Vec::new();
    for (&terrain, &(width, height)) in terrains
        .iter()
        .flat_map(|t| sizes.iter().map(move |s| (t, s)))
    {
        let mut l = load_export(&dir, String::new())?;
        l.task.threads = 1;
        let mut env = play_env(&l.task, 1, 1000, true, Some(terrain), seconds)?;
        let settings = camera_settings("follow", width, height)?;
        let hud = hud(&font, height)?;
        let mut tile = Tile::new(&env, 0, settings, hud, ground_of(&env).as_ref())?;
        let mut actions = vec![0.0f32; randpol_go2::NUM_JOINTS];
        let steps = (seconds / env.step_dt()).round() as usize;
        let cmd = timeline.command_at(0.0);
        env.set_command(0, cmd);
        env.refresh_observations();
        // Warm-up: the first frames upload the model's meshes and textures.
        for _ in 0..3 {
            tile.render(&mut env, 0, &FrameInfo::default())?;
        }
        let (mut render_s, mut simulate_s) = (0.0, 0.0);
        for step in 0..steps {
            let t0 = Instant::now();
            let info = FrameInfo {
                command: cmd,
                time_s: step as f64 * env.step_dt(),
                label: Some("bench render".into()),
            };
            tile.render(&mut env, 0, &info)?;
            render_s += t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            l.policy.act(&env.buffers().obs, 1, &mut actions)?;
            env.step(&actions);
            simulate_s += t1.elapsed().as_secs_f64();
        }
        let mj_step_s = bare_mj_step_seconds(seconds)?;
        let frames = steps;
        rows.push(RenderRow {
            terrain: format!("{:?}", TaskVariant::from(terrain)).to_lowercase(),
            width,
            height,
            frames,
            sim_seconds: seconds,
            render_s,
            ms_per_frame: 1e3 * render_s / frames as f64,
            realtime_factor: seconds / render_s,
            simulate_s,
            mj_step_s,
        });
    }
    Ok(rows)
}

/// Wall-clock of `seconds` of bare `mj_step` on one Go2 standing under the
/// task's PD law at its default pose (no policy, no env bookkeeping).
fn bare_mj_step_seconds(seconds: f64) -> Result<f64> {
    use randpol_go2::mujoco_rs::prelude::MjData;
    let go2 = randpol_go2::Go2Model::load().map_err(anyhow::Error::msg)?;
    let ids = &go2.ids;
    let mut d = MjData::new(&go2.model);
    d.reset_keyframe(ids.home_key)
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let task = Go2TaskConfig::default();
    let target = randpol_go2::DEFAULT_POSE;
    let n = (seconds / go2.model.opt().timestep).round() as usize;
    let t0 = Instant::now();
    for _ in 0..n {
        for (i, &target) in target.iter().enumerate() {
            let q = d.qpos()[ids.joint_qpos_adr[i]];
            let qd = d.qvel()[ids.joint_dof_adr[i]];
            d.ctrl_mut()[ids.actuators[i]] = task.kp * (target - q) - task.kd * qd;
        }
        d.step();
    }
    Ok(t0.elapsed().as_secs_f64())
}
