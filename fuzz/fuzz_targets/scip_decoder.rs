//! Any byte stream, in any split: the SCIP 2.0 decoder never panics, and every scan it
//! completes has finite or documented (+inf / NaN) ranges of a consistent count.
#![no_main]

use libfuzzer_sys::fuzz_target;
use scip2::{Decoder, Event};

fuzz_target!(|data: &[u8]| {
    let mut decoder = Decoder::new();
    let split = data.first().map_or(1, |&b| usize::from(b % 67) + 1);
    for chunk in data.chunks(split) {
        let mut rest = chunk;
        while !rest.is_empty() {
            let (used, event) = decoder.push(rest);
            if let Some(Ok(Event::Scan(scan))) = event {
                assert!(scan.ranges.len() <= 1081);
                assert!(
                    scan.ranges.iter().all(|r| r.is_nan() || *r == f32::INFINITY || (0.0..=60.0).contains(r))
                );
            }
            assert!(used >= 1 && used <= rest.len());
            rest = &rest[used..];
        }
    }
});
