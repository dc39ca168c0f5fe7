//! Sphere against heightfield: one contact per point where the terrain's
//! surface is locally nearest the sphere's centre.
//!
//! MuJoCo collides a heightfield as a set of triangular prisms, each
//! extruded down to the base, and runs its general convex penetration on
//! every prism under the geom. A foot resting on flat ground overlaps two to
//! eight prisms, and for a prism it touches near its side the least
//! penetrating direction is out through that side: the foot gets extra
//! contacts tilted by up to 45 degrees from the ground's normal (seen on a
//! flat tile of the rough task, `docs/performance.md`), which a plane would
//! never make, and each adds four pyramid rows to the solver.
//!
//! The surface itself is MuJoCo's triangle mesh of the samples (each cell
//! split along the diagonal from (row, col) to (row + 1, col + 1)). A
//! sphere touches it where the distance from its centre to the surface has
//! a local minimum within the radius: the foot of the perpendicular in a
//! triangle's interior, or a point on an edge or vertex that every triangle
//! holding it also has as its nearest point (a ridge or a peak). Those are
//! the contacts made here: on flat ground exactly one, with the ground's
//! normal, as on a plane. A centre below the surface (a penetration deeper
//! than the radius) goes back to MuJoCo's collider, whose prisms have a
//! volume to push it out of.

use std::os::raw::c_int;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::mujoco_rs::mujoco_c::{self, mjData, mjModel, mjPreContact, mjtGeom, mjtNum};

/// MuJoCo's own sphere-heightfield collider, restored by
/// `set_hfield_sphere_contacts(false)` and used for deep penetrations.
static MUJOCO_COLLIDER: OnceLock<mujoco_c::mjfCollision> = OnceLock::new();
static INSTALLED: AtomicBool = AtomicBool::new(false);

/// The sphere-heightfield entry of MuJoCo's collider table (the lower
/// geom type first, as MuJoCo indexes it).
const TABLE_ENTRY: (usize, usize) = (
    mjtGeom::mjGEOM_HFIELD as usize,
    mjtGeom::mjGEOM_SPHERE as usize,
);

/// Installs (or removes) [`hfield_sphere`] as the sphere-heightfield
/// collider of every model in the process (MuJoCo's collider table is
/// global, like its callbacks). Called when a terrain model is built.
pub fn set_hfield_sphere_contacts(on: bool) {
    let (h, s) = TABLE_ENTRY;
    // SAFETY: `mjCOLLISIONFUNC` is MuJoCo's public collider table
    // (mujoco.h); each entry is a function pointer and both values stored
    // are valid colliders for this pair of types.
    unsafe {
        let table = &raw mut mujoco_c::mjCOLLISIONFUNC;
        let original = mujoco_hfield_sphere();
        (*table)[h][s] = if on { Some(hfield_sphere) } else { original };
    }
    INSTALLED.store(on, Ordering::Relaxed);
}

/// MuJoCo's own sphere-heightfield collider (the prisms), whichever is
/// installed: what [`hfield_sphere`] falls back to, and what tests compare
/// it with.
pub fn mujoco_hfield_sphere() -> mujoco_c::mjfCollision {
    let (h, s) = TABLE_ENTRY;
    // SAFETY: a read of one entry of MuJoCo's public collider table.
    *MUJOCO_COLLIDER.get_or_init(|| {
        let table = &raw const mujoco_c::mjCOLLISIONFUNC;
        unsafe { (*table)[h][s] }
    })
}

/// Whether [`hfield_sphere`] is installed.
pub fn hfield_sphere_contacts() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

/// Where on a triangle its nearest point to a query lies: which corners
/// (bits 0, 1, 2) span the feature. One bit: a vertex; two: an edge;
/// three: the interior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feature(pub u8);

impl Feature {
    pub const INTERIOR: Self = Self(0b111);
    pub fn is_interior(self) -> bool {
        self == Self::INTERIOR
    }
}

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn axpy(a: V3, s: f64, b: V3) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The point of triangle `t` nearest `p`, and the feature it lies on (the
/// Voronoi-region walk of Ericson, Real-Time Collision Detection 5.1.5).
pub fn closest_on_triangle(p: V3, t: &[V3; 3]) -> (V3, Feature) {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature(0b001));
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature(0b010));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (axpy(a, d1 / (d1 - d3), ab), Feature(0b011));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature(0b100));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (axpy(a, d2 / (d2 - d6), ac), Feature(0b101));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (axpy(b, w, sub(c, b)), Feature(0b110));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (axpy(axpy(a, v, ab), w, ac), Feature::INTERIOR)
}

