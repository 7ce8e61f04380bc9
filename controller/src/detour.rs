//! Detour: when the robot stops getting closer to its target, the controller takes over and
//! follows the boundary of what is in the way until it can head for the target again, then
//! hands back to the policy. A Bug2-style strategy on the scan and the target alone
//! (Lumelsky and Stepanov, "Path-planning strategies for a point mobile automaton moving
//! amidst unknown obstacles of arbitrary shape", Algorithmica 1987): no map, no odometry
//! beyond the target's position relative to the robot, which the controller has anyway.
//!
//! - **Trigger.** The closest the robot has come to the target is remembered; when
//!   [`DetourConfig::stall_periods`] periods pass without beating it by
//!   [`DetourConfig::min_progress`], the policy is stuck (standing, chattering, or pacing
//!   behind a wall), and the detour starts. Its distance to the target then is the *hit
//!   distance*.
//! - **Side.** The obstacle is kept on the side away from the target's bearing: a target to
//!   the left means turning left along the obstacle, so it stays on the right.
//! - **Following.** Each period the nearest return on that side (robot frame) gives the
//!   boundary's direction; the robot steers along its tangent, corrected towards or away from
//!   it to hold [`DetourConfig::wall_distance`], at [`DetourConfig::speed`], turning in place
//!   when the way ahead is closer than the wall distance. Only forward motion: the 90 deg
//!   behind the laser are never driven into.
//! - **Leaving.** Once the robot is [`DetourConfig::leave_margin`] closer to the target than
//!   the hit distance and a corridor of the footprint's width towards it is free for
//!   [`DetourConfig::free_range`] (or up to the target), the policy drives again.
//! - **Giving up.** After [`DetourConfig::max_travel`] m along the boundary it hands back to
//!   the policy without leaving, and the next detour follows the other side.
//!
//! Deterministic, `no_std`, no allocation: a handful of numbers of state.

use crate::safety::BeamDirections;
use policy_core::obs::HOKUYO_ERROR_CODE_LIMIT_M;

/// The detour's parameters; [`DetourConfig::KOBUKI`] for the Kobuki at 5 Hz with a UTM-30LX.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetourConfig {
    /// Periods without progress that start a detour.
    pub stall_periods: u32,
    /// Getting this much closer to the target than ever before counts as progress, m.
    pub min_progress: f32,
    /// Distance from the robot centre to the followed boundary, m.
    pub wall_distance: f32,
    /// Forward speed along the boundary, m/s.
    pub speed: f32,
    /// Largest turning speed, rad/s.
    pub max_omega: f32,
    /// Gain from heading error (rad) to turning speed (rad/s).
    pub heading_gain: f32,
    /// Gain from distance error (m) to heading correction (rad).
    pub distance_gain: f32,
    /// How much closer than the hit distance the robot must be to leave, m.
    pub leave_margin: f32,
    /// How far the way to the target must be free to leave, m.
    pub free_range: f32,
    /// Distance along the boundary after which the detour gives up, m.
    pub max_travel: f32,
    /// Footprint radius, m.
    pub radius: f32,
    /// The laser's position ahead of the robot centre, m.
    pub laser_offset: f32,
    /// Angle of beam 0, rad.
    pub first_beam: f32,
    /// Angle between beams, rad.
    pub increment: f32,
    /// The control period, s.
    pub period: f32,
}

