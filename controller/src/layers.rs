//! The layers between the policy's action and the base command, in the order the controller
//! runs them: the deadlock [`escape`](crate::escape) (noise while the robot is stuck), the
//! Kobuki's speed limits, then the laser [`safety`](crate::safety) field, which therefore has
//! the last word over every command that moves the robot.
//!
//! [`Controller`](crate::Controller) runs them on the real scan; the simulator's evaluation
//! (`trainer eval --safety-field --escape`) and the HIL's reference run the same code, so that
//! a simulated episode sees exactly what the firmware would send.

use crate::escape::{Escape, EscapeConfig, EscapeConfigError};
use crate::safety::{self, Limited, SafetyConfig};
use policy_core::robot;

/// The largest commanded speeds, m/s and rad/s: the Kobuki's rated speeds.
const MAX_LINEAR: f32 = robot::MAX_LINEAR as f32;
const MAX_ANGULAR: f32 = robot::MAX_ANGULAR as f32;

/// The command after every layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layered {
    /// Linear speed to send, m/s.
    pub v: f32,
    /// Angular speed to send, rad/s.
    pub omega: f32,
    /// Whether the deadlock escape added noise.
    pub escaping: bool,
    /// What the safety field did, when it is on.
    pub safety: Option<Limited>,
}

impl Layered {
    /// Whether the safety field changed the command.
    pub fn limited(&self) -> bool {
        self.safety.is_some_and(|s| s.intervened)
    }
}

/// Which layers run, with their state.
#[derive(Clone, Debug, PartialEq)]
pub struct Layers {
    escape: Option<Escape>,
    safety_field: Option<SafetyConfig>,
}

impl Layers {
    /// Both off: the policy's command, within the Kobuki's speeds.
    pub const OFF: Layers = Layers { escape: None, safety_field: None };

    /// The given layers; an escape configuration that cannot be used is refused.
    pub fn new(
        escape: Option<EscapeConfig>,
        safety_field: Option<SafetyConfig>,
    ) -> Result<Self, EscapeConfigError> {
        Ok(Layers { escape: escape.map(Escape::new).transpose()?, safety_field })
    }

    /// The firmware's default: the Kobuki's escape ([`EscapeConfig::KOBUKI`]) and field
    /// ([`SafetyConfig::KOBUKI`]).
    pub fn kobuki() -> Self {
        Layers { escape: Escape::new(EscapeConfig::KOBUKI).ok(), safety_field: Some(SafetyConfig::KOBUKI) }
    }

    /// Replaces the escape (`None`: off); refused, leaving it as it was, if it cannot be used.
    pub fn set_escape(&mut self, escape: Option<EscapeConfig>) -> Result<(), EscapeConfigError> {
        self.escape = escape.map(Escape::new).transpose()?;
        Ok(())
    }

    /// Replaces the safety field (`None`: off).
    pub fn set_safety_field(&mut self, field: Option<SafetyConfig>) {
        self.safety_field = field;
    }

    /// Starts the escape's history and noise over: for a new goal.
    pub fn reset(&mut self) {
        if let Some(escape) = &mut self.escape {
            escape.reset();
        }
    }

