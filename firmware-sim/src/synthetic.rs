//! Random scans with walls: a rectangular room with rotated boxes and round pillars, and a
//! Hokuyo UTM-30LX (1080 beams, 270 deg, 0.13 m ahead of the robot centre) ray-cast against
//! them analytically in f64. These are the "realistic observations" on which the int8 path is
//! judged until the simulator can record real episodes.

use policy_core::robot::laser;
use policy_core::{Action, Target};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Beams of the UTM-30LX in ROS order.
pub const BEAMS: usize = laser::BEAMS;
/// Angle of beam 0, radians (-135 deg).
const ANGLE_MIN: f64 = laser::ANGLE_MIN;
/// Angle between beams, radians (0.25 deg).
const ANGLE_INCREMENT: f64 = laser::ANGLE_INCREMENT;
/// The laser sits 0.13 m ahead of the robot centre.
const LASER_OFFSET: f64 = laser::OFFSET;
/// Beyond its guaranteed range a beam that hits nothing reads +inf (REP 117 "no return").
const RANGE_LIMIT: f64 = laser::MAX_RANGE;

/// A line segment in the plane.
#[derive(Clone, Copy, Debug)]
struct Segment {
    a: [f64; 2],
    b: [f64; 2],
}

/// A disc in the plane.
#[derive(Clone, Copy, Debug)]
struct Disc {
    centre: [f64; 2],
    radius: f64,
}

/// A room: walls and obstacles.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    segments: Vec<Segment>,
    discs: Vec<Disc>,
    boxes: Vec<[[f64; 2]; 4]>,
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