/// Most triangles under one sphere: 4 x 4 cells, two triangles each (a
/// sphere up to three cells wide; wider ones go to MuJoCo's collider).
const MAX_TRIANGLES: usize = 32;

/// One triangle of the neighbourhood: its corners' grid vertex ids, and
/// the nearest point to the sphere's centre.
#[derive(Clone, Copy, Default)]
struct Near {
    corners: [u32; 3],
    point: V3,
    dist: f64,
    feature: u8,
}

/// A contact in the heightfield's frame: `normal` from the surface to the
/// centre, `dist` negative in penetration, `pos` midway between the
/// surfaces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalContact {
    pub dist: f64,
    pub pos: V3,
    pub normal: V3,
}

/// A heightfield in its own frame, as MuJoCo lays it out: `ncol` samples
/// along x over `[-size[0], size[0]]`, `nrow` along y over `[-size[1],
/// size[1]]`, heights `data[r * ncol + c] * size[2]`.
pub struct HfieldView<'a> {
    pub nrow: usize,
    pub ncol: usize,
    pub size: [f64; 4],
    pub data: &'a [f32],
}

/// Why [`sphere_contacts`] made no contact list of its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// The centre is below the surface, or the sphere off the grid or too
    /// wide for the neighbourhood: MuJoCo's collider decides.
    UseMuJoCo,
}

impl<'a> HfieldView<'a> {
    /// Heightfield geom `hf`'s heightfield, read from MuJoCo's model.
    ///
    /// # Safety
    /// `hf` is a heightfield geom of `m`.
    pub(super) unsafe fn of_geom(m: &'a mjModel, hf: usize) -> Self {
        // SAFETY: arrays MuJoCo sizes by ngeom, nhfield and nhfielddata, at
        // the indices the model gives.
        unsafe {
            let h = *m.geom_dataid.add(hf) as usize;
            let (nrow, ncol) = (
                *m.hfield_nrow.add(h) as usize,
                *m.hfield_ncol.add(h) as usize,
            );
            HfieldView {
                nrow,
                ncol,
                size: std::array::from_fn(|k| *m.hfield_size.add(4 * h + k)),
                data: std::slice::from_raw_parts(
                    m.hfield_data.add(*m.hfield_adr.add(h) as usize),
                    nrow * ncol,
                ),
            }
        }
    }

    fn vertex(&self, r: usize, c: usize, dx: f64, dy: f64) -> V3 {
        [
            c as f64 * dx - self.size[0],
            r as f64 * dy - self.size[1],
            f64::from(self.data[r * self.ncol + c]) * self.size[2],
        ]
    }

    /// The two triangles of cell (r, c) (rows r..r+1, columns c..c+1),
    /// split as MuJoCo splits them, as grid vertex ids.
    fn cell_triangles(&self, r: usize, c: usize) -> [[(usize, usize); 3]; 2] {
        [
            [(r + 1, c), (r, c), (r + 1, c + 1)],
            [(r, c), (r + 1, c + 1), (r, c + 1)],
        ]
    }

    /// The surface's height at (x, y), inside the grid: the plane of the
    /// triangle holding the point.
    fn height_at(&self, x: f64, y: f64, dx: f64, dy: f64) -> Option<f64> {
        let u = (x + self.size[0]) / dx;
        let v = (y + self.size[1]) / dy;
        if !(u >= 0.0 && v >= 0.0 && u <= (self.ncol - 1) as f64 && v <= (self.nrow - 1) as f64) {
            return None;
        }
        let c = (u.floor() as usize).min(self.ncol - 2);
        let r = (v.floor() as usize).min(self.nrow - 2);
        let (u, v) = (u - c as f64, v - r as f64);
        let h = |rr: usize, cc: usize| f64::from(self.data[rr * self.ncol + cc]) * self.size[2];
        let (h00, h10, h01, h11) = (h(r, c), h(r + 1, c), h(r, c + 1), h(r + 1, c + 1));
        // (r, c) at (0, 0) and (r + 1, c + 1) at (1, 1) in (u, v): the
        // triangle with (r + 1, c) holds v >= u, the one with (r, c + 1) the rest.
        Some(if v >= u {
            h00 + u * (h11 - h10) + v * (h10 - h00)
        } else {
            h00 + u * (h01 - h00) + v * (h11 - h01)
        })
    }
}

