//! The Kobuki base: a disc on differential drive, commands held for one control period and
//! integrated as exact arcs in sub-steps, with Stage's collision rule (a move that would
//! overlap an obstacle is refused and the robot stalls). [`Integrator::Stage`] integrates
//! instead as Stage 4.1.1 does, which the recordings in `navsim/tests/data/stage/` match to
//! the last bit.

use super::raycast::RayCaster;

// The footprint, the speed limits and the control period: the Kobuki's, from `policy-core`.
pub use policy_core::robot::{MAX_ANGULAR, MAX_LINEAR, PERIOD, RADIUS};
/// Sub-steps per period: 20 ms each, so a sub-step moves at most 1.4 cm, less than any wall
/// is thick, and a stall is detected within 1.4 cm of contact. (Stage itself updates every
/// 100 ms, `interval_sim 100`; finer is closer to the continuous truth.)
pub const SUBSTEPS: usize = 10;

/// Pose in the map frame: x, y (metres), heading (radians).
pub type Pose = [f64; 3];

/// Clamps a command to the base's limits. NaN becomes 0 (no motion), so a broken policy
/// output can never drive the simulated robot.
pub fn clamp_command(v: f64, omega: f64) -> (f64, f64) {
    let clean = |x: f64, limit: f64| if x.is_nan() { 0.0 } else { x.clamp(-limit, limit) };
    (clean(v, MAX_LINEAR), clean(omega, MAX_ANGULAR))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % std::f64::consts::TAU;
    if a > std::f64::consts::PI {
        a -= std::f64::consts::TAU;
    } else if a <= -std::f64::consts::PI {
        a += std::f64::consts::TAU;
    }
    a
}

/// The pose after driving (v, omega) for `dt` seconds from `pose`: the exact arc of radius
/// v/omega (a straight line when omega is 0).
pub fn integrate_arc(pose: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    let [x, y, theta] = pose;
    let turned = omega * dt;
    if turned.abs() < 1e-12 {
        return [x + v * dt * theta.cos(), y + v * dt * theta.sin(), theta];
    }
    let radius = v / omega;
    let end = theta + turned;
    [x + radius * (end.sin() - theta.sin()), y - radius * (end.cos() - theta.cos()), wrap_angle(end)]
}

/// Whether a disc of [`RADIUS`] centred at (x, y) overlaps a blocked cell.
pub fn collides(caster: &RayCaster, x: f64, y: f64) -> bool {
    let grid = caster.grid();
    let res = grid.resolution();
    let (ci, cj) = grid.cell_of(x, y);
    // Fast path: every blocked cell is at least D - sqrt(2)·res from any point of this cell.
    if f64::from(caster.field().at(ci, cj)) - std::f64::consts::SQRT_2 * res > RADIUS {
        return false;
    }
    let [ox, oy] = grid.origin();
    let reach = (RADIUS / res).ceil() as i64 + 1;
    for j in cj - reach..=cj + reach {
        for i in ci - reach..=ci + reach {
            if !grid.is_blocked(i, j) {
                continue;
            }
            // Distance from (x, y) to the cell's square.
            let (x0, y0) = (ox + i as f64 * res, oy + j as f64 * res);
            let dx = (x0 - x).max(0.0).max(x - (x0 + res));
            let dy = (y0 - y).max(0.0).max(y - (y0 + res));
            if dx * dx + dy * dy < RADIUS * RADIUS {
                return true;
            }
        }
    }
    false
}

/// Result of one control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// Pose at the end of the period.
    pub pose: Pose,
    /// Whether a sub-step was refused (Stage's `stalled`): the step's cost is 1.
    pub stalled: bool,
    /// Path length driven, metres.
    pub distance: f64,
}

/// Drives the command (clamped) for one period. Stage's rule: a sub-step whose end pose
/// overlaps an obstacle is refused, the robot stays where it was and is stalled for the rest
/// of the period (the same command from the same pose would be refused again).
pub fn drive(caster: &RayCaster, pose: Pose, v: f64, omega: f64) -> Motion {
    drive_for(caster, pose, v, omega, PERIOD, SUBSTEPS)
}

