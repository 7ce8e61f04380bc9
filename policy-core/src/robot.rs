//! The robot a policy drives: the Kobuki (TurtleBot2) base as the paper's Stage world models it.
//! These are the one source of the limits the simulator, the expert, the controller and the
//! SIL harness share; each user converts to its own float width.

/// Footprint radius, metres: Stage scales the seed's 16-gon to `size [0.356 0.356]`
/// (seed `maps/stage/turtlebot.inc`), the Kobuki's 0.356 m diameter
/// (docs/seed-code-facts.md, docs/kobuki-protocol.md §4.1).
pub const RADIUS: f64 = 0.178;
/// Largest |v|, m/s: the seed's Stage `velocity_bounds [-0.7 0.7 ...]`, the Kobuki's rated
/// translational speed (docs/kobuki-protocol.md §4.1).
pub const MAX_LINEAR: f64 = 0.7;
/// Largest |omega|, rad/s: Stage `velocity_bounds [... -180 180]` deg/s, the Kobuki's rated
/// rotational speed of 180 deg/s (docs/kobuki-protocol.md §4.1).
pub const MAX_ANGULAR: f64 = core::f64::consts::PI;
/// Control period, milliseconds: 5 Hz (seed `--action_duration 0.2`).
pub const PERIOD_MS: u64 = 200;
/// Control period, seconds.
pub const PERIOD: f64 = PERIOD_MS as f64 / 1000.0;
/// Success radius around the target on the robot centre, metres (seed
/// `--goal_distance_tolerance 0.1`): training ends an episode there and the controller stops.
pub const GOAL_TOLERANCE: f64 = 0.1;
