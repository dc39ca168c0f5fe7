//! One robot's frame: MuJoCo's offscreen renderer, a camera following the
//! base, the velocity arrows and the overlay.

use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use std::fmt;

use crate::Hud;

#[derive(Debug, Clone, PartialEq)]
pub struct ViewError(pub String);

impl fmt::Display for ViewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ViewError {}

/// What Debian packages give a GPU-less machine its GL; named in errors.
pub const SOFTWARE_GL_PACKAGES: &str = "libegl1 libegl-mesa0 libgl1-mesa-dri";

/// Frame size and the follow camera's pose relative to the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    pub width: usize,
    pub height: usize,
    /// Camera distance from the base (m).
    pub distance: f64,
    /// Camera azimuth (deg, MuJoCo's convention: 90 looks along +y) and
    /// elevation (deg, negative looks down).
    pub azimuth: f64,
    pub elevation: f64,
    /// Metres of arrow per m/s of velocity.
    pub arrow_scale: f64,
    /// Turn the camera with the robot's heading (the azimuth is then
    /// relative to it), so a turning robot stays seen from the same side.
    pub follow_heading: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            distance: 1.6,
            azimuth: 135.0,
            elevation: -20.0,
            arrow_scale: 0.5,
            follow_heading: false,
        }
    }
}

/// What a frame shows besides the robot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameInfo {
    /// The command `[vx, vy, wz]` (m/s, m/s, rad/s, base frame).
    pub command: [f64; 3],
    /// Simulated time (s).
    pub time_s: f64,
    /// A first overlay line (a checkpoint's name, a seed), if any.
    pub label: Option<String>,
}

/// The base's velocity as the overlay shows it: `[vx, vy]` in the heading
/// frame (the base's yaw only, so a pitching base does not shorten the
/// arrow; the task's observation uses the full body frame) and the
/// body-frame yaw rate `wz` (rad/s), with the yaw.
fn measured_velocity<M: ModelType>(
    data: &MjData<M>,
    qpos_adr: usize,
    dof_adr: usize,
) -> ([f64; 3], f64) {
    let (qp, qv) = (data.qpos(), data.qvel());
    let [w, x, y, z] = [
        qp[qpos_adr + 3],
        qp[qpos_adr + 4],
        qp[qpos_adr + 5],
        qp[qpos_adr + 6],
    ];
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    // The free joint's linear velocity is in the world frame, its angular
    // velocity in the body frame (MuJoCo's convention).
    let (vxw, vyw) = (qv[dof_adr], qv[dof_adr + 1]);
    let (s, c) = yaw.sin_cos();
    (
        [c * vxw + s * vyw, -s * vxw + c * vyw, qv[dof_adr + 5]],
        yaw,
    )
}

/// The base's `[vx, vy, wz]` as the overlay shows it: the linear velocity
/// in the heading frame (the base's yaw only), the body-frame yaw rate.
pub fn base_velocity<M: ModelType>(data: &MjData<M>, ids: &randpol_go2::Go2Ids) -> [f64; 3] {
    measured_velocity(data, ids.root_qpos_adr, ids.root_dof_adr).0
}

/// Renders one Go2 (the `MjData` handed to [`Go2Renderer::render`]) into an
/// RGB buffer.
pub struct Go2Renderer {
    renderer: MjRenderer,
    settings: RenderSettings,
    base_body: usize,
    root_qpos_adr: usize,
    root_dof_adr: usize,
    hud: Option<Hud>,
    frame: Vec<u8>,
}

/// The arrows' colours: the command green, the measurement orange.
const COMMAND_RGBA: [f32; 4] = [0.1, 0.85, 0.25, 1.0];
const MEASURED_RGBA: [f32; 4] = [1.0, 0.5, 0.05, 1.0];

impl Go2Renderer {
    /// A renderer for `model` (the Go2 MJCF, flat or rough); the overlay is
    /// drawn when `hud` is given.
    pub fn new(
        model: &MjModel,
        settings: RenderSettings,
        hud: Option<Hud>,
    ) -> Result<Self, ViewError> {
        let ids = randpol_go2::Go2Ids::resolve(model).map_err(ViewError)?;
        let g = &model.vis().global;
        let (maxw, maxh) = (g.offwidth as usize, g.offheight as usize);
        if settings.width == 0
            || settings.height == 0
            || settings.width > maxw
            || settings.height > maxh
        {
            return Err(ViewError(format!(
                "frame size {}x{}: must be from 1x1 to the model's offscreen size {maxw}x{maxh}",
                settings.width, settings.height
            )));
        }
        let mut camera = MjvCamera::new_tracking(ids.base_body);
        camera.distance = settings.distance;
        camera.azimuth = settings.azimuth;
        camera.elevation = settings.elevation;
        let renderer = MjRenderer::builder()
            .width(settings.width as u32)
            .height(settings.height as u32)
            .num_visual_user_geom(4)
            .camera(camera)
            .build(model)
            .map_err(|e| {
                ViewError(format!(
                    "cannot start MuJoCo's offscreen renderer (OpenGL over EGL): {e}. Without a GPU, \
                     Mesa's software GL does it: install the Debian packages {SOFTWARE_GL_PACKAGES} \
                     (`make setup` does as root)"
                ))
            })?;
        Ok(Self {
            renderer,
            settings,
            base_body: ids.base_body,
            root_qpos_adr: ids.root_qpos_adr,
            root_dof_adr: ids.root_dof_adr,
            hud,
            frame: vec![0; settings.width * settings.height * 3],
        })
    }

