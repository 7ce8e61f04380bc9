//! Summary statistics the tools report.

/// The `p`-quantile (0 to 1) of sorted values, nearest rank: the value at index
/// `round((len - 1) · p)`; the default value for an empty slice.
pub fn percentile<T: Copy + Default>(sorted: &[T], p: f64) -> T {
    sorted.get(((sorted.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_on_known_values() {
        let values: Vec<u64> = (1..=100).collect();
        // round(99 · 0.5) = 50 (rounding half away from zero: 49.5 -> 50), the 51st value.
        assert_eq!(percentile(&values, 0.5), 51);
        assert_eq!(percentile(&values, 0.99), 99);
        assert_eq!(percentile(&values, 1.0), 100);
        assert_eq!(percentile(&values, 0.0), 1);
        assert_eq!(percentile::<f64>(&[], 0.5), 0.0);
    }
}
