//! The terrain's configuration (docs/task.md, Terrain).

use serde::{Deserialize, Serialize};

/// A configuration value that cannot produce a terrain, named by its key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("terrain.{key}: {message}")]
pub struct ConfigError {
    pub key: &'static str,
    pub message: String,
}

fn err(key: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        key,
        message: message.into(),
    }
}

/// Relative weights of the four tile types over the columns. They are
/// normalised, and columns are assigned in order flat, rough, slope up,
/// slope down by cumulative proportion (Isaac Lab's curriculum layout), so the
/// defaults give 5 columns of each type out of 20.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainProportions {
    pub flat: f64,
    pub random_rough: f64,
    pub pyramid_slope: f64,
    pub pyramid_slope_inv: f64,
}

impl Default for TerrainProportions {
    fn default() -> Self {
        // The paper names the four types but no weights (docs/task.md,
        // Terrain); equal shares keep every type present at every
        // difficulty row.
        Self {
            flat: 0.25,
            random_rough: 0.25,
            pyramid_slope: 0.25,
            pyramid_slope_inv: 0.25,
        }
    }
}

impl TerrainProportions {
    pub fn as_array(&self) -> [f64; 4] {
        [
            self.flat,
            self.random_rough,
            self.pyramid_slope,
            self.pyramid_slope_inv,
        ]
    }
}

/// Geometry and randomness of the tiled terrain.
///
/// Layout: `num_rows` difficulty rows run along world +x, `num_cols` columns
/// along world +y, and the tile area is centred on the world origin (as Isaac
/// Lab centres its generated terrain). A flat border of `border_width`
/// surrounds it.
///
/// Memory with the defaults: (10*8 + 2*20)/0.1 + 1 = 1201 samples along x,
/// (20*8 + 2*20)/0.1 + 1 = 2001 along y, 2.40 M f32 = 9.6 MB here, and the
/// same again in `mjModel.hfield_data` (one shared model, not one per env).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Edge of a square tile, m.
    pub tile_size: f64,
    /// Difficulty levels; row r is the curriculum's level r.
    pub num_rows: usize,
    pub num_cols: usize,
    /// Grid spacing, m. 0.1 m is Isaac Lab's `horizontal_scale` for this task;
    /// it resolves a 0.022 m-radius foot on 0.01 m bumps well enough and keeps
    /// the map under 10 MB. Halving it quadruples the memory.
    pub horizontal_scale: f64,
    /// Flat apron around the tile area, m. 20 m is Isaac Lab's value: a robot
    /// on an outer tile commanded at 1 m/s for 20 s stays on the ground. It is
    /// 47% of the default grid's memory; set 0 if the env adds a plane instead.
    pub border_width: f64,
    pub proportions: TerrainProportions,
    /// Random-rough peak height at difficulty 0 and 1, m. Isaac Lab samples
    /// its noise range independently of difficulty; the terrain curriculum
    /// (docs/task.md, Terrain) needs the rough columns to get harder with
    /// the row, so here the bound a(d) = lo + (hi - lo) d grows and heights
    /// are drawn in [0, a(d)].
    pub rough_noise_range: [f64; 2],
    /// Whether the rough bound grows with difficulty (above). When false,
    /// every rough tile draws its heights in `rough_noise_range` itself, at
    /// every level, as Isaac Lab's `HfRandomUniformTerrain` does.
    pub rough_noise_by_difficulty: bool,
    /// Heights of the rough tiles are multiples of this, m (Isaac Lab's
    /// `noise_step`, 0.01 m in its Go2 override); 0 draws them continuously.
    pub rough_noise_step: f64,
    /// Spacing of the grid the noise is drawn on, m, bilinearly interpolated
    /// onto the height grid (Isaac Lab's `downsampled_scale`, which defaults
    /// to the horizontal scale: one independent height per sample).
    pub rough_downsampled_scale: f64,
    /// Flat band at the edge of each rough tile, m (Isaac Lab's 0.25 m), so
    /// neighbouring tiles meet at height 0.
    pub rough_border_width: f64,
    /// Pyramid face slope at difficulty 0 and 1 as rise over run (tan of the
    /// incline): 0.4 is 21.8 deg. Isaac Lab documents `slope_range` as radians
    /// but computes the peak as slope * size / 2, i.e. uses it as rise over
    /// run; this follows the computation.
    pub slope_range: [f64; 2],
    /// Edge of the flat square at a pyramid's centre where robots spawn, m.
    pub platform_width: f64,
    /// Isaac Lab's per-tile difficulty (row + U(0,1)) / num_rows when true;
    /// row / (num_rows - 1) when false, so row 0 and the last row hit the ends
    /// of the ranges exactly.
    pub difficulty_jitter: bool,
    /// An origin's height is the highest sample within this half-width of the
    /// tile centre (Isaac Lab's 1 m), so a robot never spawns inside a bump.
    pub origin_half_extent: f64,
    /// Initial curriculum levels are uniform in [0, max_init_level]. 1 is
    /// Unitree RL Lab's value (docs/task.md, Terrain: its curriculum rule is
    /// the one used here, and its commands also start small), where Isaac
    /// Lab's Go2 uses 5. While commands are at most 0.2 m/s nobody can walk
    /// the 4 m that promotes, so starting low keeps early training on
    /// near-flat ground.
    pub max_init_level: usize,
    /// Depth of MuJoCo's hfield base box below the lowest point, m.
    pub hfield_base: f64,
    pub seed: u64,
}