/// The contacts of a sphere (centre `center` in the heightfield's frame,
/// radius `radius`) within `margin`, written into `out`; their number, or
/// why MuJoCo's collider should decide instead.
pub fn sphere_contacts(
    hf: &HfieldView<'_>,
    center: V3,
    radius: f64,
    margin: f64,
    out: &mut [LocalContact],
) -> Result<usize, Fallback> {
    if hf.nrow < 2 || hf.ncol < 2 {
        return Err(Fallback::UseMuJoCo);
    }
    let dx = 2.0 * hf.size[0] / (hf.ncol - 1) as f64;
    let dy = 2.0 * hf.size[1] / (hf.nrow - 1) as f64;
    let reach = radius + margin;
    // Cells the footprint touches. A triangle holding a candidate point
    // (within reach of the centre) touches the footprint too, so the
    // neighbours the local-minimum test needs are among them.
    // A footprint wholly off the grid touches nothing; one across its edge
    // may touch the heightfield's side walls, which only the prisms have.
    let cells =
        |center: f64, half: f64, step: f64, n: usize| -> Result<Option<(usize, usize)>, Fallback> {
            let lo = ((center - reach + half) / step).floor();
            let hi = ((center + reach + half) / step).floor();
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Fallback::UseMuJoCo);
            }
            if hi < 0.0 || lo > (n - 2) as f64 {
                return Ok(None);
            }
            if lo < 0.0 || hi > (n - 2) as f64 {
                return Err(Fallback::UseMuJoCo);
            }
            Ok(Some((lo as usize, hi as usize)))
        };
    let Some((c0, c1)) = cells(center[0], hf.size[0], dx, hf.ncol)? else {
        return Ok(0);
    };
    let Some((r0, r1)) = cells(center[1], hf.size[1], dy, hf.nrow)? else {
        return Ok(0);
    };
    // A centre under the surface (a valley's edge or a pit's vertex can hide
    // it from the faces' test below).
    match hf.height_at(center[0], center[1], dx, dy) {
        Some(h) if center[2] >= h => {}
        _ => return Err(Fallback::UseMuJoCo),
    }
    let count = (c1 - c0 + 1) * (r1 - r0 + 1) * 2;
    if count > MAX_TRIANGLES {
        return Err(Fallback::UseMuJoCo);
    }
    let mut near = [Near::default(); MAX_TRIANGLES];
    let mut n = 0;
    let mut below = false;
    for r in r0..=r1 {
        for c in c0..=c1 {
            for tri in hf.cell_triangles(r, c) {
                let t = tri.map(|(vr, vc)| hf.vertex(vr, vc, dx, dy));
                let (point, feature) = closest_on_triangle(center, &t);
                let d = sub(center, point);
                if feature.is_interior() {
                    // The face's upward normal: is the centre beneath it?
                    let up = cross(sub(t[1], t[0]), sub(t[2], t[0]));
                    let up = if up[2] < 0.0 {
                        [-up[0], -up[1], -up[2]]
                    } else {
                        up
                    };
                    below |= dot(d, up) < 0.0;
                }
                near[n] = Near {
                    corners: tri.map(|(vr, vc)| (vr * hf.ncol + vc) as u32),
                    point,
                    dist: dot(d, d).sqrt(),
                    feature: feature.0,
                };
                n += 1;
            }
        }
    }
    if below {
        return Err(Fallback::UseMuJoCo);
    }
    let near = &near[..n];
    // Surface points of the contacts made so far, to skip an edge or vertex
    // reached again from another triangle.
    let mut points = [[0.0; 3]; MAX_TRIANGLES];
    let mut made = 0;
    for (i, t) in near.iter().enumerate() {
        if t.dist >= reach {
            continue;
        }
        if t.feature != Feature::INTERIOR.0 {
            // The grid vertices of the edge or vertex the point lies on:
            // every triangle holding all of them must have it nearest too.
            let mut ids = [0u32; 2];
            let mut k_ids = 0;
            for k in 0..3 {
                if t.feature & (1 << k) != 0 {
                    ids[k_ids] = t.corners[k];
                    k_ids += 1;
                }
            }
            let ids = &ids[..k_ids];
            let beaten = near.iter().enumerate().any(|(j, o)| {
                j != i && ids.iter().all(|id| o.corners.contains(id)) && o.dist < t.dist - 1e-12
            });
            if beaten {
                continue;
            }
        }
        let seen = points[..made].iter().any(|&q| {
            let e = sub(q, t.point);
            dot(e, e) < 1e-18
        });
        if seen {
            continue;
        }
        if made == out.len() || t.dist <= 1e-12 {
            return Err(Fallback::UseMuJoCo);
        }
        let d = sub(center, t.point);
        let normal = [d[0] / t.dist, d[1] / t.dist, d[2] / t.dist];
        let dist = t.dist - radius;
        out[made] = LocalContact {
            dist,
            pos: axpy(t.point, 0.5 * dist, normal),
            normal,
        };
        points[made] = t.point;
        made += 1;
    }
    Ok(made)
}

