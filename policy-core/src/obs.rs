//! The observation pipeline: one laser scan and a relative target -> the policy's input vector.
//!
//! This is the single implementation used by the trainer's simulator and by the firmware, so
//! the network is always fed exactly what it was trained on.
//!
//! Layout (paper Sec. III-A; seed `base_environment.py` l.55-60, l.86-90, l.139-141;
//! `utils/robot.py` l.4-9, l.25-31):
//!
//! - The scan is in ROS `LaserScan` order: beam 0 at -fov/2 (right), counter-clockwise, so for
//!   the Hokuyo UTM-30LX (1080 beams, 270 deg, 0.25 deg per beam) beam 540 looks straight ahead.
//! - The frontal `pooled_fov_deg` (180 deg: beams 180..899) is cut into `sectors` equal sectors
//!   (36 of 20 beams), sector 0 the rightmost, and each sector is **min**-pooled.
//! - Each sector distance d becomes `1 - 2 * min(d, r_max) / r_max` (+1 touching, -1 at or
//!   beyond `r_max` = 10 m).
//! - The target (x forward, y left, metres, robot frame) becomes
//!   `[atan2(y, x) / pi, 1 - 2 * min(|g|, cap) / cap]` and is appended: 36 + 2 = 38 values.
//! - Only when the configuration has [`ObsConfig::previous_command`] (not in the paper): the
//!   command sent in the previous period, (v, omega), each mapped onto [-1, 1] over its range
//!   as the network's own output is ([`ActionRange::normalise`]), is appended: 40 values. The
//!   virtual-to-real baseline the paper compares against feeds its previous velocities the
//!   same way (Tai et al., IROS 2017, Sec. III-B), so that the network knows which way it was
//!   already going. At the start of an episode and after a stop it is [`Action::STOP`].
//!
//! # Bad readings
//!
//! Each raw range is classified by [`classify_range`] before pooling. The rules follow ROS
//! REP 117 (which gives +inf, -inf and NaN a meaning) and the principle of the simulator,
//! where unknown cells are obstacles: **what the sensor cannot vouch for is treated as
//! an obstacle touching the robot**.
//!
//! | reading | meaning | used as |
//! | --- | --- | --- |
//! | finite, >= 0.020 m | a distance | itself (clipped at r_max) |
//! | `+inf` | REP 117: no return within range, space is free | r_max |
//! | `-inf` | REP 117: object closer than the minimum range | 0 m |
//! | `NaN` | REP 117: erroneous measurement | 0 m |
//! | 0 m or negative | not a physical distance: a broken driver or a corrupted value | 0 m |
//! | (0, 0.020) m | a raw Hokuyo error code (UTM-30LX codes 1-5 mm, below DMIN = 23 mm) | 0 m |
//!
//! Why 0 m and not "skip the beam": min-pooling takes the nearest thing in a sector, so if an
//! invalid beam were skipped, a dark or specular object that returns no valid echo on most beams
//! of a sector would be replaced by the wall behind it and the robot would drive into it. With
//! the rule above an invalid beam can only make the robot more cautious. The driver decides
//! which raw codes mean "no return" (and may report them as `+inf`); the counts in
//! [`ObsReport`] let the safety supervisor stop when too much of the scan is invalid.

pub use crate::action::{Action, ActionRange};
use serde::{Deserialize, Serialize};

/// Distances below this are Hokuyo error codes, not measurements (SCIP 2.0 spec p.12, Table 4:
/// UTM-30LX codes 1..5; the sensor's DMIN is 23 mm, so nothing real is reported below 20 mm).
pub const HOKUYO_ERROR_CODE_LIMIT_M: f32 = 0.020;

/// Longest observation (sectors + 2 target values + 2 command values) that [`observe`] writes.
pub const MAX_OBSERVATION: usize = 64;

