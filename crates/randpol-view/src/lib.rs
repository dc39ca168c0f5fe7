//! Pictures of the Go2 task: what `randpol play`, `randpol bench render`
//! and the report's clips are made of.
//!
//! - [`Go2Renderer`] renders one robot's [`MjData`](mujoco_rs::prelude::MjData)
//!   with MuJoCo's own offscreen renderer (OpenGL over EGL; on a machine
//!   without a GPU, Mesa's software rasterizer), a camera that follows the
//!   base, the commanded and the measured base velocity as arrows, and a
//!   text overlay ([`Hud`]). [`TileGrid`] lays several robots' frames side
//!   by side.
//! - [`CroppedTerrain`] stands in for the rough terrain in pictures: the
//!   ground near the robot only, moved as it walks.
//! - [`VideoWriter`] writes frames as MP4 (H.264 through the `ffmpeg`
//!   program), GIF (the `gif` crate) or one PNG still, into a temporary file
//!   renamed into place when complete, so a killed play leaves no
//!   half-written video under the asked name.
//! - [`ViewerWindow`] shows the frames in a window and turns key presses
//!   into [`ViewerAction`]s; [`KeyboardCommand`] is the command they steer.
//! - [`CommandTimeline`] is the `--commands` script: when each velocity
//!   command starts.
//!
//! This crate knows the Go2 model (for the base body and the velocity
//! conventions) but nothing of the learning algorithms.

mod hud;
mod render;
mod terrain_view;
mod timeline;
mod video;
mod viewer;

pub use hud::Hud;
pub use randpol_terrain::MujocoHfield;
pub use render::{
    FrameInfo, Go2Renderer, RenderSettings, SOFTWARE_GL_PACKAGES, TileGrid, ViewError,
    base_velocity,
};
pub use terrain_view::{CROP_HALF_M, CroppedTerrain};
pub use timeline::{CommandTimeline, TimelineError};
pub use video::{
    FFMPEG_PACKAGE, VideoFormat, VideoSummary, VideoWriter, downscale_half, write_png,
};
pub use viewer::{KEY_HELP, KeyboardCommand, ViewerAction, ViewerWindow, key_action};
