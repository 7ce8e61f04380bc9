//! The robot a policy drives: the Kobuki (TurtleBot2) base as the paper's Stage world models it.
//! These are the one source of the limits the simulator, the expert, the controller and the
//! SIL harness share; each user converts to its own float width.

/// Footprint radius, metres: Stage scales the seed's 16-gon to `size [0.356 0.356]`
/// (seed `maps/stage/turtlebot.inc`; docs/seed-code-facts.md, "Robot"), a circle of 0.356 m
/// diameter, the robot every simulated episode and the safety field are built on.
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

/// The laser the policy reads: a Hokuyo UTM-30LX mounted on the base's axis, facing forward.
/// Its beams are the SCIP 2.0 steps 0..=1079 (docs/scip2.md §4): step s looks
/// at (s - 540) x 0.25 deg, step 0 to the right.
pub mod laser {
    /// Beams in a scan: steps 0..=1079 of the UTM-30LX's 0..=1080 (docs/scip2.md §4; the
    /// seed's `samples 1080`, docs/seed-code-facts.md §10.8).
    pub const BEAMS: usize = 1080;
    /// Angle of beam 0 from the robot's heading, degrees, counter-clockwise: -135 (step 0,
    /// docs/scip2.md §4: (0 - 540) x 0.25 deg).
    pub const ANGLE_MIN_DEG: f64 = -135.0;
    /// Angle between beams, degrees: 0.25 (1440 steps per revolution, docs/scip2.md §4).
    pub const ANGLE_INCREMENT_DEG: f64 = 0.25;
    /// Angle of beam 0, radians.
    pub const ANGLE_MIN: f64 = ANGLE_MIN_DEG * core::f64::consts::PI / 180.0;
    /// Angle between beams, radians.
    pub const ANGLE_INCREMENT: f64 = ANGLE_INCREMENT_DEG * core::f64::consts::PI / 180.0;
    /// The laser's position ahead of the robot centre, metres: the seed's TurtleBot mounts it
    /// at `pose [0.13 0 0 0]` (docs/seed-code-facts.md §10.8).
    pub const OFFSET: f64 = 0.13;
    /// Range of a beam that hits nothing, metres: the UTM-30LX's guaranteed 30 m (docs/scip2.md
    /// §5).
    pub const MAX_RANGE: f64 = 30.0;
}
