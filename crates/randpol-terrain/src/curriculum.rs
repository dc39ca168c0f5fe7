//! Per-env terrain level (row) and column, and the promotion rule of
//! docs/task.md (Terrain).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::map::TerrainMap;

/// Fraction of |command| x episode length below which an env is demoted.
pub const DEMOTE_FRACTION: f64 = 0.5;

/// What one [`TerrainCurriculum::update`] did, for logging.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CurriculumUpdate {
    pub promoted: usize,
    pub demoted: usize,
    /// Promoted past the top row and re-drawn uniformly over all rows.
    pub respread: usize,
}

/// Terrain levels of all envs. Serialize it with the checkpoint: the levels,
/// the columns and the RNG position are all that a resumed run needs, and the
/// origins travel along so a resumed env cannot silently point at a
/// differently laid out map (see [`Self::matches`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TerrainCurriculum {
    num_rows: usize,
    num_cols: usize,
    /// Promote past this distance from the origin: half a tile, 4 m.
    promote_distance: f64,
    /// `[row * num_cols + col]`.
    origins: Vec<[f64; 3]>,
    levels: Vec<usize>,
    cols: Vec<usize>,
    rng: ChaCha8Rng,
}

impl TerrainCurriculum {
    /// Levels uniform in [0, max_init_level] (the map's config); columns in
    /// contiguous equal blocks, env i -> floor(i num_cols / num_envs) as Isaac
    /// Lab, which spreads even fewer envs than columns over every tile type
    /// (i % num_cols would leave the last types empty). Columns never change.
    pub fn new(map: &TerrainMap, num_envs: usize, seed: u64) -> Self {
        let cfg = map.config();
        let max_init = cfg.max_init_level.min(cfg.num_rows - 1);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let levels = (0..num_envs)
            .map(|_| rng.random_range(0..=max_init))
            .collect();
        let cols = (0..num_envs)
            .map(|i| i * cfg.num_cols / num_envs.max(1))
            .collect();
        Self {
            num_rows: cfg.num_rows,
            num_cols: cfg.num_cols,
            promote_distance: cfg.tile_size / 2.0,
            origins: map.tiles().iter().map(|t| t.origin).collect(),
            levels,
            cols,
            rng,
        }
    }

    /// Whether this state was built for `map`'s layout (checked on resume).
    pub fn matches(&self, map: &TerrainMap) -> bool {
        self.num_rows == map.num_rows()
            && self.num_cols == map.num_cols()
            && self
                .origins
                .iter()
                .zip(map.tiles())
                .all(|(o, t)| *o == t.origin)
    }

    /// The rule of docs/task.md (Terrain) at reset, for the envs in `env_ids`:
    /// promote when `distance_walked[k]` (|root_xy - origin_xy| at the end of
    /// the episode) exceeds half a tile; otherwise demote when it is below
    /// half of `commanded_distance[k]` (|command_xy| x the episode length,
    /// 20 s, as Isaac Lab uses the nominal length, not the elapsed one).
    /// Levels stop at 0; promotion past the top row re-draws a level uniformly
    /// in [0, num_rows) so solved envs keep visiting every difficulty.
    pub fn update(
        &mut self,
        env_ids: &[usize],
        distance_walked: &[f64],
        commanded_distance: &[f64],
    ) -> CurriculumUpdate {
        assert_eq!(
            env_ids.len(),
            distance_walked.len(),
            "one distance per env id"
        );
        assert_eq!(
            env_ids.len(),
            commanded_distance.len(),
            "one commanded distance per env id"
        );
        let mut out = CurriculumUpdate::default();
        for ((&env, &walked), &commanded) in
            env_ids.iter().zip(distance_walked).zip(commanded_distance)
        {
            let level = &mut self.levels[env];
            if walked > self.promote_distance {
                out.promoted += 1;
                if *level + 1 >= self.num_rows {
                    out.respread += 1;
                    *level = self.rng.random_range(0..self.num_rows);
                } else {
                    *level += 1;
                }
            } else if walked < commanded.abs() * DEMOTE_FRACTION {
                out.demoted += 1;
                *level = level.saturating_sub(1);
            }
        }
        out
    }

    /// Spawn point of `env`: its tile's origin, z at the terrain height (the
    /// env adds the base height and its U(-0.5, 0.5) m xy offset, which stays
    /// on the 2 m platform of the pyramid tiles).
    pub fn env_origin(&self, env: usize) -> [f64; 3] {
        self.origins[self.levels[env] * self.num_cols + self.cols[env]]
    }

    pub fn level(&self, env: usize) -> usize {
        self.levels[env]
    }

    pub fn column(&self, env: usize) -> usize {
        self.cols[env]
    }

    pub fn levels(&self) -> &[usize] {
        &self.levels
    }

    pub fn columns(&self) -> &[usize] {
        &self.cols
    }

    pub fn num_envs(&self) -> usize {
        self.levels.len()
    }

    pub fn num_rows(&self) -> usize {
        self.num_rows
    }

    pub fn promote_distance(&self) -> f64 {
        self.promote_distance
    }

    /// `Curriculum/terrain_levels`: the mean level over all envs.
    pub fn mean_level(&self) -> f64 {
        if self.levels.is_empty() {
            return 0.0;
        }
        self.levels.iter().sum::<usize>() as f64 / self.levels.len() as f64
    }
}
