//! A virtual Kobuki: it takes base control commands in the Kobuki serial protocol, turns
//! (speed, radius) into wheel speeds, moves in the simulated world with the simulator's
//! collision rule, and streams basic-sensor-data feedback at 50 Hz with the encoders and the
//! bumper on contact (`docs/kobuki-protocol.md` §2.1, §3, §4).
//!
//! The feedback encoder here is written from the reference independently of the firmware's
//! decoder in `kobuki_protocol`, so that the SIL loop tests one against the other.

use navsim::sim::raycast::RayCaster;
use navsim::sim::robot::{Pose, drive_for};

/// Feedback period, ms: the base streams at 50 Hz (§3.1).
pub const FEEDBACK_PERIOD_MS: u64 = 20;
/// Wheel base (the driver's "bias"), m (§4.1).
pub const WHEEL_BASE: f64 = 0.23;
/// Encoder ticks per metre of wheel travel (§4.1: 11724.4166 ticks/m).
pub const TICKS_PER_METRE: f64 = 11_724.416_6;
/// Centre bumper bit of basic sensor data (§3.2).
const BUMPER_CENTRE: u8 = 0x02;

/// Wheel speeds (left, right) in mm/s for a base control (speed, radius), the model of how the
/// firmware interprets the pair (§2.1, "How the firmware interprets").
pub fn wheel_speeds(speed: i16, radius: i16) -> (f64, f64) {
    let s = f64::from(speed);
    let half = WHEEL_BASE * 1000.0 / 2.0;
    match radius {
        0 => (s, s),
        1 => (-s, s),
        r if r > 1 => (s * (f64::from(r) - half) / (f64::from(r) + half), s),
        r if r < -1 => (s, s * (f64::from(r) + half) / (f64::from(r) - half)),
        // -1 is undefined by the protocol (§2.1): the virtual base stands still.
        _ => (0.0, 0.0),
    }
}

/// Robot-centre (v m/s, omega rad/s) of wheel speeds in mm/s.
pub fn body_velocity((left, right): (f64, f64)) -> (f64, f64) {
    ((left + right) / 2000.0, (right - left) / 1000.0 / WHEEL_BASE)
}

/// XOR of `bytes` (the Kobuki checksum covers the length byte and the payload, §1.1).
fn xor(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, &b| a ^ b)
}

/// The virtual base.
#[derive(Clone, Debug)]
pub struct VirtualKobuki {
    /// Pose in the map frame.
    pub pose: Pose,
    /// The base control in force (speed mm/s, radius mm).
    pub command: (i16, i16),
    /// Encoder positions, fractional ticks (wrapped to u16 on the wire).
    encoders: (f64, f64),
    /// Whether the last move was refused (the bumper is pressed).
    pub stalled: bool,
    /// Whether the robot has stalled at least once.
    pub crashed: bool,
    next_feedback_ms: u64,
    /// Bytes for the controller.
    pub output: Vec<u8>,
}

impl VirtualKobuki {
    /// A base at rest at `pose`.
    pub fn new(pose: Pose) -> Self {
        VirtualKobuki {
            pose,
            command: (0, 0),
            encoders: (0.0, 0.0),
            stalled: false,
            crashed: false,
            next_feedback_ms: 0,
            output: Vec::new(),
        }
    }

    /// For every 20 ms period starting by `now_ms`: reports the state at its start (one
    /// feedback packet), then moves through it with the command in force.
    pub fn advance(&mut self, now_ms: u64, caster: &RayCaster) {
        while self.next_feedback_ms <= now_ms {
            self.feedback(self.next_feedback_ms);
            let wheels = wheel_speeds(self.command.0, self.command.1);
            let (v, omega) = body_velocity(wheels);
            let dt = FEEDBACK_PERIOD_MS as f64 / 1000.0;
            let motion = drive_for(caster, self.pose, v, omega, dt, 1);
            self.stalled = motion.stalled;
            self.crashed |= motion.stalled;
            if !motion.stalled {
                self.pose = motion.pose;
                self.encoders.0 += wheels.0 / 1000.0 * dt * TICKS_PER_METRE;
                self.encoders.1 += wheels.1 / 1000.0 * dt * TICKS_PER_METRE;
            }
            self.next_feedback_ms += FEEDBACK_PERIOD_MS;
        }
    }

    /// A feedback packet: basic sensor data only (ID 0x01, LEN 15, §3.2).
    fn feedback(&mut self, time_ms: u64) {
        let ticks = |t: f64| (t.floor().rem_euclid(65536.0) as u32 as u16).to_le_bytes();
        let mut data = Vec::with_capacity(15);
        data.extend_from_slice(&((time_ms % 65536) as u16).to_le_bytes());
        data.push(if self.stalled { BUMPER_CENTRE } else { 0 });
        data.push(0); // wheel drop
        data.push(0); // cliff
        data.extend_from_slice(&ticks(self.encoders.0));
        data.extend_from_slice(&ticks(self.encoders.1));
        data.extend_from_slice(&[0, 0, 0, 0]); // PWM left/right, buttons, charger
        data.push(160); // battery 16.0 V
        data.push(0); // over-current
        let mut body = vec![2 + data.len() as u8, 0x01, data.len() as u8];
        body.extend_from_slice(&data);
        let checksum = xor(&body);
        self.output.extend_from_slice(&[0xAA, 0x55]);
        self.output.extend_from_slice(&body);
        self.output.push(checksum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_radius_model_inverts_the_drivers_velocity_commands() {
        // The reference driver sends (v=0.3, w=0.7) as R = 428, S = 380 (§2.1): the outer
        // (right) wheel at 380 mm/s.
        let (l, r) = wheel_speeds(380, 428);
        let (v, w) = body_velocity((l, r));
        assert!((r - 380.0).abs() < 1e-9);
        assert!((v - 0.3).abs() < 0.002 && (w - 0.7).abs() < 0.005, "v {v} w {w}");
        // Pure rotation: S = 115 * w on the right wheel, radius +1.
        let (v, w) = body_velocity(wheel_speeds(115, 1));
        assert!(v.abs() < 1e-12 && (w - 1.0).abs() < 1e-9);
        assert_eq!(body_velocity(wheel_speeds(250, 0)), (0.25, 0.0));
    }

    #[test]
    fn feedback_packet_bytes() {
        let caster = RayCaster::new(navsim::sim::Grid::free(100, 100, 0.05, [-2.5, -2.5]));
        let mut base = VirtualKobuki::new([0.0, 0.0, 0.0]);
        base.command = (100, 0); // 0.1 m/s straight
        base.advance(20, &caster);
        // Two packets (t = 0 and t = 20 ms), 21 bytes each: AA 55 11 01 0F <15 data> checksum;
        // the second reports the first period's motion.
        assert_eq!(base.output.len(), 42);
        let second = &base.output[21..];
        assert_eq!(&second[..5], &[0xAA, 0x55, 0x11, 0x01, 0x0F]);
        assert_eq!(&second[5..7], &[20, 0], "timestamp 20 ms");
        // One period of 2 mm = 23.4 ticks on both wheels.
        assert_eq!(u16::from_le_bytes([second[10], second[11]]), 23);
        assert_eq!(second.iter().skip(2).fold(0, |a, &b| a ^ b), 0, "checksum");
    }
}