impl DetourConfig {
    /// For the Kobuki: a detour after 20 s (100 periods) without getting 0.25 m closer, which
    /// leaves the deadlock escape (2 s) and the policy's own way round their chance first
    /// (measured with the default through every layer on the 600 test and validation
    /// episodes: 10 s 93.7% success, 15 s 94.8%, 20 s 95.0%, 25 s 95.2%, no crash in any;
    /// `weights/MANIFEST.md`); the boundary held 0.45 m from the
    /// centre (0.27 m of clearance for the 0.178 m radius: more than the safety field's
    /// 0.05 m margin at the follow speed, less than half a 1 m corridor) at 0.25 m/s, turning
    /// at most 1 rad/s (the policy's own range); leaving 0.2 m closer than the hit point with
    /// 1.5 m free towards the target; giving up after 20 m, about two sides of a building
    /// block in the validation families. The laser as in [`crate::safety::SafetyConfig::KOBUKI`].
    pub const KOBUKI: DetourConfig = DetourConfig {
        stall_periods: 100,
        min_progress: 0.25,
        wall_distance: 0.45,
        speed: 0.25,
        max_omega: 1.0,
        heading_gain: 1.5,
        distance_gain: 1.5,
        leave_margin: 0.2,
        free_range: 1.5,
        max_travel: 20.0,
        radius: 0.178,
        laser_offset: 0.13,
        first_beam: -3.0 * core::f32::consts::FRAC_PI_4,
        increment: core::f32::consts::PI / 720.0,
        period: 0.2,
    };

    /// The detour for another laser geometry: beam 0 at `first_beam` rad, `increment` rad
    /// apart, mounted `laser_offset` m ahead of the centre; the rest as `self`.
    pub fn with_laser(self, first_beam: f32, increment: f32, laser_offset: f32) -> Self {
        DetourConfig { first_beam, increment, laser_offset, ..self }
    }

    /// Checks the parameters.
    pub fn check(&self) -> Result<(), DetourConfigError> {
        if self.stall_periods == 0 {
            return Err(DetourConfigError::StallPeriods);
        }
        let positive = [
            self.min_progress,
            self.wall_distance,
            self.speed,
            self.max_omega,
            self.heading_gain,
            self.free_range,
            self.max_travel,
            self.radius,
            self.increment,
            self.period,
        ];
        let finite = [self.distance_gain, self.leave_margin, self.laser_offset, self.first_beam];
        if !positive.iter().all(|x| x.is_finite() && *x > 0.0) || !finite.iter().all(|x| x.is_finite()) {
            return Err(DetourConfigError::NotPositive);
        }
        if self.wall_distance <= self.radius {
            return Err(DetourConfigError::WallInsideFootprint);
        }
        Ok(())
    }
}

/// A [`DetourConfig`] that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DetourConfigError {
    /// `stall_periods` is 0.
    StallPeriods,
    /// A distance, speed, gain or period is not finite and positive (or, for the signed ones,
    /// not finite).
    NotPositive,
    /// `wall_distance` is within the footprint.
    WallInsideFootprint,
}

impl core::fmt::Display for DetourConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            DetourConfigError::StallPeriods => "detour: stall_periods must be at least 1",
            DetourConfigError::NotPositive => {
                "detour: distances, speeds, gains and the period must be finite and positive"
            }
            DetourConfigError::WallInsideFootprint => {
                "detour: wall_distance must exceed the footprint radius"
            }
        })
    }
}

impl core::error::Error for DetourConfigError {}

/// Which side of the robot the followed boundary is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Obstacle on the left (the robot turned right along it).
    Left,
    /// Obstacle on the right.
    Right,
}

impl Side {
    /// +1 for the left, -1 for the right: the sign of the side's angles.
    fn sign(self) -> f32 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// What the detour is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// The policy drives; progress is watched.
    Watching,
    /// Following a boundary.
    Following {
        /// Where the boundary is.
        side: Side,
        /// Distance to the target when the detour started, m.
        hit_distance: f32,
        /// Distance driven along the boundary so far, m.
        travelled: f32,
    },
}

/// The command for a period, and whether the detour drives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detoured {
    /// Linear speed, m/s.
    pub v: f32,
    /// Angular speed, rad/s.
    pub omega: f32,
    /// Whether the detour replaced the policy's command.
    pub detouring: bool,
}

/// The detour with its state.
#[derive(Clone, Debug, PartialEq)]
pub struct Detour {
    config: DetourConfig,
    mode: Mode,
    /// Closest distance to the target since the last progress, m.
    best: f32,
    /// Periods since the last progress.
    stalled: u32,
    /// The side the next detour follows when the target's bearing does not choose one
    /// (after a detour gave up: the other side).
    next_side: Option<Side>,
}