/// How a scan and a target are turned into the policy's input. Stored in the weights header.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsConfig {
    /// Beams in one scan (1080 for the UTM-30LX in ROS/Stage order).
    pub scan_beams: u16,
    /// Angle the scan spans, degrees (270).
    pub scan_fov_deg: u16,
    /// Frontal field of view that is pooled, degrees (180).
    pub pooled_fov_deg: u16,
    /// Number of pooled sectors (36 in the paper, 10 in the V2R-style variant).
    pub sectors: u16,
    /// Laser clip distance r_max, metres (10; seed `utils/robot.py` `max_clip = 10.0`).
    pub range_max: f32,
    /// Target distance cap, metres (10; seed `--max_clip 10`).
    pub target_cap: f32,
    /// The ranges of (v, omega) over which the previous command is read back as two more
    /// inputs; `None` in the paper's layouts (weights format version 3 on).
    pub previous_command: Option<[ActionRange; 2]>,
}

impl ObsConfig {
    /// The paper's configuration: 1080 beams over 270 deg, 36 sectors over the frontal 180 deg,
    /// r_max = target cap = 10 m (seed `options.py`, `base_environment.py`).
    pub const PAPER: ObsConfig = ObsConfig {
        scan_beams: crate::robot::laser::BEAMS as u16,
        scan_fov_deg: 270,
        pooled_fov_deg: 180,
        sectors: 36,
        range_max: 10.0,
        target_cap: 10.0,
        previous_command: None,
    };

    /// The V2R-style variant of the seed's `tai` architecture: 10 sectors of 18 deg.
    pub const V2R: ObsConfig = ObsConfig { sectors: 10, ..ObsConfig::PAPER };

    /// The paper's layout with the previous command over `ranges` as two more inputs.
    pub const fn with_previous_command(self, ranges: [ActionRange; 2]) -> ObsConfig {
        ObsConfig { previous_command: Some(ranges), ..self }
    }

    /// Length of the observation vector: sectors + 2, and 2 more with the previous command.
    pub const fn observation_len(&self) -> usize {
        self.sectors as usize + 2 + if self.previous_command.is_some() { 2 } else { 0 }
    }

    /// Checks the configuration and returns the beam ranges it pools.
    ///
    /// The pooled window must be a whole number of beams, centred in the scan, and split into
    /// sectors of equal whole numbers of beams (the seed's `int(...)` arithmetic would silently
    /// drop beams otherwise).
    pub fn plan(&self) -> Result<PoolingPlan, ObsConfigError> {
        let beams = u32::from(self.scan_beams);
        let scan_fov = u32::from(self.scan_fov_deg);
        let pooled_fov = u32::from(self.pooled_fov_deg);
        let sectors = u32::from(self.sectors);
        if beams == 0 || scan_fov == 0 || pooled_fov == 0 || pooled_fov > scan_fov {
            return Err(ObsConfigError::FieldOfView);
        }
        if sectors == 0 || self.observation_len() > MAX_OBSERVATION {
            return Err(ObsConfigError::SectorCount);
        }
        let scaled = beams * pooled_fov;
        if scaled % scan_fov != 0 {
            return Err(ObsConfigError::FieldOfView);
        }
        let pooled_beams = scaled / scan_fov;
        if (beams - pooled_beams) % 2 != 0 || pooled_beams % sectors != 0 {
            return Err(ObsConfigError::SectorCount);
        }
        if !(self.range_max.is_finite() && self.range_max > 0.0) {
            return Err(ObsConfigError::RangeMax);
        }
        if !(self.target_cap.is_finite() && self.target_cap > 0.0) {
            return Err(ObsConfigError::TargetCap);
        }
        if let Some(index) = self.previous_command.and_then(|r| r.iter().position(|r| !r.is_valid())) {
            return Err(ObsConfigError::CommandRange { index });
        }
        Ok(PoolingPlan {
            first_beam: ((beams - pooled_beams) / 2) as usize,
            beams_per_sector: (pooled_beams / sectors) as usize,
            sectors: sectors as usize,
        })
    }
}