    /// The command to send for the policy's (v, omega), given the whole scan.
    pub fn apply(&mut self, scan: &[f32], v: f32, omega: f32) -> Layered {
        let (mut v, mut omega, mut escaping) = (v, omega, false);
        if let Some(escape) = &mut self.escape {
            let escaped = escape.perturb(v, omega);
            (v, omega, escaping) = (escaped.v, escaped.omega, escaped.escaping);
        }
        let (v, omega) = (v.clamp(-MAX_LINEAR, MAX_LINEAR), omega.clamp(-MAX_ANGULAR, MAX_ANGULAR));
        let layered = match &self.safety_field {
            Some(field) => {
                let limited = safety::limit(field, scan, v, omega);
                Layered { v: limited.v, omega: limited.omega, escaping, safety: Some(limited) }
            }
            None => Layered { v, omega, escaping, safety: None },
        };
        if let Some(escape) = &mut self.escape {
            escape.record(layered.v, layered.omega);
        }
        layered
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clear 1080-beam scan but for a wall `d` m ahead of the laser across the frontal beams.
    fn wall_at(d: f32) -> [f32; 1080] {
        let mut scan = [30.0f32; 1080];
        for (k, r) in scan.iter_mut().enumerate() {
            let angle = -0.75 * core::f32::consts::PI + k as f32 * core::f32::consts::PI / 720.0;
            if libm::cosf(angle) > 0.1 {
                *r = d / libm::cosf(angle);
            }
        }
        scan
    }

    fn wall_ahead() -> [f32; 1080] {
        wall_at(0.5)
    }

    #[test]
    fn off_passes_the_command_on_within_the_kobuki_speeds() {
        let mut layers = Layers::OFF;
        let scan = wall_ahead();
        let out = layers.apply(&scan, 0.3, -0.2);
        assert_eq!(out, Layered { v: 0.3, omega: -0.2, escaping: false, safety: None });
        let out = layers.apply(&scan, 0.9, -4.0);
        assert_eq!((out.v, out.omega), (0.7, -core::f32::consts::PI));
    }

    #[test]
    fn the_field_comes_after_the_escape_so_noise_never_passes_it() {
        // Standing still in front of a wall 0.5 m ahead of the laser, with an escape whose
        // noise is straight (omega std 0) and large (v std 1 m/s). Straight ahead the
        // footprint (radius 0.207 m, the laser 0.13 m ahead of the centre) touches the wall
        // after 0.423 m; stopping within that at 0.6 m/s^2 with 0.25 s to react and a 0.05 m
        // margin allows 0.6 (sqrt(0.25^2 + 2 (0.423 - 0.05) / 0.6) - 0.25) = 0.5356 m/s.
        let scan = wall_ahead();
        let noisy = EscapeConfig { noise_std: [1.0, 0.0], ..EscapeConfig::KOBUKI };
        let mut layers = Layers::new(Some(noisy), Some(SafetyConfig::KOBUKI)).unwrap();
        let (mut escaped, mut limited) = (0, 0);
        for _ in 0..400 {
            let out = layers.apply(&scan, 0.0, 0.0);
            escaped += usize::from(out.escaping);
            limited += usize::from(out.limited());
            assert!(out.v <= 0.5356 + 1e-3, "{out:?}");
        }
        assert!(escaped > 100 && limited > 10, "{escaped} {limited}");
    }

    #[test]
    fn a_robot_the_field_holds_while_the_policy_pushes_on_gets_the_escape() {
        // The wall 0.1 m ahead of the laser: the footprint's front is 0.023 m from it, inside
        // the 0.05 m margin, so the field allows no speed at all, and the policy's 0.3 m/s
        // straight on becomes a stop. The escape sees the stops it sent, not the 0.3 m/s asked.
        let scan = wall_at(0.1);
        let mut layers = Layers::kobuki();
        let out: [Layered; 11] = core::array::from_fn(|_| layers.apply(&scan, 0.3, 0.0));
        assert!(out[..10].iter().all(|o| (o.v, o.omega, o.escaping) == (0.0, 0.0, false)), "{out:?}");
        assert!(out[10].escaping && out[10].limited());
    }

    #[test]
    fn reset_and_bad_escape_parameters() {
        let scan = [30.0f32; 1080];
        let mut layers = Layers::new(Some(EscapeConfig::KOBUKI), None).unwrap();
        let first: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, 0.0, 0.0));
        assert!(first[10].escaping && !first[9].escaping);
        layers.reset();
        let again: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, 0.0, 0.0));
        assert_eq!(first, again);
        let bad = EscapeConfig { window: 0, ..EscapeConfig::KOBUKI };
        assert_eq!(Layers::new(Some(bad), None).unwrap_err(), EscapeConfigError::Window);
        assert_eq!(layers.set_escape(Some(bad)), Err(EscapeConfigError::Window));
        // Refused: the escape it had is still there.
        layers.reset();
        let kept: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, 0.0, 0.0));
        assert_eq!(kept, first);
    }
}
