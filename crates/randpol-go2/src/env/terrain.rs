//! The rough variant (docs/task.md, Terrain): the Go2 model on the
//! terrain's heightfield, and the terrain curriculum's levels and the spawn
//! origins they give.

use randpol_terrain::{TerrainCurriculum, TerrainMap};

use super::{EnvSlot, Go2VecEnv};
use crate::{GO2_XML, Go2Model, names};

/// The Go2 MJCF with its plane swapped for `map`'s heightfield, under the
/// same geom name, so every contact rule keyed on the floor applies as is.
/// The heights are copied into `hfield_data` after compiling: as XML text
/// they would be ~20 MB to parse.
pub fn terrain_model(map: &TerrainMap) -> Result<Go2Model, String> {
    hfield_model(&map.mujoco_hfield())
}

/// The Go2 MJCF on the heightfield `hf` (a whole map, or a crop of one for
/// pictures: [`MujocoHfield::crop`](randpol_terrain::MujocoHfield::crop)).
pub fn hfield_model(hf: &randpol_terrain::MujocoHfield) -> Result<Go2Model, String> {
    const PLANE: &str = r#"<geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="0" material="ground"/>"#;
    if !GO2_XML.contains(PLANE) {
        return Err("go2: the MJCF's floor geom changed; update terrain_model".into());
    }
    let geom = hf.mjcf_geom(
        names::FLOOR_GEOM,
        "terrain",
        r#"contype="1" conaffinity="0" material="ground""#,
    );
    let xml = GO2_XML.replacen(PLANE, &geom, 1).replacen(
        "<worldbody>",
        &format!("<asset>{}</asset>\n  <worldbody>", hf.mjcf_asset("terrain")),
        1,
    );
    let mut go2 = Go2Model::from_xml_str(&xml)?;
    let adr = usize::try_from(go2.model.hfield_adr()[0]).map_err(|e| e.to_string())?;
    let dst = &mut go2.model.hfield_data_mut()[adr..adr + hf.data.len()];
    dst.copy_from_slice(&hf.data);
    // The same contacts, without the narrow phase of geoms in the air; and
    // the feet's contacts with the surface itself, not its prisms.
    super::set_hfield_culling(true);
    super::set_hfield_sphere_contacts(true);
    Ok(go2)
}

/// The terrain curriculum's inputs of one step's ended episodes, kept
/// between steps so a step allocates nothing.
#[derive(Default)]
pub(super) struct CurriculumScratch {
    env_ids: Vec<usize>,
    walked: Vec<f64>,
    commanded: Vec<f64>,
}

impl CurriculumScratch {
    pub(super) fn with_capacity(n: usize) -> Self {
        Self {
            env_ids: Vec::with_capacity(n),
            walked: Vec::with_capacity(n),
            commanded: Vec::with_capacity(n),
        }
    }

    pub(super) fn clear(&mut self) {
        self.env_ids.clear();
        self.walked.clear();
        self.commanded.clear();
    }

    /// Env `i`'s ended episode, for Isaac Lab's `terrain_levels_vel`:
    /// distance from the tile origin (root qpos at `root`), and |command| x
    /// the nominal episode length `len_s`. A diverged env (numerical reset)
    /// has no meaningful position: NaN compares false, so its level stays.
    pub(super) fn record(&mut self, i: usize, slot: &EnvSlot, root: usize, len_s: f64) {
        let qp = slot.data.qpos();
        let (dx, dy) = (qp[root] - slot.origin[0], qp[root + 1] - slot.origin[1]);
        let cmd = slot.scalars.command;
        self.env_ids.push(i);
        self.walked.push((dx * dx + dy * dy).sqrt());
        self.commanded
            .push((cmd[0] * cmd[0] + cmd[1] * cmd[1]).sqrt() * len_s);
    }
}

/// The tile env `i` plays on: its level's row of its column (`None` off
/// the terrain). A free function so the serial pass can call it while it
/// holds the envs mutably.
pub(super) fn env_tile<'a>(
    tc: Option<&TerrainCurriculum>,
    map: Option<&'a TerrainMap>,
    i: usize,
) -> Option<&'a randpol_terrain::Tile> {
    let (tc, map) = (tc?, map?);
    Some(map.tile(tc.level(i), tc.column(i)))
}

impl Go2VecEnv {
    /// Starts the terrain levels of run `seed` (rough variant) and puts
    /// every env's origin on its tile (the world origin on the flat one).
    pub(super) fn reset_terrain_levels(&mut self, seed: u64) {
        let n = self.consts.cfg.num_envs;
        // Its own stream of the run seed: levels and columns must not shift
        // when the per-env streams change.
        self.terrain_curriculum = self
            .consts
            .terrain
            .as_ref()
            .map(|map| TerrainCurriculum::new(map, n, seed ^ 0x7465_7272_6169_6e00));
        for (i, slot) in self.envs.iter_mut().enumerate() {
            slot.origin = match &self.terrain_curriculum {
                Some(tc) => tc.env_origin(i),
                None => [0.0; 3],
            };
        }
    }

    /// Applies the terrain curriculum to the episodes the serial pass
    /// collected (promote past half a tile, demote below half the commanded
    /// distance), then sets their new origins for the resets that follow.
    pub(super) fn update_terrain_levels(&mut self) {
        let Some(tc) = self.terrain_curriculum.as_mut() else {
            return;
        };
        let sc = &self.curriculum_scratch;
        tc.update(&sc.env_ids, &sc.walked, &sc.commanded);
        for &i in &sc.env_ids {
            self.envs[i].origin = tc.env_origin(i);
        }
    }

    /// Terrain level of every env (rough variant), for tests and logs.
    pub fn terrain_levels(&self) -> Option<&[usize]> {
        self.terrain_curriculum.as_ref().map(|t| t.levels())
    }

    /// The tile env `i`'s episode plays on (rough variant): its level's
    /// row of its column.
    pub fn terrain_tile(&self, i: usize) -> Option<randpol_terrain::Tile> {
        env_tile(
            self.terrain_curriculum.as_ref(),
            self.consts.terrain.as_deref(),
            i,
        )
        .copied()
    }

    /// The terrain map (rough variant).
    pub fn terrain(&self) -> Option<&TerrainMap> {
        self.consts.terrain.as_deref()
    }

    /// Env `i`'s spawn origin (world xyz).
    pub fn origin(&self, i: usize) -> [f64; 3] {
        self.envs[i].origin
    }
}