    /// Uploads `model`'s heightfield again after its data changed in place
    /// (the GL context keeps its own copy).
    pub fn reload_heightfield(&mut self, model: &MjModel) -> Result<(), ViewError> {
        self.renderer
            .update_hfields_from(model)
            .map_err(|e| ViewError(format!("re-uploading the heightfield: {e}")))
    }

    /// The last frame [`render`](Self::render) returned.
    pub fn frame(&self) -> &[u8] {
        &self.frame
    }

    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Renders `data`'s state and returns the RGB frame (rows top to bottom).
    pub fn render<M: ModelType>(
        &mut self,
        data: &mut MjData<M>,
        info: &FrameInfo,
    ) -> Result<&[u8], ViewError> {
        let (measured, yaw) = measured_velocity(data, self.root_qpos_adr, self.root_dof_adr);
        let base = data.xpos()[self.base_body];
        let (s, c) = yaw.sin_cos();
        let k = self.settings.arrow_scale;
        if self.settings.follow_heading {
            self.renderer.camera_mut().azimuth = self.settings.azimuth + yaw.to_degrees();
        }
        let scene = self.renderer.user_scene_mut();
        scene.clear_geom();
        // The two arrows one above the other, so that a tracked command
        // (the same direction and length) still shows both.
        for (v, rgba, width, dz) in [
            (info.command, COMMAND_RGBA, 0.02, 0.2),
            (measured, MEASURED_RGBA, 0.02, 0.27),
        ] {
            let from = [base[0], base[1], base[2] + dz];
            let tip = [
                from[0] + k * (c * v[0] - s * v[1]),
                from[1] + k * (s * v[0] + c * v[1]),
                from[2],
            ];
            // A zero-length connector has no direction to draw.
            if v[0].hypot(v[1]) * k < 1e-3 {
                continue;
            }
            // SAFETY: the geom keeps mjv_initGeom's matid and texid of -1
            // (none) and is no flex or skin, as create_geom requires.
            let geom =
                unsafe { scene.create_geom(MjtGeom::mjGEOM_ARROW, None, None, None, Some(rgba)) };
            geom.connect(width, from, tip);
        }
        self.renderer
            .sync_data(data)
            .and_then(|()| self.renderer.render())
            .map_err(|e| ViewError(format!("rendering a frame failed: {e}")))?;
        let rgb = self
            .renderer
            .rgb_flat()
            .ok_or_else(|| ViewError("the renderer returned no RGB image".into()))?;
        self.frame.copy_from_slice(rgb);
        if let Some(hud) = self.hud.as_mut() {
            let mut lines: Vec<String> = Vec::with_capacity(4);
            if let Some(l) = &info.label {
                lines.push(l.clone());
            }
            let [cx, cy, cw] = info.command;
            let [mx, my, mw] = measured;
            lines.push(format!("t {:5.1} s", info.time_s));
            lines.push(format!("command   vx {cx:+.2}  vy {cy:+.2}  wz {cw:+.2}"));
            lines.push(format!("measured  vx {mx:+.2}  vy {my:+.2}  wz {mw:+.2}"));
            let refs: Vec<&str> = lines.iter().map(String::as_str).collect();
            let (w, h) = (self.settings.width, self.settings.height);
            hud.draw(&mut self.frame, w, h, 6, 6, &refs);
        }
        Ok(&self.frame)
    }
}

/// Several equal tiles in one image, row-major.
pub struct TileGrid {
    pub cols: usize,
    pub rows: usize,
    pub tile_width: usize,
    pub tile_height: usize,
    image: Vec<u8>,
}

impl TileGrid {
    /// The most square grid that holds `n` tiles.
    pub fn for_count(n: usize, tile_width: usize, tile_height: usize) -> Self {
        let cols = (n.max(1) as f64).sqrt().ceil() as usize;
        let rows = n.max(1).div_ceil(cols);
        Self {
            cols,
            rows,
            tile_width,
            tile_height,
            image: vec![0; cols * rows * tile_width * tile_height * 3],
        }
    }

    pub fn width(&self) -> usize {
        self.cols * self.tile_width
    }

    pub fn height(&self) -> usize {
        self.rows * self.tile_height
    }

    /// Copies tile `k`'s RGB pixels into its place.
    pub fn place(&mut self, k: usize, tile: &[u8]) {
        let (tw, th, w) = (self.tile_width, self.tile_height, self.width());
        assert_eq!(tile.len(), tw * th * 3, "a tile of the wrong size");
        let (c, r) = (k % self.cols, k / self.cols);
        assert!(r < self.rows, "tile {k} is outside the grid");
        for y in 0..th {
            let dst = ((r * th + y) * w + c * tw) * 3;
            self.image[dst..dst + tw * 3].copy_from_slice(&tile[y * tw * 3..(y + 1) * tw * 3]);
        }
    }

    pub fn image(&self) -> &[u8] {
        &self.image
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_land_in_their_cells() {
        let mut g = TileGrid::for_count(3, 2, 1);
        assert_eq!((g.cols, g.rows, g.width(), g.height()), (2, 2, 4, 2));
        g.place(0, &[1; 6]);
        g.place(1, &[2; 6]);
        g.place(2, &[3; 6]);
        let px: Vec<u8> = g.image().chunks(3).map(|p| p[0]).collect();
        assert_eq!(px, vec![1, 1, 2, 2, 3, 3, 0, 0]);
    }
}
