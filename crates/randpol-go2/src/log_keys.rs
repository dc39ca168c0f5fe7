//! The Go2 task's log keys beyond the per-term `Episode_Reward/<term>` and
//! per-cause `Episode_Termination/<cause>` (prefixes in
//! `randpol_core::log_keys`). The env writes them and `randpol report`
//! reads them, both through these constants.

/// The command curriculum's upper vx and wz limits (m/s, rad/s).
pub const LIN_VEL_X_MAX: &str = "Curriculum/lin_vel_x_max";
pub const ANG_VEL_Z_MAX: &str = "Curriculum/ang_vel_z_max";
/// Mean terrain level over the envs (rough variant).
pub const TERRAIN_LEVELS: &str = "Curriculum/terrain_levels";
/// Prefixes of the rough variant's per-tile-kind logs (`<prefix><kind>`):
/// the fraction of the ended episodes that fell, and their mean level.
pub const TERRAIN_FALLS: &str = "Terrain/falls_";
pub const TERRAIN_LEVEL: &str = "Terrain/level_";

/// `Terrain/falls_<kind>`.
pub fn terrain_falls(kind: randpol_terrain::TileKind) -> String {
    format!("{TERRAIN_FALLS}{}", kind.name())
}

/// `Terrain/level_<kind>`.
pub fn terrain_level(kind: randpol_terrain::TileKind) -> String {
    format!("{TERRAIN_LEVEL}{}", kind.name())
}
/// Mean absolute tracking errors over the command periods that ended.
pub const ERROR_VEL_XY: &str = "Metrics/error_vel_xy";
pub const ERROR_VEL_YAW: &str = "Metrics/error_vel_yaw";
/// The two tracking terms' episode sums, which Table I reports.
pub const TRACK_LIN_VEL_XY: &str = "Episode_Reward/track_lin_vel_xy";
pub const TRACK_ANG_VEL_Z: &str = "Episode_Reward/track_ang_vel_z";
/// Fraction of episodes that ended by running out of time (not falling).
pub const TIME_OUT: &str = "Episode_Termination/time_out";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Termination;
    use crate::rewards::{REWARD_TERMS, TRACK_ANG, TRACK_LIN};
    use randpol_core::log_keys::{EPISODE_REWARD, EPISODE_TERMINATION};

    /// The spelled-out keys are the ones the env composes from its names.
    #[test]
    fn spelled_out_keys_match_the_composed_ones() {
        assert_eq!(
            TRACK_LIN_VEL_XY,
            format!("{EPISODE_REWARD}{}", REWARD_TERMS[TRACK_LIN])
        );
        assert_eq!(
            TRACK_ANG_VEL_Z,
            format!("{EPISODE_REWARD}{}", REWARD_TERMS[TRACK_ANG])
        );
        assert_eq!(
            TIME_OUT,
            format!("{EPISODE_TERMINATION}{}", Termination::TimeOut.name())
        );
    }
}
