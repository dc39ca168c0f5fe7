//! Skips the heightfield narrow phase for geoms that are clear of it.
//!
//! MuJoCo's broad phase compares a geom's box with the heightfield's, and
//! the heightfield's box spans the whole terrain and its highest point, so
//! every robot geom (trunk, head, hips, thighs, calves, feet: 23) goes on
//! to the heightfield's narrow phase every `mj_step`. For a geom in the air
//! that narrow phase still sets up two convex objects, takes six support
//! points and walks the prisms under it before it finds nothing: about
//! 5-6 of the 18-19 us of the trotting Go2's narrow phase on the terrain
//! (`cargo run --release -p randpol-go2 --example step_profile --
//! terrain-uncull terrain`).
//!
//! [`cull_hfield_pairs`] is installed as MuJoCo's contact filter
//! (`mjcb_contactfilter`), which MuJoCo calls for each candidate pair in
//! place of its own contype/conaffinity test. It applies that same test
//! first, and then, for a geom against a heightfield, drops the pair when
//! the geom's bounding sphere lies above every heightfield sample under the
//! sphere's square footprint: no prism there reaches the sphere, so the
//! narrow phase could not have made a contact. The contacts, and with them
//! the whole simulation, are bit for bit those without it (checked by
//! `the_hfield_filter_changes_no_state` in `tests/hfield_collision.rs`);
//! only the time changes. MuJoCo has no per-model hook for this, so the
//! filter is global to the process; for any pair without a heightfield it
//! returns what MuJoCo's own test returns.

use std::os::raw::c_int;
use std::sync::atomic::{AtomicBool, Ordering};

use super::hfield_sphere::{HfieldView, in_hfield_frame};
use crate::mujoco_rs::mujoco_c::{self, mjData, mjModel, mjtGeom};

static INSTALLED: AtomicBool = AtomicBool::new(false);

/// Installs (or with `false`, removes) [`cull_hfield_pairs`] as MuJoCo's
/// contact filter for every model in the process. Called when a terrain
/// model is built; removing it only serves comparisons.
pub fn set_hfield_culling(on: bool) {
    // SAFETY: MuJoCo reads the callback pointer at each collision pass;
    // a pointer-sized store is all that changes, and both values are valid.
    unsafe {
        mujoco_c::mjcb_contactfilter = if on { Some(cull_hfield_pairs) } else { None };
    }
    INSTALLED.store(on, Ordering::Relaxed);
}

/// Whether the filter is installed.
pub fn hfield_culling() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

/// MuJoCo's contact filter: nonzero discards the pair `g1`, `g2`.
///
/// # Safety
/// Called by MuJoCo with a valid model and data and two geom ids of it.
pub unsafe extern "C" fn cull_hfield_pairs(
    m: *const mjModel,
    d: *mut mjData,
    g1: c_int,
    g2: c_int,
) -> c_int {
    // SAFETY: MuJoCo passes its own model and data and ids in range.
    let (m, d) = unsafe { (&*m, &*d) };
    let (g1, g2) = (g1 as usize, g2 as usize);
    let at = |p: *mut c_int, g: usize| unsafe { *p.add(g) };
    // MuJoCo's own rule (filterBitmask): a pair collides when either
    // geom's contype shares a bit with the other's conaffinity.
    if at(m.geom_contype, g1) & at(m.geom_conaffinity, g2) == 0
        && at(m.geom_contype, g2) & at(m.geom_conaffinity, g1) == 0
    {
        return 1;
    }
    let hfield = mjtGeom::mjGEOM_HFIELD as c_int;
    let (hf, other) = match (at(m.geom_type, g1), at(m.geom_type, g2)) {
        (a, b) if a == hfield && b != hfield => (g1, g2),
        (a, b) if b == hfield && a != hfield => (g2, g1),
        _ => return 0,
    };
    // SAFETY: as above; `hf` is a heightfield geom of `m`.
    c_int::from(unsafe { clear_of_hfield(m, d, hf, other) })
}

/// Whether geom `g`'s bounding sphere (grown by both margins) lies above
/// every sample of heightfield geom `hf` under its footprint.
///
/// # Safety
/// `m` and `d` belong together and `hf` is a heightfield geom of `m`.
unsafe fn clear_of_hfield(m: &mjModel, d: &mjData, hf: usize, g: usize) -> bool {
    // SAFETY: every read is of an array MuJoCo sizes by ngeom or nhfield /
    // nhfielddata, at an index the model defines.
    unsafe {
        let rbound = *m.geom_rbound.add(g);
        if rbound <= 0.0 {
            // A plane's rbound is 0: leave such pairs to MuJoCo.
            return false;
        }
        // MuJoCo adds both geoms' margins and gaps to a pair's reach (the
        // override margin when enabled); all of them, and the override's
        // value unconditionally, only widen the test.
        let margin = *m.geom_margin.add(g)
            + *m.geom_margin.add(hf)
            + *m.geom_gap.add(g)
            + *m.geom_gap.add(hf)
            + m.opt.o_margin.max(0.0);
        let radius = rbound + margin;
        let (_, _, local) = in_hfield_frame(d, hf, g);
        let view = HfieldView::of_geom(m, hf);
        let (nrow, ncol, size) = (view.nrow, view.ncol, view.size);
        if nrow < 2 || ncol < 2 {
            return false;
        }
        let dx = 2.0 * size[0] / (ncol - 1) as f64;
        let dy = 2.0 * size[1] / (nrow - 1) as f64;
        // Sample columns and rows whose cells the footprint touches; a
        // footprint off the grid is left to MuJoCo.
        let span = |c: f64, half: f64, step: f64, n: usize| -> Option<(usize, usize)> {
            let lo = ((c - radius + half) / step).floor();
            let hi = ((c + radius + half) / step).ceil();
            if hi < 0.0 || lo > (n - 1) as f64 || !lo.is_finite() || !hi.is_finite() {
                return None;
            }
            Some((lo.max(0.0) as usize, (hi as usize).min(n - 1)))
        };
        let Some((c0, c1)) = span(local[0], size[0], dx, ncol) else {
            return false;
        };
        let Some((r0, r1)) = span(local[1], size[1], dy, nrow) else {
            return false;
        };
        let mut top = f32::NEG_INFINITY;
        for r in r0..=r1 {
            for &z in &view.data[r * ncol + c0..=r * ncol + c1] {
                top = top.max(z);
            }
        }
        // MuJoCo scales the stored [0, 1] samples by the elevation size.
        local[2] - radius > f64::from(top) * size[2]
    }
}