impl Scene {
    /// A random room of 4-16 m sides with 0-8 boxes and 0-6 pillars.
    pub fn random(rng: &mut impl Rng) -> Self {
        let (w, h) = (rng.random_range(4.0..16.0), rng.random_range(4.0..16.0));
        let mut scene = Scene::default();
        scene.add_polygon(&[[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]);
        for _ in 0..rng.random_range(0..=8) {
            let (cx, cy) = (rng.random_range(0.0..w), rng.random_range(0.0..h));
            let (hx, hy) = (rng.random_range(0.1..1.0), rng.random_range(0.1..1.0));
            let yaw: f64 = rng.random_range(0.0..PI);
            let (s, c) = yaw.sin_cos();
            let corner = |dx: f64, dy: f64| [cx + c * dx - s * dy, cy + s * dx + c * dy];
            let b = [corner(-hx, -hy), corner(hx, -hy), corner(hx, hy), corner(-hx, hy)];
            scene.add_polygon(&b);
            scene.boxes.push(b);
        }
        for _ in 0..rng.random_range(0..=6) {
            let centre = [rng.random_range(0.0..w), rng.random_range(0.0..h)];
            scene.discs.push(Disc { centre, radius: rng.random_range(0.1..0.6) });
        }
        scene
    }

    fn add_polygon(&mut self, corners: &[[f64; 2]]) {
        for (i, &a) in corners.iter().enumerate() {
            self.segments.push(Segment { a, b: corners[(i + 1) % corners.len()] });
        }
    }

    /// Whether `p` lies inside an obstacle.
    pub fn is_blocked(&self, p: [f64; 2]) -> bool {
        let in_disc = self.discs.iter().any(|d| (p[0] - d.centre[0]).hypot(p[1] - d.centre[1]) <= d.radius);
        let in_box = self.boxes.iter().any(|b| {
            (0..4).all(|i| {
                let (a, c) = (b[i], b[(i + 1) % 4]);
                cross([c[0] - a[0], c[1] - a[1]], [p[0] - a[0], p[1] - a[1]]) >= 0.0
            })
        });
        in_disc || in_box
    }

    /// Distance from `origin` along the unit vector `dir` to the first surface (or the limit).
    pub fn cast(&self, origin: [f64; 2], dir: [f64; 2]) -> f64 {
        let mut nearest = RANGE_LIMIT;
        for s in &self.segments {
            let e = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
            let denom = cross(dir, e);
            if denom.abs() < 1e-12 {
                continue;
            }
            let w = [s.a[0] - origin[0], s.a[1] - origin[1]];
            let t = cross(w, e) / denom;
            let u = cross(w, dir) / denom;
            if t > 0.0 && (0.0..=1.0).contains(&u) {
                nearest = nearest.min(t);
            }
        }
        for d in &self.discs {
            let m = [origin[0] - d.centre[0], origin[1] - d.centre[1]];
            let b = m[0] * dir[0] + m[1] * dir[1];
            let c = m[0] * m[0] + m[1] * m[1] - d.radius * d.radius;
            let disc = b * b - c;
            if disc >= 0.0 {
                let t = -b - disc.sqrt();
                if t > 0.0 {
                    nearest = nearest.min(t);
                }
            }
        }
        nearest
    }

    /// The scan of a robot whose centre is at `pose` = (x, y, heading).
    pub fn scan(&self, pose: [f64; 3]) -> Vec<f32> {
        let [x, y, heading] = pose;
        let origin = [x + LASER_OFFSET * heading.cos(), y + LASER_OFFSET * heading.sin()];
        (0..BEAMS)
            .map(|i| {
                let angle = heading + ANGLE_MIN + ANGLE_INCREMENT * i as f64;
                let r = self.cast(origin, [angle.cos(), angle.sin()]);
                if r >= RANGE_LIMIT { f32::INFINITY } else { r as f32 }
            })
            .collect()
    }
}

/// One synthetic sample: a scan, a target in the robot frame and the previous command.
#[derive(Clone, Debug)]
pub struct Sample {
    /// 1080 ranges, metres.
    pub scan: Vec<f32>,
    /// Target, robot frame.
    pub target: Target,
    /// The command sent in the period before (read only by a policy whose observation has
    /// `previous_command`).
    pub previous: Action,
}

/// Added to the seed for the previous commands' stream, so that the scans and targets of a
/// seed do not depend on whether commands are drawn.
const COMMAND_STREAM: u64 = 0xC0DE_0F0F;

/// `count` samples from `seed`: a new room every 10 samples, the robot placed uniformly in free
/// space with a uniform heading, the target at a uniform bearing and a distance of 0.1-12 m,
/// the previous command uniform over v in [-0.2, 0.9] m/s and omega in [-pi/2, pi/2] rad/s
/// (the widest policy ranges, `trainer/src/architecture.rs`) from a stream of its own.
pub fn samples(count: usize, seed: u64) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut commands = ChaCha8Rng::seed_from_u64(seed ^ COMMAND_STREAM);
    let mut scene = Scene::default();
    (0..count)
        .map(|i| {
            if i % 10 == 0 {
                scene = Scene::random(&mut rng);
            }
            let pose = loop {
                let p = [rng.random_range(0.3..16.0), rng.random_range(0.3..16.0)];
                let inside_room =
                    scene.cast(p, [1.0, 0.0]) < RANGE_LIMIT && scene.cast(p, [-1.0, 0.0]) < RANGE_LIMIT;
                if inside_room && !scene.is_blocked(p) {
                    break [p[0], p[1], rng.random_range(-PI..PI)];
                }
            };
            let (distance, bearing) = (rng.random_range(0.1..12.0f64), rng.random_range(-PI..PI));
            let target =
                Target { x: (distance * bearing.cos()) as f32, y: (distance * bearing.sin()) as f32 };
            let previous = Action {
                v: commands.random_range(-0.2..0.9),
                omega: commands.random_range(-core::f32::consts::FRAC_PI_2..core::f32::consts::FRAC_PI_2),
            };
            Sample { scan: scene.scan(pose), target, previous }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_square_room_gives_analytic_distances() {
        let mut scene = Scene::default();
        scene.add_polygon(&[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]);
        // Robot centre at (2 - 0.13, 2) facing +x: the laser sits at the room's centre.
        let scan = scene.scan([2.0 - LASER_OFFSET, 2.0, 0.0]);
        assert!((scan[540] - 2.0).abs() < 1e-5); // straight ahead
        assert!((scan[180] - 2.0).abs() < 1e-5); // -90 deg
        assert!((scan[900] - 2.0).abs() < 1e-5); // +90 deg
        assert!((scan[360] - 2.0 * 2f32.sqrt()).abs() < 1e-4); // -45 deg, the corner
    }

    #[test]
    fn pillar_in_front_is_seen_at_its_surface() {
        let mut scene = Scene::default();
        scene.discs.push(Disc { centre: [3.0, 0.0], radius: 0.5 });
        let scan = scene.scan([0.0, 0.0, 0.0]);
        assert!((f64::from(scan[540]) - (2.5 - LASER_OFFSET)).abs() < 1e-5);
        assert!(scan[0].is_infinite());
    }

    #[test]
    fn samples_are_reproducible() {
        let (a, b) = (samples(3, 9), samples(3, 9));
        assert_eq!(a[2].scan, b[2].scan);
        assert!(a.iter().all(|s| s.scan.len() == BEAMS && s.scan.iter().all(|&r| r > 0.0)));
    }
}
