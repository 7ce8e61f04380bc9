//! A virtual Hokuyo UTM-30LX speaking SCIP 2.0 (`docs/scip2.md`): it answers the
//! commands a driver sends and streams `MD` scan messages of the simulated world.
//!
//! This is the sensor side, written from the specification independently of the firmware's
//! decoder in `scip2`, so that the SIL loop tests one against the other.

use navsim::sim::raycast::{LaserSpec, RayCaster};
use navsim::sim::robot::Pose;

/// Steps of a full UTM-30LX scan (0..=1080, SCIP 2.0 spec p.5).
pub const STEPS: usize = 1081;
/// Scan period, ms: 2400 rpm.
pub const SCAN_PERIOD_MS: u64 = 25;
/// The sensor's largest reported distance, mm (PP DMAX); farther returns read error code 1.
const DMAX_MM: u32 = 60_000;
/// Beyond the UTM-30LX's 30 m rated range the simulated beam hit nothing: error code 1,
/// "no object in range" (spec p.12, Table 4).
const NO_OBJECT: u32 = 1;

/// The SCIP check character of `bytes`: low 6 bits of the byte sum, plus 0x30 (§2.3).
pub fn check_character(bytes: &[u8]) -> u8 {
    (bytes.iter().fold(0u32, |s, &b| s + u32::from(b)) & 0x3F) as u8 + 0x30
}

/// `value` in `chars` SCIP characters, 6 bits each, most significant first (§3).
pub fn encode_value(value: u32, chars: usize, out: &mut Vec<u8>) {
    for k in (0..chars).rev() {
        out.push(((value >> (6 * k)) & 0x3F) as u8 + 0x30);
    }
}

/// One SCIP line with its check character and LF.
fn push_line(payload: &[u8], out: &mut Vec<u8>) {
    out.extend_from_slice(payload);
    out.push(check_character(payload));
    out.push(b'\n');
}

/// A running MD request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Streaming {
    start: usize,
    end: usize,
    cluster: usize,
    skip: u64,
    remaining: Option<u32>,
    /// The command line as received (`MD` and 13 digits); scan messages echo it with the
    /// last two digits replaced by the scans still to come (docs/scip2.md §5.3).
    echo: [u8; 15],
    next_ms: u64,
}

/// The virtual sensor.
#[derive(Clone, Debug, Default)]
pub struct VirtualHokuyo {
    input: Vec<u8>,
    laser_on: bool,
    streaming: Option<Streaming>,
    /// Bytes for the host.
    pub output: Vec<u8>,
}

impl VirtualHokuyo {
    /// Bytes from the host (commands, LF / CR / CR LF terminated).
    pub fn receive(&mut self, bytes: &[u8], now_ms: u64) {
        self.input.extend_from_slice(bytes);
        while let Some(end) = self.input.iter().position(|&b| b == b'\n' || b == b'\r') {
            let line: Vec<u8> = self.input.drain(..=end).take(end).collect();
            if !line.is_empty() {
                self.command(&line, now_ms);
            }
        }
    }

    fn reply(&mut self, echo: &[u8], status: &[u8; 2]) {
        self.output.extend_from_slice(echo);
        self.output.push(b'\n');
        push_line(status, &mut self.output);
        self.output.push(b'\n');
    }

    fn command(&mut self, line: &[u8], now_ms: u64) {
        let digits = |range: std::ops::Range<usize>| {
            line.get(range).and_then(|d| std::str::from_utf8(d).ok()).and_then(|d| d.parse::<usize>().ok())
        };
        match line.get(..2) {
            Some(b"BM") => {
                let status = if self.laser_on { b"02" } else { b"00" };
                self.laser_on = true;
                self.reply(line, status);
            }
            Some(b"QT") => {
                self.laser_on = false;
                self.streaming = None;
                self.reply(line, b"00");
            }
            Some(b"RS") => {
                self.laser_on = false;
                self.streaming = None;
                self.reply(line, b"00");
            }
            Some(b"MD") => {
                match (digits(2..6), digits(6..10), digits(10..12), digits(12..13), digits(13..15)) {
                    (Some(start), Some(end), Some(cluster), Some(skip), Some(scans))
                        if start <= end && end < STEPS =>
                    {
                        let mut echo = [b'0'; 15];
                        echo.copy_from_slice(&line[..15]);
                        self.reply(line, b"00");
                        self.laser_on = true;
                        self.streaming = Some(Streaming {
                            start,
                            end,
                            cluster: cluster.max(1),
                            skip: skip as u64,
                            remaining: (scans > 0).then_some(scans as u32),
                            echo,
                            next_ms: now_ms,
                        });
                    }
                    (Some(_), Some(_), Some(_), Some(_), Some(_)) => self.reply(line, b"04"),
                    _ => self.reply(line, b"01"),
                }
            }
            _ => self.reply(line, b"0E"),
        }
    }