impl Detour {
    /// A detour watching, or the reason `config` cannot be used.
    pub fn new(config: DetourConfig) -> Result<Self, DetourConfigError> {
        config.check()?;
        Ok(Detour { config, mode: Mode::Watching, best: f32::INFINITY, stalled: 0, next_side: None })
    }

    /// What it is doing.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Back to watching with no history: for a new goal.
    pub fn reset(&mut self) {
        *self = Detour {
            config: self.config,
            mode: Mode::Watching,
            best: f32::INFINITY,
            stalled: 0,
            next_side: None,
        };
    }

    /// The command for this period: the policy's (v, omega), or the detour's own. `target` is
    /// the target in the robot frame (x forward, y left), `scan` the whole scan.
    pub fn apply(&mut self, scan: &[f32], target: [f32; 2], v: f32, omega: f32) -> Detoured {
        let distance = libm::hypotf(target[0], target[1]);
        let policy = Detoured { v, omega, detouring: false };
        if !distance.is_finite() {
            return policy;
        }
        match self.mode {
            Mode::Watching => {
                if !self.best.is_finite() || distance < self.best - self.config.min_progress {
                    self.best = distance;
                    self.stalled = 0;
                    return policy;
                }
                self.stalled = self.stalled.saturating_add(1);
                if self.stalled < self.config.stall_periods {
                    return policy;
                }
                let side = match self.next_side.take() {
                    Some(side) => side,
                    None => self.choose_side(scan, target, distance),
                };
                self.mode = Mode::Following { side, hit_distance: distance, travelled: 0.0 };
                let view = self.view(scan, side, [target[0] / distance, target[1] / distance]);
                self.follow(&view, side)
            }
            Mode::Following { side, hit_distance, travelled } => {
                let towards =
                    if distance > 0.0 { [target[0] / distance, target[1] / distance] } else { [1.0, 0.0] };
                let view = self.view(scan, side, towards);
                let closer = distance < hit_distance - self.config.leave_margin;
                if closer && view.towards >= self.config.free_range.min(distance) {
                    self.hand_back(distance, None);
                    return policy;
                }
                if travelled >= self.config.max_travel {
                    self.hand_back(distance, Some(side.other()));
                    return policy;
                }
                let out = self.follow(&view, side);
                let travelled = travelled + libm::fabsf(out.v) * self.config.period;
                self.mode = Mode::Following { side, hit_distance, travelled };
                out
            }
        }
    }

    fn hand_back(&mut self, distance: f32, next_side: Option<Side>) {
        self.mode = Mode::Watching;
        self.best = distance;
        self.stalled = 0;
        self.next_side = next_side;
    }

    /// TangentBug's choice (Kamon, Rivlin and Rimon, "A new range-sensor based globally
    /// convergent navigation algorithm for mobile robots", ICRA 1996): the obstacle blocking
    /// the target's bearing is walked along the scan to its two visible ends (a beam reading
    /// nothing nearer than the target, or a jump wider than the footprint); the end with the
    /// shorter way to the target through it is passed, so the obstacle is kept on the other
    /// side. Nothing in the way: the side away from the target's bearing.
    fn choose_side(&self, scan: &[f32], target: [f32; 2], distance: f32) -> Side {
        let c = &self.config;
        let by_bearing = if target[1] >= 0.0 { Side::Right } else { Side::Left };
        let n = scan.len();
        if n == 0 {
            return by_bearing;
        }
        let bearing = libm::atan2f(target[1], target[0] - c.laser_offset);
        // `as` saturates (a NaN becomes 0) and `min` keeps it on the scan: no panic path, as
        // `clamp` with bounds known only at run time would have.
        let k0 = (libm::roundf((bearing - c.first_beam) / c.increment).max(0.0) as usize).min(n - 1);
        let point = |k: usize| {
            let range = scan.get(k).copied().unwrap_or(f32::NAN);
            let blocking = range > HOKUYO_ERROR_CODE_LIMIT_M && range < distance;
            let angle = c.first_beam + k as f32 * c.increment;
            blocking.then(|| (range, [c.laser_offset + range * libm::cosf(angle), range * libm::sinf(angle)]))
        };
        let Some(start) = point(k0) else { return by_bearing };
        // The end reached walking one way (`step` +1: counter-clockwise, the obstacle's left
        // end as the robot sees it).
        let end_of = |step: isize| {
            let (mut k, (mut last_range, mut end)) = (k0, start);
            while let Some(next) = k.checked_add_signed(step).filter(|&k| k < n) {
                match point(next) {
                    Some((range, p)) if libm::fabsf(range - last_range) < 2.0 * c.radius => {
                        (k, last_range, end) = (next, range, p);
                    }
                    _ => break,
                }
            }
            end
        };
        let (left, right) = (end_of(1), end_of(-1));
        let via = |p: [f32; 2]| libm::hypotf(p[0], p[1]) + libm::hypotf(target[0] - p[0], target[1] - p[1]);
        // Passing the left end puts the obstacle on the robot's right.
        if via(left) <= via(right) { Side::Right } else { Side::Left }
    }

