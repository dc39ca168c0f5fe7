//! The terrain as MuJoCo hfield data, without depending on MuJoCo.
//!
//! MuJoCo's hfield: `size = [rx, ry, z_top, z_base]`; sample (r, c) of the
//! `nrow x ncol` row-major data sits at geom-frame
//! (x, y) = (-rx + 2 rx c / (ncol - 1), -ry + 2 ry r / (nrow - 1)), i.e. rows
//! run along +y starting at -y, and its height is data * z_top with data in
//! [0, 1]; a box of depth z_base lies below z = 0. (PNG files are flipped by
//! the compiler so the image's top is +y; raw data and `elevation` are not.)
//! The compiler rescales user data to span [0, 1], which is why the export
//! normalises with the exact min and max: the rescale is then the identity.

use crate::map::TerrainMap;

/// What the MJCF and `mjModel.hfield_*` need.
#[derive(Debug, Clone, PartialEq)]
pub struct MujocoHfield {
    /// Samples along y.
    pub nrow: usize,
    /// Samples along x.
    pub ncol: usize,
    /// [x_half, y_half, z_top, z_base].
    pub size: [f64; 4],
    /// World position of the hfield geom: the grid's centre (the world
    /// origin) at the lowest height, so data 0 is the lowest point and 1 the highest.
    pub pos: [f64; 3],
    /// `nrow * ncol` values in [0, 1], `[r * ncol + c]`.
    pub data: Vec<f32>,
}

/// z_top when the terrain is flat: MuJoCo needs a positive size, and with all
/// data 0 its value does not change any height.
const FLAT_Z_TOP: f64 = 1e-3;

impl MujocoHfield {
    /// World height of data sample (r, c).
    pub fn height(&self, r: usize, c: usize) -> f64 {
        self.pos[2] + self.data[r * self.ncol + c] as f64 * self.size[2]
    }

    /// World (x, y) of data sample (r, c).
    pub fn sample_xy(&self, r: usize, c: usize) -> [f64; 2] {
        [
            self.pos[0] - self.size[0] + 2.0 * self.size[0] * c as f64 / (self.ncol - 1) as f64,
            self.pos[1] - self.size[1] + 2.0 * self.size[1] * r as f64 / (self.nrow - 1) as f64,
        ]
    }

    /// The samples within `half_m` metres (in x and in y) of `center`, as a
    /// smaller hfield with the same spacing, heights and base: a picture
    /// of the ground near a robot, which the renderer can draw every frame
    /// where the whole map (millions of samples) it cannot. The window is
    /// clamped to the map and keeps at least 2 samples a side.
    pub fn crop(&self, center: [f64; 2], half_m: f64) -> MujocoHfield {
        let dx = 2.0 * self.size[0] / (self.ncol - 1) as f64;
        let dy = 2.0 * self.size[1] / (self.nrow - 1) as f64;
        let window = |c: f64, lo: f64, step: f64, n: usize| {
            let first = ((c - half_m - lo) / step)
                .floor()
                .clamp(0.0, (n - 2) as f64) as usize;
            let last = ((c + half_m - lo) / step)
                .ceil()
                .clamp((first + 1) as f64, (n - 1) as f64) as usize;
            (first, last)
        };
        let (c0, c1) = window(center[0], self.pos[0] - self.size[0], dx, self.ncol);
        let (r0, r1) = window(center[1], self.pos[1] - self.size[1], dy, self.nrow);
        let (ncol, nrow) = (c1 - c0 + 1, r1 - r0 + 1);
        let (x0, y0) = (self.sample_xy(r0, c0)[0], self.sample_xy(r0, c0)[1]);
        let (hx, hy) = (dx * (ncol - 1) as f64 / 2.0, dy * (nrow - 1) as f64 / 2.0);
        let mut data = Vec::with_capacity(nrow * ncol);
        for r in r0..=r1 {
            data.extend_from_slice(&self.data[r * self.ncol + c0..=r * self.ncol + c1]);
        }
        MujocoHfield {
            nrow,
            ncol,
            size: [hx, hy, self.size[2], self.size[3]],
            pos: [x0 + hx, y0 + hy, self.pos[2]],
            data,
        }
    }

    /// `<hfield .../>` for `<asset>`, without data: with nrow and ncol but no
    /// `elevation` MuJoCo allocates zeros, and the env copies [`Self::data`]
    /// into `hfield_data` at `hfield_adr` after compiling (once: the model is
    /// shared by all envs). Inlining 2.4 M values as text would add
    /// ~20 MB of XML to parse; see [`Self::mjcf_asset_inline`] for small maps.
    pub fn mjcf_asset(&self, name: &str) -> String {
        format!(
            r#"<hfield name="{name}" nrow="{}" ncol="{}" size="{} {} {} {}"/>"#,
            self.nrow, self.ncol, self.size[0], self.size[1], self.size[2], self.size[3]
        )
    }

    /// `<hfield .../>` carrying the data in its `elevation` attribute.
    pub fn mjcf_asset_inline(&self, name: &str) -> String {
        let mut s = format!(
            r#"<hfield name="{name}" nrow="{}" ncol="{}" size="{} {} {} {}" elevation=""#,
            self.nrow, self.ncol, self.size[0], self.size[1], self.size[2], self.size[3]
        );
        s.reserve(self.data.len() * 10);
        for (i, v) in self.data.iter().enumerate() {
            if i > 0 {
                s.push(' ');
            }
            s.push_str(&v.to_string());
        }
        s.push_str("\"/>");
        s
    }

    /// `<geom type="hfield" .../>` for `<worldbody>`; `extra` is spliced in
    /// verbatim (contype, conaffinity, friction, material...).
    pub fn mjcf_geom(&self, name: &str, hfield: &str, extra: &str) -> String {
        let sep = if extra.is_empty() { "" } else { " " };
        format!(
            r#"<geom name="{name}" type="hfield" hfield="{hfield}" pos="{} {} {}"{sep}{extra}/>"#,
            self.pos[0], self.pos[1], self.pos[2]
        )
    }
}

impl TerrainMap {
    /// MuJoCo hfield data for this terrain.
    pub fn mujoco_hfield(&self) -> MujocoHfield {
        let (lo, hi) = self.height_range();
        let (lo, hi) = (lo as f64, hi as f64);
        let span = hi - lo;
        let z_top = if span > 0.0 { span } else { FLAT_Z_TOP };
        let inv = if span > 0.0 { 1.0 / span } else { 0.0 };
        let half = self.grid_max();
        let data = self
            .heights()
            .iter()
            .map(|&z| (((z as f64 - lo) * inv).clamp(0.0, 1.0)) as f32)
            .collect();
        MujocoHfield {
            nrow: self.ny(),
            ncol: self.nx(),
            size: [half[0], half[1], z_top, self.config().hfield_base],
            pos: [0.0, 0.0, lo],
            data,
        }
    }
}
