//! The generated height grid, its tiles and their origins.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, TerrainConfig};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TileKind {
    Flat,
    RandomRough,
    /// A pyramid rising from the tile edge to the central platform.
    PyramidSlope,
    /// The same pyramid inverted: a pit with the platform at its bottom.
    PyramidSlopeInv,
}

impl TileKind {
    pub const ALL: [TileKind; 4] = [
        TileKind::Flat,
        TileKind::RandomRough,
        TileKind::PyramidSlope,
        TileKind::PyramidSlopeInv,
    ];

    /// The kind's name in configs and logs (`random_rough`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            TileKind::Flat => "flat",
            TileKind::RandomRough => "random_rough",
            TileKind::PyramidSlope => "pyramid_slope",
            TileKind::PyramidSlopeInv => "pyramid_slope_inv",
        }
    }
}

/// One tile of the grid and the parameter its difficulty gave it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tile {
    /// Difficulty level, along world x.
    pub row: usize,
    /// Along world y.
    pub col: usize,
    pub kind: TileKind,
    /// In [0, 1].
    pub difficulty: f64,
    /// Rise over run of the pyramid faces (negative for the pit), or the
    /// rough noise bound in metres, or 0 for flat tiles.
    pub parameter: f64,
    /// World-frame spawn point: the tile centre, at the terrain height there.
    pub origin: [f64; 3],
}

/// The type of column `col`: the first type whose cumulative normalised
/// proportion exceeds col / num_cols (+0.001 as Isaac Lab, so exact shares
/// such as 0.25 of 20 columns give 5 columns each despite rounding).
pub fn column_kind(cfg: &TerrainConfig, col: usize) -> TileKind {
    let p = cfg.proportions.as_array();
    let total: f64 = p.iter().sum();
    let x = col as f64 / cfg.num_cols as f64 + 0.001;
    let mut cum = 0.0;
    for (kind, w) in TileKind::ALL.iter().zip(p) {
        cum += w / total;
        if x < cum {
            return *kind;
        }
    }
    // Rounding left the last column past the final cumulative sum.
    *TileKind::ALL
        .iter()
        .zip(p)
        .rev()
        .find(|(_, w)| *w > 0.0)
        .map(|(k, _)| k)
        .unwrap_or(&TileKind::Flat)
}

/// Height grid of the whole terrain plus its tiles.
///
/// Sample (ix, iy) lies at world (x0 + ix h, y0 + iy h) and is stored at
/// `iy * nx + ix`: rows of the array run along y, which is also MuJoCo's
/// hfield row order, so the export is a rescale with no transpose.
#[derive(Clone)]
pub struct TerrainMap {
    cfg: TerrainConfig,
    nx: usize,
    ny: usize,
    /// Half extents of the grid, which is centred on the world origin.
    half: [f64; 2],
    origin: [f64; 2],
    heights: Vec<f32>,
    tiles: Vec<Tile>,
}

impl std::fmt::Debug for TerrainMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TerrainMap")
            .field("nx", &self.nx)
            .field("ny", &self.ny)
            .field("origin", &self.origin)
            .field("resolution", &self.cfg.horizontal_scale)
            .field("tiles", &self.tiles.len())
            .finish_non_exhaustive()
    }
}

/// Distinct ChaCha stream per tile: a tile's content depends on the seed and
/// its position only, not on generation order.
fn tile_rng(seed: u64, tile_index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(tile_index as u64);
    rng
}

fn lerp(r: [f64; 2], d: f64) -> f64 {
    r[0] + (r[1] - r[0]) * d
}