    /// One pass over the scan: the nearest return on `side` (bearing from the robot centre on
    /// that side) within reach of the boundary, and how far the footprint can drive straight
    /// ahead and along the unit vector `towards` (robot frame) before it meets a return.
    fn view(&self, scan: &[f32], side: Side, towards: [f32; 2]) -> View {
        let c = &self.config;
        let r = c.radius;
        let s = side.sign();
        let mut view = View { nearest: None, ahead: f32::INFINITY, towards: f32::INFINITY };
        let mut nearest_sq = f32::INFINITY;
        // Farther than this, the boundary has been lost (round a corner, into the unseen 90 deg).
        let reach = c.wall_distance + c.radius * 3.0;
        let mut directions = BeamDirections::from(c.first_beam, c.increment);
        for &range in scan {
            let (sin, cos) = directions.next_beam();
            // NaN, -inf, zero, negative, an error code, +inf: no return.
            let measured = range > HOKUYO_ERROR_CODE_LIMIT_M && range.is_finite();
            if !measured {
                continue;
            }
            let (x, y) = (c.laser_offset + range * cos, range * sin);
            let on_side = s * y >= 0.0;
            let d2 = x * x + y * y;
            if on_side && d2 < nearest_sq && d2 < reach * reach {
                nearest_sq = d2;
                view.nearest = Some([x, y]);
            }
            view.ahead = view.ahead.min(contact(x, y, r));
            let (along, across) = (x * towards[0] + y * towards[1], -x * towards[1] + y * towards[0]);
            view.towards = view.towards.min(contact(along, across, r));
        }
        view
    }

    /// Along the boundary on `side`: steer along its tangent, corrected to hold the wall
    /// distance; turn in place, away from it, while the way ahead is closer than that.
    fn follow(&self, view: &View, side: Side) -> Detoured {
        let c = &self.config;
        let s = side.sign();
        let Some([x, y]) = view.nearest else {
            // Nothing on that side (the boundary went round a corner into the unseen 90 deg
            // behind, or the scan reads nothing): turn in place towards it until it shows.
            return Detoured { v: 0.0, omega: s * c.max_omega, detouring: true };
        };
        let (distance, angle) = (libm::sqrtf(x * x + y * y), libm::atan2f(y, x));
        // The tangent keeps the boundary at the side: its bearing minus (plus) 90 deg; too far
        // from it turns towards it, too close away.
        let tangent = angle - s * core::f32::consts::FRAC_PI_2;
        let error = distance - c.wall_distance;
        let heading = tangent + s * (c.distance_gain * error).clamp(-1.0, 1.0);
        let omega = (c.heading_gain * heading).max(-c.max_omega).min(c.max_omega);
        if view.ahead < c.wall_distance {
            // Blocked ahead (a concave corner): turn in place away from the boundary.
            return Detoured { v: 0.0, omega: -s * c.max_omega, detouring: true };
        }
        let v = if libm::fabsf(heading) > core::f32::consts::FRAC_PI_2 {
            0.0
        } else {
            c.speed * libm::cosf(heading).max(0.0)
        };
        Detoured { v, omega, detouring: true }
    }
}

