//! A laser safety field: the layer an industrial mobile robot gets from its safety scanner's
//! protective field. From the whole 270 deg scan it limits the commanded (v, omega) so that
//! the robot's footprint, driving the commanded arc, can stop before it reaches any return,
//! given the base's deceleration and the time before the next command, plus a margin.
//! Returns are placed from the laser's mounting position ([`SafetyConfig::laser_offset`]).
//!
//! For a command (v, omega) the robot centre follows the arc of curvature omega / v. Each
//! return p (robot frame, x forward, y left, centred on the robot) is met
//! after `s(p)` metres of that arc: the first arc length at which p lies within the footprint
//! radius (straight: `p.x - sqrt(R^2 - p.y^2)`; on a circle of radius r about (0, r), from the
//! law of cosines). Stopping from speed v needs `v T + v^2 / (2 a) + margin`: the distance
//! driven until the next command can take effect (T), then braking at a. The field keeps
//! the largest |v| whose stopping distance fits in `min s(p)`, and scales omega by the same
//! factor, so the robot stays on its path and only slows down. Turning in place moves no
//! point of a round footprint and is never limited: when no speed at all is allowed, the
//! command becomes a turn in place at the asked omega, so that the robot can still turn
//! towards free space instead of standing locked.
//!
//! Beams that read no distance (NaN, -inf, zero, a Hokuyo error code) are not obstacles to
//! the field, but a scan in which more than [`SafetyConfig::max_invalid_share`] of them are
//! invalid stops translation: a scanner that cannot see is not a safety device.
//! Reversing is checked the same way against the returns behind the robot; the 90 deg behind
//! it that the UTM-30LX cannot see are not covered here, which is why the layers end with the
//! rear limit (`crate::layers`): no reversing at all.

use policy_core::obs::HOKUYO_ERROR_CODE_LIMIT_M;
use policy_core::robot;

/// Added to the footprint's radius in [`SafetyConfig::KOBUKI`], m: the Kobuki's bumper gives
/// a few millimetres before it reports contact, and odometry and the scan's timing place the
/// returns to within a few centimetres, so the field keeps 2.9 cm more than the 0.178 m the
/// simulator collides with (0.207 m in all).
pub const FOOTPRINT_CLEARANCE: f32 = 0.029;

/// The field's parameters; [`SafetyConfig::KOBUKI`] for a TurtleBot2 with a UTM-30LX.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyConfig {
    /// Footprint radius, m.
    pub radius: f32,
    /// The laser's position ahead of the robot centre, m.
    pub laser_offset: f32,
    /// Distance kept beyond the stopping point, m.
    pub margin: f32,
    /// Braking deceleration, m/s^2.
    pub deceleration: f32,
    /// Time from the scan to the next command taking effect, s.
    pub reaction_time: f32,
    /// Angle of beam 0, rad (counter-clockwise from the robot's x axis).
    pub first_beam: f32,
    /// Angle between beams, rad.
    pub increment: f32,
    /// Share of invalid beams above which translation stops.
    pub max_invalid_share: f32,
}

impl SafetyConfig {
    /// A Kobuki with a UTM-30LX ([`robot::laser`]: 0.13 m ahead of its centre, beam 0 at
    /// -135 deg every 0.25 deg): the footprint ([`robot::RADIUS`], 0.178 m) widened by
    /// [`FOOTPRINT_CLEARANCE`] to 0.207 m, a 0.05 m margin, the reference driver's braking
    /// ramp of 0.6 m/s^2 (its acceleration limiter slowing down, docs/kobuki-protocol.md),
    /// 0.25 s to react (one 0.2 s control period, and the scan's age: 25 ms at 40 Hz, rounded
    /// up), and a stop when more than a tenth of the beams are invalid.
    pub const KOBUKI: SafetyConfig = SafetyConfig {
        radius: robot::RADIUS as f32 + FOOTPRINT_CLEARANCE,
        laser_offset: robot::laser::OFFSET as f32,
        margin: 0.05,
        deceleration: 0.6,
        reaction_time: 0.25,
        first_beam: robot::laser::ANGLE_MIN as f32,
        increment: robot::laser::ANGLE_INCREMENT as f32,
        max_invalid_share: 0.1,
    };

