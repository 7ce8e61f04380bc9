//! Wheel odometry from the encoder ticks of [`BasicSensorData`], as the
//! reference driver's `DiffDrive::update` computes it and `kobuki_node` composes it
//! (`docs/kobuki-protocol.md` §4), in `f32` with libm.
//!
//! Per feedback packet:
//!
//! ```text
//! dL, dR  = (i16)(current - last)                       wrap-safe tick deltas
//! dphi    = TICK_TO_RAD * d                             wheel angle increments
//! ds      = r (dphi_L + dphi_R) / 2                     r = 0.035 m
//! dtheta  = wrap_angle(r (dphi_R - dphi_L) / b)         b = 0.23 m
//! pose:   x += cos(theta) ds, y += sin(theta) ds, theta = wrap(theta + dtheta)   (old heading)
//! if timestamp changed: dt = (i16)(ts - last_ts) / 1000 s; wheel rates = dphi / dt
//! rates   = (ds / dt, dtheta / dt) with the latest dt
//! ```
//!
//! Deviations from the reference, all at the start of a stream: the reference keeps its "first
//! call" flags in function-level statics and never initialises `last_timestamp`, so its first
//! dt is garbage. Here the first update only sets the baseline (zero motion) and no rate is
//! reported until a second, different timestamp has given a real dt.
//!
//! As in the reference, a dt from a timestamp that ran backwards (a jump of 32.768 s or more,
//! or a reboot of the base) is used as it is; a reboot also resets the encoders, which shows as
//! one large bogus step. Detecting that is the caller's job (e.g. a step longer than the
//! wheels can travel in dt).

use core::f32::consts::PI;

use super::feedback::BasicSensorData;

/// Radians of wheel rotation per encoder tick. The reference writes the float literal
/// `0.002436916871363930187454f`, so this `f32` is bit-identical to the value it uses
/// (2 pi / (52 * 6545 / 132) = 0.00243691737835 exactly; relative difference 2.5e-7, §4.1).
// The reference's literal verbatim, so that the two are visibly the same number.
#[allow(clippy::excessive_precision)]
pub const TICK_TO_RAD: f32 = 0.002_436_916_871_363_930_187_454;

/// Wheel radius, metres (`wheel_radius(0.035)`).
pub const WHEEL_RADIUS_M: f32 = 0.035;

/// Wheel base (distance between the wheels), metres (`bias(0.23)`).
pub const WHEEL_BASE_M: f32 = 0.23;

/// Encoder ticks per wheel revolution: 52 * 6545 / 132 = 2578.33 (§4.1).
pub const TICKS_PER_REVOLUTION: f32 = 52.0 * 6545.0 / 132.0;

/// Ticks per radian of wheel rotation: 1 / [`TICK_TO_RAD`] = 410.35.
pub const TICKS_PER_RADIAN: f32 = 1.0 / TICK_TO_RAD;

/// Metres of wheel travel per tick: [`TICK_TO_RAD`] * r = 8.5292e-5 (doc:
/// 0.000085292090497737556558).
pub const TICK_TO_M: f32 = TICK_TO_RAD * WHEEL_RADIUS_M;

/// Ticks per metre of wheel travel: 11724.42 (doc: 11724.4166).
pub const TICKS_PER_METRE: f32 = 1.0 / TICK_TO_M;

/// Signed ticks from `last` to `current` across the 16-bit wrap:
/// `(short)((current - last) & 0xFFFF)`. 65530 -> 4 is +10; 4 -> 65530 is -10.
pub const fn tick_delta(current: u16, last: u16) -> i16 {
    current.wrapping_sub(last) as i16
}

/// `ecl::wrap_angle`: an angle in [-pi, pi] is returned unchanged, any other is wrapped with
/// `fmod`. NaN and infinities give NaN.
pub fn wrap_angle(angle: f32) -> f32 {
    if (-PI..=PI).contains(&angle) {
        angle
    } else if angle < 0.0 {
        libm::fmodf(angle - PI, 2.0 * PI) + PI
    } else {
        libm::fmodf(angle + PI, 2.0 * PI) - PI
    }
}

/// A planar pose in the odometry frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose2D {
    /// Metres.
    pub x: f32,
    /// Metres.
    pub y: f32,
    /// Radians, in [-pi, pi].
    pub heading: f32,
}

impl Pose2D {
    /// `ecl::extend_pose` with a robot-frame step (ds, 0, dtheta): an Euler step at the **old**
    /// heading, then the heading is advanced and wrapped.
    pub fn extend(&mut self, ds: f32, dtheta: f32) {
        let (s, c) = libm::sincosf(self.heading);
        self.x += c * ds;
        self.y += s * ds;
        self.heading = wrap_angle(self.heading + dtheta);
    }
}

/// The pose increment of one update, robot frame (`DiffDrive::update`'s `pose_update`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseUpdate {
    /// Forward travel, metres.
    pub ds: f32,
    /// Heading change, radians (wrapped).
    pub dtheta: f32,
}

