//! The baseline's parameters, named as move_base, costmap_2d, dwa_local_planner and
//! rotate_recovery name them, with the TurtleBot's values as defaults. The sources, all in
//! the public `turtlebot/turtlebot_apps` and `ros-planning/navigation` repositories, are
//! restated with every value in `docs/baseline.md`:
//! - [move_base] `turtlebot_navigation/param/move_base_params.yaml`;
//! - [kobuki costmap] `turtlebot_navigation/param/kobuki/costmap_common_params.yaml`;
//! - [costmap] `turtlebot_navigation/param/costmap_common_params.yaml` (inflation layer);
//! - [local costmap] `turtlebot_navigation/param/local_costmap_params.yaml`;
//! - [dwa] `turtlebot_navigation/param/dwa_local_planner_params.yaml`, the Kobuki section;
//! - [move_base defaults] the move_base node's own defaults, where the TurtleBot sets none;
//! - [rotate_recovery] the rotate_recovery plugin's defaults.

use navsim::expert::local::DwaConfig;
use navsim::sim::robot::{MAX_ANGULAR, PERIOD};
use std::fmt;

/// Every parameter of the classical map-less stack.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveBaseParams {
    /// How often the global plan is recomputed, Hz ([move_base] 1.0).
    pub planner_frequency: f64,
    /// How long the planner may fail before the recoveries start, s ([move_base] 5.0).
    pub planner_patience: f64,
    /// How long the local planner may find no admissible command before the recoveries
    /// start, s ([move_base] 3.0).
    pub controller_patience: f64,
    /// How long the robot may stay within `oscillation_distance` before the recoveries start,
    /// s ([move_base] 10.0).
    pub oscillation_timeout: f64,
    /// Distance that counts as progress for the oscillation timeout, m ([move_base] 0.2).
    pub oscillation_distance: f64,
    /// Whether the recoveries run at all ([move_base defaults] true).
    pub recovery_behavior_enabled: bool,
    /// Whether the recoveries include rotating in place ([move_base defaults] true).
    pub clearing_rotation_allowed: bool,
    /// The conservative reset keeps the obstacles within a square of this side around the
    /// robot, m ([move_base defaults] 3.0).
    pub conservative_reset_dist: f64,

    /// Side of the rolling costmap along x, m (the 8 m; [local costmap] 4.0 for the
    /// local one alone).
    pub width: f64,
    /// Side of the rolling costmap along y, m.
    pub height: f64,
    /// Cell side of the costmap, m ([local costmap] 0.05).
    pub resolution: f64,
    /// The footprint, a circle, m ([kobuki costmap] 0.18).
    pub robot_radius: f64,
    /// Added to the footprint, m ([kobuki costmap] 0.01).
    pub footprint_padding: f64,
    /// Distance from an obstacle over which costs decay, m ([kobuki costmap] 0.50).
    pub inflation_radius: f64,
    /// Exponential rate of that decay, 1/m ([costmap] 5.0).
    pub cost_scaling_factor: f64,
    /// Returns nearer than this are marked as obstacles, m ([kobuki costmap] 2.5).
    pub obstacle_range: f64,
    /// Rays clear the cells they cross up to this distance, m ([kobuki costmap] 3.0).
    pub raytrace_range: f64,

    /// Largest forward speed, m/s ([dwa] 0.5; `min_vel_x` is 0: it never reverses).
    pub max_vel_x: f64,
    /// Largest |omega|, rad/s ([dwa] 5.0, above the Kobuki's pi, to which it is clamped).
    pub max_rot_vel: f64,
    /// Linear acceleration limit, m/s^2 ([dwa] 2.0).
    pub acc_lim_x: f64,
    /// Angular acceleration limit, rad/s^2 ([dwa] 2.0).
    pub acc_lim_theta: f64,
    /// Roll-out horizon, s ([dwa] 3.0).
    pub sim_time: f64,
    /// Distance between the points of a roll-out at full speed, m (dwa_local_planner's own
    /// default 0.025).
    pub sim_granularity: f64,
    /// Samples slower than this and than `min_rot_vel` are not tried, m/s ([dwa] 0.1).
    pub min_trans_vel: f64,
    /// See `min_trans_vel`, rad/s ([dwa] 0.4).
    pub min_rot_vel: f64,
    /// Samples of v in the window ([dwa] 6).
    pub vx_samples: usize,
    /// Samples of omega in the window ([dwa] 20).
    pub vtheta_samples: usize,
    /// Weight of a roll-out's distance to the global plan, per m ([dwa] 32.0).
    pub path_distance_bias: f64,
    /// Weight of a roll-out's cost-to-go, per m ([dwa] 24.0).
    pub goal_distance_bias: f64,
    /// Weight of the highest costmap cost along a roll-out ([dwa] 0.50).
    pub occdist_scale: f64,
    /// Distance of the second scoring point ahead of a roll-out's end, m ([dwa] 0.325).
    pub forward_point_distance: f64,

    /// Turning speed of the in-place rotation, rad/s ([rotate_recovery] 1.0).
    pub max_rotational_vel: f64,
    /// Slowest turning speed at its end, rad/s ([rotate_recovery] 0.4).
    pub min_in_place_rotational_vel: f64,
    /// Angular deceleration towards its end, rad/s^2 ([rotate_recovery] 3.2).
    pub acc_lim_th: f64,
    /// The rotation ends this short of a full turn, rad ([rotate_recovery] 0.1).
    pub rotation_tolerance: f64,
}