    /// Emits every scan due by `now_ms`, cast from `pose` in `caster`'s world.
    pub fn advance(&mut self, now_ms: u64, caster: &RayCaster, pose: Pose) {
        self.advance_with(now_ms, || step_distances(caster, pose));
    }

    /// Emits every scan due by `now_ms`, each of the step distances `distances()` gives (mm
    /// or error codes, [`STEPS`] of them).
    pub fn advance_with(&mut self, now_ms: u64, mut distances: impl FnMut() -> Vec<u32>) {
        let Some(mut s) = self.streaming else { return };
        while s.next_ms <= now_ms {
            let remaining = s.remaining.map_or(0, |r| r.saturating_sub(1));
            self.scan_message(&s, remaining, s.next_ms, &distances());
            s.next_ms += SCAN_PERIOD_MS * (s.skip + 1);
            if let Some(r) = &mut s.remaining {
                *r -= 1;
                if *r == 0 {
                    self.streaming = None;
                    self.laser_on = false;
                    return;
                }
            }
        }
        self.streaming = Some(s);
    }

    /// One MD data message: echo with the remaining-scans digits, status 99, timestamp, data.
    fn scan_message(&mut self, s: &Streaming, remaining: u32, time_ms: u64, distances: &[u32]) {
        let mut echo = s.echo;
        echo[13] = b'0' + (remaining / 10 % 10) as u8;
        echo[14] = b'0' + (remaining % 10) as u8;
        self.output.extend_from_slice(&echo);
        self.output.push(b'\n');
        push_line(b"99", &mut self.output);
        let mut stamp = Vec::new();
        encode_value((time_ms & 0xFF_FFFF) as u32, 4, &mut stamp);
        push_line(&stamp, &mut self.output);
        let mut data = Vec::new();
        let mut step = s.start;
        while step <= s.end {
            let last = (step + s.cluster - 1).min(s.end);
            // Cluster: the smallest value of the group with error codes ignored (spec p.10).
            let group = distances.get(step..=last).unwrap_or(&[]);
            let value = group.iter().copied().filter(|&d| d >= 20).min().unwrap_or(NO_OBJECT);
            encode_value(value, 3, &mut data);
            step = last + 1;
        }
        for block in data.chunks(64) {
            push_line(block, &mut self.output);
        }
        self.output.push(b'\n');
    }
}

/// Distances (mm, or error code 1) of all 1081 steps for a robot at `pose`: step s looks at
/// (s - 540) · 0.25 deg, so step k is ROS beam k for k < 1080.
pub fn step_distances(caster: &RayCaster, pose: Pose) -> Vec<u32> {
    distances_of_steps(&step_ranges(caster, pose))
}

/// The ranges (m) of all 1081 steps for a robot at `pose`, as the simulator casts them.
pub fn step_ranges(caster: &RayCaster, pose: Pose) -> Vec<f32> {
    let mut ranges = vec![0.0f32; STEPS];
    LaserSpec { beams: STEPS, ..LaserSpec::UTM30LX }.scan(caster, pose, &mut ranges);
    ranges
}

/// The step distances of the ranges (m) of all steps.
pub fn distances_of_steps(ranges: &[f32]) -> Vec<u32> {
    let max_range = LaserSpec::UTM30LX.max_range;
    ranges.iter().map(|&r| step_value(r, max_range)).collect()
}

/// The step distances of a scan of ROS beams (metres): beam k is step k, the last step reads
/// "no object".
pub fn distances_of(ranges: &[f32]) -> Vec<u32> {
    let max_range = LaserSpec::UTM30LX.max_range;
    ranges.iter().take(STEPS - 1).map(|&r| step_value(r, max_range)).chain([NO_OBJECT]).collect()
}

/// One range as the sensor reports it: mm, or error code 1 beyond the rated range.
fn step_value(range: f32, max_range: f64) -> u32 {
    let r = f64::from(range);
    let mm = (r * 1000.0).round() as u32;
    if !r.is_finite() || r >= max_range || mm > DMAX_MM { NO_OBJECT } else { mm }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_worked_examples() {
        let mut out = Vec::new();
        encode_value(1234, 2, &mut out);
        encode_value(5432, 3, &mut out);
        encode_value(16_000_000, 4, &mut out);
        assert_eq!(out, b"CB1Dhm2@0");
        assert_eq!(check_character(b"00"), b'P');
        assert_eq!(check_character(b"99"), b'b');
    }

    #[test]
    fn replies_to_commands() {
        let mut h = VirtualHokuyo::default();
        h.receive(b"BM\nBM\r\nXX\n", 0);
        assert_eq!(h.output, b"BM\n00P\n\nBM\n02R\n\nXX\n0Ee\n\n");
    }
}
