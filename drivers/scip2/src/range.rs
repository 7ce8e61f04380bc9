//! Raw UTM-30LX millimetres -> metres, with the sensor's error codes mapped to the REP 117
//! values the observation pipeline understands (see the table in the [module docs](super)).

/// The UTM-30LX's minimum measurable distance, mm (PP reply `DMIN:23`, ref. §5.5, §6). Every
/// smaller value is an error code, not a distance.
pub const DMIN_MM: u32 = 23;

/// The UTM-30LX's maximum measurable distance, mm (PP reply `DMAX:60000`, ref. §5.5, §6).
pub const DMAX_MM: u32 = 60_000;

/// UTM-30LX error code 1, "no object in range" (SPEC p.12, Table 4; ref. §5.5).
pub const NO_OBJECT_CODE: u32 = 1;

/// One raw value in mm -> metres, by the rule of the module docs:
///
/// - [`NO_OBJECT_CODE`] (1) -> `+inf`: nothing within range (REP 117 "no return"), which
///   `obs` pools as `r_max`;
/// - 0, the other error codes 2..=5 and every other value below [`DMIN_MM`] -> NaN: the sensor
///   does not vouch for it, and `obs` pools NaN as an obstacle at 0 m;
/// - above [`DMAX_MM`] (undocumented, possible in the 18-bit encoding) -> NaN, defensively;
/// - [`DMIN_MM`]..=[`DMAX_MM`] -> `mm / 1000`, correctly rounded.
pub fn range_from_mm(mm: u32) -> f32 {
    if mm == NO_OBJECT_CODE {
        f32::INFINITY
    } else if (DMIN_MM..=DMAX_MM).contains(&mm) {
        // Exact conversion: mm <= 60000 < 2^24.
        mm as f32 / 1000.0
    } else {
        f32::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use policy_core::obs::{RangeClass, classify_range};

    #[test]
    fn every_encodable_value_lands_in_the_documented_class() {
        // All 2^18 values a 3-character field can carry, through the observation pipeline's
        // own classifier: the decoder and `obs` agree on every one.
        for mm in 0..(1u32 << 18) {
            let class = classify_range(range_from_mm(mm));
            match mm {
                1 => assert_eq!(class, RangeClass::NoReturn),
                23..=60_000 => assert_eq!(class, RangeClass::Distance(mm as f32 / 1000.0), "{mm}"),
                _ => assert_eq!(class, RangeClass::Invalid, "{mm}"),
            }
        }
    }

    #[test]
    fn boundaries() {
        assert_eq!(range_from_mm(1), f32::INFINITY);
        for mm in [0, 2, 3, 4, 5, 22, 60_001, 65_533, 262_143] {
            assert!(range_from_mm(mm).is_nan(), "{mm}");
        }
        assert_eq!(range_from_mm(23), 0.023);
        assert_eq!(range_from_mm(60_000), 60.0);
        assert!(range_from_mm(23) >= policy_core::obs::HOKUYO_ERROR_CODE_LIMIT_M);
    }
}