impl TerrainMap {
    /// Builds the terrain; the same config (seed included) gives the same
    /// bits. Invalid configs are refused rather than clamped.
    pub fn generate(cfg: &TerrainConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let h = cfg.horizontal_scale;
        let n = cfg.tile_cells();
        let b = cfg.border_cells();
        let (nx, ny) = cfg.grid_dims();
        // Computed from the config rather than from nx * h so that the
        // exported MJCF carries the exact 60 / 100 m, not 60.00000000000001.
        let half = [
            cfg.num_rows as f64 * cfg.tile_size / 2.0 + cfg.border_width,
            cfg.num_cols as f64 * cfg.tile_size / 2.0 + cfg.border_width,
        ];
        let origin = [-half[0], -half[1]];
        let mut map = TerrainMap {
            cfg: cfg.clone(),
            nx,
            ny,
            half,
            origin,
            heights: vec![0.0; nx * ny],
            tiles: Vec::with_capacity(cfg.num_rows * cfg.num_cols),
        };
        for row in 0..cfg.num_rows {
            for col in 0..cfg.num_cols {
                let index = row * cfg.num_cols + col;
                let mut rng = tile_rng(cfg.seed, index);
                // Drawn even without jitter so the noise stream does not
                // shift when the option changes.
                let u: f64 = rng.random();
                let difficulty = if cfg.difficulty_jitter {
                    (row as f64 + u) / cfg.num_rows as f64
                } else if cfg.num_rows > 1 {
                    row as f64 / (cfg.num_rows - 1) as f64
                } else {
                    0.0
                };
                let kind = column_kind(cfg, col);
                let ix0 = b + row * n;
                let iy0 = b + col * n;
                let parameter = match kind {
                    TileKind::Flat => 0.0,
                    TileKind::RandomRough => {
                        let (lo, hi) = if cfg.rough_noise_by_difficulty {
                            (0.0, lerp(cfg.rough_noise_range, difficulty))
                        } else {
                            (cfg.rough_noise_range[0], cfg.rough_noise_range[1])
                        };
                        map.fill_rough(ix0, iy0, lo, hi, &mut rng);
                        hi
                    }
                    TileKind::PyramidSlope | TileKind::PyramidSlopeInv => {
                        let s = lerp(cfg.slope_range, difficulty);
                        let s = if kind == TileKind::PyramidSlopeInv {
                            -s
                        } else {
                            s
                        };
                        map.fill_pyramid(ix0, iy0, s);
                        s
                    }
                };
                let centre = [
                    origin[0] + (ix0 as f64 + n as f64 / 2.0) * h,
                    origin[1] + (iy0 as f64 + n as f64 / 2.0) * h,
                ];
                let z = map.max_height_around(centre, cfg.origin_half_extent);
                map.tiles.push(Tile {
                    row,
                    col,
                    kind,
                    difficulty,
                    parameter,
                    origin: [centre[0], centre[1], z as f64],
                });
            }
        }
        Ok(map)
    }

    /// Square pyramid: height s * (distance to the nearest tile edge), capped
    /// at the platform's edge, so every face has exactly slope s.
    fn fill_pyramid(&mut self, ix0: usize, iy0: usize, s: f64) {
        let h = self.cfg.horizontal_scale;
        let t = self.cfg.tile_size;
        let n = self.cfg.tile_cells();
        let cap = t / 2.0 - self.cfg.platform_width / 2.0;
        for j in 0..=n {
            let v = j as f64 * h;
            for i in 0..=n {
                let u = i as f64 * h;
                let d = u.min(t - u).min(v).min(t - v).min(cap);
                self.heights[(iy0 + j) * self.nx + ix0 + i] = (s * d) as f32;
            }
        }
    }

    /// Uniform heights in [lo, hi] (multiples of the noise step) on the
    /// coarse grid, bilinear onto the samples, zero on the tile's edge band.
    fn fill_rough(&mut self, ix0: usize, iy0: usize, lo: f64, hi: f64, rng: &mut ChaCha8Rng) {
        let cfg = &self.cfg;
        let h = cfg.horizontal_scale;
        let t = cfg.tile_size;
        let n = cfg.tile_cells();
        let g = cfg.rough_downsampled_scale;
        let m = (t / g - 1e-9).ceil() as usize + 1;
        let step = cfg.rough_noise_step;
        let levels = if step > 0.0 {
            let first = (lo / step - 1e-9).ceil() as u32;
            Some((first, (hi / step + 1e-9).floor().max(first as f64) as u32))
        } else {
            None
        };
        let coarse: Vec<f64> = (0..(m + 1) * (m + 1))
            .map(|_| match levels {
                Some((a, k)) => rng.random_range(a..=k) as f64 * step,
                None => lo + rng.random::<f64>() * (hi - lo),
            })
            .collect();
        let at = |a: usize, b: usize| coarse[b * (m + 1) + a];
        // Grid to coarse-grid coordinate; snapped so that equal spacings
        // reproduce the coarse values exactly.
        let coord = |i: usize| {
            let c = i as f64 * h / g;
            let r = c.round();
            let c = if (c - r).abs() < 1e-9 { r } else { c };
            let k = (c.floor() as usize).min(m - 1);
            (k, c - k as f64)
        };
        let edge = cfg.rough_border_width - 1e-9;
        for j in 0..=n {
            let v = j as f64 * h;
            let (kb, tb) = coord(j);
            for i in 0..=n {
                let u = i as f64 * h;
                let idx = (iy0 + j) * self.nx + ix0 + i;
                if u.min(t - u).min(v).min(t - v) < edge {
                    self.heights[idx] = 0.0;
                    continue;
                }
                let (ka, ta) = coord(i);
                let z = (1.0 - ta) * (1.0 - tb) * at(ka, kb)
                    + ta * (1.0 - tb) * at(ka + 1, kb)
                    + (1.0 - ta) * tb * at(ka, kb + 1)
                    + ta * tb * at(ka + 1, kb + 1);
                self.heights[idx] = z as f32;
            }
        }
    }

