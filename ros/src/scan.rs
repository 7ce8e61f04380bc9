//! Any ROS `LaserScan` onto the beams the policy and the safety field read: the UTM-30LX
//! layout of `policy_core::obs`, 1080 beams from -135 deg in steps of 0.25 deg, counter-clockwise.
//!
//! Each reading first gets its REP 117 meaning (`sensor_msgs/LaserScan`'s own rules): a finite
//! range below `range_min` is "too close" (-inf), one above `range_max` is "no return" (+inf);
//! NaN and the infinities stay as they are, for `policy_core::obs` to treat as it says (NaN
//! and -inf as an obstacle touching the robot, +inf as free). Then, by angle (wrapped, so a
//! 360 deg scan from 0 to 2 pi works as well as one from -pi to pi, and a clockwise scan with a
//! negative increment as well as a counter-clockwise one):
//!
//! - a denser scan: every target beam takes the nearest thing among the readings within its
//!   0.25 deg (an obstacle, then the shortest range, then "no return"), as min-pooling would;
//! - a sparser scan: a target beam with no reading in its 0.25 deg takes the reading whose own
//!   increment covers its angle (the nearest by angle).
//!
//! A target beam that no reading covers is NaN (not seen: the safety field counts it as
//! invalid). The frontal 180 deg the policy pools must be covered in full, or the scan is
//! refused with an error naming what it covers.

use policy_core::obs::{RangeClass, classify_range};
use policy_core::robot::laser;

/// Beams of the layout the controller reads.
pub const BEAMS: usize = laser::BEAMS;
/// Angle of beam 0, rad: -135 deg.
pub const ANGLE_MIN: f32 = laser::ANGLE_MIN as f32;
/// Angle between beams, rad: 0.25 deg.
pub const ANGLE_INCREMENT: f32 = laser::ANGLE_INCREMENT as f32;
/// The beams the policy pools: the frontal 180 deg (`policy_core::obs`, beams 180..899).
const FRONTAL: core::ops::Range<usize> = 180..900;

/// The fields of a `LaserScan` the mapping reads.
#[derive(Clone, Copy, Debug)]
pub struct ScanGeometry {
    /// `angle_min`, rad.
    pub angle_min: f32,
    /// `angle_increment`, rad (negative for a clockwise scan).
    pub angle_increment: f32,
    /// `range_min`, m.
    pub range_min: f32,
    /// `range_max`, m.
    pub range_max: f32,
}

/// Why a scan cannot be used.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ScanError {
    /// No ranges.
    Empty,
    /// `angle_increment` is zero or not finite, or `angle_min` is not finite.
    Angles {
        /// The message's `angle_min`.
        angle_min: f32,
        /// The message's `angle_increment`.
        angle_increment: f32,
    },
    /// The scan does not cover the frontal 180 deg the policy needs.
    Coverage {
        /// First beam's angle, deg.
        first_deg: f32,
        /// Last beam's angle, deg.
        last_deg: f32,
        /// Frontal beams (of 720) no reading covers.
        uncovered: usize,
    },
}

impl core::fmt::Display for ScanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScanError::Empty => write!(f, "the scan has no ranges"),
            ScanError::Angles { angle_min, angle_increment } => write!(
                f,
                "the scan's angles cannot be used: angle_min {angle_min}, angle_increment {angle_increment}"
            ),
            ScanError::Coverage { first_deg, last_deg, uncovered } => write!(
                f,
                "the scan covers {first_deg:.1} to {last_deg:.1} deg, the policy needs -90 to +90 deg: \
                 {uncovered} of its 720 frontal beams are not covered"
            ),
        }
    }
}

impl std::error::Error for ScanError {}

/// A reading under REP 117 given the sensor's limits.
fn rep117(r: f32, g: &ScanGeometry) -> f32 {
    if r.is_finite() && r < g.range_min {
        f32::NEG_INFINITY
    } else if r.is_finite() && r > g.range_max {
        f32::INFINITY
    } else {
        r
    }
}