impl Default for MoveBaseParams {
    fn default() -> Self {
        Self::TURTLEBOT
    }
}

/// A parameter outside the range it is meaningful in.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ParamError {
    /// Its name, as move_base spells it.
    pub name: &'static str,
    /// The value given.
    pub value: f64,
    /// What it must be.
    pub rule: &'static str,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "baseline parameter {} = {} must be {}", self.name, self.value, self.rule)
    }
}

impl std::error::Error for ParamError {}

/// Parameters that passed [`MoveBaseParams::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checked {
    params: MoveBaseParams,
}

impl Checked {
    /// The parameters.
    pub fn params(&self) -> &MoveBaseParams {
        &self.params
    }
}

impl MoveBaseParams {
    /// These parameters, checked.
    pub fn checked(self) -> Result<Checked, ParamError> {
        self.validate().map(|()| Checked { params: self })
    }

    /// The TurtleBot's move_base with a rolling 8 x 8 m costmap and no map.
    pub const TURTLEBOT: MoveBaseParams = MoveBaseParams {
        planner_frequency: 1.0,
        planner_patience: 5.0,
        controller_patience: 3.0,
        oscillation_timeout: 10.0,
        oscillation_distance: 0.2,
        recovery_behavior_enabled: true,
        clearing_rotation_allowed: true,
        conservative_reset_dist: 3.0,
        width: 8.0,
        height: 8.0,
        resolution: 0.05,
        robot_radius: 0.18,
        footprint_padding: 0.01,
        inflation_radius: 0.5,
        cost_scaling_factor: 5.0,
        obstacle_range: 2.5,
        raytrace_range: 3.0,
        max_vel_x: 0.5,
        max_rot_vel: 5.0,
        acc_lim_x: 2.0,
        acc_lim_theta: 2.0,
        sim_time: 3.0,
        sim_granularity: 0.025,
        min_trans_vel: 0.1,
        min_rot_vel: 0.4,
        vx_samples: 6,
        vtheta_samples: 20,
        path_distance_bias: 32.0,
        goal_distance_bias: 24.0,
        occdist_scale: 0.5,
        forward_point_distance: 0.325,
        max_rotational_vel: 1.0,
        min_in_place_rotational_vel: 0.4,
        acc_lim_th: 3.2,
        rotation_tolerance: 0.1,
    };