    fn max_height_around(&self, c: [f64; 2], half: f64) -> f32 {
        let h = self.cfg.horizontal_scale;
        let lo = |w: f64, o: f64, n: usize| {
            (((w - half - o) / h - 1e-9).ceil().max(0.0) as usize).min(n - 1)
        };
        let hi = |w: f64, o: f64, n: usize| {
            (((w + half - o) / h + 1e-9).floor().max(0.0) as usize).min(n - 1)
        };
        let mut z = f32::NEG_INFINITY;
        for iy in lo(c[1], self.origin[1], self.ny)..=hi(c[1], self.origin[1], self.ny) {
            for ix in lo(c[0], self.origin[0], self.nx)..=hi(c[0], self.origin[0], self.nx) {
                z = z.max(self.heights[iy * self.nx + ix]);
            }
        }
        z
    }

    pub fn config(&self) -> &TerrainConfig {
        &self.cfg
    }

    /// Samples along x (array columns).
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Samples along y (array rows).
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Grid spacing, m.
    pub fn resolution(&self) -> f64 {
        self.cfg.horizontal_scale
    }

    /// World (x, y) of sample (0, 0), the grid's -x/-y corner.
    pub fn grid_origin(&self) -> [f64; 2] {
        self.origin
    }

    /// World (x, y) of the +x/+y corner.
    pub fn grid_max(&self) -> [f64; 2] {
        self.half
    }

    /// Heights in metres, `[iy * nx + ix]`.
    pub fn heights(&self) -> &[f32] {
        &self.heights
    }

    pub fn height_index(&self, ix: usize, iy: usize) -> f32 {
        self.heights[iy * self.nx + ix]
    }

    /// Bytes held by the height grid.
    pub fn memory_bytes(&self) -> usize {
        self.heights.len() * std::mem::size_of::<f32>()
    }

    /// Tiles in `[row * num_cols + col]` order.
    pub fn tiles(&self) -> &[Tile] {
        &self.tiles
    }

    pub fn tile(&self, row: usize, col: usize) -> &Tile {
        assert!(row < self.cfg.num_rows && col < self.cfg.num_cols);
        &self.tiles[row * self.cfg.num_cols + col]
    }

    pub fn num_rows(&self) -> usize {
        self.cfg.num_rows
    }

    pub fn num_cols(&self) -> usize {
        self.cfg.num_cols
    }

    /// Bilinear height at world (x, y), clamped to the grid's edge outside it.
    /// MuJoCo splits each cell into two triangles, so inside a cell whose four
    /// corners are not coplanar the two surfaces differ slightly.
    pub fn height_at(&self, x: f64, y: f64) -> f32 {
        let h = self.cfg.horizontal_scale;
        let cell = |w: f64, o: f64, n: usize| {
            let f = ((w - o) / h).clamp(0.0, (n - 1) as f64);
            let i = (f.floor() as usize).min(n - 2);
            (i, f - i as f64)
        };
        let (ix, tx) = cell(x, self.origin[0], self.nx);
        let (iy, ty) = cell(y, self.origin[1], self.ny);
        let z = |i: usize, j: usize| self.heights[j * self.nx + i] as f64;
        ((1.0 - tx) * (1.0 - ty) * z(ix, iy)
            + tx * (1.0 - ty) * z(ix + 1, iy)
            + (1.0 - tx) * ty * z(ix, iy + 1)
            + tx * ty * z(ix + 1, iy + 1)) as f32
    }

    /// Lowest and highest sample.
    pub fn height_range(&self) -> (f32, f32) {
        self.heights
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &z| {
                (lo.min(z), hi.max(z))
            })
    }
}