/// What the detour reads of a scan.
#[derive(Clone, Copy, Debug, PartialEq)]
struct View {
    /// The nearest return on the followed side, robot frame.
    nearest: Option<[f32; 2]>,
    /// Free distance straight ahead, m.
    ahead: f32,
    /// Free distance towards the target, m.
    towards: f32,
}

/// How far a disc of radius `r` at the origin drives along +x before it touches the point
/// (`along`, `across`): infinite when the point is behind or beside its path.
fn contact(along: f32, across: f32, r: f32) -> f32 {
    if along <= 0.0 || libm::fabsf(across) >= r {
        return f32::INFINITY;
    }
    (along - libm::sqrtf(r * r - across * across)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const BEAMS: usize = 1080;
    /// The Kobuki's detour with the laser at the centre, so that hand computations measure
    /// from the robot centre.
    const CENTRED: DetourConfig = DetourConfig { laser_offset: 0.0, ..DetourConfig::KOBUKI };

    /// The ranges a centred UTM-30LX reads of an infinite wall `y = offset` (left positive).
    fn wall_along_x(offset: f32) -> [f32; BEAMS] {
        core::array::from_fn(|k| {
            let a = CENTRED.first_beam + k as f32 * CENTRED.increment;
            let s = libm::sinf(a);
            if s * offset > 1e-6 { offset / s } else { f32::INFINITY }
        })
    }

    /// A wall `x = ahead` across the robot's way (beyond: nothing).
    fn wall_across(ahead: f32) -> [f32; BEAMS] {
        core::array::from_fn(|k| {
            let a = CENTRED.first_beam + k as f32 * CENTRED.increment;
            let c = libm::cosf(a);
            if c > 1e-6 { ahead / c } else { f32::INFINITY }
        })
    }

    #[test]
    fn it_waits_for_the_stall_and_turns_away_from_the_target_side() {
        let mut detour = Detour::new(CENTRED).unwrap();
        let scan = wall_across(0.6);
        // Target 3 m straight behind the wall, slightly left: the first period sets the mark,
        // the next `stall_periods - 1` stalled ones pass the policy through, and the
        // `stall_periods`-th starts following with the wall on the right.
        for _ in 0..CENTRED.stall_periods {
            let out = detour.apply(&scan, [3.0, 0.1], 0.0, 0.0);
            assert!(!out.detouring);
        }
        let out = detour.apply(&scan, [3.0, 0.1], 0.0, 0.0);
        assert!(out.detouring);
        assert!(matches!(detour.mode(), Mode::Following { side: Side::Right, .. }), "{:?}", detour.mode());
        // The wall is 0.6 m ahead, beyond the 0.45 m wall distance: its tangent is 90 deg to
        // the left, so the robot turns left in place (heading error beyond 90 deg).
        assert_eq!(out.v, 0.0);
        assert!(out.omega > 0.9, "{out:?}");
    }

    #[test]
    fn progress_keeps_the_policy_driving() {
        let mut detour = Detour::new(CENTRED).unwrap();
        let scan = wall_along_x(-0.5);
        // 0.05 m closer every period: 0.25 m every 5 periods, never a stall.
        for k in 0..500 {
            let out = detour.apply(&scan, [30.0 - 0.05 * k as f32, 0.2], 0.4, 0.0);
            assert!(!out.detouring && out.v == 0.4, "period {k}");
        }
    }

    #[test]
    fn along_a_wall_it_holds_the_distance_and_drives_parallel() {
        let detour = Detour::new(CENTRED).unwrap();
        // The wall on the right at exactly the wall distance: straight ahead at full speed.
        let follow = |scan: &[f32; BEAMS], side| detour.follow(&detour.view(scan, side, [1.0, 0.0]), side);
        let out = follow(&wall_along_x(-0.45), Side::Right);
        assert!((out.v - 0.25).abs() < 1e-3 && out.omega.abs() < 0.02, "{out:?}");
        // Closer (0.35 m): turn away (left), by 1.5 x 1.5 x 0.1 = 0.225 rad/s.
        let out = follow(&wall_along_x(-0.35), Side::Right);
        assert!((out.omega - 0.225).abs() < 0.02, "{out:?}");
        // Farther (0.6 m): turn towards it (right), -0.3375 rad/s.
        let out = follow(&wall_along_x(-0.6), Side::Right);
        assert!((out.omega + 0.3375).abs() < 0.02, "{out:?}");
        // Mirrored for a wall on the left.
        let out = follow(&wall_along_x(0.35), Side::Left);
        assert!((out.omega + 0.225).abs() < 0.02, "{out:?}");
    }

    #[test]
    fn it_leaves_once_closer_than_the_hit_point_with_the_way_free() {
        let mut detour = Detour::new(CENTRED).unwrap();
        detour.mode = Mode::Following { side: Side::Right, hit_distance: 3.0, travelled: 2.0 };
        let wall = wall_along_x(-0.45);
        // 2.9 m: not 0.2 m closer yet.
        assert!(detour.apply(&wall, [0.0, 2.9], 0.1, 0.0).detouring);
        // 2.7 m to the left, the wall on the right: the way is free, the policy drives.
        let out = detour.apply(&wall, [0.0, 2.7], 0.1, 0.0);
        assert!(!out.detouring && out.v == 0.1 && detour.mode() == Mode::Watching);
        // Closer but the way blocked: the wall lies between the robot and the target.
        detour.mode = Mode::Following { side: Side::Right, hit_distance: 3.0, travelled: 2.0 };
        assert!(detour.apply(&wall, [0.0, -2.7], 0.1, 0.0).detouring);
    }

    #[test]
    fn it_gives_up_after_the_longest_detour_and_tries_the_other_side_next() {
        let mut detour = Detour::new(CENTRED).unwrap();
        let wall = wall_along_x(-0.45);
        detour.mode = Mode::Following { side: Side::Right, hit_distance: 3.0, travelled: 19.96 };
        // 0.25 m/s for 0.2 s: 0.05 m, past 20 m; the next period hands back.
        assert!(detour.apply(&wall, [0.0, -3.0], 0.0, 0.0).detouring);
        assert!(!detour.apply(&wall, [0.0, -3.0], 0.0, 0.0).detouring);
        for _ in 0..CENTRED.stall_periods {
            detour.apply(&wall, [0.0, -3.0], 0.0, 0.0);
        }
        assert!(matches!(detour.mode(), Mode::Following { side: Side::Left, .. }), "{:?}", detour.mode());
    }

    #[test]
    fn it_never_reverses_and_bad_parameters_are_refused() {
        let mut detour = Detour::new(CENTRED).unwrap();
        detour.mode = Mode::Following { side: Side::Left, hit_distance: 3.0, travelled: 0.0 };
        for scan in [wall_across(0.2), wall_across(0.5), wall_along_x(0.3), [f32::NAN; BEAMS]] {
            let out = detour.apply(&scan, [3.0, 0.0], -0.3, 0.0);
            assert!(out.v >= 0.0 && out.v.is_finite() && out.omega.is_finite(), "{out:?}");
        }
        let bad = DetourConfig { wall_distance: 0.1, ..DetourConfig::KOBUKI };
        assert_eq!(Detour::new(bad).unwrap_err(), DetourConfigError::WallInsideFootprint);
        let bad = DetourConfig { speed: f32::NAN, ..DetourConfig::KOBUKI };
        assert_eq!(Detour::new(bad).unwrap_err(), DetourConfigError::NotPositive);
        let bad = DetourConfig { stall_periods: 0, ..DetourConfig::KOBUKI };
        assert_eq!(Detour::new(bad).unwrap_err(), DetourConfigError::StallPeriods);
    }
}
