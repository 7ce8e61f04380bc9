//! (v, omega) -> Base Control (speed, radius), exactly as the reference driver's
//! `DiffDrive::velocityCommands(vx, wz)` followed by `bound()` (`docs/kobuki-protocol.md` §2.1).
//!
//! ```text
//! if |wz| < 1e-4:                          straight:  radius = 0, speed = 1000 vx
//! else:
//!     radius = 1000 vx / wz                (mm, unrounded)
//!     if |vx| < 1e-4 or |radius| <= 1:     rotation:  speed = 1000 b wz / 2, radius = 1
//!     elif radius > 0:                     speed = (radius + 1000 b / 2) wz
//!     else:                                speed = (radius - 1000 b / 2) wz
//! sent: bound(speed), bound(radius)        bound: saturate to i16, else truncate toward 0
//! ```
//!
//! Everything is computed in `f64` as the reference does (`double`), so the truncation
//! boundaries fall exactly where the reference's do (an `f32` input converts to `f64`
//! exactly). Consequences worth knowing (§2.1, §8 item 8):
//!
//! - values are truncated, not rounded (pure rotation at 0.5 rad/s: 57.5 -> 57);
//! - `speed` is the signed speed of the wheel farthest from the centre of rotation and is
//!   computed from the unrounded radius; a large radius saturates to +-32767/-32768 while the
//!   speed does not;
//! - pure rotation always sends radius **+1**; the direction is the sign of speed;
//! - quirk of the reference, kept: a general-case radius in (1, 2) mm or (-2, -1) mm is
//!   truncated to 1 or **-1** when sent, which the firmware reads as a pure rotation (+1) or
//!   an undocumented radius (-1). The reference document's "do not send -1" only holds for
//!   the pure-rotation branch;
//! - no speed limit is applied beyond the i16 saturation: clamp (v, omega) to the Kobuki's
//!   0.7 m/s and 180 deg/s before calling.
//!
//! Non-finite input (undefined behaviour in the reference's `(short)` cast): a NaN in either
//! argument gives [`BaseControl::STOP`] (every comparison fails and the saturating cast maps
//! NaN to 0), infinities saturate like any large value.

use super::command::BaseControl;

/// Wheel base ("bias") in metres (`DiffDrive` `bias(0.23)`, §4.1).
pub const WHEEL_BASE_M: f64 = 0.23;

/// The reference's `epsilon`: |omega| below this drives straight, |v| below it turns on the spot.
pub const VELOCITY_EPSILON: f64 = 0.0001;

/// The reference's `bound()`: saturate to i16, otherwise truncate toward zero (C++ cast).
/// NaN, which is undefined behaviour in C++, gives 0.
pub fn bound(value: f64) -> i16 {
    if value > f64::from(i16::MAX) {
        i16::MAX
    } else if value < f64::from(i16::MIN) {
        i16::MIN
    } else {
        // In range or NaN: `as` truncates toward zero, NaN -> 0.
        value as i16
    }
}

/// The unbounded (speed mm/s, radius mm) of `DiffDrive::velocityCommands(vx, wz)`, before
/// [`bound`]. `vx` in m/s, `wz` in rad/s.
pub fn velocity_commands_unbounded(vx: f64, wz: f64) -> (f64, f64) {
    // Special case 1: straight run (strict <).
    if wz.abs() < VELOCITY_EPSILON {
        return (1000.0 * vx, 0.0);
    }
    let radius = vx * 1000.0 / wz;
    // Special case 2: pure rotation, or a radius of at most 1 mm.
    if vx.abs() < VELOCITY_EPSILON || radius.abs() <= 1.0 {
        return (1000.0 * WHEEL_BASE_M * wz / 2.0, 1.0);
    }
    if radius > 0.0 {
        ((radius + 1000.0 * WHEEL_BASE_M / 2.0) * wz, radius)
    } else {
        ((radius - 1000.0 * WHEEL_BASE_M / 2.0) * wz, radius)
    }
}

/// The Base Control command the reference driver sends for `vx` m/s and `wz` rad/s
/// (positive counter-clockwise): `bound()` of [`velocity_commands_unbounded`].
pub fn velocity_commands(vx: f64, wz: f64) -> BaseControl {
    let (speed, radius) = velocity_commands_unbounded(vx, wz);
    BaseControl { speed: bound(speed), radius: bound(radius) }
}

impl BaseControl {
    /// [`velocity_commands`]`(vx, wz)`.
    pub fn from_velocity(vx: f64, wz: f64) -> Self {
        velocity_commands(vx, wz)
    }
}