/// The heightfield geom `hf`'s world position and rotation (row-major),
/// and geom `g`'s centre in the heightfield's frame.
///
/// # Safety
/// `hf` and `g` are geoms of the model `d` belongs to.
pub(super) unsafe fn in_hfield_frame(d: &mjData, hf: usize, g: usize) -> (&[f64], &[f64], V3) {
    // SAFETY: geom_xpos and geom_xmat hold 3 and 9 numbers per geom.
    unsafe {
        let p1 = std::slice::from_raw_parts(d.geom_xpos.add(3 * hf), 3);
        let r1 = std::slice::from_raw_parts(d.geom_xmat.add(9 * hf), 9);
        let p2 = std::slice::from_raw_parts(d.geom_xpos.add(3 * g), 3);
        let dp = [p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]];
        // R1^T dp.
        let local = std::array::from_fn(|j| r1[j] * dp[0] + r1[3 + j] * dp[1] + r1[6 + j] * dp[2]);
        (p1, r1, local)
    }
}

/// MuJoCo's collider signature for (heightfield `g1`, sphere `g2`).
///
/// # Safety
/// Called by MuJoCo with its own model and data, a heightfield and a
/// sphere geom of them, and room for `mjMAXCONPAIR` contacts at `con`.
pub unsafe extern "C" fn hfield_sphere(
    m: *const mjModel,
    d: *mut mjData,
    con: *mut mjPreContact,
    g1: c_int,
    g2: c_int,
    margin: mjtNum,
) -> c_int {
    // SAFETY: MuJoCo's arguments, read within the arrays it sizes.
    unsafe {
        let (mm, dd) = (&*m, &*d);
        let (hf, g) = (g1 as usize, g2 as usize);
        let view = HfieldView::of_geom(mm, hf);
        let (p1, r1, center) = in_hfield_frame(dd, hf, g);
        let radius = *mm.geom_size.add(3 * g);
        let mut local = [LocalContact {
            dist: 0.0,
            pos: [0.0; 3],
            normal: [0.0; 3],
        }; 16];
        match sphere_contacts(&view, center, radius, margin, &mut local) {
            Ok(n) => {
                let to_world = |v: V3| -> V3 {
                    std::array::from_fn(|j| {
                        r1[3 * j] * v[0] + r1[3 * j + 1] * v[1] + r1[3 * j + 2] * v[2]
                    })
                };
                for (k, lc) in local[..n].iter().enumerate() {
                    let c = &mut *con.add(k);
                    c.dist = lc.dist;
                    let pw = to_world(lc.pos);
                    c.pos = [pw[0] + p1[0], pw[1] + p1[1], pw[2] + p1[2]];
                    c.normal = to_world(lc.normal);
                    c.tangent = [0.0; 3];
                }
                n as c_int
            }
            Err(Fallback::UseMuJoCo) => match mujoco_hfield_sphere() {
                Some(original) => original(m, d, con, g1, g2, margin),
                None => 0,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9 x 9 grid over [-0.4, 0.4]^2 m (0.1 m cells), heights from `f`.
    fn grid(f: impl Fn(f64, f64) -> f64) -> (Vec<f32>, [f64; 4]) {
        let (n, half) = (9usize, 0.4);
        let step = 2.0 * half / (n - 1) as f64;
        let heights: Vec<f64> = (0..n * n)
            .map(|i| f((i % n) as f64 * step - half, (i / n) as f64 * step - half))
            .collect();
        let lo = heights.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = heights.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // MuJoCo's layout: samples in [0, 1] times the elevation size; the
        // geom's frame is shifted so that 0 maps to `lo` (here lo = 0).
        assert!(lo.abs() < 1e-12, "grids here start at height 0");
        let top = if hi > 0.0 { hi } else { 1.0 };
        let data = heights.iter().map(|&h| (h / top) as f32).collect();
        (data, [half, half, top, 0.1])
    }

    fn contacts(
        data: &[f32],
        size: [f64; 4],
        c: V3,
        r: f64,
    ) -> Result<Vec<LocalContact>, Fallback> {
        let hf = HfieldView {
            nrow: 9,
            ncol: 9,
            size,
            data,
        };
        let mut out = [LocalContact {
            dist: 0.0,
            pos: [0.0; 3],
            normal: [0.0; 3],
        }; 16];
        sphere_contacts(&hf, c, r, 0.0, &mut out).map(|n| out[..n].to_vec())
    }

    fn close(a: V3, b: V3, tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < tol)
    }

    #[test]
    fn nearest_points_of_a_triangle_by_hand() {
        let t = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let (q, f) = closest_on_triangle([0.25, 0.25, 1.0], &t);
        assert_eq!((q, f), ([0.25, 0.25, 0.0], Feature::INTERIOR));
        assert_eq!(
            closest_on_triangle([-1.0, -1.0, 0.5], &t),
            (t[0], Feature(0b001))
        );
        assert_eq!(
            closest_on_triangle([2.0, -0.5, 0.0], &t),
            (t[1], Feature(0b010))
        );
        assert_eq!(
            closest_on_triangle([-0.5, 2.0, 0.0], &t),
            (t[2], Feature(0b100))
        );
        assert_eq!(
            closest_on_triangle([0.5, -1.0, 0.0], &t),
            ([0.5, 0.0, 0.0], Feature(0b011))
        );
        assert_eq!(
            closest_on_triangle([-1.0, 0.25, 3.0], &t),
            ([0.0, 0.25, 0.0], Feature(0b101))
        );
        // Beyond the hypotenuse: its midpoint.
        let (q, f) = closest_on_triangle([1.0, 1.0, 0.0], &t);
        assert!(close(q, [0.5, 0.5, 0.0], 1e-15));
        assert_eq!(f, Feature(0b110));
    }

    #[test]
    fn on_flat_ground_a_sphere_has_one_contact_like_on_a_plane() {
        let (data, size) = grid(|_, _| 0.0);
        let r = 0.022;
        // Inside a cell, on its diagonal, on a grid line, on a grid vertex.
        for (x, y) in [
            (0.013, 0.037),
            (0.05, 0.05),
            (0.1, 0.031),
            (0.1, 0.2),
            (0.0, 0.0),
        ] {
            let c = contacts(&data, size, [x, y, r - 0.001], r).unwrap();
            assert_eq!(c.len(), 1, "at ({x}, {y}): {c:?}");
            assert!((c[0].dist + 0.001).abs() < 1e-12);
            assert!(close(c[0].normal, [0.0, 0.0, 1.0], 1e-12));
            assert!(close(c[0].pos, [x, y, -0.0005], 1e-12));
        }
        // Out of reach: none.
        assert!(
            contacts(&data, size, [0.013, 0.037, r + 1e-4], r)
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn on_a_slope_the_contact_has_the_slopes_normal() {
        // z = 0.3 (x + 0.4): rise 0.3 over run 1.
        let (data, size) = grid(|x, _| 0.3 * (x + 0.4));
        let n = {
            let l = (0.09f64 + 1.0).sqrt();
            [-0.3 / l, 0.0, 1.0 / l]
        };
        let (r, depth) = (0.022, 0.002);
        let q = [0.03, 0.07, 0.3 * (0.03 + 0.4)];
        let c0 = axpy(q, r - depth, n);
        let c = contacts(&data, size, c0, r).unwrap();
        assert_eq!(c.len(), 1, "{c:?}");
        assert!(close(c[0].normal, n, 1e-6), "{:?}", c[0].normal);
        assert!((c[0].dist + depth).abs() < 1e-6);
    }

    #[test]
    fn in_a_valley_two_faces_on_a_ridge_one_edge() {
        // A V along x = 0 (a grid line): z = 0.2 |x|.
        let (data, size) = grid(|x, _| 0.2 * x.abs());
        let r = 0.022;
        let l = (1.0f64 + 0.04).sqrt();
        // Centre above the valley line, low enough to reach both faces.
        let h = r * l / 1.0 - 0.001;
        let c = contacts(&data, size, [0.0, 0.03, h], r).unwrap();
        assert_eq!(c.len(), 2, "{c:?}");
        let mut nx: Vec<f64> = c.iter().map(|k| k.normal[0]).collect();
        nx.sort_by(f64::total_cmp);
        assert!((nx[0] + 0.2 / l).abs() < 1e-9 && (nx[1] - 0.2 / l).abs() < 1e-9);
        assert!((c[0].dist - c[1].dist).abs() < 1e-12);

        // A ridge: z = 0.08 - 0.2 |x|; above its crest, one contact on the
        // edge, pointing straight up.
        let (data, size) = grid(|x, _| 0.08 - 0.2 * x.abs());
        let c = contacts(&data, size, [0.0, 0.03, 0.08 + r - 0.001], r).unwrap();
        assert_eq!(c.len(), 1, "{c:?}");
        assert!(close(c[0].normal, [0.0, 0.0, 1.0], 1e-12));
        assert!((c[0].dist + 0.001).abs() < 1e-12);
    }

    #[test]
    fn a_cell_is_split_along_the_diagonal_mujoco_uses() {
        // One raised sample at (x, y) = (0, 0), grid (row 4, col 4). Its cell
        // towards +x, +y is split from (4, 4) to (5, 5); the triangle with
        // (5, 4) holds (0.025, 0.075), where the surface is 0.05 - 0.5 y.
        let (data, size) = grid(|x, y| {
            if x.abs() < 1e-9 && y.abs() < 1e-9 {
                0.05
            } else {
                0.0
            }
        });
        let l = 1.25f64.sqrt();
        let n = [0.0, 0.5 / l, 1.0 / l];
        let (r, depth) = (0.022, 0.001);
        let q = [0.025, 0.075, 0.05 - 0.5 * 0.075];
        let c = contacts(&data, size, axpy(q, r - depth, n), r).unwrap();
        assert_eq!(c.len(), 1, "{c:?}");
        assert!(close(c[0].normal, n, 1e-9), "{:?}", c[0].normal);
        assert!((c[0].dist + depth).abs() < 1e-9);
    }

    #[test]
    fn a_centre_below_the_surface_goes_back_to_mujoco() {
        let (data, size) = grid(|_, _| 0.0);
        assert_eq!(
            contacts(&data, size, [0.013, 0.037, -0.001], 0.022),
            Err(Fallback::UseMuJoCo)
        );
        // Under a valley's edge, where both faces' nearest points are the edge.
        let (data, size) = grid(|x, _| 0.2 * x.abs());
        assert_eq!(
            contacts(&data, size, [0.0, 0.03, -0.002], 0.022),
            Err(Fallback::UseMuJoCo)
        );
        // Across the grid's edge: the heightfield's side wall is MuJoCo's.
        let (data, size) = grid(|_, _| 0.0);
        assert_eq!(
            contacts(&data, size, [0.41, 0.0, 0.02], 0.022),
            Err(Fallback::UseMuJoCo)
        );
        assert_eq!(contacts(&data, size, [0.5, 0.0, 0.02], 0.022), Ok(vec![]));
    }
}