/// How a command is integrated over one control period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Integrator {
    /// Exact arcs in [`SUBSTEPS`] sub-steps ([`drive`]): the continuous motion of a
    /// differential drive, and what the firmware's SIL harness uses.
    #[default]
    Arc,
    /// Stage 4.1.1's `ModelPosition::Move` ([`drive_stage`]), the simulator the paper trained in.
    Stage,
}

impl Integrator {
    /// Drives the command (clamped) for one period.
    pub fn drive(self, caster: &RayCaster, pose: Pose, v: f64, omega: f64) -> Motion {
        match self {
            Integrator::Arc => drive(caster, pose, v, omega),
            Integrator::Stage => drive_stage(caster, pose, v, omega),
        }
    }
}

/// Stage's updates per control period: `interval_sim 100` ms (seed `train_env.world`) in a
/// period of 0.2 s.
pub const STAGE_UPDATES: usize = 2;

/// Drives the command (clamped) for one period as Stage 4.1.1 does (`model_position.cc`,
/// `ModelPosition::Move`): each 0.1 s update moves v·dt along the current heading, then turns
/// by omega·dt (forward Euler); an update whose end pose collides is undone whole and stalls.
/// The result's `stalled` is the last update's, as `Stalled()` reports it after the period.
/// Two differences remain: Stage's footprint is the seed's 16-gon and its obstacles a 1 cm
/// raster, where we test a disc against the map's cells; and Stage keeps the previous stall
/// flag on a (0, 0) command, where we report no stall.
pub fn drive_stage(caster: &RayCaster, pose: Pose, v: f64, omega: f64) -> Motion {
    let (v, omega) = clamp_command(v, omega);
    let dt = PERIOD / STAGE_UPDATES as f64;
    let mut current = pose;
    let mut stalled = false;
    let mut distance = 0.0;
    for _ in 0..STAGE_UPDATES {
        let [x, y, theta] = current;
        let next = [x + v * dt * theta.cos(), y + v * dt * theta.sin(), wrap_angle(theta + omega * dt)];
        stalled = collides(caster, next[0], next[1]);
        if !stalled {
            current = next;
            distance += v.abs() * dt;
        }
    }
    Motion { pose: current, stalled, distance }
}

