//! The 2D world simulator: occupancy grids, the Hokuyo ray-cast laser, Kobuki differential
//! drive with Stage's stall rule, episodes, rewards and a parallel batch API.
//!
//! Free of learning code: the SIL harness in `firmware-sim` reuses it as the robot's world.

pub mod distance;
pub mod domain;
pub mod env;
pub mod grid;
pub mod navigation;
pub mod raycast;
pub mod robot;
pub mod world;

pub use grid::{Cell, Grid};
pub use raycast::{LaserSpec, RayCaster};
