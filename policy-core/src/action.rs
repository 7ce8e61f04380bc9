//! The command a policy gives and the ranges its outputs map to: shared by the observation
//! (which may read the previous command back, [`crate::obs::ObsConfig::previous_command`]) and
//! by the weights header (which maps the output tanh onto them).

use serde::{Deserialize, Serialize};

/// A velocity command: the deterministic action (the mean of the trained Gaussian policy).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Action {
    /// Linear velocity, m/s.
    pub v: f32,
    /// Angular velocity, rad/s, counter-clockwise positive.
    pub omega: f32,
}

impl Action {
    /// Standing still: the command before the first period of an episode, and after any stop.
    pub const STOP: Action = Action { v: 0.0, omega: 0.0 };
}

/// Physical range of one action: the output tanh t in [-1, 1] becomes `lo + (hi - lo)(t + 1)/2`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionRange {
    /// Value at t = -1.
    pub lo: f32,
    /// Value at t = +1.
    pub hi: f32,
}

impl ActionRange {
    /// `lo + (hi - lo)(t + 1)/2`.
    pub fn denormalise(&self, t: f32) -> f32 {
        self.lo + (self.hi - self.lo) * (t + 1.0) * 0.5
    }

    /// The inverse of [`ActionRange::denormalise`], clamped to [-1, 1]: a value outside the
    /// range reads as its nearer end, a NaN as the middle (0), so the result is always finite.
    pub fn normalise(&self, value: f32) -> f32 {
        let t = 2.0 * (value - self.lo) / (self.hi - self.lo) - 1.0;
        if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) }
    }

    /// Whether both ends are finite and `lo < hi`.
    pub fn is_valid(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite() && self.lo < self.hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_inverts_denormalise_and_clamps() {
        let v = ActionRange { lo: 0.0, hi: 0.7 };
        // By hand: 0.35 m/s is the middle, 0.7 the top, 0 the bottom of [0, 0.7].
        for (value, t) in [(0.35, 0.0), (0.7, 1.0), (0.0, -1.0), (0.175, -0.5), (-0.2, -1.0), (2.0, 1.0)] {
            assert!((v.normalise(value) - t).abs() < 1e-6, "{value} -> {}", v.normalise(value));
        }
        for t in [-1.0, -0.3, 0.0, 0.8, 1.0] {
            assert!((v.normalise(v.denormalise(t)) - t).abs() < 1e-6);
        }
        assert_eq!(v.normalise(f32::NAN), 0.0);
        assert_eq!(v.normalise(f32::INFINITY), 1.0);
        assert!(!ActionRange { lo: 1.0, hi: 1.0 }.is_valid() && v.is_valid());
    }
}