impl Default for TerrainConfig {
    fn default() -> Self {
        Self {
            tile_size: 8.0,
            num_rows: 10,
            num_cols: 20,
            horizontal_scale: 0.1,
            border_width: 20.0,
            proportions: TerrainProportions::default(),
            rough_noise_range: [0.01, 0.06],
            rough_noise_by_difficulty: true,
            rough_noise_step: 0.01,
            rough_downsampled_scale: 0.1,
            rough_border_width: 0.25,
            slope_range: [0.0, 0.4],
            platform_width: 2.0,
            difficulty_jitter: true,
            origin_half_extent: 1.0,
            max_init_level: 1,
            hfield_base: 1.0,
            seed: 0,
        }
    }
}

/// `a / b` as an integer when it is one (to 1e-6), for spacings that must
/// land on grid samples.
pub(crate) fn whole_ratio(a: f64, b: f64) -> Option<usize> {
    let r = a / b;
    let n = r.round();
    ((r - n).abs() <= 1e-6 * n.max(1.0) && n >= 0.0).then_some(n as usize)
}

fn finite_pos(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("must be finite and > 0, got {v}")))
    }
}

fn finite_nonneg(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(err(key, format!("must be finite and >= 0, got {v}")))
    }
}

fn range(key: &'static str, r: [f64; 2]) -> Result<(), ConfigError> {
    if r.iter().all(|v| v.is_finite() && *v >= 0.0) && r[0] <= r[1] {
        Ok(())
    } else {
        Err(err(
            key,
            format!("must be [lo, hi] with 0 <= lo <= hi, got {r:?}"),
        ))
    }
}

impl TerrainConfig {
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite_pos("tile_size", self.tile_size)?;
        if self.num_rows == 0 {
            return Err(err("num_rows", "must be >= 1"));
        }
        if self.num_cols == 0 {
            return Err(err("num_cols", "must be >= 1"));
        }
        finite_pos("horizontal_scale", self.horizontal_scale)?;
        match whole_ratio(self.tile_size, self.horizontal_scale) {
            Some(n) if n >= 2 => {}
            _ => {
                return Err(err(
                    "horizontal_scale",
                    format!(
                        "tile_size {} must be a whole multiple (>= 2) of it, got {}",
                        self.tile_size, self.horizontal_scale
                    ),
                ));
            }
        }
        finite_nonneg("border_width", self.border_width)?;
        if whole_ratio(self.border_width, self.horizontal_scale).is_none() {
            return Err(err(
                "border_width",
                format!(
                    "must be a whole multiple of horizontal_scale {}, got {}",
                    self.horizontal_scale, self.border_width
                ),
            ));
        }
        let p = self.proportions.as_array();
        if p.iter().any(|v| !v.is_finite() || *v < 0.0) || p.iter().sum::<f64>() <= 0.0 {
            return Err(err(
                "proportions",
                format!("must be finite, >= 0 and not all 0, got {p:?}"),
            ));
        }
        range("rough_noise_range", self.rough_noise_range)?;
        finite_nonneg("rough_noise_step", self.rough_noise_step)?;
        if self.rough_noise_step > 0.0 && self.rough_noise_step > self.rough_noise_range[1] {
            return Err(err(
                "rough_noise_step",
                format!(
                    "must not exceed rough_noise_range's upper bound {}, got {}",
                    self.rough_noise_range[1], self.rough_noise_step
                ),
            ));
        }
        finite_pos("rough_downsampled_scale", self.rough_downsampled_scale)?;
        if self.rough_downsampled_scale < self.horizontal_scale * (1.0 - 1e-9) {
            return Err(err(
                "rough_downsampled_scale",
                format!(
                    "must be >= horizontal_scale {}, got {}",
                    self.horizontal_scale, self.rough_downsampled_scale
                ),
            ));
        }
        finite_nonneg("rough_border_width", self.rough_border_width)?;
        if self.rough_border_width >= self.tile_size / 2.0 {
            return Err(err(
                "rough_border_width",
                format!("must be < tile_size / 2, got {}", self.rough_border_width),
            ));
        }
        range("slope_range", self.slope_range)?;
        finite_nonneg("platform_width", self.platform_width)?;
        if self.platform_width >= self.tile_size {
            return Err(err(
                "platform_width",
                format!(
                    "must be < tile_size {}, got {}",
                    self.tile_size, self.platform_width
                ),
            ));
        }
        finite_nonneg("origin_half_extent", self.origin_half_extent)?;
        if self.origin_half_extent > self.tile_size / 2.0 {
            return Err(err(
                "origin_half_extent",
                format!("must be <= tile_size / 2, got {}", self.origin_half_extent),
            ));
        }
        if self.max_init_level >= self.num_rows {
            return Err(err(
                "max_init_level",
                format!(
                    "must be < num_rows {}, got {}",
                    self.num_rows, self.max_init_level
                ),
            ));
        }
        finite_pos("hfield_base", self.hfield_base)?;
        let (nx, ny) = self.grid_dims();
        // MuJoCo indexes hfield data with int.
        if nx.checked_mul(ny).is_none_or(|n| n > i32::MAX as usize) {
            return Err(err(
                "horizontal_scale",
                format!("grid of {nx} x {ny} samples is too large for MuJoCo"),
            ));
        }
        Ok(())
    }

    /// Grid cells per tile edge.
    pub(crate) fn tile_cells(&self) -> usize {
        whole_ratio(self.tile_size, self.horizontal_scale).unwrap_or(0)
    }

    pub(crate) fn border_cells(&self) -> usize {
        whole_ratio(self.border_width, self.horizontal_scale).unwrap_or(0)
    }

    /// Samples along x and y (both ends included) for a valid config.
    pub fn grid_dims(&self) -> (usize, usize) {
        let t = self.tile_cells();
        let b = self.border_cells();
        (
            self.num_rows.saturating_mul(t).saturating_add(2 * b + 1),
            self.num_cols.saturating_mul(t).saturating_add(2 * b + 1),
        )
    }
}
