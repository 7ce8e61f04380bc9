//! The safety supervisor: decides, every time it is asked, whether the base may move. It
//! always wins over the policy.
//!
//! Rules (the issue's, with the reference driver's timing):
//! - bumper pressed, a wheel dropped or a cliff sensed: stop, and hold the stop until a
//!   feedback packet reports all three clear (the latch keeps a second hazard arriving while
//!   the first holds from being forgotten; the robot resumes on the first all-clear packet);
//! - no feedback for more than [`FEEDBACK_TIMEOUT_MS`] (100 ms: the base streams at 50 Hz, so
//!   five packets are missing): stop, the odometry and the hazard sensors are stale;
//! - no scan for more than [`SCAN_TIMEOUT_MS`] (two control periods, 400 ms): stop, the policy
//!   would act on an old view of the world.

/// Longest feedback silence tolerated, ms.
pub const FEEDBACK_TIMEOUT_MS: u64 = 100;
/// Longest scan silence tolerated, ms: two 200 ms control periods.
pub const SCAN_TIMEOUT_MS: u64 = 400;

/// Why the supervisor stops the base. Several may hold at once; see [`Stops::bits`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stops {
    /// A bumper is (or was, until the next all-clear feedback) pressed.
    pub bumper: bool,
    /// A wheel drop sensor is (or was) triggered.
    pub wheel_drop: bool,
    /// A cliff sensor is (or was) triggered.
    pub cliff: bool,
    /// Feedback is older than [`FEEDBACK_TIMEOUT_MS`], or none has arrived.
    pub stale_feedback: bool,
    /// The scan is older than [`SCAN_TIMEOUT_MS`], or none has arrived.
    pub stale_scan: bool,
}

impl Stops {
    /// Whether the base must stand still.
    pub fn any(&self) -> bool {
        self.bumper || self.wheel_drop || self.cliff || self.stale_feedback || self.stale_scan
    }

    /// Bit 0 bumper, 1 wheel drop, 2 cliff, 3 stale feedback, 4 stale scan (the CAN status
    /// frame's safety byte).
    pub fn bits(&self) -> u8 {
        [self.bumper, self.wheel_drop, self.cliff, self.stale_feedback, self.stale_scan]
            .iter()
            .enumerate()
            .fold(0, |bits, (i, &on)| bits | (u8::from(on) << i))
    }
}

/// The hazard sensors of one feedback packet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Hazards {
    /// Any bumper pressed.
    pub bumper: bool,
    /// Any wheel dropped.
    pub wheel_drop: bool,
    /// Any cliff sensor triggered.
    pub cliff: bool,
}

/// The supervisor's memory: latched hazards and the last arrival times.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Supervisor {
    latched: Hazards,
    last_feedback_ms: Option<u64>,
    last_scan_ms: Option<u64>,
}

impl Supervisor {
    /// A valid feedback packet arrived at `now_ms` with these hazard sensors. Hazards latch;
    /// a packet with all three clear releases the latch.
    pub fn on_feedback(&mut self, now_ms: u64, hazards: Hazards) {
        self.last_feedback_ms = Some(now_ms);
        let clear = !(hazards.bumper || hazards.wheel_drop || hazards.cliff);
        self.latched = if clear {
            Hazards::default()
        } else {
            Hazards {
                bumper: self.latched.bumper || hazards.bumper,
                wheel_drop: self.latched.wheel_drop || hazards.wheel_drop,
                cliff: self.latched.cliff || hazards.cliff,
            }
        };
    }

    /// A complete, valid scan arrived at `now_ms`.
    pub fn on_scan(&mut self, now_ms: u64) {
        self.last_scan_ms = Some(now_ms);
    }

    /// The stops in force at `now_ms`.
    pub fn check(&self, now_ms: u64) -> Stops {
        let stale = |last: Option<u64>, limit: u64| last.is_none_or(|t| now_ms.saturating_sub(t) > limit);
        Stops {
            bumper: self.latched.bumper,
            wheel_drop: self.latched.wheel_drop,
            cliff: self.latched.cliff,
            stale_feedback: stale(self.last_feedback_ms, FEEDBACK_TIMEOUT_MS),
            stale_scan: stale(self.last_scan_ms, SCAN_TIMEOUT_MS),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(now: u64) -> Supervisor {
        let mut s = Supervisor::default();
        s.on_feedback(now, Hazards::default());
        s.on_scan(now);
        s
    }

    #[test]
    fn nothing_received_means_stop() {
        let s = Supervisor::default();
        let stops = s.check(0);
        assert!(stops.stale_feedback && stops.stale_scan && stops.any());
        assert_eq!(stops.bits(), 0b11000);
    }

    #[test]
    fn timeouts_are_strictly_after_the_limits() {
        let s = fresh(1000);
        assert!(!s.check(1100).any(), "100 ms of silence is still fresh");
        assert!(s.check(1101).stale_feedback);
        assert!(!s.check(1101).stale_scan);
        let mut s = fresh(1000);
        s.on_feedback(1390, Hazards::default());
        assert!(!s.check(1400).any());
        assert!(s.check(1401).stale_scan && !s.check(1401).stale_feedback);
    }

    #[test]
    fn hazards_latch_until_an_all_clear_packet() {
        let mut s = fresh(0);
        s.on_feedback(20, Hazards { bumper: true, ..Hazards::default() });
        assert!(s.check(20).bumper);
        s.on_feedback(40, Hazards { cliff: true, ..Hazards::default() });
        let stops = s.check(40);
        assert!(stops.bumper && stops.cliff, "the bumper stays latched while the cliff fires");
        assert_eq!(stops.bits(), 0b101);
        s.on_scan(50);
        s.on_feedback(60, Hazards::default());
        assert!(!s.check(60).any());
    }
}
