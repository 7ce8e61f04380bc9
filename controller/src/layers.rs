//! The layers between the policy's action and the base command, in the order the controller
//! runs them: the [`detour`](crate::detour) (boundary following while the robot gets no
//! closer to its target), the deadlock [`escape`](crate::escape) (noise on the policy's
//! commands while the robot is stuck), the Kobuki's speed limits, the laser
//! [`safety`](crate::safety) field, then the rear limit: the field and the rear limit
//! therefore have the last word over every command that moves the robot.
//!
//! **Rear limit.** The UTM-30LX does not see the 90 deg behind the robot, and nothing the
//! controller holds certifies that space free (it keeps no map and no memory of earlier
//! scans), so no command may drive into it: the linear speed is limited to zero from below.
//! Turning in place stays free, since a round footprint turning about its centre sweeps no
//! new space. A crash "reversing into something" cannot happen through these layers.
//!
//! [`Controller`](crate::Controller) runs them on the real scan; the simulator's evaluation
//! (`trainer eval`, whose `--layers` chooses them) and the HIL's reference run the same code, so that
//! a simulated episode sees exactly what the firmware would send.

pub mod selection;

pub use selection::LayerSelection;

use crate::detour::{Detour, DetourConfig, DetourConfigError};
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
    /// Whether the detour drove instead of the policy.
    pub detouring: bool,
    /// Whether the deadlock escape added noise.
    pub escaping: bool,
    /// What the safety field did, when it is on.
    pub safety: Option<Limited>,
    /// Whether the rear limit stopped a reversing command.
    pub reverse_limited: bool,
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
    detour: Option<Detour>,
    escape: Option<Escape>,
    safety_field: Option<SafetyConfig>,
    rear_limit: bool,
}

/// A layer configuration that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum LayersError {
    /// The detour's.
    Detour(DetourConfigError),
    /// The escape's.
    Escape(EscapeConfigError),
}

impl core::fmt::Display for LayersError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LayersError::Detour(e) => e.fmt(f),
            LayersError::Escape(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for LayersError {}

impl From<EscapeConfigError> for LayersError {
    fn from(e: EscapeConfigError) -> Self {
        LayersError::Escape(e)
    }
}

impl From<DetourConfigError> for LayersError {
    fn from(e: DetourConfigError) -> Self {
        LayersError::Detour(e)
    }
}

/// Which layers to run and with what parameters (`None`: off).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerConfig {
    /// The detour.
    pub detour: Option<DetourConfig>,
    /// The deadlock escape.
    pub escape: Option<EscapeConfig>,
    /// The laser safety field.
    pub safety_field: Option<SafetyConfig>,
    /// The rear limit.
    pub rear_limit: bool,
}

impl LayerConfig {
    /// Every layer off: the policy's command, within the Kobuki's speeds.
    pub const OFF: LayerConfig =
        LayerConfig { detour: None, escape: None, safety_field: None, rear_limit: false };

    /// The firmware's default: every layer on with the Kobuki's parameters.
    pub const KOBUKI: LayerConfig = LayerConfig {
        detour: Some(DetourConfig::KOBUKI),
        escape: Some(EscapeConfig::KOBUKI),
        safety_field: Some(SafetyConfig::KOBUKI),
        rear_limit: true,
    };
}

impl Layers {
    /// Every layer off: the policy's command, within the Kobuki's speeds.
    pub const OFF: Layers = Layers { detour: None, escape: None, safety_field: None, rear_limit: false };

    /// The layers of `config`; parameters that cannot be used are refused.
    pub fn with(config: LayerConfig) -> Result<Self, LayersError> {
        Ok(Layers {
            detour: config.detour.map(Detour::new).transpose()?,
            escape: config.escape.map(Escape::new).transpose()?,
            safety_field: config.safety_field,
            rear_limit: config.rear_limit,
        })
    }

    /// The escape and the field alone (no detour, no rear limit); an escape configuration
    /// that cannot be used is refused.
    pub fn new(
        escape: Option<EscapeConfig>,
        safety_field: Option<SafetyConfig>,
    ) -> Result<Self, EscapeConfigError> {
        Ok(Layers {
            detour: None,
            escape: escape.map(Escape::new).transpose()?,
            safety_field,
            rear_limit: false,
        })
    }