/// [`drive`] for `duration` seconds in `substeps` arcs (the SIL harness moves its virtual
/// Kobuki every 20 ms, one sub-step each).
pub fn drive_for(
    caster: &RayCaster,
    pose: Pose,
    v: f64,
    omega: f64,
    duration: f64,
    substeps: usize,
) -> Motion {
    let (v, omega) = clamp_command(v, omega);
    let substeps = substeps.max(1);
    let dt = duration / substeps as f64;
    let mut current = pose;
    let mut distance = 0.0;
    for _ in 0..substeps {
        let next = integrate_arc(current, v, omega, dt);
        if collides(caster, next[0], next[1]) {
            return Motion { pose: current, stalled: true, distance };
        }
        current = next;
        distance += v.abs() * dt;
    }
    Motion { pose: current, stalled: false, distance }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::grid::{Cell, Grid};
    use std::f64::consts::PI;

    fn open_caster() -> RayCaster {
        RayCaster::new(Grid::free(200, 200, 0.05, [-5.0, -5.0]))
    }

    #[test]
    fn arcs_follow_closed_form_circles() {
        // A quarter circle of radius 1 m: from (0,0) heading +x, turning left.
        let end = integrate_arc([0.0, 0.0, 0.0], 0.5, 0.5, PI);
        assert!((end[0] - 1.0).abs() < 1e-12 && (end[1] - 1.0).abs() < 1e-12);
        assert!((end[2] - PI / 2.0).abs() < 1e-12);
        // Sub-steps compose exactly: ten arcs of 0.02 s equal one of 0.2 s.
        let mut p = [0.3, -0.2, 1.0];
        for _ in 0..10 {
            p = integrate_arc(p, 0.6, -2.0, 0.02);
        }
        let q = integrate_arc([0.3, -0.2, 1.0], 0.6, -2.0, 0.2);
        assert!(p.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-12));
        // Turning in place and straight lines.
        assert_eq!(integrate_arc([1.0, 2.0, 0.0], 0.0, 1.0, 0.5), [1.0, 2.0, 0.5]);
        let s = integrate_arc([0.0, 0.0, PI / 2.0], 0.7, 0.0, 0.2);
        assert!(s[0].abs() < 1e-12 && (s[1] - 0.14).abs() < 1e-12);
    }

    #[test]
    fn stage_moves_along_the_heading_then_turns_in_each_update() {
        // Two forward-Euler updates of 0.1 s, by hand: (0.05, 0) then turn 0.25 rad, then
        // (0.05 cos 0.25, 0.05 sin 0.25) and turn again.
        let m = drive_stage(&open_caster(), [0.0, 0.0, 0.0], 0.5, 2.5);
        let expected = [0.05 + 0.05 * 0.25f64.cos(), 0.05 * 0.25f64.sin(), 0.5];
        assert!(m.pose.iter().zip(expected).all(|(a, b)| (a - b).abs() < 1e-15), "{:?}", m.pose);
        assert!(!m.stalled && (m.distance - 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_stage_update_into_a_wall_is_undone_whole() {
        let mut grid = Grid::free(200, 200, 0.05, [-5.0, -5.0]);
        for j in 0..200 {
            grid.set(120, j, Cell::Occupied); // wall face at x = 1.0
        }
        let caster = RayCaster::new(grid);
        // 0.1 m fits before the wall, the second 0.07 m step would not.
        let start = [1.0 - RADIUS - 0.1, 0.0, 0.0];
        let m = drive_stage(&caster, start, 0.7, 0.0);
        assert!(m.stalled && (m.pose[0] - (start[0] + 0.07)).abs() < 1e-12, "{:?}", m.pose);
        // Turning in place there succeeds, so the period ends unstalled.
        assert!(!drive_stage(&caster, m.pose, 0.0, 1.0).stalled);
    }

    #[test]
    fn commands_are_clamped_to_the_base_limits() {
        assert_eq!(clamp_command(1.0, -4.0), (0.7, -PI));
        assert_eq!(clamp_command(f64::NAN, 0.3), (0.0, 0.3));
        let m = drive(&open_caster(), [0.0, 0.0, 0.0], 5.0, 0.0);
        assert!((m.pose[0] - 0.14).abs() < 1e-12, "0.7 m/s for 0.2 s");
    }

    #[test]
    fn disc_collision_against_a_wall_is_exact() {
        let mut grid = Grid::free(200, 200, 0.05, [-5.0, -5.0]);
        for j in 0..200 {
            grid.set(120, j, Cell::Occupied); // wall face at x = 1.0
        }
        let caster = RayCaster::new(grid);
        assert!(!collides(&caster, 1.0 - RADIUS - 1e-6, 0.3));
        assert!(collides(&caster, 1.0 - RADIUS + 1e-6, 0.3));
    }

    #[test]
    fn a_move_into_a_wall_stalls_where_it_last_fitted() {
        let mut grid = Grid::free(200, 200, 0.05, [-5.0, -5.0]);
        for j in 0..200 {
            grid.set(120, j, Cell::Occupied);
        }
        let caster = RayCaster::new(grid);
        let start = [1.0 - RADIUS - 0.05, 0.0, 0.0];
        let m = drive(&caster, start, 0.7, 0.0);
        assert!(m.stalled);
        // Sub-steps of 1.4 cm: three fit into the 5 cm gap, the fourth would touch.
        assert!((m.pose[0] - (start[0] + 3.0 * 0.014)).abs() < 1e-9, "{:?}", m.pose);
        // Turning in place next to the wall is allowed: the disc does not move.
        let turn = drive(&caster, m.pose, 0.0, 1.0);
        assert!(!turn.stalled && (turn.pose[2] - 0.2).abs() < 1e-12);
        // Backing away works.
        assert!(!drive(&caster, m.pose, -0.3, 0.0).stalled);
    }
}