/// Velocities over the last timestamp interval (`pose_update_rates`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Twist {
    /// Forward speed, m/s.
    pub v: f32,
    /// Yaw rate, rad/s.
    pub omega: f32,
}

/// The result of one [`Odometry::update`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OdometryStep {
    /// Left ticks since the previous update (0 on the first).
    pub left_ticks: i16,
    /// Right ticks since the previous update.
    pub right_ticks: i16,
    /// The robot-frame increment.
    pub update: PoseUpdate,
    /// The time base of the rates, seconds: the latest dt (kept when the timestamp did not
    /// change, as in the reference); `None` until one is known.
    pub dt: Option<f32>,
    /// `update / dt`; `None` until a dt is known.
    pub rates: Option<Twist>,
}

/// The odometry state: last encoder readings, the composed pose, wheel angles and rates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Odometry {
    last_ticks: Option<(u16, u16)>,
    last_timestamp: Option<u16>,
    dt: Option<f32>,
    /// Accumulated signed ticks per wheel (left, right); wheel angles are derived from these
    /// so that they do not lose resolution as they grow (an f32 sum would after ~10^4 rad).
    total_ticks: (i64, i64),
    wheel_rates: (f32, f32),
    pose: Pose2D,
}

impl Odometry {
    /// Odometry at the origin, waiting for its first reading.
    pub const fn new() -> Self {
        Odometry {
            last_ticks: None,
            last_timestamp: None,
            dt: None,
            total_ticks: (0, 0),
            wheel_rates: (0.0, 0.0),
            pose: Pose2D { x: 0.0, y: 0.0, heading: 0.0 },
        }
    }

    /// Feeds one packet's timestamp and encoder readings; updates and returns the step.
    pub fn update(&mut self, timestamp_ms: u16, left_encoder: u16, right_encoder: u16) -> OdometryStep {
        let (left_ticks, right_ticks) = match self.last_ticks {
            Some((l, r)) => (tick_delta(left_encoder, l), tick_delta(right_encoder, r)),
            None => (0, 0),
        };
        self.last_ticks = Some((left_encoder, right_encoder));
        self.total_ticks = (
            self.total_ticks.0.saturating_add(i64::from(left_ticks)),
            self.total_ticks.1.saturating_add(i64::from(right_ticks)),
        );

        let dphi_left = TICK_TO_RAD * f32::from(left_ticks);
        let dphi_right = TICK_TO_RAD * f32::from(right_ticks);
        // ecl::DifferentialDriveKinematics::poseUpdateFromWheelDifferential.
        let ds = WHEEL_RADIUS_M * (dphi_left + dphi_right) / 2.0;
        let dtheta = wrap_angle(WHEEL_RADIUS_M * (dphi_right - dphi_left) / WHEEL_BASE_M);
        let update = PoseUpdate { ds, dtheta };

        match self.last_timestamp {
            Some(last) if last != timestamp_ms => {
                // Non-zero: the timestamps differ, so the i16 delta is not 0.
                let dt = f32::from(tick_delta(timestamp_ms, last)) / 1000.0;
                self.dt = Some(dt);
                self.wheel_rates = (dphi_left / dt, dphi_right / dt);
            }
            // Unchanged timestamp: the reference keeps the previous dt and wheel rates.
            Some(_) => {}
            None => {}
        }
        self.last_timestamp = Some(timestamp_ms);

        self.pose.extend(ds, dtheta);
        let rates = self.dt.map(|dt| Twist { v: ds / dt, omega: dtheta / dt });
        OdometryStep { left_ticks, right_ticks, update, dt: self.dt, rates }
    }

    /// [`update`](Self::update) from a basic sensor data sub-payload.
    pub fn update_from(&mut self, data: &BasicSensorData) -> OdometryStep {
        self.update(data.timestamp_ms, data.left_encoder, data.right_encoder)
    }

    /// The composed pose.
    pub fn pose(&self) -> Pose2D {
        self.pose
    }

    /// Replaces the pose (e.g. a reset of the odometry frame); keeps the encoder baseline.
    pub fn set_pose(&mut self, pose: Pose2D) {
        self.pose = Pose2D { heading: wrap_angle(pose.heading), ..pose };
    }

    /// Overwrites the heading, as `kobuki_node` does with the gyro heading when
    /// `use_imu_heading` is set (its default): call after each [`update`](Self::update) with
    /// the [`Inertia`](super::Inertia) heading minus its first reading.
    pub fn set_heading(&mut self, heading: f32) {
        self.pose.heading = wrap_angle(heading);
    }

    /// Wheel joint angles (left, right), radians since the first update.
    pub fn wheel_angles(&self) -> (f32, f32) {
        (TICK_TO_RAD * self.total_ticks.0 as f32, TICK_TO_RAD * self.total_ticks.1 as f32)
    }

    /// Wheel angular rates (left, right), rad/s, over the latest timestamp interval (0 until
    /// one is known).
    pub fn wheel_rates(&self) -> (f32, f32) {
        self.wheel_rates
    }
}
