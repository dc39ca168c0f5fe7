//! Procedural terrain for the Go2 task (docs/task.md, Terrain): a grid
//! of 8 m tiles, 10 difficulty rows x 20 columns of flat, random-rough and
//! pyramid slope up / down tiles, as one height grid with the origin of every
//! tile, exported as MuJoCo hfield data; plus the terrain curriculum that
//! moves each env between rows.
//!
//! No MuJoCo dependency: the env splices [`MujocoHfield::mjcf_asset`] and
//! [`MujocoHfield::mjcf_geom`] into its MJCF and copies
//! [`MujocoHfield::data`] into `hfield_data` after compiling.

mod config;
mod curriculum;
mod map;
mod mujoco;

pub use config::{ConfigError, TerrainConfig, TerrainProportions};
pub use curriculum::{CurriculumUpdate, DEMOTE_FRACTION, TerrainCurriculum};
pub use map::{TerrainMap, Tile, TileKind, column_kind};
pub use mujoco::MujocoHfield;