/// How near a reading says the nearest thing is: an obstacle touching the robot (as
/// `policy_core::obs` reads NaN, -inf and error codes) first, "no return" last.
fn nearness(r: f32) -> f32 {
    match classify_range(r) {
        RangeClass::Distance(d) => d,
        RangeClass::NoReturn => f32::INFINITY,
        _ => -1.0,
    }
}

/// How many `step`s (signed: the direction of the scan) `angle` lies past `start`, going
/// round the circle in the step's direction, to the nearest whole step; from 0 up, so an angle
/// half a step before `start` still rounds to 0.
fn steps_past(angle: f32, start: f32, step: f32) -> f32 {
    let tau = 2.0 * core::f32::consts::PI;
    let half = step.abs() / 2.0;
    let along = (angle - start) * step.signum();
    (((along + half).rem_euclid(tau) - half) / step.abs()).round()
}

/// Maps `ranges` of a scan of geometry `g` onto the 1080-beam layout.
pub fn resample(ranges: &[f32], g: &ScanGeometry) -> Result<[f32; BEAMS], ScanError> {
    if ranges.is_empty() {
        return Err(ScanError::Empty);
    }
    if !(g.angle_min.is_finite() && g.angle_increment.is_finite() && g.angle_increment != 0.0) {
        return Err(ScanError::Angles { angle_min: g.angle_min, angle_increment: g.angle_increment });
    }
    let mut out = [f32::NAN; BEAMS];
    let mut covered = [false; BEAMS];
    // Denser readings: each into the target beam whose 0.25 deg holds it, the nearest kept.
    for (i, &r) in ranges.iter().enumerate() {
        let angle = g.angle_min + g.angle_increment * i as f32;
        let k = steps_past(angle, ANGLE_MIN, ANGLE_INCREMENT);
        if !(0.0..BEAMS as f32).contains(&k) {
            continue;
        }
        let k = k as usize;
        let r = rep117(r, g);
        if !covered[k] || nearness(r) < nearness(out[k]) {
            out[k] = r;
        }
        covered[k] = true;
    }
    // Sparser readings: a target beam left empty takes the reading whose increment covers it.
    let step = g.angle_increment.abs();
    if step > ANGLE_INCREMENT {
        for (k, slot) in out.iter_mut().enumerate() {
            if covered[k] {
                continue;
            }
            let angle = ANGLE_MIN + ANGLE_INCREMENT * k as f32;
            // Rounded to the nearest reading, so within half its increment.
            let i = steps_past(angle, g.angle_min, g.angle_increment);
            if let Some(&r) = (i >= 0.0).then(|| ranges.get(i as usize)).flatten() {
                *slot = rep117(r, g);
                covered[k] = true;
            }
        }
    }
    let uncovered = covered[FRONTAL].iter().filter(|&&c| !c).count();
    if uncovered > 0 {
        let last = g.angle_min + g.angle_increment * (ranges.len() - 1) as f32;
        return Err(ScanError::Coverage {
            first_deg: g.angle_min.to_degrees(),
            last_deg: last.to_degrees(),
            uncovered,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    fn utm(range_max: f32) -> ScanGeometry {
        ScanGeometry { angle_min: ANGLE_MIN, angle_increment: ANGLE_INCREMENT, range_min: 0.023, range_max }
    }

    #[test]
    fn the_utm_30lx_layout_maps_onto_itself_with_rep_117_limits() {
        let mut ranges: Vec<f32> = (0..BEAMS).map(|k| 1.0 + k as f32 / 1000.0).collect();
        ranges[10] = 0.01; // below range_min: too close
        ranges[20] = 40.0; // beyond range_max: no return
        ranges[30] = f32::NAN;
        let out = resample(&ranges, &utm(30.0)).unwrap();
        assert_eq!(out[0], 1.0);
        assert_eq!(out[1079], 1.0 + 1079.0 / 1000.0);
        assert_eq!((out[10], out[20]), (f32::NEG_INFINITY, f32::INFINITY));
        assert!(out[30].is_nan());
    }

    #[test]
    fn a_denser_scan_keeps_the_nearest_thing_of_each_beam() {
        // 0.125 deg: two readings per target beam, from the same first angle.
        let g = ScanGeometry { angle_increment: ANGLE_INCREMENT / 2.0, ..utm(30.0) };
        let mut ranges = vec![5.0f32; 2 * BEAMS - 1];
        ranges[2 * 540 + 1] = 2.0; // between beams 540 and 541: rounds to 541
        ranges[2 * 300] = 3.0;
        ranges[2 * 300 + 1] = f32::INFINITY; // beam 301's: no return
        ranges[2 * 700] = f32::NAN; // an obstacle wins over a range
        ranges[2 * 700 + 1] = 1.0; // rounds to 701
        let out = resample(&ranges, &g).unwrap();
        assert_eq!((out[540], out[541]), (5.0, 2.0));
        assert_eq!((out[300], out[301]), (3.0, 5.0));
        assert!(out[700].is_nan());
    }

    #[test]
    fn a_sparser_360_degree_scan_from_zero_to_two_pi_fills_every_beam_by_angle() {
        // 1 deg from 0 counter-clockwise: reading i looks at i deg, i.e. i - 360 deg past 180.
        let g = ScanGeometry { angle_min: 0.0, angle_increment: PI / 180.0, range_min: 0.1, range_max: 12.0 };
        let ranges: Vec<f32> = (0..360).map(|i| 1.0 + i as f32 / 100.0).collect();
        let out = resample(&ranges, &g).unwrap();
        // Straight ahead is reading 0; 90 deg left is reading 90; 90 deg right is reading 270.
        assert_eq!(out[540], 1.0);
        assert_eq!(out[900], 1.9);
        assert_eq!(out[180], 1.0 + 270.0 / 100.0);
        // Beam 542 (+0.5 deg) is as near to reading 0 as to reading 1; 543 (+0.75) takes 1.
        assert_eq!(out[543], 1.01);
        assert!(out.iter().all(|r| r.is_finite()), "360 deg covers every beam");
    }

    #[test]
    fn a_clockwise_scan_is_read_by_angle_too() {
        let g = ScanGeometry { angle_min: PI / 2.0, angle_increment: -PI / 720.0, ..utm(30.0) };
        let ranges: Vec<f32> = (0..721).map(|i| i as f32 / 100.0 + 0.5).collect();
        let out = resample(&ranges, &g).unwrap();
        assert_eq!(out[900], 0.5); // +90 deg: the first reading
        assert_eq!(out[180], 7.7); // -90 deg: the last
        assert!(out[..180].iter().chain(&out[901..]).all(|r| r.is_nan()), "not seen");
    }

    #[test]
    fn a_scan_narrower_than_the_frontal_180_degrees_is_refused_naming_what_it_covers() {
        let g =
            ScanGeometry { angle_min: -60f32.to_radians(), angle_increment: ANGLE_INCREMENT, ..utm(30.0) };
        let error = resample(&[1.0; 481], &g).unwrap_err();
        let ScanError::Coverage { first_deg, last_deg, uncovered } = error else { panic!("{error:?}") };
        assert!((first_deg + 60.0).abs() < 1e-3 && (last_deg - 60.0).abs() < 1e-3, "{error}");
        assert_eq!(uncovered, 720 - 481);
        assert!(error.to_string().contains("-60.0 to 60.0 deg"), "{error}");
        assert_eq!(resample(&[], &utm(30.0)), Err(ScanError::Empty));
        let bad = ScanGeometry { angle_increment: 0.0, ..utm(30.0) };
        assert!(matches!(resample(&[1.0; 10], &bad), Err(ScanError::Angles { .. })));
    }
}