    /// The field for another laser geometry: beam 0 at `first_beam` rad, `increment` rad
    /// apart, mounted `laser_offset` m ahead of the centre; the rest as `self`.
    pub fn with_laser(self, first_beam: f32, increment: f32, laser_offset: f32) -> Self {
        SafetyConfig { first_beam, increment, laser_offset, ..self }
    }

    /// The distance needed to stop from speed `v` (>= 0), m.
    pub fn stopping_distance(&self, v: f32) -> f32 {
        v * self.reaction_time + v * v / (2.0 * self.deceleration) + self.margin
    }

    /// The largest speed whose stopping distance is at most `free`, m/s (0 when even
    /// standing needs more than `free`): the positive root of v^2 / 2a + v T + m = free.
    pub fn speed_for(&self, free: f32) -> f32 {
        let room = free - self.margin;
        if room <= 0.0 {
            return 0.0;
        }
        let (a, t) = (self.deceleration, self.reaction_time);
        a * (libm::sqrtf(t * t + 2.0 * room / a) - t)
    }
}

/// What the field did to a command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limited {
    /// Linear speed sent, m/s.
    pub v: f32,
    /// Angular speed sent, rad/s.
    pub omega: f32,
    /// Free arc length ahead (or behind, reversing) found in the scan, m: infinity when no
    /// return lies within the distance that matters at the asked speed.
    pub free: f32,
    /// Whether the command was changed.
    pub intervened: bool,
}

/// Arc length the robot centre travels on the arc of signed radius `r` (centre (0, r); `None`
/// for a straight line) before a disc of `radius` about it touches `p`; `f32::INFINITY` when it
/// never does within half a turn. Forward motion; for reversing, mirror `p.x` first.
fn free_arc(p: [f32; 2], r: Option<f32>, radius: f32) -> f32 {
    let [x, y] = p;
    match r {
        None => {
            if libm::fabsf(y) > radius || x + radius < 0.0 {
                return f32::INFINITY;
            }
            // Contact when the centre reaches x - sqrt(R^2 - y^2); already inside counts as 0.
            if x * x + y * y <= radius * radius {
                return 0.0;
            }
            if x < 0.0 {
                return f32::INFINITY;
            }
            (x - libm::sqrtf(radius * radius - y * y)).max(0.0)
        }
        Some(r) => {
            // Work with a left turn (r > 0): mirror y for a right one.
            let (y, r) = if r < 0.0 { (-y, -r) } else { (y, r) };
            if x * x + y * y <= radius * radius {
                return 0.0;
            }
            // p relative to the arc centre (0, r); the robot starts at angle -pi/2 about it and
            // moves counter-clockwise.
            let (dx, dy) = (x, y - r);
            // Plain sqrt (one VSQRT on a Cortex-M4F): the operands are metres, far from the
            // overflow `hypotf` guards against.
            let d = libm::sqrtf(dx * dx + dy * dy);
            if d < r - radius || d > r + radius {
                return f32::INFINITY;
            }
            // Angle of p about the centre, measured from the start, in [0, 2 pi).
            let mut phi = libm::atan2f(dy, dx) + core::f32::consts::FRAC_PI_2;
            if phi < 0.0 {
                phi += 2.0 * core::f32::consts::PI;
            }
            // The centre at angle theta is at distance R from p when
            // cos(phi - theta) = (r^2 + d^2 - R^2) / (2 r d).
            let c = ((r * r + d * d - radius * radius) / (2.0 * r * d)).clamp(-1.0, 1.0);
            let reach = libm::acosf(c);
            let theta = phi - reach;
            if theta > core::f32::consts::PI {
                return f32::INFINITY;
            }
            (theta.max(0.0)) * r
        }
    }
}