/// [`ObsConfig`] as weights format versions 1-2 and demonstration files of versions 1-2
/// stored it: today's fields without `previous_command`. Frozen, to read those files
/// (postcard writes fields in order, without names); never change it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObsConfigV2 {
    /// [`ObsConfig::scan_beams`].
    pub scan_beams: u16,
    /// [`ObsConfig::scan_fov_deg`].
    pub scan_fov_deg: u16,
    /// [`ObsConfig::pooled_fov_deg`].
    pub pooled_fov_deg: u16,
    /// [`ObsConfig::sectors`].
    pub sectors: u16,
    /// [`ObsConfig::range_max`].
    pub range_max: f32,
    /// [`ObsConfig::target_cap`].
    pub target_cap: f32,
}

impl From<ObsConfigV2> for ObsConfig {
    /// Those versions knew only the paper's inputs: no previous command.
    fn from(o: ObsConfigV2) -> Self {
        ObsConfig {
            scan_beams: o.scan_beams,
            scan_fov_deg: o.scan_fov_deg,
            pooled_fov_deg: o.pooled_fov_deg,
            sectors: o.sectors,
            range_max: o.range_max,
            target_cap: o.target_cap,
            previous_command: None,
        }
    }
}

/// Which beams [`observe`] pools, derived from an [`ObsConfig`] by [`ObsConfig::plan`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoolingPlan {
    /// First pooled beam (180 for the paper's configuration).
    pub first_beam: usize,
    /// Beams per sector (20 for 36 sectors, 72 for 10).
    pub beams_per_sector: usize,
    /// Number of sectors.
    pub sectors: usize,
}

/// An [`ObsConfig`] that cannot be pooled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ObsConfigError {
    /// Zero beams or angles, a pooled field wider than the scan, or one that is not a whole
    /// number of beams.
    FieldOfView,
    /// Zero sectors, more than [`MAX_OBSERVATION`] - 2, or sectors of unequal beam counts.
    SectorCount,
    /// `range_max` is not a positive finite number.
    RangeMax,
    /// `target_cap` is not a positive finite number.
    TargetCap,
    /// A range of the previous command has a non-finite end or lo >= hi.
    CommandRange {
        /// 0 = v, 1 = omega.
        index: usize,
    },
}

/// The goal relative to the robot centre, robot frame: x forward, y left, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Forward, metres.
    pub x: f32,
    /// Left, metres.
    pub y: f32,
}

/// What [`observe`] saw in the pooled part of the scan, for the safety supervisor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObsReport {
    /// Beams that were NaN, -inf, <= 0 or a Hokuyo error code: pooled as 0 m.
    pub invalid_beams: u16,
    /// Beams that were +inf (no return): pooled as r_max.
    pub no_return_beams: u16,
}

/// Why [`observe`] produced no observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ObsError {
    /// The configuration cannot be pooled.
    Config(ObsConfigError),
    /// The scan does not have `scan_beams` ranges.
    ScanLength {
        /// Beams the configuration expects.
        expected: usize,
        /// Beams given.
        found: usize,
    },
    /// The output slice is shorter than [`ObsConfig::observation_len`].
    OutputTooShort {
        /// Values needed.
        needed: usize,
        /// Values available.
        available: usize,
    },
    /// A target coordinate is NaN or infinite: there is no safe interpretation of a target.
    TargetNotFinite,
}

impl From<ObsConfigError> for ObsError {
    fn from(e: ObsConfigError) -> Self {
        ObsError::Config(e)
    }
}

impl core::fmt::Display for ObsConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ObsConfigError::FieldOfView => "the pooled field of view is not a centred whole number of beams",
            ObsConfigError::SectorCount => "the sectors do not split the pooled beams evenly (or exceed 62)",
            ObsConfigError::RangeMax => "range_max is not a positive finite number",
            ObsConfigError::TargetCap => "target_cap is not a positive finite number",
            ObsConfigError::CommandRange { index: 0 } => {
                "the previous command's v range is not finite with lo < hi"
            }
            ObsConfigError::CommandRange { .. } => {
                "the previous command's omega range is not finite with lo < hi"
            }
        })
    }
}

