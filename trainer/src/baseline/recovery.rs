//! move_base's recovery behaviours, the default list it loads when none is configured (the
//! TurtleBot configures none): a conservative costmap reset, a rotation in place, an
//! aggressive reset, a second rotation. After the last one move_base gives up on the goal.

use super::params::MoveBaseParams;
use navsim::sim::robot::wrap_angle;

/// One recovery behaviour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Behaviour {
    /// ClearCostmapRecovery: forget every obstacle outside a square of this side around the
    /// robot, m.
    Clear {
        /// The square's side (its `reset_distance`).
        side: f64,
    },
    /// RotateRecovery: turn once in place, so that the laser sees all round.
    Rotate,
}

/// move_base's default list: `conservative_reset` (`conservative_reset_dist`), a rotation,
/// `aggressive_reset` (four circumscribed radii), a rotation; the rotations only when
/// `clearing_rotation_allowed`, nothing when `recovery_behavior_enabled` is off.
pub fn default_behaviours(params: &MoveBaseParams) -> Vec<Behaviour> {
    if !params.recovery_behavior_enabled {
        return Vec::new();
    }
    let rotate = params.clearing_rotation_allowed.then_some(Behaviour::Rotate);
    let conservative = Behaviour::Clear { side: params.conservative_reset_dist };
    let aggressive = Behaviour::Clear { side: 4.0 * params.inscribed_radius() };
    [Some(conservative), rotate, Some(aggressive), rotate].into_iter().flatten().collect()
}

/// A rotation in progress: how far it has turned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation {
    turned: f64,
    heading: f64,
}

impl Rotation {
    /// A rotation starting at `heading`.
    pub fn new(heading: f64) -> Self {
        Rotation { turned: 0.0, heading }
    }

    /// The turning speed for the next period at `heading` (counter-clockwise), `None` once a
    /// full turn less `rotation_tolerance` is done. rotate_recovery's speed profile: the
    /// speed from which it could stop by the end at `acc_lim_th`, between
    /// `min_in_place_rotational_vel` and `max_rotational_vel`.
    pub fn next(&mut self, heading: f64, params: &MoveBaseParams) -> Option<f64> {
        self.turned += wrap_angle(heading - self.heading).max(0.0);
        self.heading = heading;
        let left = std::f64::consts::TAU - params.rotation_tolerance - self.turned;
        if left <= 0.0 {
            return None;
        }
        let speed = (2.0 * params.acc_lim_th * left).sqrt();
        Some(speed.clamp(params.min_in_place_rotational_vel, params.max_rotational_vel))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use navsim::sim::robot::PERIOD;

    #[test]
    fn the_default_list_is_move_bases() {
        let params = MoveBaseParams::TURTLEBOT;
        assert_eq!(
            default_behaviours(&params),
            vec![
                Behaviour::Clear { side: 3.0 },
                Behaviour::Rotate,
                Behaviour::Clear { side: 0.76 },
                Behaviour::Rotate
            ]
        );
        let no_rotation = MoveBaseParams { clearing_rotation_allowed: false, ..params };
        assert_eq!(default_behaviours(&no_rotation).len(), 2);
        let none = MoveBaseParams { recovery_behavior_enabled: false, ..params };
        assert!(default_behaviours(&none).is_empty());
    }

    #[test]
    fn a_rotation_turns_once_round_and_stops() {
        let params = MoveBaseParams::TURTLEBOT;
        let mut rotation = Rotation::new(3.0);
        let (mut heading, mut periods) = (3.0, 0);
        while let Some(omega) = rotation.next(wrap_angle(heading), &params) {
            assert!((0.4..=1.0).contains(&omega), "{omega}");
            heading += omega * PERIOD;
            periods += 1;
            assert!(periods < 100, "never ends");
        }
        let turned = heading - 3.0;
        // A full turn less the tolerance, overshot by at most one period at full speed.
        let full = std::f64::consts::TAU - 0.1;
        assert!(turned >= full && turned < full + 1.0 * PERIOD + 1e-9, "{turned}");
        // About 2 pi / 1 rad/s, and a little more for the slow end.
        assert!((31..=36).contains(&periods), "{periods}");
    }
}