/// Beams between two exact evaluations of sin and cos in [`BeamDirections`].
const ANCHOR_EVERY: usize = 30;

/// (sin, cos) of every beam's angle in turn: exact (`libm`) every [`ANCHOR_EVERY`] beams and
/// rotated by the beam increment in between (four multiplications instead of two library
/// calls). The rotation's rounding error grows by about one f32 ulp per step, so within 30
/// steps the direction is off by less than 3e-6 rad: 3 um at a metre, against the field's
/// 5 cm margin.
pub(crate) struct BeamDirections {
    first: f32,
    increment: f32,
    step: (f32, f32),
    current: (f32, f32),
    k: usize,
}

impl BeamDirections {
    fn new(config: &SafetyConfig) -> Self {
        Self::from(config.first_beam, config.increment)
    }

    /// Beam 0 at `first` rad, each next `increment` rad on.
    pub(crate) fn from(first: f32, increment: f32) -> Self {
        BeamDirections {
            first,
            increment,
            step: (libm::sinf(increment), libm::cosf(increment)),
            current: (0.0, 1.0),
            k: 0,
        }
    }

    /// (sin, cos) of the next beam's angle.
    pub(crate) fn next_beam(&mut self) -> (f32, f32) {
        self.current = if self.k.is_multiple_of(ANCHOR_EVERY) {
            let angle = self.first + self.k as f32 * self.increment;
            (libm::sinf(angle), libm::cosf(angle))
        } else {
            let ((s, c), (ss, cs)) = (self.current, self.step);
            (s * cs + c * ss, c * cs - s * ss)
        };
        self.k += 1;
        self.current
    }
}