impl core::error::Error for ObsConfigError {}

impl core::fmt::Display for ObsError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ObsError::Config(e) => write!(f, "{e}"),
            ObsError::ScanLength { expected, found } => {
                write!(f, "scan has {found} beams, expected {expected}")
            }
            ObsError::OutputTooShort { needed, available } => {
                write!(f, "observation buffer holds {available} values, {needed} needed")
            }
            ObsError::TargetNotFinite => write!(f, "target is not finite"),
        }
    }
}

impl core::error::Error for ObsError {}

/// A raw range after the bad-reading rules (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RangeClass {
    /// A distance in metres, >= [`HOKUYO_ERROR_CODE_LIMIT_M`].
    Distance(f32),
    /// `+inf`: nothing within range.
    NoReturn,
    /// NaN, `-inf`, <= 0 or an error code: treated as an obstacle at 0 m.
    Invalid,
}

/// Applies the bad-reading rules of the module docs to one raw range.
pub fn classify_range(r: f32) -> RangeClass {
    if r == f32::INFINITY {
        RangeClass::NoReturn
    } else if r >= HOKUYO_ERROR_CODE_LIMIT_M && r.is_finite() {
        RangeClass::Distance(r)
    } else {
        // NaN fails every comparison and lands here, as do -inf, 0, negatives and error codes.
        RangeClass::Invalid
    }
}

/// `1 - 2 * min(d, cap) / cap`: +1 at 0, -1 at and beyond `cap` (seed `utils/robot.py` l.4-9).
fn normalise_distance(d: f32, cap: f32) -> f32 {
    1.0 - 2.0 * d.clamp(0.0, cap) / cap
}

/// Writes the observation for `scan`, `target` and the command sent in the previous period
/// (read only by a configuration with [`ObsConfig::previous_command`]) into
/// `out[..config.observation_len()]`.
///
/// Runs in time linear in the pooled beams, allocates nothing and never panics.
pub fn observe(
    config: &ObsConfig,
    scan: &[f32],
    target: Target,
    previous: Action,
    out: &mut [f32],
) -> Result<ObsReport, ObsError> {
    let plan = config.plan()?;
    if scan.len() != usize::from(config.scan_beams) {
        return Err(ObsError::ScanLength { expected: usize::from(config.scan_beams), found: scan.len() });
    }
    let needed = config.observation_len();
    let Some(out) = out.get_mut(..needed) else {
        return Err(ObsError::OutputTooShort { needed, available: out.len() });
    };
    if !(target.x.is_finite() && target.y.is_finite()) {
        return Err(ObsError::TargetNotFinite);
    }
    let (laser_out, rest) = out.split_at_mut(plan.sectors);
    let (target_out, command_out) = rest.split_at_mut(2);

    let pooled_beams = plan.sectors * plan.beams_per_sector;
    let pooled = scan
        .get(plan.first_beam..plan.first_beam + pooled_beams)
        .ok_or(ObsError::Config(ObsConfigError::FieldOfView))?;
    let mut report = ObsReport::default();
    // `plan()` guarantees beams_per_sector > 0 and that the window lies inside the scan; the
    // `max(1)` says so to the compiler, which otherwise keeps `chunks_exact`'s panic for a zero
    // size (the firmware's panic check, `firmware/pil/src/bin/panic-check.rs`, found it).
    for (value, sector) in laser_out.iter_mut().zip(pooled.chunks_exact(plan.beams_per_sector.max(1))) {
        *value = normalise_distance(sector_min(sector, &mut report, config.range_max), config.range_max);
    }

    let bearing = libm::atan2f(target.y, target.x) / core::f32::consts::PI;
    let distance = libm::hypotf(target.x, target.y);
    for (slot, value) in target_out.iter_mut().zip([bearing, normalise_distance(distance, config.target_cap)])
    {
        *slot = value;
    }
    if let Some([v_range, omega_range]) = config.previous_command {
        let command = [v_range.normalise(previous.v), omega_range.normalise(previous.omega)];
        for (slot, value) in command_out.iter_mut().zip(command) {
            *slot = value;
        }
    }
    Ok(report)
}