    /// Checks every value; the first one out of range is the error.
    pub fn validate(&self) -> Result<(), ParamError> {
        let positive = [
            ("planner_frequency", self.planner_frequency),
            ("width", self.width),
            ("height", self.height),
            ("resolution", self.resolution),
            ("robot_radius", self.robot_radius),
            ("max_vel_x", self.max_vel_x),
            ("max_rot_vel", self.max_rot_vel),
            ("acc_lim_x", self.acc_lim_x),
            ("acc_lim_theta", self.acc_lim_theta),
            ("sim_time", self.sim_time),
            ("sim_granularity", self.sim_granularity),
            ("max_rotational_vel", self.max_rotational_vel),
            ("min_in_place_rotational_vel", self.min_in_place_rotational_vel),
            ("acc_lim_th", self.acc_lim_th),
        ];
        let not_negative = [
            ("planner_patience", self.planner_patience),
            ("controller_patience", self.controller_patience),
            ("oscillation_timeout", self.oscillation_timeout),
            ("oscillation_distance", self.oscillation_distance),
            ("conservative_reset_dist", self.conservative_reset_dist),
            ("footprint_padding", self.footprint_padding),
            ("inflation_radius", self.inflation_radius),
            ("cost_scaling_factor", self.cost_scaling_factor),
            ("obstacle_range", self.obstacle_range),
            ("raytrace_range", self.raytrace_range),
            ("path_distance_bias", self.path_distance_bias),
            ("goal_distance_bias", self.goal_distance_bias),
            ("occdist_scale", self.occdist_scale),
            ("forward_point_distance", self.forward_point_distance),
            ("min_trans_vel", self.min_trans_vel),
            ("min_rot_vel", self.min_rot_vel),
            ("rotation_tolerance", self.rotation_tolerance),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError { name, value, rule: "finite and positive" });
            }
        }
        for (name, value) in not_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ParamError { name, value, rule: "finite and not negative" });
            }
        }
        for (name, count) in [("vx_samples", self.vx_samples), ("vtheta_samples", self.vtheta_samples)] {
            if count == 0 {
                return Err(ParamError { name, value: 0.0, rule: "at least 1" });
            }
        }
        if self.width.min(self.height) < 4.0 * (self.inflation_radius + self.robot_radius) {
            return Err(ParamError {
                name: "width",
                value: self.width.min(self.height),
                rule: "at least 4 x (inflation_radius + robot_radius) on both sides",
            });
        }
        if self.rotation_tolerance >= std::f64::consts::TAU {
            return Err(ParamError {
                name: "rotation_tolerance",
                value: self.rotation_tolerance,
                rule: "below 2 pi",
            });
        }
        Ok(())
    }

    /// The footprint with its padding: costmap_2d's inscribed radius, m.
    pub fn inscribed_radius(&self) -> f64 {
        self.robot_radius + self.footprint_padding
    }

    /// The shared local planner configured as dwa_local_planner: the DWA's window, samples
    /// and scoring, no heading, clearance or speed terms of the expert's own (the DWA has
    /// none), and the expert's approach controller near the target (the simulator's success
    /// test is the seed's 0.1 m, tighter than the TurtleBot's `xy_goal_tolerance` 0.15).
    pub fn dwa(&self) -> DwaConfig {
        let expert = DwaConfig::default();
        DwaConfig {
            max_v: self.max_vel_x,
            max_omega: self.max_rot_vel.min(MAX_ANGULAR),
            acc_v: self.acc_lim_x,
            acc_omega: self.acc_lim_theta,
            horizon: self.sim_time,
            // A roll-out point every `sim_granularity` at full speed, and at least one per
            // control period.
            dt: (self.sim_granularity / self.max_vel_x).min(PERIOD),
            samples: (self.vx_samples, self.vtheta_samples),
            min_speeds: (self.min_trans_vel, self.min_rot_vel),
            safety_margin: self.footprint_padding,
            goal_weight: self.goal_distance_bias,
            path_weight: self.path_distance_bias,
            obstacle_weight: self.occdist_scale,
            forward_point: self.forward_point_distance,
            heading_weight: 0.0,
            clearance_weight: 0.0,
            speed_weight: 0.0,
            ..expert
        }
    }

    /// Control periods between two global plans.
    pub fn planner_period_steps(&self) -> usize {
        ((1.0 / self.planner_frequency) / PERIOD).round().max(1.0) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_turtlebot_values_are_valid_and_a_bad_one_is_named() {
        assert_eq!(MoveBaseParams::TURTLEBOT.validate(), Ok(()));
        let bad = MoveBaseParams { occdist_scale: f64::NAN, ..MoveBaseParams::TURTLEBOT };
        assert_eq!(bad.validate().unwrap_err().name, "occdist_scale");
        let bad = MoveBaseParams { resolution: 0.0, ..MoveBaseParams::TURTLEBOT };
        assert_eq!(bad.validate().unwrap_err().name, "resolution");
        let bad = MoveBaseParams { vtheta_samples: 0, ..MoveBaseParams::TURTLEBOT };
        assert_eq!(bad.validate().unwrap_err().name, "vtheta_samples");
        let bad = MoveBaseParams { width: 2.0, ..MoveBaseParams::TURTLEBOT };
        assert_eq!(bad.validate().unwrap_err().name, "width");
    }

    #[test]
    fn the_dwa_window_is_the_turtlebots_within_the_kobukis_limits() {
        let dwa = MoveBaseParams::TURTLEBOT.dwa();
        assert_eq!(dwa.max_omega, std::f64::consts::PI);
        assert_eq!(dwa.samples, (6, 20));
        assert!((dwa.dt - 0.05).abs() < 1e-12, "0.025 m at 0.5 m/s");
        assert_eq!(MoveBaseParams::TURTLEBOT.planner_period_steps(), 5, "1 Hz at 5 Hz");
    }
}