/// Limits (v, omega) by the field of `scan` (ranges in m, beam k at `first_beam + k increment`).
pub fn limit(config: &SafetyConfig, scan: &[f32], v: f32, omega: f32) -> Limited {
    let unchanged = Limited { v, omega, free: f32::INFINITY, intervened: false };
    if !v.is_finite() || !omega.is_finite() {
        return Limited { v: 0.0, omega: 0.0, free: 0.0, intervened: true };
    }
    if v == 0.0 {
        return unchanged;
    }
    // Radius of the arc; straight below 1 mrad/m of curvature.
    let curvature = omega / v;
    let r = if libm::fabsf(curvature) < 1e-3 { None } else { Some(1.0 / curvature) };
    let backwards = v < 0.0;
    // A return farther from the centre than the footprint plus the stopping distance at the
    // asked speed cannot lower it (the arc to a point is at least the straight distance minus
    // the radius); the laser is `laser_offset` from the centre. Those beams need no geometry.
    let reach = config.stopping_distance(libm::fabsf(v)) + config.radius + libm::fabsf(config.laser_offset);
    let mut free = f32::INFINITY;
    let mut invalid = 0usize;
    let mut directions = BeamDirections::new(config);
    for &range in scan {
        let (s, c) = directions.next_beam();
        // NaN, -inf, zero, negative, an error code: no distance.
        let measured = range > HOKUYO_ERROR_CODE_LIMIT_M;
        if !measured {
            invalid += 1;
            continue;
        }
        if range > reach {
            continue;
        }
        // Reversing: the mirror image along x turns it into forward motion on the mirrored arc
        // (curvature omega / v keeps its sign, so the mirrored arc's radius does too).
        let x = config.laser_offset + range * c;
        let p = if backwards { [-x, range * s] } else { [x, range * s] };
        free = free.min(free_arc(p, r, config.radius));
    }
    let blind = invalid as f32 > config.max_invalid_share * scan.len() as f32;
    let allowed = if blind { 0.0 } else { config.speed_for(free) };
    let speed = libm::fabsf(v);
    if speed <= allowed {
        return Limited { free, ..unchanged };
    }
    let scale = allowed / speed;
    let omega = if allowed > 0.0 { omega * scale } else { omega };
    Limited { v: v * scale, omega, free, intervened: true }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::{FRAC_PI_2, PI};

    const BEAMS: usize = 1080;

    /// The Kobuki field with the laser at the centre, so that the hand computations below
    /// measure returns from the robot centre.
    const CENTRED: SafetyConfig = SafetyConfig { laser_offset: 0.0, ..SafetyConfig::KOBUKI };

    /// A scan with nothing in range, and a single return at `angle` (rad) and `range`.
    fn one_return(angle: f32, range: f32) -> [f32; BEAMS] {
        let mut scan = [f32::INFINITY; BEAMS];
        let k = ((angle - SafetyConfig::KOBUKI.first_beam) / SafetyConfig::KOBUKI.increment).round() as usize;
        scan[k] = range;
        scan
    }

    #[test]
    fn beam_directions_stay_within_3e6_rad_of_the_f64_angles() {
        let config = SafetyConfig::KOBUKI;
        let mut directions = BeamDirections::new(&config);
        let mut worst = 0.0f64;
        for k in 0..1080 {
            let (s, c) = directions.next_beam();
            let angle = f64::from(config.first_beam) + k as f64 * f64::from(config.increment);
            let error = (f64::from(s) - angle.sin()).abs().max((f64::from(c) - angle.cos()).abs());
            worst = worst.max(error);
        }
        assert!(worst < 3e-6, "largest error {worst}");
    }

    #[test]
    fn stopping_distances_and_speeds_are_inverse() {
        let c = SafetyConfig::KOBUKI;
        // By hand: at 0.5 m/s, 0.5 x 0.25 + 0.25 / 1.2 + 0.05 = 0.125 + 0.2083 + 0.05 = 0.3833 m.
        assert!((c.stopping_distance(0.5) - 0.383_333).abs() < 1e-5);
        for v in [0.0, 0.1, 0.35, 0.7] {
            assert!((c.speed_for(c.stopping_distance(v)) - v).abs() < 1e-5, "{v}");
        }
        assert_eq!(c.speed_for(0.04), 0.0);
    }

    #[test]
    fn a_wall_ahead_slows_a_straight_drive_to_the_speed_that_stops_in_time() {
        let c = CENTRED;
        // A return 1.0 m dead ahead: the footprint (0.207 m) meets it after 0.793 m. By hand:
        // v = 0.6 (sqrt(0.0625 + 2 (0.793 - 0.05) / 0.6) - 0.25) = 0.6 (1.5943 - 0.25) = 0.8066,
        // above 0.7: a 0.7 m/s command passes unchanged ...
        let scan = one_return(0.0, 1.0);
        assert!((free_over_all_beams(&c, &scan, 0.7, 0.0) - 0.793).abs() < 1e-4);
        let l = limit(&c, &scan, 0.7, 0.0);
        assert!(!l.intervened && l.v == 0.7, "{l:?}");
        // ... at 0.6 m: free 0.393, v = 0.6 (sqrt(0.0625 + 1.1433) - 0.25) = 0.6 x 0.8480 = 0.5088.
        let l = limit(&c, &one_return(0.0, 0.6), 0.7, 0.0);
        assert!(l.intervened && (l.v - 0.5088).abs() < 1e-3, "{l:?}");
        // Turning, the robot slows as much as that arc needs, and stays on it.
        let l = limit(&c, &one_return(0.0, 0.6), 0.7, 0.3);
        assert!(l.intervened && l.v > 0.5088 && l.v < 0.7, "{l:?}");
        assert!((l.omega / l.v - 0.3 / 0.7).abs() < 1e-5, "the arc is kept");
        // A return 0.3 m to the side of the path is not in the way.
        let l = limit(&c, &one_return(FRAC_PI_2, 0.3), 0.7, 0.0);
        assert!(!l.intervened && l.free == f32::INFINITY);
        // With the laser 0.13 m ahead, a return read at 0.87 m is 1.0 m from the centre.
        let mounted = limit(&SafetyConfig::KOBUKI, &one_return(0.0, 0.87), 0.7, 0.0);
        assert!((mounted.free - 0.793).abs() < 1e-4, "{mounted:?}");
    }

    #[test]
    fn on_an_arc_the_contact_comes_from_the_law_of_cosines() {
        // Left turn of radius 1 m (v 0.5, omega 0.5): a return at the arc's point a quarter
        // turn on, (1, 1), is first touched when the centre is R = 0.207 m short of it, at
        // angle pi/2 - 2 asin(R / 2) = 1.36365 rad: 1.36365 m of arc.
        let c = CENTRED;
        let p = [1.0f32, 1.0];
        let s = free_arc(p, Some(1.0), c.radius);
        let expected = FRAC_PI_2 - 2.0 * libm::asinf(c.radius / 2.0);
        assert!((s - expected).abs() < 1e-4, "{s} vs {expected}");
        // The mirror image for a right turn.
        assert!((free_arc([1.0, -1.0], Some(-1.0), c.radius) - expected).abs() < 1e-4);
        // The same point is out of the way of a right turn, and of a straight drive.
        assert_eq!(free_arc(p, Some(-1.0), c.radius), f32::INFINITY);
        assert_eq!(free_arc(p, None, c.radius), f32::INFINITY);
        // Through the scan: beam at 45 deg, sqrt(2) m.
        let scan = one_return(PI / 4.0, core::f32::consts::SQRT_2);
        assert!((free_over_all_beams(&c, &scan, 0.5, 0.5) - expected).abs() < 2e-3);
    }

    /// The first arc length at which the centre, stepped along the arc in f64 every 0.1 mm,
    /// comes within `radius` of p (up to half a turn, or 20 m straight).
    fn stepped(p: [f32; 2], r: Option<f32>, radius: f32) -> f32 {
        let (px, py, rr) = (f64::from(p[0]), f64::from(p[1]), f64::from(radius));
        let ds = 1e-4;
        let limit = r.map_or(20.0, |r| core::f64::consts::PI * libm::fabs(f64::from(r)));
        let mut s = 0.0;
        while s <= limit {
            let (x, y) = match r {
                None => (s, 0.0),
                Some(r) => {
                    let r = f64::from(r);
                    let theta = s / r;
                    (r * libm::sin(theta), r * (1.0 - libm::cos(theta)))
                }
            };
            if libm::hypot(px - x, py - y) <= rr {
                return s as f32;
            }
            s += ds;
        }
        f32::INFINITY
    }

    #[test]
    fn free_arcs_match_stepping_along_the_arc() {
        let radius = SafetyConfig::KOBUKI.radius;
        let mut checked = 0;
        for i in 0..25 {
            for j in 0..25 {
                let p = [-1.0 + 0.13 * i as f32, -1.5 + 0.125 * j as f32];
                for r in [None, Some(0.8), Some(-1.7), Some(3.0), Some(-0.4)] {
                    let (got, want) = (free_arc(p, r, radius), stepped(p, r, radius));
                    if want.is_infinite() {
                        assert!(got.is_infinite() || got > 3.0, "{p:?} {r:?}: {got} vs never");
                    } else {
                        assert!((got - want).abs() < 2e-3, "{p:?} {r:?}: {got} vs {want}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 250, "{checked}");
    }

    /// The free arc over every beam, without the reach shortcut.
    fn free_over_all_beams(c: &SafetyConfig, scan: &[f32], v: f32, omega: f32) -> f32 {
        let curvature = omega / v;
        let r = if libm::fabsf(curvature) < 1e-3 { None } else { Some(1.0 / curvature) };
        let mut free = f32::INFINITY;
        for (k, &range) in scan.iter().enumerate() {
            if range.is_finite() && range > HOKUYO_ERROR_CODE_LIMIT_M {
                let angle = c.first_beam + k as f32 * c.increment;
                let x = c.laser_offset + range * libm::cosf(angle);
                let p =
                    if v < 0.0 { [-x, range * libm::sinf(angle)] } else { [x, range * libm::sinf(angle)] };
                free = free.min(free_arc(p, r, c.radius));
            }
        }
        free
    }

    #[test]
    fn skipping_far_returns_changes_no_command() {
        // Rooms of random walls: ranges 0.1-4 m, smooth along the scan.
        let c = SafetyConfig::KOBUKI;
        let mut state = 12345u32;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32
        };
        for _ in 0..200 {
            let (base, wave, phase) = (0.1 + 3.0 * next(), 1.5 * next(), 6.0 * next());
            let scan: [f32; BEAMS] =
                core::array::from_fn(|k| (base + wave * libm::sinf(k as f32 * 0.01 + phase)).max(0.05));
            let (v, omega) = (1.4 * next() - 0.4, 3.0 * next() - 1.5);
            let l = limit(&c, &scan, v, omega);
            let allowed = c.speed_for(free_over_all_beams(&c, &scan, v, omega));
            let expected = libm::fabsf(v).min(allowed);
            assert!((libm::fabsf(l.v) - expected).abs() < 1e-5, "v {v} omega {omega}: {l:?} vs {expected}");
        }
    }

    #[test]
    fn turning_in_place_is_free_reversing_looks_behind_and_bad_scans_stop() {
        let c = CENTRED;
        let scan = one_return(0.0, 0.25);
        let l = limit(&c, &scan, 0.0, 1.5);
        assert_eq!((l.v, l.omega, l.intervened), (0.0, 1.5, false));
        // Forward into a return 0.25 m ahead: contact after 0.043 m, below the margin: stop.
        let l = limit(&c, &scan, 0.3, 0.0);
        assert_eq!((l.v, l.intervened), (0.0, true));
        // Backwards, that return is not in the way. One at 130 deg (behind, left) 0.3 m away
        // lies 0.2298 m off the axis, clear of the 0.207 m footprint; at 0.25 m it is 0.1915 m
        // off and 0.1607 m back: contact after 0.1607 - sqrt(0.207^2 - 0.1915^2) = 0.0821 m,
        // 0.0321 m beyond the margin: v = 0.6 (sqrt(0.0625 + 0.1070) - 0.25) = 0.0970 m/s.
        assert!(!limit(&c, &scan, -0.2, 0.0).intervened);
        let behind = 130f32.to_radians();
        assert!(!limit(&c, &one_return(behind, 0.3), -0.2, 0.0).intervened);
        let l = limit(&c, &one_return(behind, 0.25), -0.2, 0.0);
        assert!(l.intervened && (l.v + 0.0970).abs() < 2e-3, "{l:?}");
        // Nothing allowed while turning: the turn goes on in place.
        let l = limit(&c, &one_return(0.0, 0.25), 0.3, 0.8);
        assert_eq!((l.v, l.omega, l.intervened), (0.0, 0.8, true));
        // A tenth of the beams invalid is tolerated; more stops translation, not rotation.
        let mut scan = [f32::INFINITY; BEAMS];
        scan[..108].fill(f32::NAN);
        assert!(!limit(&c, &scan, 0.5, 0.2).intervened);
        scan[108] = 0.003; // an error code
        let l = limit(&c, &scan, 0.5, 0.2);
        assert_eq!((l.v, l.omega, l.intervened), (0.0, 0.2, true));
        assert_eq!(limit(&c, &scan, 0.0, 0.5).omega, 0.5);
        // A non-finite command is a stop.
        assert_eq!(limit(&c, &[f32::INFINITY; BEAMS], f32::NAN, 0.0).v, 0.0);
    }
}
