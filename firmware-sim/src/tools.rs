//! Protocol tools for people debugging a real robot: the base control packet of a velocity,
//! a JSON dump of a Kobuki byte stream, and a JSON dump of a SCIP 2.0 reply.

use kobuki_protocol::{
    self, BaseControl, Command, Dropped, Event, Feedback, PacketFinder, Resync, VersionWord,
};
use scip2 as scip;
use serde_json::{Value, json};

/// Hex, two digits per byte, space-separated.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02X}")).collect::<Vec<_>>().join(" ")
}

/// Why an input is not hex text.
#[derive(Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum HexError {
    /// The input is not UTF-8 text at all: most likely a binary capture.
    NotText {
        /// Offset of the first byte that is not UTF-8.
        offset: usize,
    },
    /// A character that is not a hex digit, whitespace or a `0x` prefix.
    NotHex {
        /// The character.
        character: char,
        /// Its position among the hex digits, from 0.
        digit: usize,
    },
    /// An odd number of hex digits.
    OddLength {
        /// Digits read.
        digits: usize,
    },
}

impl std::fmt::Display for HexError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HexError::NotText { offset } => write!(
                f,
                "the input is not hex text (byte {offset} is not UTF-8); for a binary capture use --raw"
            ),
            HexError::NotHex { character, digit } => write!(f, "{character:?} at digit {digit} is not hex"),
            HexError::OddLength { digits } => write!(f, "an odd number of hex digits ({digits})"),
        }
    }
}

impl std::error::Error for HexError {}

/// Parses hex digits separated by any whitespace (and optional `0x` prefixes).
pub fn parse_hex(input: &[u8]) -> Result<Vec<u8>, HexError> {
    let text = std::str::from_utf8(input).map_err(|e| HexError::NotText { offset: e.valid_up_to() })?;
    let digits: String =
        text.split_whitespace().map(|w| w.trim_start_matches("0x").trim_start_matches("0X")).collect();
    // `hex` reports an odd byte length before a bad character, and counts bytes, not
    // characters: name the first character that is not a digit, if any, by its position.
    hex::decode(&digits).map_err(|_| match digits.chars().enumerate().find(|(_, c)| !c.is_ascii_hexdigit()) {
        Some((digit, character)) => HexError::NotHex { character, digit },
        None => HexError::OddLength { digits: digits.len() },
    })
}

/// The base control of (v m/s, omega rad/s), as the reference driver computes it, and its
/// packet.
pub fn kobuki_encode(v: f64, omega: f64) -> (BaseControl, Vec<u8>) {
    let control = kobuki_protocol::velocity_commands(v, omega);
    let mut out = [0u8; kobuki_protocol::MAX_COMMAND_PACKET_LEN];
    let n = Command::BaseControl(control).encode(&mut out).expect("a base control always fits");
    (control, out[..n].to_vec())
}

fn version(word: VersionWord) -> Value {
    match word {
        VersionWord::Packed(w) => json!({ "packed": w }),
        VersionWord::Legacy(w) => json!({ "legacy": w }),
    }
}

/// Every field of one feedback sub-payload.
pub fn feedback_json(feedback: &Feedback<'_>) -> Value {
    match feedback {
        Feedback::BasicSensorData(d) => json!({ "type": "basic_sensor_data", "timestamp_ms": d.timestamp_ms,
            "bumper": d.bumper, "wheel_drop": d.wheel_drop, "cliff": d.cliff, "left_encoder": d.left_encoder,
            "right_encoder": d.right_encoder, "left_pwm": d.left_pwm, "right_pwm": d.right_pwm, "buttons": d.buttons,
            "charger": d.charger, "battery": d.battery, "battery_volts": d.battery_volts(), "over_current": d.over_current }),
        Feedback::DockingIr(d) => {
            json!({ "type": "docking_ir", "right": d.right, "central": d.central, "left": d.left })
        }
        Feedback::Inertia(d) => json!({ "type": "inertia", "angle": d.angle, "angle_rate": d.angle_rate,
            "heading_rad": d.heading_rad(), "rate_rad_s": d.rate_rad_s(), "unused": d.unused }),
        Feedback::Cliff(d) => {
            json!({ "type": "cliff", "right": d.right, "central": d.central, "left": d.left })
        }
        Feedback::Current(d) => json!({ "type": "current", "left": d.left, "right": d.right }),
        Feedback::HardwareVersion(d) => json!({ "type": "hardware_version", "word": version(d.word),
            "version": d.version().map(|v| format!("{}.{}.{}", v.major, v.minor, v.patch)) }),
        Feedback::FirmwareVersion(d) => json!({ "type": "firmware_version", "word": version(d.word),
            "version": d.version().map(|v| format!("{}.{}.{}", v.major, v.minor, v.patch)) }),
        Feedback::RawGyro(d) => {
            json!({ "type": "raw_gyro", "frame_id": d.frame_id, "followed_len": d.followed_len,
            "samples": d.samples().map(|s| [s.x, s.y, s.z]).collect::<Vec<_>>() })
        }
        Feedback::Eeprom(d) => json!({ "type": "eeprom", "frame_id": d.frame_id, "data": d.data }),
        Feedback::GpInput(d) => {
            json!({ "type": "gp_input", "digital_in": d.digital_in, "analog_in": d.analog_in,
            "unused": d.unused })
        }
        Feedback::UniqueDeviceId(d) => json!({ "type": "unique_device_id", "udid": d.udid,
            "printed": format!("{}-{}-{}", d.udid[0], d.udid[1], d.udid[2]) }),
        Feedback::ControllerInfo(d) => {
            json!({ "type": "controller_info", "gain_type": d.gain_type, "p": d.p, "i": d.i, "d": d.d })
        }
        Feedback::Unknown(sub) => json!({ "type": "unknown", "id": sub.id, "data": hex(sub.data) }),
        _ => json!({ "type": "unsupported" }),
    }
}