    /// The firmware's default: [`LayerConfig::KOBUKI`].
    pub fn kobuki() -> Self {
        let kobuki = LayerConfig::KOBUKI;
        Layers {
            detour: kobuki.detour.and_then(|c| Detour::new(c).ok()),
            escape: kobuki.escape.and_then(|c| Escape::new(c).ok()),
            safety_field: kobuki.safety_field,
            rear_limit: kobuki.rear_limit,
        }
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

    /// Starts the detour's and the escape's history (and the escape's noise) over: for a new
    /// goal.
    pub fn reset(&mut self) {
        if let Some(escape) = &mut self.escape {
            escape.reset();
        }
        if let Some(detour) = &mut self.detour {
            detour.reset();
        }
    }

    /// The command to send for the policy's (v, omega), given the whole scan and the target
    /// in the robot frame (x forward, y left, m).
    pub fn apply(&mut self, scan: &[f32], target: [f32; 2], v: f32, omega: f32) -> Layered {
        let (mut v, mut omega, mut detouring, mut escaping) = (v, omega, false, false);
        if let Some(detour) = &mut self.detour {
            let detoured = detour.apply(scan, target, v, omega);
            (v, omega, detouring) = (detoured.v, detoured.omega, detoured.detouring);
        }
        if let Some(escape) = self.escape.as_mut().filter(|_| !detouring) {
            let escaped = escape.perturb(v, omega);
            (v, omega, escaping) = (escaped.v, escaped.omega, escaped.escaping);
        }
        let (v, omega) = (v.clamp(-MAX_LINEAR, MAX_LINEAR), omega.clamp(-MAX_ANGULAR, MAX_ANGULAR));
        let (v, omega, safety) = match &self.safety_field {
            Some(field) => {
                let limited = safety::limit(field, scan, v, omega);
                (limited.v, limited.omega, Some(limited))
            }
            None => (v, omega, None),
        };
        // Anything but a forward or zero speed (a NaN too, with the field off) is stopped.
        let forward = v >= 0.0;
        let reverse_limited = self.rear_limit && !forward;
        let v = if reverse_limited { 0.0 } else { v };
        let layered = Layered { v, omega, detouring, escaping, safety, reverse_limited };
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

    /// A target 3 m straight ahead.
    const AHEAD: [f32; 2] = [3.0, 0.0];

    #[test]
    fn off_passes_the_command_on_within_the_kobuki_speeds() {
        let mut layers = Layers::OFF;
        let scan = wall_ahead();
        let out = layers.apply(&scan, AHEAD, 0.3, -0.2);
        assert_eq!(
            out,
            Layered {
                v: 0.3,
                omega: -0.2,
                detouring: false,
                escaping: false,
                safety: None,
                reverse_limited: false
            }
        );
        let out = layers.apply(&scan, AHEAD, 0.9, -4.0);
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
            let out = layers.apply(&scan, AHEAD, 0.0, 0.0);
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
        let out: [Layered; 11] = core::array::from_fn(|_| layers.apply(&scan, AHEAD, 0.3, 0.0));
        assert!(out[..10].iter().all(|o| (o.v, o.omega, o.escaping) == (0.0, 0.0, false)), "{out:?}");
        assert!(out[10].escaping && out[10].limited());
    }

    #[test]
    fn reset_and_bad_escape_parameters() {
        let scan = [30.0f32; 1080];
        let mut layers = Layers::new(Some(EscapeConfig::KOBUKI), None).unwrap();
        let first: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, AHEAD, 0.0, 0.0));
        assert!(first[10].escaping && !first[9].escaping);
        layers.reset();
        let again: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, AHEAD, 0.0, 0.0));
        assert_eq!(first, again);
        let bad = EscapeConfig { window: 0, ..EscapeConfig::KOBUKI };
        assert_eq!(Layers::new(Some(bad), None).unwrap_err(), EscapeConfigError::Window);
        assert_eq!(layers.set_escape(Some(bad)), Err(EscapeConfigError::Window));
        // Refused: the escape it had is still there.
        layers.reset();
        let kept: [Layered; 15] = core::array::from_fn(|_| layers.apply(&scan, AHEAD, 0.0, 0.0));
        assert_eq!(kept, first);
    }

    #[test]
    fn the_rear_limit_stops_every_reversing_command_and_keeps_the_turn() {
        let scan = [30.0f32; 1080];
        let rear = LayerConfig { rear_limit: true, ..LayerConfig::OFF };
        let mut layers = Layers::with(rear).unwrap();
        for (v, omega) in [(-0.3, 0.5), (-0.01, 0.0), (f32::NAN, 0.2), (-0.7, -3.0)] {
            let out = layers.apply(&scan, AHEAD, v, omega);
            assert_eq!(out.v, 0.0, "{v}");
            assert!(out.reverse_limited);
            assert!(out.omega == omega.clamp(-MAX_ANGULAR, MAX_ANGULAR), "the turn in place stays: {out:?}");
        }
        let out = layers.apply(&scan, AHEAD, 0.3, 0.5);
        assert!(!out.reverse_limited && out.v == 0.3);
        // Without it, reversing passes (nothing behind is ever seen).
        let mut off = Layers::OFF;
        let out = off.apply(&scan, AHEAD, -0.3, 0.5);
        assert_eq!(out.v, -0.3);
    }

    #[test]
    fn the_detour_takes_over_from_the_escape_once_the_robot_stalls() {
        // In front of a wall, the policy standing still: the escape's noise from period 10,
        // then, at the detour's stall limit, the detour drives and the escape stays quiet.
        let scan = wall_at(0.6);
        let mut layers = Layers::kobuki();
        let stall = DetourConfig::KOBUKI.stall_periods as usize;
        let out: [Layered; 130] = core::array::from_fn(|_| layers.apply(&scan, AHEAD, 0.0, 0.0));
        assert!(out[10].escaping && !out[10].detouring);
        assert!(out[..stall].iter().all(|o| !o.detouring));
        assert!(out[stall..].iter().all(|o| o.detouring && !o.escaping), "{:?}", out[stall]);
        assert!(out.iter().all(|o| o.v >= 0.0));
        layers.reset();
        assert!(!layers.apply(&scan, AHEAD, 0.0, 0.0).detouring, "a new goal starts watching again");
    }
}
