//! Byte links between the firmware and the virtual devices, with fault injection.
//!
//! A link delivers bytes in order after a latency (plus a per-write jitter), and can corrupt
//! (flip one random bit of) or drop bytes at given rates. All randomness comes from a seed,
//! so a faulty run is reproducible.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;

/// Fault model of a link.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Faults {
    /// Probability that a byte has one random bit flipped.
    pub corrupt: f64,
    /// Probability that a byte is lost.
    pub drop: f64,
    /// Delay of every write, ms.
    pub latency_ms: u64,
    /// Extra delay of a write, uniform in [0, jitter], ms (order is kept).
    pub jitter_ms: u64,
}

impl Faults {
    /// Parses `corrupt=0.001,drop=0.001,latency=5,jitter=3` (any subset, any order).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut faults = Faults::default();
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, value) = item.split_once('=').ok_or_else(|| format!("{item:?}: expected key=value"))?;
            let number = |v: &str| v.parse::<f64>().map_err(|e| format!("{item:?}: {e}"));
            match key {
                "corrupt" => faults.corrupt = number(value)?,
                "drop" => faults.drop = number(value)?,
                "latency" => faults.latency_ms = number(value)? as u64,
                "jitter" => faults.jitter_ms = number(value)? as u64,
                _ => return Err(format!("unknown fault {key:?} (corrupt, drop, latency, jitter)")),
            }
        }
        if !(0.0..=1.0).contains(&faults.corrupt) || !(0.0..=1.0).contains(&faults.drop) {
            return Err("corrupt and drop are probabilities in [0, 1]".into());
        }
        Ok(faults)
    }
}

/// What a link did to the bytes it carried.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Bytes written.
    pub sent: u64,
    /// Bytes corrupted.
    pub corrupted: u64,
    /// Bytes dropped.
    pub dropped: u64,
}

/// One direction of a byte link, in memory.
#[derive(Clone, Debug)]
pub struct Link {
    faults: Faults,
    rng: ChaCha8Rng,
    queue: VecDeque<(u64, u8)>,
    last_delivery: u64,
    /// Counters.
    pub stats: LinkStats,
}

impl Link {
    /// A link with `faults`, randomness from `seed`.
    pub fn new(faults: Faults, seed: u64) -> Self {
        Link {
            faults,
            rng: ChaCha8Rng::seed_from_u64(seed),
            queue: VecDeque::new(),
            last_delivery: 0,
            stats: LinkStats::default(),
        }
    }

    /// Writes `bytes` at `now_ms`.
    pub fn send(&mut self, bytes: &[u8], now_ms: u64) {
        let jitter =
            if self.faults.jitter_ms > 0 { self.rng.random_range(0..=self.faults.jitter_ms) } else { 0 };
        // A later write never overtakes an earlier one: serial lines keep order.
        let at = (now_ms + self.faults.latency_ms + jitter).max(self.last_delivery);
        self.last_delivery = at;
        for &b in bytes {
            self.stats.sent += 1;
            if self.faults.drop > 0.0 && self.rng.random::<f64>() < self.faults.drop {
                self.stats.dropped += 1;
                continue;
            }
            let b = if self.faults.corrupt > 0.0 && self.rng.random::<f64>() < self.faults.corrupt {
                self.stats.corrupted += 1;
                b ^ (1 << self.rng.random_range(0..8))
            } else {
                b
            };
            self.queue.push_back((at, b));
        }
    }

    /// The bytes delivered by `now_ms`.
    pub fn receive(&mut self, now_ms: u64, out: &mut Vec<u8>) {
        while let Some(&(at, b)) = self.queue.front() {
            if at > now_ms {
                break;
            }
            out.push(b);
            self.queue.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clean_link_delivers_in_order_after_the_latency() {
        let mut link = Link::new(Faults { latency_ms: 5, ..Faults::default() }, 1);
        link.send(b"abc", 10);
        let mut out = Vec::new();
        link.receive(14, &mut out);
        assert!(out.is_empty());
        link.receive(15, &mut out);
        assert_eq!(out, b"abc");
    }

    #[test]
    fn fault_rates_are_respected_and_reproducible() {
        let faults = Faults::parse("corrupt=0.01, drop=0.02, jitter=4").unwrap();
        let run = |seed| {
            let mut link = Link::new(faults, seed);
            let data: Vec<u8> = (0..100_000u32).map(|i| i as u8).collect();
            link.send(&data, 0);
            let mut out = Vec::new();
            link.receive(10, &mut out);
            (link.stats, out)
        };
        let (stats, out) = run(3);
        assert_eq!(run(3).1, out);
        assert!((1700..2300).contains(&stats.dropped), "{stats:?}");
        assert!((800..1200).contains(&stats.corrupted), "{stats:?}");
        assert_eq!(out.len() as u64, stats.sent - stats.dropped);
        assert!(Faults::parse("noise=1").is_err() && Faults::parse("drop=2").is_err());
    }
}
