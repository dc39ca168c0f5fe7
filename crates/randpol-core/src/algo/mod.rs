//! The on-policy algorithm seam, PPO behind it, the PPO loss, the two
//! actor-critic models that train through it, and the update.

pub mod loss;
pub mod mlp_model;
pub mod model;
pub mod natural;
pub mod on_policy;
pub mod ppo;
pub mod randpol_model;
pub mod ridge;
pub mod update;
pub mod volume;

pub use model::{ActorCritic, build_model};
pub use on_policy::OnPolicyAlgorithm;
pub use ppo::Ppo;
pub use update::{PpoUpdate, UpdateStats};