/// Minimum of one sector's beams under the bad-reading rules, counting them in `report`.
fn sector_min(sector: &[f32], report: &mut ObsReport, range_max: f32) -> f32 {
    sector.iter().fold(range_max, |nearest, &r| {
        let d = match classify_range(r) {
            RangeClass::Distance(d) => d,
            RangeClass::NoReturn => {
                report.no_return_beams = report.no_return_beams.saturating_add(1);
                range_max
            }
            RangeClass::Invalid => {
                report.invalid_beams = report.invalid_beams.saturating_add(1);
                0.0
            }
        };
        nearest.min(d)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: ObsConfig = ObsConfig::PAPER;

    fn observe_paper(scan: &[f32], target: Target) -> ([f32; 38], ObsReport) {
        let mut out = [0.0; 38];
        let report = observe(&PAPER, scan, target, Action::STOP, &mut out).unwrap();
        (out, report)
    }

    fn ahead() -> Target {
        Target { x: 1.0, y: 0.0 }
    }

    #[test]
    fn paper_plan_is_beams_180_to_899_in_20s() {
        let plan = PAPER.plan().unwrap();
        assert_eq!(plan, PoolingPlan { first_beam: 180, beams_per_sector: 20, sectors: 36 });
        assert_eq!(
            ObsConfig::V2R.plan().unwrap(),
            PoolingPlan { first_beam: 180, beams_per_sector: 72, sectors: 10 }
        );
    }

    #[test]
    fn empty_world_reads_minus_one_everywhere() {
        let (out, report) = observe_paper(&[30.0; 1080], ahead());
        assert!(out[..36].iter().all(|&s| s == -1.0));
        assert_eq!(report, ObsReport::default());
    }

    #[test]
    fn each_sector_takes_the_minimum_of_its_own_twenty_beams() {
        let mut scan = [30.0f32; 1080];
        // Beam 180 + 20k + j belongs to sector k; put a distinct obstacle in each sector.
        for k in 0..36 {
            scan[180 + 20 * k + (k % 20)] = 0.25 * (k as f32 + 1.0);
            scan[180 + 20 * k + 19 - (k % 20)] = 9.0; // a farther return must not win
        }
        // Beams outside the frontal 180 deg are ignored.
        scan[179] = 0.05;
        scan[900] = 0.05;
        let (out, _) = observe_paper(&scan, ahead());
        for (k, &value) in out[..36].iter().enumerate() {
            let d = 0.25 * (k as f64 + 1.0);
            let expected = 1.0 - 2.0 * d.min(10.0) / 10.0;
            assert!((f64::from(value) - expected).abs() < 1e-6, "sector {k}: {value} vs {expected}");
        }
    }

    #[test]
    fn sector_zero_is_the_right_hand_side() {
        let mut scan = [30.0f32; 1080];
        scan[180] = 1.0; // -90 deg: the robot's right
        let (out, _) = observe_paper(&scan, ahead());
        assert!((out[0] - 0.8).abs() < 1e-6);
        assert!(out[1..36].iter().all(|&s| s == -1.0));
    }

    #[test]
    fn normalisation_endpoints() {
        for (d, expected) in [(0.02, 0.996), (5.0, 0.0), (10.0, -1.0), (25.0, -1.0)] {
            let (out, _) = observe_paper(&[d; 1080], ahead());
            assert!((out[7] - expected).abs() < 1e-6, "{d} m -> {}", out[7]);
        }
    }

    #[test]
    fn bad_readings_follow_the_documented_rules() {
        // Each bad value alone in sector 3 of a world where everything else is 8 m away.
        let cases: [(f32, f32, u16, u16); 8] = [
            (f32::NAN, 1.0, 1, 0),
            (f32::NEG_INFINITY, 1.0, 1, 0),
            (0.0, 1.0, 1, 0),
            (-0.5, 1.0, 1, 0),
            (0.001, 1.0, 1, 0), // UTM-30LX error code 1
            (0.005, 1.0, 1, 0), // error code 5
            (0.0199, 1.0, 1, 0),
            (f32::INFINITY, 1.0 - 2.0 * 8.0 / 10.0, 0, 1), // no return: free, the 8 m beams win
        ];
        for (bad, expected, invalid, no_return) in cases {
            let mut scan = [8.0f32; 1080];
            scan[180 + 3 * 20 + 5] = bad;
            let (out, report) = observe_paper(&scan, ahead());
            assert!((out[3] - expected).abs() < 1e-6, "{bad} -> {}", out[3]);
            assert!(out.iter().all(|v| v.is_finite()));
            assert_eq!(report, ObsReport { invalid_beams: invalid, no_return_beams: no_return }, "{bad}");
        }
        // 20 mm is the first real distance.
        let mut scan = [8.0f32; 1080];
        scan[200] = 0.020;
        assert!((observe_paper(&scan, ahead()).0[1] - 0.996).abs() < 1e-6);
    }

    #[test]
    fn a_sector_of_only_no_returns_reads_r_max() {
        let (out, report) = observe_paper(&[f32::INFINITY; 1080], ahead());
        assert!(out[..36].iter().all(|&s| s == -1.0));
        assert_eq!(report.no_return_beams, 720);
    }

    #[test]
    fn target_encoding_is_bearing_over_pi_and_capped_distance() {
        let cases = [
            (Target { x: 2.0, y: 0.0 }, 0.0, 0.6),
            (Target { x: 0.0, y: 3.0 }, 0.5, 0.4),   // left
            (Target { x: 0.0, y: -3.0 }, -0.5, 0.4), // right
            (Target { x: -1.0, y: 1e-9 }, 1.0, 0.8), // behind
            (Target { x: 30.0, y: 40.0 }, (4.0f64).atan2(3.0) / core::f64::consts::PI, -1.0), // capped
            (Target { x: 0.0, y: 0.0 }, 0.0, 1.0),   // at the target
        ];
        for (target, bearing, distance) in cases {
            let (out, _) = observe_paper(&[30.0; 1080], target);
            assert!((f64::from(out[36]) - bearing).abs() < 1e-6, "{target:?}: bearing {}", out[36]);
            assert!((f64::from(out[37]) - distance).abs() < 1e-6, "{target:?}: distance {}", out[37]);
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_guess() {
        let mut out = [0.0f32; 38];
        assert_eq!(
            observe(&PAPER, &[1.0; 1079], ahead(), Action::STOP, &mut out),
            Err(ObsError::ScanLength { expected: 1080, found: 1079 })
        );
        assert_eq!(
            observe(&PAPER, &[1.0; 1080], ahead(), Action::STOP, &mut [0.0; 37]),
            Err(ObsError::OutputTooShort { needed: 38, available: 37 })
        );
        for target in [Target { x: f32::NAN, y: 0.0 }, Target { x: 0.0, y: f32::INFINITY }] {
            assert_eq!(
                observe(&PAPER, &[1.0; 1080], target, Action::STOP, &mut out),
                Err(ObsError::TargetNotFinite)
            );
        }
    }

    #[test]
    fn v2r_variant_pools_ten_sectors_of_72_beams() {
        let mut scan = [30.0f32; 1080];
        scan[180 + 72 * 4 + 71] = 2.0; // last beam of sector 4
        scan[180 + 72 * 5] = 3.0; // first beam of sector 5
        let mut out = [0.0f32; 12];
        observe(&ObsConfig::V2R, &scan, ahead(), Action::STOP, &mut out).unwrap();
        assert!((out[4] - 0.6).abs() < 1e-6 && (out[5] - 0.4).abs() < 1e-6);
        assert!(out[..4].iter().chain(&out[6..10]).all(|&s| s == -1.0));
    }

    #[test]
    fn inconsistent_configurations_are_rejected() {
        let bad = [
            (ObsConfig { sectors: 0, ..PAPER }, ObsConfigError::SectorCount),
            (ObsConfig { sectors: 7, ..PAPER }, ObsConfigError::SectorCount), // 720 / 7
            (ObsConfig { sectors: 63, ..PAPER }, ObsConfigError::SectorCount), // > MAX_OBSERVATION
            (ObsConfig { pooled_fov_deg: 300, ..PAPER }, ObsConfigError::FieldOfView),
            (ObsConfig { scan_beams: 1081, ..PAPER }, ObsConfigError::FieldOfView),
            (ObsConfig { range_max: 0.0, ..PAPER }, ObsConfigError::RangeMax),
            (ObsConfig { range_max: f32::NAN, ..PAPER }, ObsConfigError::RangeMax),
            (ObsConfig { target_cap: -1.0, ..PAPER }, ObsConfigError::TargetCap),
            (
                PAPER.with_previous_command([
                    ActionRange { lo: 0.7, hi: 0.0 },
                    ActionRange { lo: -1.0, hi: 1.0 },
                ]),
                ObsConfigError::CommandRange { index: 0 },
            ),
            (
                PAPER.with_previous_command([
                    ActionRange { lo: 0.0, hi: 0.7 },
                    ActionRange { lo: -1.0, hi: f32::NAN },
                ]),
                ObsConfigError::CommandRange { index: 1 },
            ),
        ];
        for (config, error) in bad {
            assert_eq!(config.plan(), Err(error), "{config:?}");
        }
    }

    #[test]
    fn the_previous_command_follows_the_target_mapped_over_its_ranges() {
        let ranges = [ActionRange { lo: 0.0, hi: 0.7 }, ActionRange { lo: -1.5, hi: 1.5 }];
        let config = PAPER.with_previous_command(ranges);
        assert_eq!(config.observation_len(), 40);
        let mut scan = [30.0f32; 1080];
        scan[540] = 2.0; // straight ahead: sector 18
        let target = Target { x: 0.0, y: 3.0 };
        // By hand: v 0.525 of [0, 0.7] is 2 * 0.75 - 1 = 0.5; omega -0.75 of [-1.5, 1.5] is -0.5;
        // a reversing command reads as the bottom of v, a spin beyond the range as its top.
        for (previous, expected) in [
            (Action { v: 0.525, omega: -0.75 }, [0.5, -0.5]),
            (Action::STOP, [-1.0, 0.0]),
            (Action { v: -0.15, omega: 3.0 }, [-1.0, 1.0]),
            (Action { v: f32::NAN, omega: f32::NEG_INFINITY }, [0.0, -1.0]),
        ] {
            let mut out = [9.0f32; 40];
            observe(&config, &scan, target, previous, &mut out).unwrap();
            let (paper, _) = observe_paper(&scan, target);
            assert_eq!(out[..38], paper, "the first 38 values are the paper's");
            for (k, e) in expected.iter().enumerate() {
                assert!((out[38 + k] - e).abs() < 1e-6, "{previous:?}: {} vs {e}", out[38 + k]);
            }
        }
        // The paper's layout never reads the command and leaves the slots after it alone.
        let mut out = [9.0f32; 40];
        observe(&PAPER, &scan, target, Action { v: 0.5, omega: 0.5 }, &mut out).unwrap();
        assert_eq!(out[38..], [9.0, 9.0]);
        assert_eq!(
            observe(&config, &scan, target, Action::STOP, &mut [0.0; 39]),
            Err(ObsError::OutputTooShort { needed: 40, available: 39 })
        );
    }
}
