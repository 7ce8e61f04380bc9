//! `navsim`: the world the policies navigate, free of learning code so that the SIL harness
//! and the firmware tools reuse it without the learning stack. Its layers, each using only
//! the ones above it:
//!
//! - [`rng`]: the normal sampler and the seed mixer every random stream uses;
//! - [`sim`]: grids, the laser, the Kobuki's differential drive, episodes, rewards and domain
//!   randomisation;
//! - [`maps`]: map_server files, the built-in rooms, procedural families, rendering;
//! - [`pairs`]: the fixed start/target pairs every model is evaluated on;
//! - [`files`]: the atomic file writer every tool's output goes through;
//! - [`record`]: MCAP recordings of closed-loop runs, for Foxglove;
//! - [`expert`]: the move_base-style planner whose demonstrations the policies learn from and
//!   whose path and time on each pair the evaluation compares with;
//! - [`evaluation`]: one result type for every closed-loop evaluator (the simulator's, the
//!   SIL's, the HIL's, a drive's): outcomes, path and time against the expert, layer actions;
//! - [`rollout`]: a policy driven through an episode on a pair, as the evaluation scores it;
//! - [`stats`]: the percentiles the tools report.

pub mod evaluation;
pub mod expert;
pub mod files;
pub mod maps;
pub mod numbers;
pub mod pairs;
pub mod record;
pub mod rng;
pub mod rollout;
pub mod sim;
pub mod stats;