fn dropped_json(d: &Dropped<'_>) -> Value {
    json!({ "dropped": d.count, "reason": d.to_string(), "bytes": d.bytes().map(hex) })
}

/// One JSON value per packet (every decoded field) and per dropped byte run, in stream order.
pub fn kobuki_decode(bytes: &[u8]) -> Vec<Value> {
    let mut finder = PacketFinder::new(Resync::Rescan);
    let mut out = Vec::new();
    let mut on_event = |event: Event<'_>| match event {
        Event::Packet(packet) => {
            let subs: Vec<Value> = packet
                .feedback()
                .map(|f| match f {
                    Ok(f) => feedback_json(&f),
                    Err(e) => json!({ "type": "error", "error": e.to_string() }),
                })
                .collect();
            out.push(json!({ "packet": hex(packet.as_bytes()), "sub_payloads": subs }));
        }
        Event::Dropped(d) => out.push(dropped_json(&d)),
    };
    finder.feed(bytes, &mut on_event);
    finder.finish(&mut on_event);
    out
}

/// The replies and scans of a SCIP 2.0 byte stream, one JSON value each.
pub fn scip_decode(bytes: &[u8]) -> Vec<Value> {
    let mut decoder = scip::Decoder::new();
    let mut out = Vec::new();
    let mut rest = bytes;
    while !rest.is_empty() {
        let (used, event) = decoder.push(rest);
        match event {
            Some(Ok(scip::Event::Scan(scan))) => out.push(json!({
                "scan": scan.command.to_string(), "timestamp_ms": scan.timestamp_ms, "start_step": scan.start_step,
                "end_step": scan.end_step, "cluster": scan.cluster,
                "ranges": scan.ranges.iter().map(|&r| if r.is_finite() { json!(r) } else if r.is_nan() { Value::Null } else { json!("inf") }).collect::<Vec<_>>(),
            })),
            Some(Ok(scip::Event::Reply(reply))) => out.push(json!({
                "reply": String::from_utf8_lossy(reply.echo()), "status": String::from_utf8_lossy(reply.status()), "ok": reply.is_ok(),
            })),
            Some(Err(e)) => out.push(json!({ "error": e.to_string() })),
            None => {}
        }
        rest = &rest[used.max(1).min(rest.len())..];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_matches_the_reference_examples() {
        // (0.3 m/s, 0.7 rad/s): R = 428.57 -> 428 = 0x01AC, S = 543.57 * 0.7 = 380.5 -> 380 =
        // 0x017C (docs/kobuki-protocol.md §2.1). Packet: AA 55 06 01 04 7C 01 AC 01 + XOR.
        let (control, bytes) = kobuki_encode(0.3, 0.7);
        assert_eq!((control.speed, control.radius), (380, 428));
        let xor = [0x06u8, 0x01, 0x04, 0x7C, 0x01, 0xAC, 0x01].iter().fold(0, |a, b| a ^ b);
        assert_eq!(bytes, [0xAA, 0x55, 0x06, 0x01, 0x04, 0x7C, 0x01, 0xAC, 0x01, xor]);
        assert_eq!(parse_hex(b"aa 55\n0x06 01").unwrap(), [0xAA, 0x55, 0x06, 0x01]);
        assert!(parse_hex(b"a").is_err() && parse_hex(b"zz").is_err());
    }

    #[test]
    fn decode_reports_packets_and_dropped_runs_in_order() {
        let (_, packet) = kobuki_encode(0.1, 0.0);
        let mut stream = vec![0x00, 0x13];
        stream.extend(&packet);
        let values = kobuki_decode(&stream);
        assert_eq!(values[0]["dropped"], 2);
        assert_eq!(values[1]["packet"], hex(&packet));
    }
}
