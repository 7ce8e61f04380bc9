//! Conformance tests of `kobuki_protocol` against `docs/kobuki-protocol.md`.
//!
//! Every expected byte vector is written out literally, derived by hand from the spec in the
//! comment next to it (XORs worked left to right); none is produced by the code under test.
//! Expected kinematics values come from the reference formulas, evaluated by hand (the
//! digits are quoted in the comments).

// Test code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use kobuki_protocol::command::id as cmd_id;
use kobuki_protocol::feedback::id as fb_id;
use kobuki_protocol::odometry::{TICK_TO_M, TICKS_PER_METRE, TICKS_PER_RADIAN, TICKS_PER_REVOLUTION};
use kobuki_protocol::*;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

/// An owned copy of a finder event, for comparing sequences.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Ev {
    Packet(Vec<u8>),
    NoHeader(usize),
    /// (bytes dropped, claimed frame length, stored, computed)
    BadChecksum(usize, usize, u8, u8),
    /// (bytes dropped, frame length)
    Malformed(usize, usize),
    Incomplete(Vec<u8>),
}

fn own(event: Event<'_>) -> Ev {
    match event {
        Event::Packet(p) => Ev::Packet(p.as_bytes().to_vec()),
        Event::Dropped(d) => match d.reason {
            DropReason::NoHeader => Ev::NoHeader(d.count),
            DropReason::BadChecksum { frame, stored, computed } => {
                Ev::BadChecksum(d.count, frame.len(), stored, computed)
            }
            DropReason::Malformed { frame, .. } => Ev::Malformed(d.count, frame.len()),
            DropReason::Incomplete { bytes } => {
                assert_eq!(bytes.len(), d.count);
                Ev::Incomplete(bytes.to_vec())
            }
            other => panic!("unexpected reason {other:?}"),
        },
    }
}

/// Feeds `bytes` one at a time, then `finish`; returns every event.
fn run_bytewise(resync: Resync, bytes: &[u8]) -> Vec<Ev> {
    let mut finder = PacketFinder::new(resync);
    let mut events = Vec::new();
    for &b in bytes {
        finder.push(b, |e| events.push(own(e)));
    }
    finder.finish(|e| events.push(own(e)));
    events
}

/// Feeds `bytes` as one slice, then `finish`.
fn run_slice(resync: Resync, bytes: &[u8]) -> Vec<Ev> {
    let mut finder = PacketFinder::new(resync);
    let mut events = Vec::new();
    finder.feed(bytes, |e| events.push(own(e)));
    finder.finish(|e| events.push(own(e)));
    events
}

/// Both modes, byte-wise and sliced, must agree with `expected`.
fn check_stream(resync: Resync, bytes: &[u8], expected: &[Ev]) {
    assert_eq!(run_bytewise(resync, bytes), expected, "byte-wise, {resync:?}");
    assert_eq!(run_slice(resync, bytes), expected, "sliced, {resync:?}");
}

fn cat(parts: &[&[u8]]) -> Vec<u8> {
    parts.concat()
}

/// Test-side framing (for generated streams only): header, length, payload, XOR.
fn frame_of(payload: &[u8]) -> Vec<u8> {
    assert!(payload.len() <= 255);
    let mut v = vec![0xAA, 0x55, payload.len() as u8];
    v.extend_from_slice(payload);
    let cs = v[2..].iter().fold(0u8, |a, b| a ^ b);
    v.push(cs);
    v
}

fn encode(command: Command) -> Vec<u8> {
    let mut out = [0u8; MAX_COMMAND_PACKET_LEN];
    let n = command.encode(&mut out).unwrap();
    assert_eq!(n, command.packet_len());
    out[..n].to_vec()
}

fn feedback_of(frame: &[u8]) -> Vec<Result<Feedback<'_>, FeedbackError>> {
    Packet::parse(frame).unwrap().feedback().collect()
}

fn close(a: f32, b: f64, rel: f64) -> bool {
    let a = f64::from(a);
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

// ---------------------------------------------------------------------------------------------
// Literal packets used in several tests
// ---------------------------------------------------------------------------------------------

/// Sound Sequence "button" (§2: ID 0x04, LEN 1, seq 3). LENGTH = 3.
/// XOR: 03^04 = 07, ^01 = 06, ^03 = 05.
const SEQ_BUTTON: [u8; 7] = [0xAA, 0x55, 0x03, 0x04, 0x01, 0x03, 0x05];

/// GP output 0x01F0 (power rails + LED1 red): ID 0x0C LEN 2, data F0 01. LENGTH 4.
/// XOR: 04^0C = 08, ^02 = 0A, ^F0 = FA, ^01 = FB.
const GP_LED1_RED: [u8; 8] = [0xAA, 0x55, 0x04, 0x0C, 0x02, 0xF0, 0x01, 0xFB];

/// Base control speed 100 (64 00), radius -100 (9C FF). LENGTH 6.
/// XOR: 06^01 = 07, ^04 = 03, ^64 = 67, ^00 = 67, ^9C = FB, ^FF = 04.
/// (Also the unit-test vector of the third-party rust-aarhus/kobuki-interface crate.)
const BASE_100_M100: [u8; 10] = [0xAA, 0x55, 0x06, 0x01, 0x04, 0x64, 0x00, 0x9C, 0xFF, 0x04];

/// GP output 0x55AA: the payload holds the bytes `AA 55`. XOR: 04^0C = 08, ^02 = 0A, ^AA = A0,
/// ^55 = F5.
const GP_AA55: [u8; 8] = [0xAA, 0x55, 0x04, 0x0C, 0x02, 0xAA, 0x55, 0xF5];

/// A real 81-byte default feedback packet captured from a Kobuki (published in
/// rust-aarhus/kobuki-interface `src/rx/feedback_decoder.rs`; §1.2, §3.1): LENGTH 0x4D = 77,
/// sub-payloads 01 (17 B), 03 (5), 04 (9), 05 (8), 06 (4), 0D with 2 samples (16), 10 (18).
const CAPTURE: [u8; 81] = [
    0xaa, 0x55, 0x4d, // header, LENGTH 77
    0x01, 0x0f, 0xa8, 0x0b, 0x00, 0x00, 0x00, 0xfc, 0xff, 0xef, 0xf3, 0x00, 0x00, 0x00, 0x00, 0x9d, 0x00,
    0x03, 0x03, 0x00, 0x00, 0x00, // docking IR
    0x04, 0x07, 0x9b, 0xe7, 0x00, 0x00, 0x00, 0x00, 0x00, // inertia
    0x05, 0x06, 0x89, 0x06, 0xad, 0x07, 0x49, 0x06, // cliff
    0x06, 0x02, 0x00, 0x00, // current
    0x0d, 0x0e, 0xee, 0x06, 0x2a, 0x00, 0x92, 0xff, 0xbc, 0xff, 0x23, 0x00, 0x98, 0xff, 0xb9,
    0xff, // gyro
    0x10, 0x10, 0x00, 0x00, 0xff, 0x0f, 0xff, 0x0f, 0xff, 0x0f, 0xff, 0x0f, 0xf0, 0x0f, 0x00, 0x00, 0x00,
    0x00, 0x62, // checksum
];

// ---------------------------------------------------------------------------------------------
// Commands (§2)
// ---------------------------------------------------------------------------------------------

#[test]
fn base_control_bytes() {
    assert_eq!(encode(BaseControl { speed: 100, radius: -100 }.into()), BASE_100_M100);
    // speed -200 = 0xFF38 -> 38 FF, radius 0 -> 00 00. LENGTH 6.
    // XOR: 06^01 = 07, ^04 = 03, ^38 = 3B, ^FF = C4, ^00 ^00 = C4.
    assert_eq!(
        encode(BaseControl { speed: -200, radius: 0 }.into()),
        [0xAA, 0x55, 0x06, 0x01, 0x04, 0x38, 0xFF, 0x00, 0x00, 0xC4]
    );
    // STOP: all data zero; XOR 06^01^04 = 03.
    assert_eq!(encode(BaseControl::STOP.into()), [0xAA, 0x55, 0x06, 0x01, 0x04, 0, 0, 0, 0, 0x03]);
}

#[test]
fn sound_bytes() {
    // 440 Hz: note = 1 / (440 * 0.00000275) = 826.45 -> 826 = 0x033A.
    assert_eq!(Sound::note_for_frequency(440.0), Some(826));
    // ID 03 LEN 03, note 3A 03, duration 100 = 0x64. LENGTH 5.
    // XOR: 05^03 = 06, ^03 = 05, ^3A = 3F, ^03 = 3C, ^64 = 58.
    assert_eq!(
        encode(Sound { note: 826, duration_ms: 100 }.into()),
        [0xAA, 0x55, 0x05, 0x03, 0x03, 0x3A, 0x03, 0x64, 0x58]
    );
    assert_eq!(Sound::note_for_frequency(0.0), None);
    assert_eq!(Sound::note_for_frequency(-1.0), None);
    assert_eq!(Sound::note_for_frequency(f32::NAN), None);
    assert_eq!(Sound::note_for_frequency(f32::INFINITY), None);
    assert_eq!(Sound::note_for_frequency(1.0), None); // 363636 does not fit u16
    assert_eq!(Sound::note_for_frequency(1e30), None); // rounds to 0
}

#[test]
fn sound_sequence_bytes() {
    assert_eq!(encode(SoundSequence::Button.into()), SEQ_BUTTON);
    // Each sequence: AA 55 03 04 01 s (03^04^01 ^ s) = 06 ^ s.
    let all = [
        (SoundSequence::On, 0u8),
        (SoundSequence::Off, 1),
        (SoundSequence::Recharge, 2),
        (SoundSequence::Button, 3),
        (SoundSequence::Error, 4),
        (SoundSequence::CleaningStart, 5),
        (SoundSequence::CleaningEnd, 6),
    ];
    let expected_cs = [0x06, 0x07, 0x04, 0x05, 0x02, 0x03, 0x00];
    for ((seq, s), cs) in all.into_iter().zip(expected_cs) {
        assert_eq!(encode(seq.into()), [0xAA, 0x55, 0x03, 0x04, 0x01, s, cs], "{seq:?}");
    }
}

#[test]
fn request_extra_bytes() {
    // The driver's 0x000B: ID 09 LEN 02, 0B 00. XOR: 04^09 = 0D, ^02 = 0F, ^0B = 04, ^00 = 04.
    assert_eq!(RequestExtra::ALL.flags, 0x000B);
    assert_eq!(encode(RequestExtra::ALL.into()), [0xAA, 0x55, 0x04, 0x09, 0x02, 0x0B, 0x00, 0x04]);
    // Unique id only (0x0008): XOR 04^09^02^08^00 = 07.
    assert_eq!(
        encode(RequestExtra { flags: RequestExtra::UNIQUE_DEVICE_ID }.into()),
        [0xAA, 0x55, 0x04, 0x09, 0x02, 0x08, 0x00, 0x07]
    );
}

#[test]
fn gp_output_bytes_and_bits() {
    assert_eq!(GpOutput::default().bits, 0x00F0);
    let red1 = GpOutput::DEFAULT.with_led1(LedColour::Red);
    assert_eq!(red1.bits, 0x01F0);
    assert_eq!(encode(red1.into()), GP_LED1_RED);
    // LED2 green is LED1 green << 2 = 0x0800: 0x08F0 -> F0 08. XOR: 04^0C^02 = 0A, ^F0 = FA, ^08 = F2.
    let green2 = GpOutput::DEFAULT.with_led2(LedColour::Green);
    assert_eq!(green2.bits, 0x08F0);
    assert_eq!(encode(green2.into()), [0xAA, 0x55, 0x04, 0x0C, 0x02, 0xF0, 0x08, 0xF2]);
    // Orange = red | green; setting a colour replaces the previous one of that LED only.
    assert_eq!(red1.with_led2(LedColour::Orange).bits, 0x0DF0);
    assert_eq!(red1.with_led2(LedColour::Orange).with_led1(LedColour::Off).bits, 0x0CF0);
    assert_eq!(red1.with_led1(LedColour::Green).bits, 0x02F0);
    // Digital outputs and power rails.
    assert_eq!(GpOutput::DEFAULT.with_digital_output(2, true).bits, 0x00F4);
    assert_eq!(GpOutput::DEFAULT.with_digital_output(4, true).bits, 0x00F0);
    assert_eq!(GpOutput::DEFAULT.with_power(GpOutput::EXT_12V_5A | 0x0100, false).bits, 0x00B0);
}

#[test]
fn controller_gain_bytes() {
    // Set, user gains Kp 100 000, Ki 100, Kd 2 000: ID 0D LEN 0D, type 01,
    // P 100000 = 0x000186A0 -> A0 86 01 00, I 100 = 0x64 -> 64 00 00 00, D 2000 = 0x07D0 -> D0 07 00 00.
    // LENGTH 15 = 0F. XOR: 0F^0D = 02, ^0D = 0F, ^01 = 0E, ^A0 = AE, ^86 = 28, ^01 = 29, ^00 = 29,
    // ^64 = 4D, ^00^00^00 = 4D, ^D0 = 9D, ^07 = 9A, ^00^00 = 9A.
    let user = SetControllerGain { gain_type: GainType::User, p: 100_000, i: 100, d: 2_000 };
    assert_eq!(
        encode(user.into()),
        [
            0xAA, 0x55, 0x0F, 0x0D, 0x0D, 0x01, 0xA0, 0x86, 0x01, 0x00, 0x64, 0x00, 0x00, 0x00, 0xD0, 0x07,
            0x00, 0x00, 0x9A
        ]
    );
    // Factory: same gains, type 00, so the checksum is 9A ^ 01 = 9B.
    assert_eq!(
        encode(SetControllerGain::FACTORY.into()),
        [
            0xAA, 0x55, 0x0F, 0x0D, 0x0D, 0x00, 0xA0, 0x86, 0x01, 0x00, 0x64, 0x00, 0x00, 0x00, 0xD0, 0x07,
            0x00, 0x00, 0x9B
        ]
    );
    // Get: ID 0E LEN 01, reserved 00. XOR: 03^0E = 0D, ^01 = 0C, ^00 = 0C.
    assert_eq!(encode(GetControllerGain.into()), [0xAA, 0x55, 0x03, 0x0E, 0x01, 0x00, 0x0C]);
    // The IDs are 13 and 14, not the doc tables' 1 (§8 item 1).
    assert_eq!((cmd_id::SET_CONTROLLER_GAIN, cmd_id::GET_CONTROLLER_GAIN), (13, 14));
}

#[test]
fn several_commands_in_one_packet() {
    // BaseControl(0, 0) | RequestExtra(0x000B) | GetControllerGain: payload
    // 01 04 00 00 00 00 | 09 02 0B 00 | 0E 01 00 = 13 bytes, LENGTH 0D.
    // XOR: 0D^01 = 0C, ^04 = 08, (^00 x4) = 08, ^09 = 01, ^02 = 03, ^0B = 08, ^00 = 08, ^0E = 06,
    // ^01 = 07, ^00 = 07.
    let cmds = [Command::BaseControl(BaseControl::STOP), RequestExtra::ALL.into(), GetControllerGain.into()];
    let mut out = [0u8; 64];
    let n = encode_commands(&cmds, &mut out).unwrap();
    assert_eq!(
        &out[..n],
        [
            0xAA, 0x55, 0x0D, 0x01, 0x04, 0x00, 0x00, 0x00, 0x00, 0x09, 0x02, 0x0B, 0x00, 0x0E, 0x01, 0x00,
            0x07
        ]
    );
    // The packet is valid and walks back into the same sub-payloads.
    let packet = Packet::parse(&out[..n]).unwrap();
    let ids: Vec<u8> = packet.sub_payloads().map(|s| s.unwrap().id).collect();
    assert_eq!(ids, [1, 9, 14]);
}

#[test]
fn encoder_errors() {
    // The longest command packet is 19 bytes and fits exactly.
    let gain: Command = SetControllerGain::FACTORY.into();
    assert_eq!(MAX_COMMAND_PACKET_LEN, 19);
    let mut exact = [0u8; 19];
    assert_eq!(gain.encode(&mut exact), Ok(19));
    let mut short = [0u8; 18];
    assert_eq!(gain.encode(&mut short), Err(EncodeError::BufferTooSmall { needed: 19, available: 18 }));
    assert_eq!(gain.encode(&mut [0u8; 3]), Err(EncodeError::BufferTooSmall { needed: 4, available: 3 }));
    assert_eq!(encode_commands(&[], &mut [0u8; 8]), Err(EncodeError::NoSubPayloads));

    // Raw sub-payloads: empty data is refused, a 255-byte payload is the limit.
    let mut buf = [0u8; 300];
    let mut w = PacketWriter::new(&mut buf).unwrap();
    assert_eq!(w.sub_payload(0x40, &[]).err(), Some(EncodeError::EmptySubPayload { id: 0x40 }));
    assert_eq!(w.sub_payload(0x40, &[0; 254]).err(), Some(EncodeError::PayloadTooLong { len: 256 }));
    w.sub_payload(0x40, &[7; 200]).unwrap();
    assert_eq!(w.sub_payload(0x41, &[0; 54]).err(), Some(EncodeError::PayloadTooLong { len: 258 }));
    // A failed call leaves the packet unchanged; 202 + 53 = 255 then fits.
    w.sub_payload(0x41, &[1; 51]).unwrap();
    assert_eq!(w.payload_len(), 255);
    let n = w.finish().unwrap();
    assert_eq!(n, 259);
    let p = Packet::parse(&buf[..n]).unwrap();
    assert_eq!(p.payload().len(), 255);

    // A buffer that runs out mid-packet.
    let mut small = [0u8; 10];
    let mut w = PacketWriter::new(&mut small).unwrap();
    w.sub_payload(1, &[1, 2, 3, 4]).unwrap(); // 3 + 6 + 1 = 10
    assert_eq!(w.sub_payload(2, &[1]).err(), Some(EncodeError::BufferTooSmall { needed: 13, available: 10 }));
    assert_eq!(w.finish(), Ok(10));
}

// ---------------------------------------------------------------------------------------------
// Framing (§1.1)
// ---------------------------------------------------------------------------------------------

#[test]
fn packet_parse_errors() {
    assert_eq!(Packet::parse(&[0xAA, 0x55]), Err(FrameError::Truncated { needed: 4, available: 2 }));
    assert_eq!(Packet::parse(&[0xAA, 0x56, 0, 0]), Err(FrameError::BadHeader { found: [0xAA, 0x56] }));
    assert_eq!(Packet::parse(&SEQ_BUTTON[..6]), Err(FrameError::Truncated { needed: 7, available: 6 }));
    let mut long = SEQ_BUTTON.to_vec();
    long.push(0);
    assert_eq!(Packet::parse(&long), Err(FrameError::TrailingBytes { count: 1 }));
    let mut bad = SEQ_BUTTON;
    bad[6] = 0x06;
    assert_eq!(Packet::parse(&bad), Err(FrameError::BadChecksum { stored: 0x06, computed: 0x05 }));
    // LENGTH 0 with checksum 0 is accepted, as by the reference (§8 item 4).
    let empty = Packet::parse(&[0xAA, 0x55, 0x00, 0x00]).unwrap();
    assert!(empty.payload().is_empty());
    assert_eq!(empty.sub_payloads().count(), 0);
    let p = Packet::parse(&SEQ_BUTTON).unwrap();
    assert_eq!((p.payload(), p.checksum(), p.as_bytes()), (&[4u8, 1, 3][..], 0x05, &SEQ_BUTTON[..]));
    assert_eq!(checksum(&SEQ_BUTTON[2..]), 0);
}

#[test]
fn sub_payload_walk_errors() {
    // LEN runs past the end: 01 0F with 2 data bytes (§1.3 (g)).
    let mut it = SubPayloads::new(&[0x01, 0x0F, 0x00, 0x00]);
    assert_eq!(it.next(), Some(Err(SubPayloadError::Overrun { offset: 0, id: 1, len: 15, available: 2 })));
    assert_eq!(it.next(), None);
    // A lone ID byte after a good sub-payload.
    let mut it = SubPayloads::new(&[0x06, 0x02, 0x01, 0x02, 0x07]);
    assert_eq!(it.next(), Some(Ok(SubPayload { id: 6, data: &[1, 2] })));
    assert_eq!(it.next(), Some(Err(SubPayloadError::Truncated { offset: 4 })));
    assert_eq!(it.next(), None);
    // An empty sub-payload is well-formed framing.
    let mut it = SubPayloads::new(&[0x20, 0x00]);
    assert_eq!(it.next(), Some(Ok(SubPayload { id: 0x20, data: &[] })));
    assert_eq!(it.next(), None);
}

// ---------------------------------------------------------------------------------------------
// Feedback (§3)
// ---------------------------------------------------------------------------------------------

#[test]
fn captured_default_packet_decodes_field_by_field() {
    let fb = feedback_of(&CAPTURE);
    assert_eq!(fb.len(), 7);
    // 01 0F: a8 0b -> ts 0x0BA8 = 2984; bumper 00, wheel drop 00, cliff 00; left fc ff = 65532;
    // right ef f3 = 0xF3EF = 62447; pwm 00 00; buttons 00; charger 00; battery 9d = 157 (15.7 V);
    // over current 00.
    assert_eq!(
        fb[0],
        Ok(Feedback::BasicSensorData(BasicSensorData {
            timestamp_ms: 2984,
            bumper: 0,
            wheel_drop: 0,
            cliff: 0,
            left_encoder: 65532,
            right_encoder: 62447,
            left_pwm: 0,
            right_pwm: 0,
            buttons: 0,
            charger: 0,
            battery: 157,
            over_current: 0,
        }))
    );
    assert_eq!(fb[1], Ok(Feedback::DockingIr(DockingIr { right: 0, central: 0, left: 0 })));
    // 04 07: 9b e7 -> 0xE79B = 59291 - 65536 = -6245 (-62.45 deg); rate 0; 3 unused zeros.
    let Ok(Feedback::Inertia(inertia)) = fb[2] else { panic!("{:?}", fb[2]) };
    assert_eq!(inertia, Inertia { angle: -6245, angle_rate: 0, unused: [0, 0, 0] });
    // -62.45 * pi / 180 = -1.0899581.
    assert!(close(inertia.heading_rad(), -1.089958117870459, 1e-6));
    // 05 06: 0x0689 = 1673, 0x07AD = 1965, 0x0649 = 1609.
    assert_eq!(fb[3], Ok(Feedback::Cliff(Cliff { right: 1673, central: 1965, left: 1609 })));
    assert_eq!(fb[4], Ok(Feedback::Current(Current { left: 0, right: 0 })));
    // 0d 0e: frame ee = 238, followed 06 (2 samples): (0x002a, 0xff92, 0xffbc) = (42, -110, -68),
    // (0x0023, 0xff98, 0xffb9) = (35, -104, -71).
    let Ok(Feedback::RawGyro(gyro)) = fb[5] else { panic!("{:?}", fb[5]) };
    assert_eq!((gyro.frame_id, gyro.followed_len, gyro.sample_count()), (238, 6, 2));
    assert_eq!(gyro.values().collect::<Vec<_>>(), [42, -110, -68, 35, -104, -71]);
    assert_eq!(
        gyro.samples().collect::<Vec<_>>(),
        [GyroSample { x: 42, y: -110, z: -68 }, GyroSample { x: 35, y: -104, z: -71 }]
    );
    // Robot frame: x = -0.00875 * -110 = 0.9625, y = 0.00875 * 42 = 0.3675, z = 0.00875 * -68 = -0.595.
    let [rx, ry, rz] = GyroSample { x: 42, y: -110, z: -68 }.robot_frame_deg_s();
    assert!(close(rx, 0.9625, 1e-6) && close(ry, 0.3675, 1e-6) && close(rz, -0.595, 1e-6));
    // 10 10: digital 0; analog 0x0FFF x4; unused 0x0FF0, 0, 0.
    assert_eq!(
        fb[6],
        Ok(Feedback::GpInput(GpInput { digital_in: 0, analog_in: [4095; 4], unused: [0x0FF0, 0, 0] }))
    );
}

/// Non-zero, signed and every-bit values for every streamed sub-payload plus EEPROM, in one
/// 106-byte packet (LENGTH 0x66 = 102 = 17 + 9 + 5 + 8 + 4 + 22 + 18 + 19).
#[test]
fn hand_built_packet_decodes_field_by_field() {
    let frame: [u8; 106] = [
        0xAA, 0x55, 0x66, //
        // Basic: ts 34 12 = 0x1234; bumper 05 (right|left); wheel drop 02 (left); cliff 04 (left);
        // left FA FF = 65530; right 04 00 = 4; pwm CE = -50, 7F = 127; buttons 04 (B2);
        // charger 16 = 22 (adapter, charging); battery A7 = 167 (16.7 V); over current 02 (right).
        0x01, 0x0F, 0x34, 0x12, 0x05, 0x02, 0x04, 0xFA, 0xFF, 0x04, 0x00, 0xCE, 0x7F, 0x04, 0x16, 0xA7, 0x02,
        // Inertia: D8 DC = 0xDCD8 = -9000 (-90 deg); D2 04 = 1234; unused 01 02 03.
        0x04, 0x07, 0xD8, 0xDC, 0xD2, 0x04, 0x01, 0x02, 0x03, //
        // Docking IR: right 08 FAR_CENTRE, central 12 FAR_LEFT|NEAR_CENTRE, left 24 FAR_RIGHT|NEAR_RIGHT.
        0x03, 0x03, 0x08, 0x12, 0x24, //
        // Cliff: FF 0F = 4095, 00 00 = 0, 00 08 = 2048.
        0x05, 0x06, 0xFF, 0x0F, 0x00, 0x00, 0x00, 0x08, //
        // Current: 3 (30 mA), 5 (50 mA).
        0x06, 0x02, 0x03, 0x05, //
        // Gyro: LEN 0x14 = 20 = 2 + 2 * 9; frame 7; 9 values: (1, -1, 32767), (-32768, 0, 256), (2, 3, 4).
        0x0D, 0x14, 0x07, 0x09, 0x01, 0x00, 0xFF, 0xFF, 0xFF, 0x7F, 0x00, 0x80, 0x00, 0x00, 0x00, 0x01, 0x02,
        0x00, 0x03, 0x00, 0x04, 0x00, //
        // GP input: digital 0x000F; analog 0, 4095, 0x0123 = 291, 0x0800 = 2048; unused 1, 2, 3.
        0x10, 0x10, 0x0F, 0x00, 0x00, 0x00, 0xFF, 0x0F, 0x23, 0x01, 0x00, 0x08, 0x01, 0x00, 0x02, 0x00, 0x03,
        0x00, //
        // EEPROM: LEN 0x11 = 17, frame 5, bytes 00..0F.
        0x0F, 0x11, 0x05, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B, 0x0C, 0x0D,
        0x0E, 0x0F, //
        // XOR of LENGTH and payload, sub-payload by sub-payload (each sub-payload's own XOR in
        // brackets): 66 ^ basic [2C] = 4A, ^ inertia [D1] = 9B, ^ dock [3E] = A5, ^ cliff [FB] = 5E,
        // ^ current [02] = 5C, ^ gyro [12] = 4E, ^ gp [D5] = 9B, ^ eeprom [1B] = 80.
        0x80,
    ];
    let fb = feedback_of(&frame);
    assert_eq!(fb.len(), 8);
    let Ok(Feedback::BasicSensorData(b)) = fb[0] else { panic!("{:?}", fb[0]) };
    assert_eq!(
        b,
        BasicSensorData {
            timestamp_ms: 0x1234,
            bumper: BasicSensorData::BUMPER_RIGHT | BasicSensorData::BUMPER_LEFT,
            wheel_drop: BasicSensorData::WHEEL_DROP_LEFT,
            cliff: BasicSensorData::CLIFF_LEFT,
            left_encoder: 65530,
            right_encoder: 4,
            left_pwm: -50,
            right_pwm: 127,
            buttons: BasicSensorData::BUTTON_2,
            charger: BasicSensorData::CHARGER_ADAPTER | BasicSensorData::CHARGER_CHARGING,
            battery: 167,
            over_current: BasicSensorData::OVER_CURRENT_RIGHT,
        }
    );
    assert!(close(b.battery_volts(), 16.7, 1e-6));
    assert_eq!(fb[1], Ok(Feedback::Inertia(Inertia { angle: -9000, angle_rate: 1234, unused: [1, 2, 3] })));
    let Ok(Feedback::Inertia(i)) = fb[1] else { unreachable!() };
    assert!(close(i.heading_rad(), -core::f64::consts::FRAC_PI_2, 1e-6));
    assert!(close(i.rate_rad_s(), 12.34f64.to_radians(), 1e-6));
    assert_eq!(
        fb[2],
        Ok(Feedback::DockingIr(DockingIr {
            right: DockingIr::FAR_CENTRE,
            central: DockingIr::FAR_LEFT | DockingIr::NEAR_CENTRE,
            left: DockingIr::FAR_RIGHT | DockingIr::NEAR_RIGHT,
        }))
    );
    assert_eq!(fb[3], Ok(Feedback::Cliff(Cliff { right: 4095, central: 0, left: 2048 })));
    assert_eq!(fb[4], Ok(Feedback::Current(Current { left: 3, right: 5 })));
    let Ok(Feedback::RawGyro(g)) = fb[5] else { panic!("{:?}", fb[5]) };
    assert_eq!((g.frame_id, g.followed_len, g.sample_count()), (7, 9, 3));
    assert_eq!(
        g.samples().collect::<Vec<_>>(),
        [
            GyroSample { x: 1, y: -1, z: 32767 },
            GyroSample { x: -32768, y: 0, z: 256 },
            GyroSample { x: 2, y: 3, z: 4 }
        ]
    );
    assert_eq!(
        fb[6],
        Ok(Feedback::GpInput(GpInput {
            digital_in: 0x000F,
            analog_in: [0, 4095, 291, 2048],
            unused: [1, 2, 3]
        }))
    );
    let mut bytes = [0u8; 16];
    for (k, b) in bytes.iter_mut().enumerate() {
        *b = k as u8;
    }
    assert_eq!(fb[7], Ok(Feedback::Eeprom(Eeprom { frame_id: 5, data: bytes })));
}

#[test]
fn on_request_sub_payloads() {
    // Hardware 1.0.4 = 0x00010004 -> 04 00 01 00; firmware 1.2.0 = 0x00010200 -> 00 02 01 00;
    // UDID 0x12345678, 1, 0xFFFFFFFF. LENGTH 6 + 6 + 14 = 26 = 0x1A.
    // XOR: 1A; ^0A^04^04^00^01^00 = 11; ^0B^04^00^02^01^00 = 1D; ^13^0C = 02; ^78^56^34^12 = 0A;
    // ^01 = 0B; ^FF^FF^FF^FF = 0B.
    let frame = [
        0xAA, 0x55, 0x1A, 0x0A, 0x04, 0x04, 0x00, 0x01, 0x00, 0x0B, 0x04, 0x00, 0x02, 0x01, 0x00, 0x13, 0x0C,
        0x78, 0x56, 0x34, 0x12, 0x01, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, 0x0B,
    ];
    let fb = feedback_of(&frame);
    let Ok(Feedback::HardwareVersion(hw)) = fb[0] else { panic!("{:?}", fb[0]) };
    assert_eq!(hw.word, VersionWord::Packed(0x0001_0004));
    assert_eq!(hw.version(), Some(Version { major: 1, minor: 0, patch: 4 }));
    let Ok(Feedback::FirmwareVersion(fw)) = fb[1] else { panic!("{:?}", fb[1]) };
    assert_eq!(fw.version(), Some(Version { major: 1, minor: 2, patch: 0 }));
    assert_eq!(fw.version().unwrap().to_string(), "1.2.0");
    assert_eq!(fb[2], Ok(Feedback::UniqueDeviceId(UniqueDeviceId { udid: [0x1234_5678, 1, 0xFFFF_FFFF] })));
    assert_eq!(fb.len(), 3);

    // Controller info: ID 0x15 LEN 0D, type 01, P 100000, I 100, D 2000 (same data as the Set
    // command above). LENGTH 0F. XOR: 0F^15 = 1A, ^0D = 17, ^01 = 16, ^A0^86^01 = 31, ^64 = 55,
    // ^D0 = 85, ^07 = 82.
    let frame = [
        0xAA, 0x55, 0x0F, 0x15, 0x0D, 0x01, 0xA0, 0x86, 0x01, 0x00, 0x64, 0x00, 0x00, 0x00, 0xD0, 0x07, 0x00,
        0x00, 0x82,
    ];
    assert_eq!(
        feedback_of(&frame),
        [Ok(Feedback::ControllerInfo(ControllerInfo { gain_type: 1, p: 100_000, i: 100, d: 2_000 }))]
    );
}

#[test]
fn legacy_two_byte_versions() {
    // Hardware LEN 2: 68 00 = 104 -> 1.0.4; firmware LEN 2: 6E 00 = 110 -> 1.1.0. LENGTH 8.
    // XOR: 08^0A = 02, ^02 = 00, ^68 = 68, ^00, ^0B = 63, ^02 = 61, ^6E = 0F.
    let frame = [0xAA, 0x55, 0x08, 0x0A, 0x02, 0x68, 0x00, 0x0B, 0x02, 0x6E, 0x00, 0x0F];
    let fb = feedback_of(&frame);
    let Ok(Feedback::HardwareVersion(hw)) = fb[0] else { panic!() };
    let Ok(Feedback::FirmwareVersion(fw)) = fb[1] else { panic!() };
    assert_eq!(hw.word, VersionWord::Legacy(104));
    assert_eq!(hw.version(), Some(Version { major: 1, minor: 0, patch: 4 }));
    assert_eq!(fw.version(), Some(Version { major: 1, minor: 1, patch: 0 }));
    // The other legacy codes of firmware.cpp, and an unknown one.
    let fw = |code| FirmwareVersion { word: VersionWord::Legacy(code) }.version();
    assert_eq!(fw(123), Some(Version { major: 1, minor: 0, patch: 0 }));
    assert_eq!(fw(10100), Some(Version { major: 1, minor: 1, patch: 0 }));
    assert_eq!(fw(10101), Some(Version { major: 1, minor: 1, patch: 1 }));
    assert_eq!(fw(111), Some(Version { major: 1, minor: 1, patch: 1 }));
    assert_eq!(fw(999), None);
    assert_eq!(HardwareVersion { word: VersionWord::Legacy(105) }.version(), None);
}

#[test]
fn unknown_ids_are_skipped_by_len() {
    // Unknown 0x20 with 3 bytes, reserved 20 (0x14) with LEN 0, then Current (1, 2) (§1.3 (f)).
    // LENGTH 0B. XOR: 0B^20 = 2B, ^03 = 28, ^AA = 82, ^BB = 39, ^CC = F5, ^14 = E1, ^00, ^06 = E7,
    // ^02 = E5, ^01 = E4, ^02 = E6.
    let frame = [0xAA, 0x55, 0x0B, 0x20, 0x03, 0xAA, 0xBB, 0xCC, 0x14, 0x00, 0x06, 0x02, 0x01, 0x02, 0xE6];
    assert_eq!(
        feedback_of(&frame),
        [
            Ok(Feedback::Unknown(SubPayload { id: 0x20, data: &[0xAA, 0xBB, 0xCC] })),
            Ok(Feedback::Unknown(SubPayload { id: fb_id::RESERVED, data: &[] })),
            Ok(Feedback::Current(Current { left: 1, right: 2 })),
        ]
    );
}

#[test]
fn wrong_length_for_known_id_is_an_error_and_skipped() {
    // Current with LEN 3 (the doc's "2 bytes each" would be LEN 4; the truth is 2), then a good
    // Docking IR. LENGTH 0A. XOR: 0A^06 = 0C, ^03 = 0F, ^01 = 0E, ^02 = 0C, ^03 = 0F, ^03 = 0C,
    // ^03 = 0F, ^01 = 0E, ^02 = 0C, ^04 = 08.
    let frame = [0xAA, 0x55, 0x0A, 0x06, 0x03, 0x01, 0x02, 0x03, 0x03, 0x03, 0x01, 0x02, 0x04, 0x08];
    assert_eq!(
        feedback_of(&frame),
        [
            Err(FeedbackError::BadLength { id: 6, len: 3, expected: 2 }),
            Ok(Feedback::DockingIr(DockingIr { right: 1, central: 2, left: 4 })),
        ]
    );
    // Decoding single sub-payloads: every fixed-length ID refuses one byte more and one less.
    let fixed = [(1u8, 15u16), (3, 3), (4, 7), (5, 6), (6, 2), (15, 17), (16, 16), (19, 12), (21, 13)];
    let zeros = [0u8; 20];
    for (id, len) in fixed {
        let n = usize::from(len);
        assert!(Feedback::decode(SubPayload { id, data: &zeros[..n] }).is_ok(), "id {id}");
        for bad in [n - 1, n + 1] {
            assert_eq!(
                Feedback::decode(SubPayload { id, data: &zeros[..bad] }),
                Err(FeedbackError::BadLength { id, len: bad as u8, expected: len }),
                "id {id} len {bad}"
            );
        }
    }
    // Versions: 2 and 4 accepted, 0, 1, 3, 5 refused.
    for id in [10u8, 11] {
        for n in [2usize, 4] {
            assert!(Feedback::decode(SubPayload { id, data: &zeros[..n] }).is_ok());
        }
        for n in [0usize, 1, 3, 5] {
            assert_eq!(
                Feedback::decode(SubPayload { id, data: &zeros[..n] }),
                Err(FeedbackError::BadLength { id, len: n as u8, expected: 4 })
            );
        }
    }
}

#[test]
fn gyro_length_rules() {
    fn decode(data: &[u8]) -> Result<Feedback<'_>, FeedbackError> {
        Feedback::decode(SubPayload { id: fb_id::RAW_GYRO, data })
    }
    // LEN 4 = 2 + 2 * 1: one value, no whole sample (accepted, as in the reference).
    let Ok(Feedback::RawGyro(g)) = decode(&[9, 1, 0x34, 0x12]) else { panic!() };
    assert_eq!((g.values().collect::<Vec<_>>(), g.sample_count(), g.samples().count()), (vec![0x1234], 0, 0));
    // LEN 4 but followed_len 2 -> needs LEN 6.
    assert_eq!(decode(&[0, 2, 1, 0]), Err(FeedbackError::BadLength { id: 13, len: 4, expected: 6 }));
    // Below the minimum LEN 4 (`payloadBase(true, 4)`), even when consistent (followed 0, LEN 2).
    assert_eq!(decode(&[0, 0]), Err(FeedbackError::BadLength { id: 13, len: 2, expected: 4 }));
    assert_eq!(decode(&[0, 1, 0]), Err(FeedbackError::BadLength { id: 13, len: 3, expected: 4 }));
    // More than the firmware's 8 samples is still decoded (borrowed, no capacity limit).
    let mut long = vec![0u8, 27];
    long.extend((0..27u16).flat_map(|v| v.to_le_bytes()));
    let Ok(Feedback::RawGyro(g)) = decode(&long) else { panic!() };
    assert_eq!(g.sample_count(), 9);
    assert!(g.sample_count() > MAX_GYRO_SAMPLES);
    assert_eq!(g.samples().last(), Some(GyroSample { x: 24, y: 25, z: 26 }));
    // followed_len 126 makes LEN 254, the largest consistent value; 127 would need 256.
    let mut v = vec![0u8; 254];
    v[1] = 126;
    let Ok(Feedback::RawGyro(g)) = decode(&v) else { panic!() };
    assert_eq!((g.values().count(), g.sample_count(), g.samples().count()), (126, 42, 42));
    let mut v = vec![0u8; 253];
    v[1] = 127;
    assert_eq!(decode(&v), Err(FeedbackError::BadLength { id: 13, len: 253, expected: 256 }));
}

#[test]
fn overrunning_sub_payload_is_rejected() {
    // Current claims LEN 5 with 2 bytes left: LENGTH 4, payload 06 05 01 02.
    // XOR: 04^06 = 02, ^05 = 07, ^01 = 06, ^02 = 04.
    let frame = [0xAA, 0x55, 0x04, 0x06, 0x05, 0x01, 0x02, 0x04];
    assert_eq!(
        feedback_of(&frame),
        [Err(FeedbackError::Framing(SubPayloadError::Overrun { offset: 0, id: 6, len: 5, available: 2 }))]
    );
}

// ---------------------------------------------------------------------------------------------
// Packet finder (§1.3)
// ---------------------------------------------------------------------------------------------

const BOTH: [Resync; 2] = [Resync::Reference, Resync::Rescan];

#[test]
fn finder_skips_leading_garbage() {
    // (a) 4 garbage bytes, one of them a lone 55.
    let stream = cat(&[&[0x00, 0xFF, 0x55, 0x13], &SEQ_BUTTON]);
    for r in BOTH {
        check_stream(r, &stream, &[Ev::NoHeader(4), Ev::Packet(SEQ_BUTTON.to_vec())]);
    }
}

#[test]
fn finder_handles_stray_aa_before_header() {
    // (b) AA AA 55: the first AA is dropped, one byte, as in `WaitForStx`.
    for r in BOTH {
        check_stream(r, &cat(&[&[0xAA], &SEQ_BUTTON]), &[Ev::NoHeader(1), Ev::Packet(SEQ_BUTTON.to_vec())]);
        check_stream(
            r,
            &cat(&[&[0xAA, 0xAA, 0xAA], &SEQ_BUTTON]),
            &[Ev::NoHeader(3), Ev::Packet(SEQ_BUTTON.to_vec())],
        );
        check_stream(
            r,
            &cat(&[&[0xAA, 0x00, 0xAA, 0x56], &SEQ_BUTTON]),
            &[Ev::NoHeader(4), Ev::Packet(SEQ_BUTTON.to_vec())],
        );
        // Between two packets.
        check_stream(
            r,
            &cat(&[&SEQ_BUTTON, &[0xAA], &GP_LED1_RED]),
            &[Ev::Packet(SEQ_BUTTON.to_vec()), Ev::NoHeader(1), Ev::Packet(GP_LED1_RED.to_vec())],
        );
    }
}

#[test]
fn finder_byte_at_a_time_emits_exactly_at_the_last_byte() {
    for r in BOTH {
        let mut finder = PacketFinder::new(r);
        for (k, &b) in CAPTURE.iter().enumerate() {
            let mut events = Vec::new();
            finder.push(b, |e| events.push(own(e)));
            if k + 1 < CAPTURE.len() {
                assert!(events.is_empty(), "byte {k}");
                assert_eq!(finder.buffered(), k + 1);
            } else {
                assert_eq!(events, [Ev::Packet(CAPTURE.to_vec())]);
                assert_eq!(finder.buffered(), 0);
            }
        }
        assert_eq!(finder.stats(), FinderStats { packets: 1, ..FinderStats::default() });
    }
}

#[test]
fn finder_frames_by_length_not_by_aa55() {
    // (e) AA 55 inside a payload, and a whole valid frame inside a payload: unknown sub-payload
    // 0x30 whose 7 data bytes are SEQ_BUTTON. LENGTH 9. XOR: 09^30 = 39, ^07 = 3E, ^AA = 94,
    // ^55 = C1, then the inner frame's own bytes from its LENGTH XOR to 0 -> C1.
    let nested = [0xAA, 0x55, 0x09, 0x30, 0x07, 0xAA, 0x55, 0x03, 0x04, 0x01, 0x03, 0x05, 0xC1];
    let stream = cat(&[&GP_AA55, &nested, &SEQ_BUTTON]);
    for r in BOTH {
        check_stream(
            r,
            &stream,
            &[Ev::Packet(GP_AA55.to_vec()), Ev::Packet(nested.to_vec()), Ev::Packet(SEQ_BUTTON.to_vec())],
        );
    }
}

#[test]
fn finder_never_emits_a_bad_checksum() {
    // (c), (d): SEQ_BUTTON with checksum 06 instead of 05, then a good packet.
    let mut bad = SEQ_BUTTON;
    bad[6] = 0x06;
    let stream = cat(&[&bad, &GP_LED1_RED]);
    // Reference: the whole 7-byte frame is dropped.
    check_stream(
        Resync::Reference,
        &stream,
        &[Ev::BadChecksum(7, 7, 0x06, 0x05), Ev::Packet(GP_LED1_RED.to_vec())],
    );
    // Rescan: its header is dropped, then its 5 other bytes are garbage (no AA among them).
    check_stream(
        Resync::Rescan,
        &stream,
        &[Ev::BadChecksum(2, 7, 0x06, 0x05), Ev::NoHeader(5), Ev::Packet(GP_LED1_RED.to_vec())],
    );
    // A corrupted payload byte: SEQ_BUTTON with seq 03 -> 07; computed XOR 03^04^01^07 = 01.
    let mut bad = SEQ_BUTTON;
    bad[5] = 0x07;
    check_stream(Resync::Reference, &bad, &[Ev::BadChecksum(7, 7, 0x05, 0x01)]);
}

#[test]
fn finder_corrupted_length_smaller() {
    // SEQ_BUTTON with LENGTH 03 -> 01: the claimed frame is AA 55 01 04 | 01, XOR 01^04 = 05 vs
    // stored 01. Its real tail 03 05 is then garbage.
    let bad = [0xAA, 0x55, 0x01, 0x04, 0x01, 0x03, 0x05];
    let stream = cat(&[&bad, &GP_LED1_RED]);
    check_stream(
        Resync::Reference,
        &stream,
        &[Ev::BadChecksum(5, 5, 0x01, 0x05), Ev::NoHeader(2), Ev::Packet(GP_LED1_RED.to_vec())],
    );
    check_stream(
        Resync::Rescan,
        &stream,
        &[Ev::BadChecksum(2, 5, 0x01, 0x05), Ev::NoHeader(5), Ev::Packet(GP_LED1_RED.to_vec())],
    );
}

#[test]
fn finder_corrupted_length_larger() {
    // SEQ_BUTTON with LENGTH 03 -> 20 claims 3 + 32 + 1 = 36 bytes, swallowing GP_LED1_RED (8),
    // BASE_100_M100 (10), GP_AA55 (8) and the first 3 bytes (AA 55 4D) of CAPTURE; 7 + 8 + 10 +
    // 8 + 3 = 36. Then SEQ_BUTTON again.
    let bad = [0xAA, 0x55, 0x20, 0x04, 0x01, 0x03, 0x05];
    let stream = cat(&[&bad, &GP_LED1_RED, &BASE_100_M100, &GP_AA55, &CAPTURE, &SEQ_BUTTON]);
    // The claimed frame's checksum byte is CAPTURE[2] = 4D; its covered bytes are LENGTH 20,
    // 04 01 03 05 (XOR 20^04^01^03^05 = 23), three whole packets from their header (each
    // contributes AA^55 = FF, as its LENGTH..checksum XORs to 0: FF^FF^FF = FF) and CAPTURE's
    // AA 55 (FF): 23 ^ FF ^ FF = 23.
    let claimed = 36;
    let (stored, computed) = (0x4D, 0x23);
    // Reference: 36 bytes gone; the rest of CAPTURE (78 bytes) is garbage; SEQ_BUTTON found.
    check_stream(
        Resync::Reference,
        &stream,
        &[
            Ev::BadChecksum(claimed, claimed, stored, computed),
            Ev::NoHeader(CAPTURE.len() - 3),
            Ev::Packet(SEQ_BUTTON.to_vec()),
        ],
    );
    // Rescan: only the false header goes; everything intact inside the span is recovered.
    check_stream(
        Resync::Rescan,
        &stream,
        &[
            Ev::BadChecksum(2, claimed, stored, computed),
            Ev::NoHeader(5),
            Ev::Packet(GP_LED1_RED.to_vec()),
            Ev::Packet(BASE_100_M100.to_vec()),
            Ev::Packet(GP_AA55.to_vec()),
            Ev::Packet(CAPTURE.to_vec()),
            Ev::Packet(SEQ_BUTTON.to_vec()),
        ],
    );
}

#[test]
fn finder_finish_reports_what_is_left() {
    // Garbage, then a partial frame.
    let stream = cat(&[&[1, 2, 3], &CAPTURE[..10]]);
    for r in BOTH {
        check_stream(r, &stream, &[Ev::NoHeader(3), Ev::Incomplete(CAPTURE[..10].to_vec())]);
        // Trailing garbage and a lone AA.
        check_stream(
            r,
            &[&SEQ_BUTTON[..], &[9, 9, 0xAA]].concat(),
            &[Ev::Packet(SEQ_BUTTON.to_vec()), Ev::NoHeader(2), Ev::Incomplete(vec![0xAA])],
        );
    }
    let mut finder = PacketFinder::default();
    finder.feed(&[5, 6, 7], |_| panic!("nothing to report yet"));
    assert_eq!((finder.pending_garbage(), finder.buffered()), (3, 0));
    finder.reset();
    assert_eq!((finder.pending_garbage(), finder.stats()), (0, FinderStats::default()));
}

#[test]
fn finder_empty_and_largest_packets() {
    // LENGTH 0 is accepted (reference behaviour, §8 item 4).
    for r in BOTH {
        check_stream(r, &[0xAA, 0x55, 0x00, 0x00], &[Ev::Packet(vec![0xAA, 0x55, 0x00, 0x00])]);
    }
    // A 259-byte packet (LENGTH 255: one unknown sub-payload of 253 bytes 0..252), fed byte by
    // byte after an `AA AA 55` lead-in, then another packet.
    let payload: Vec<u8> = [0x40, 253].into_iter().chain(0..253u8).collect();
    let big = frame_of(&payload);
    assert_eq!(big.len(), MAX_PACKET_LEN);
    assert_eq!(FINDER_CAPACITY, 259);
    let stream = cat(&[&[0xAA], &big, &SEQ_BUTTON]);
    for r in BOTH {
        check_stream(
            r,
            &stream,
            &[Ev::NoHeader(1), Ev::Packet(big.clone()), Ev::Packet(SEQ_BUTTON.to_vec())],
        );
    }
    let p = Packet::parse(&big).unwrap();
    let subs: Vec<_> = p.feedback().collect();
    assert_eq!(subs.len(), 1);
    assert!(matches!(subs[0], Ok(Feedback::Unknown(SubPayload { id: 0x40, data })) if data.len() == 253));
}

#[test]
fn finder_dropped_display_and_bytes() {
    let mut bad = SEQ_BUTTON;
    bad[6] = 0x06;
    let mut lines = Vec::new();
    let mut dropped_bytes = Vec::new();
    let mut finder = PacketFinder::new(Resync::Reference);
    finder.feed(&cat(&[&[0x11, 0x22], &bad, &[0xAA, 0x55]]), |e| {
        if let Event::Dropped(d) = e {
            lines.push(d.to_string());
            dropped_bytes.push(d.bytes().map(<[u8]>::to_vec));
        }
    });
    finder.finish(|e| {
        if let Event::Dropped(d) = e {
            lines.push(d.to_string());
            dropped_bytes.push(d.bytes().map(<[u8]>::to_vec));
        }
    });
    assert_eq!(
        lines,
        [
            "dropped 2 bytes: no AA 55 header",
            "dropped 7 bytes: 7-byte frame failed its checksum (stored 0x06, computed 0x05)",
            "dropped 2 bytes: incomplete frame at end of input",
        ]
    );
    assert_eq!(dropped_bytes, [None, Some(bad.to_vec()), Some(vec![0xAA, 0x55])]);
    assert_eq!(finder.stats(), FinderStats { packets: 0, bad_checksums: 1, malformed: 0, dropped_bytes: 11 });
}

/// Deterministic 64-bit LCG (Knuth's MMIX constants); the high byte is the output.
struct Lcg(u64);

impl Lcg {
    fn next_u8(&mut self) -> u8 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 56) as u8
    }
    fn below(&mut self, n: u32) -> u32 {
        (u32::from(self.next_u8()) << 8 | u32::from(self.next_u8())) % n
    }
}

/// Feeds `stream` in chunks of random length; returns events paired with their stream offset
/// (every byte is accounted for exactly once and events come in stream order, so the offset
/// of an event is the sum of the byte counts of the events before it).
fn run_tracked(resync: Resync, stream: &[u8], rng: &mut Lcg) -> (Vec<(usize, Ev)>, PacketFinder) {
    run_tracked_with(PacketFinder::new(resync), stream, rng)
}

fn run_tracked_with(
    mut finder: PacketFinder,
    stream: &[u8],
    rng: &mut Lcg,
) -> (Vec<(usize, Ev)>, PacketFinder) {
    let mut events = Vec::new();
    let mut pos = 0usize;
    let mut record = |e: Event<'_>, events: &mut Vec<(usize, Ev)>| {
        let len = match e {
            Event::Packet(p) => {
                // Every emitted packet is a valid frame.
                assert_eq!(Packet::parse(p.as_bytes()), Ok(p));
                p.as_bytes().len()
            }
            Event::Dropped(d) => d.count,
        };
        events.push((pos, own(e)));
        pos += len;
    };
    let mut rest = stream;
    while !rest.is_empty() {
        let n = (rng.below(40) as usize).min(rest.len());
        let (now, later) = rest.split_at(n);
        finder.feed(now, |e| record(e, &mut events));
        rest = later;
        // Accounting: reported + pending + buffered = fed.
        let fed = stream.len() - rest.len();
        let reported: usize = events
            .iter()
            .map(|(_, e)| match e {
                Ev::Packet(b) | Ev::Incomplete(b) => b.len(),
                Ev::NoHeader(n) | Ev::BadChecksum(n, ..) | Ev::Malformed(n, _) => *n,
            })
            .sum();
        assert_eq!(reported + finder.pending_garbage() + finder.buffered(), fed);
        assert!(finder.buffered() < FINDER_CAPACITY);
    }
    finder.finish(|e| record(e, &mut events));
    (events, finder)
}

/// Random garbage rich in AA and 55 (so false headers, `AA AA 55` and stray bytes are common)
/// with valid packets spliced in; some spliced packets are followed by a corrupted copy.
fn spliced_stream(
    rng: &mut Lcg,
    packets: &[Vec<u8>],
    total: usize,
    allow_aa: bool,
) -> (Vec<u8>, Vec<(usize, Vec<u8>)>) {
    let mut stream = Vec::with_capacity(total + 300);
    let mut spliced = Vec::new();
    while stream.len() < total {
        for _ in 0..rng.below(60) {
            let b = match rng.below(8) {
                0 if allow_aa => 0xAA,
                1 => 0x55,
                _ => rng.next_u8(),
            };
            stream.push(if !allow_aa && b == 0xAA { 0xAB } else { b });
        }
        if allow_aa && rng.below(4) == 0 {
            stream.push(0xAA); // a stray AA right before the header
        }
        let p = &packets[rng.below(packets.len() as u32) as usize];
        spliced.push((stream.len(), p.clone()));
        stream.extend_from_slice(p);
        if !allow_aa && rng.below(3) == 0 {
            // A copy with a bad checksum byte only: its claimed span is the copy itself. (Never
            // AA, which with a following garbage 55 would make a false header.)
            let mut bad = p.clone();
            let last = bad.last_mut().unwrap();
            *last ^= 1 << rng.below(8);
            if *last == 0xAA {
                *last ^= 0x03;
            }
            stream.extend_from_slice(&bad);
        }
    }
    (stream, spliced)
}

fn packet_set(rng: &mut Lcg) -> Vec<Vec<u8>> {
    let mut packets =
        vec![SEQ_BUTTON.to_vec(), GP_LED1_RED.to_vec(), BASE_100_M100.to_vec(), CAPTURE.to_vec()];
    // Random feedback-like packets of 1..4 unknown sub-payloads with random data.
    for _ in 0..20 {
        let mut payload = Vec::new();
        for _ in 0..1 + rng.below(4) {
            let len = 1 + rng.below(40) as u8;
            payload.push(0x30 + rng.below(16) as u8);
            payload.push(len);
            payload.extend((0..len).map(|_| rng.next_u8()));
        }
        packets.push(frame_of(&payload));
    }
    packets
}

#[test]
fn finder_finds_every_spliced_packet_in_a_long_stream_without_false_headers() {
    // Garbage without AA and packets with no AA after their header (so no false header can
    // swallow a packet), plus checksum-corrupted copies.
    // Every intact spliced packet must be found at its exact offset, in both modes.
    let mut rng = Lcg(0x5EED_0001);
    let packets: Vec<Vec<u8>> =
        packet_set(&mut rng).into_iter().filter(|p| !p[2..].contains(&0xAA)).collect();
    let (stream, spliced) = spliced_stream(&mut rng, &packets, 300_000, false);
    assert!(spliced.len() > 2_000);
    for r in BOTH {
        let (events, finder) = run_tracked(r, &stream, &mut rng);
        let found: Vec<(usize, Vec<u8>)> = events
            .iter()
            .filter_map(|(pos, e)| if let Ev::Packet(b) = e { Some((*pos, b.clone())) } else { None })
            .collect();
        assert_eq!(found, spliced, "{r:?}");
        assert!(finder.stats().bad_checksums > 500);
    }
}

#[test]
fn finder_survives_a_long_stream_dense_in_false_headers() {
    // Garbage dense in AA and 55: false headers with random LENGTH are frequent. In Rescan mode
    // every spliced packet is found, unless a false frame passed the 8-bit XOR by chance (the
    // protocol cannot rule that out) and consumed it: check exactly that, and that it is rare;
    // the tiling check must make it rarer still.
    let mut rng = Lcg(0xC0FF_EE00_2024);
    let packets = packet_set(&mut rng);
    let (stream, spliced) = spliced_stream(&mut rng, &packets, 400_000, true);
    assert!(spliced.len() > 3_000, "{}", spliced.len());
    let spliced_at: std::collections::HashSet<usize> = spliced.iter().map(|(p, _)| *p).collect();
    let mut outcomes = Vec::new();
    for finder in [PacketFinder::new(Resync::Rescan), PacketFinder::new(Resync::Rescan).with_tiling_check()] {
        let tiling = finder.tiling_check();
        let (events, finder) = run_tracked_with(finder, &stream, &mut rng);
        let found: std::collections::HashMap<usize, Vec<u8>> = events
            .iter()
            .filter_map(|(pos, e)| if let Ev::Packet(b) = e { Some((*pos, b.clone())) } else { None })
            .collect();
        let false_positives: Vec<(usize, usize)> = found
            .iter()
            .filter(|(pos, _)| !spliced_at.contains(pos))
            .map(|(pos, b)| (*pos, pos + b.len()))
            .collect();
        let mut missed = 0;
        for (pos, bytes) in &spliced {
            match found.get(pos) {
                Some(b) => assert_eq!(b, bytes),
                None => {
                    missed += 1;
                    let end = pos + bytes.len();
                    assert!(
                        false_positives.iter().any(|&(s, e)| s < end && *pos < e),
                        "spliced packet at {pos} missed without a false positive over it (tiling {tiling})"
                    );
                }
            }
        }
        assert!(missed * 100 <= spliced.len(), "missed {missed} of {}", spliced.len());
        assert!(finder.stats().bad_checksums > 1_000, "{:?}", finder.stats());
        println!(
            "tiling check {tiling}: {} spliced, {missed} missed, {} false positives, {:?}",
            spliced.len(),
            false_positives.len(),
            finder.stats()
        );
        outcomes.push((missed, false_positives.len()));
    }
    // The tiling check only ever removes false positives (the spliced packets all tile). For
    // this (deterministic) stream it removes all of them: 9 false positives and 18 misses
    // without it (about 2151 false headers / 256, as expected of an 8-bit XOR), none with it.
    assert!(outcomes[1].0 <= outcomes[0].0 && outcomes[1].1 <= outcomes[0].1, "{outcomes:?}");
    assert_eq!(outcomes[1], (0, 0));
}

#[test]
fn finder_tiling_check() {
    // A checksum-valid frame that does not tile: Current claims LEN 5 with 2 bytes left
    // (AA 55 04 06 05 01 02 04, see `overrunning_sub_payload_is_rejected`).
    let untiled = [0xAA, 0x55, 0x04, 0x06, 0x05, 0x01, 0x02, 0x04];
    let stream = cat(&[&untiled, &SEQ_BUTTON]);
    // Off (default, reference behaviour): emitted.
    check_stream(Resync::Rescan, &stream, &[Ev::Packet(untiled.to_vec()), Ev::Packet(SEQ_BUTTON.to_vec())]);
    // On: dropped like a bad checksum, per the resync policy.
    for (resync, expected) in [
        (Resync::Reference, vec![Ev::Malformed(8, 8), Ev::Packet(SEQ_BUTTON.to_vec())]),
        (Resync::Rescan, vec![Ev::Malformed(2, 8), Ev::NoHeader(6), Ev::Packet(SEQ_BUTTON.to_vec())]),
    ] {
        let mut finder = PacketFinder::new(resync).with_tiling_check();
        let mut events = Vec::new();
        let mut text = Vec::new();
        for &b in &stream {
            finder.push(b, |e| {
                if let Event::Dropped(d) = e {
                    text.push(d.to_string());
                }
                events.push(own(e));
            });
        }
        assert_eq!(events, expected);
        assert_eq!(finder.stats().malformed, 1);
        assert_eq!(
            text[0],
            format!(
                "dropped {} bytes: 8-byte frame does not tile: sub-payload 6 at offset 0 claims 5 bytes, 2 are left in the payload",
                if resync == Resync::Reference { 8 } else { 2 }
            )
        );
        finder.reset();
        assert!(finder.tiling_check());
    }
    // The empty packet and the capture tile.
    let mut finder = PacketFinder::default().with_tiling_check();
    let mut n = 0;
    finder.feed(&cat(&[&[0xAA, 0x55, 0x00, 0x00], &CAPTURE]), |e| {
        assert!(matches!(e, Event::Packet(_)));
        n += 1;
    });
    assert_eq!(n, 2);
}

#[test]
fn finder_never_panics_on_arbitrary_bytes_and_splitting_does_not_matter() {
    let mut rng = Lcg(42);
    for (resync, alphabet) in
        [(Resync::Rescan, 0u8), (Resync::Reference, 0), (Resync::Rescan, 1), (Resync::Reference, 2)]
    {
        let stream: Vec<u8> = (0..200_000)
            .map(|_| match alphabet {
                0 => rng.next_u8(),
                // Only AA and 55: every other pair is a header.
                1 => [0xAA, 0x55][rng.below(2) as usize],
                // AA, 55 and small lengths.
                _ => [0xAA, 0x55, 0x00, 0x01, 0x02, 0xFF][rng.below(6) as usize],
            })
            .collect();
        let (tracked, _) = run_tracked(resync, &stream, &mut rng);
        let tracked: Vec<Ev> = tracked.into_iter().map(|(_, e)| e).collect();
        assert_eq!(tracked, run_bytewise(resync, &stream), "{resync:?} {alphabet}");
        assert_eq!(tracked, run_slice(resync, &stream), "{resync:?} {alphabet}");
        for e in &tracked {
            if let Ev::Packet(b) = e {
                // Walking and decoding arbitrary accepted packets never panics either.
                for fb in Packet::parse(b).unwrap().feedback() {
                    let _ = fb.map_err(|e| e.to_string());
                }
            }
        }
    }
    // Pure AA 55 repeated: AA 55 AA 55 ... is a header with LENGTH AA; never panics.
    let stream: Vec<u8> = [0xAA, 0x55].repeat(5_000);
    let (events, finder) = run_tracked(Resync::Rescan, &stream, &mut rng);
    assert!(!events.is_empty());
    assert!(finder.buffered() == 0);
}

// ---------------------------------------------------------------------------------------------
// velocityCommands (§2.1)
// ---------------------------------------------------------------------------------------------

fn vc(vx: f64, wz: f64) -> (i16, i16) {
    let c = velocity_commands(vx, wz);
    (c.speed, c.radius)
}

#[test]
fn velocity_commands_straight() {
    // |wz| < 1e-4: radius 0, speed 1000 vx truncated toward zero.
    assert_eq!(vc(0.0, 0.0), (0, 0));
    assert_eq!(vc(0.7, 0.0), (700, 0));
    assert_eq!(vc(0.1234567, 0.0), (123, 0)); // 123.4567 -> 123
    assert_eq!(vc(-0.1239, 0.00005), (-123, 0)); // -123.9 -> -123, not -124
    assert_eq!(vc(0.1, 0.0000999), (100, 0)); // just below epsilon
    assert_eq!(vc(0.1, -0.0000999), (100, 0));
    // Saturation to i16.
    assert_eq!(vc(40.0, 0.0), (32767, 0));
    assert_eq!(vc(-40.0, 0.0), (-32768, 0));
}

#[test]
fn velocity_commands_pure_rotation() {
    // speed = 1000 * 0.23 * wz / 2 = 115 wz, radius always +1.
    assert_eq!(vc(0.0, 0.3), (34, 1)); // 34.5 -> 34
    assert_eq!(vc(0.0, -0.3), (-34, 1)); // -34.5 -> -34
    assert_eq!(vc(0.0, 0.5), (57, 1)); // 57.5 -> 57 (§8 item 8: not 58)
    assert_eq!(vc(0.0, -0.5), (-57, 1));
    assert_eq!(vc(0.0, core::f64::consts::PI), (361, 1)); // 361.28
    assert_eq!(vc(0.0, 300.0), (32767, 1)); // 34500 saturates
    assert_eq!(vc(0.0, -300.0), (-32768, 1));
    // |vx| < 1e-4 turns on the spot even with a large radius: 0.0000999 / 0.01 -> R = 9.99 mm.
    assert_eq!(vc(0.0000999, 0.01), (1, 1)); // 1.15 -> 1
    // |vx| = 1e-4 exactly is not < 1e-4: general case, R = 0.1 / 0.01 = 10, speed = 125 * 0.01.
    assert_eq!(vc(0.0001, 0.01), (1, 10)); // 1.25 -> 1
    // |radius| <= 1 mm: R = 0.5 -> (115, 1); R = +1.0 and -1.0 exactly also rotate.
    assert_eq!(vc(0.0005, 1.0), (115, 1));
    assert_eq!(vc(0.001, 1.0), (115, 1));
    assert_eq!(vc(0.001, -1.0), (-115, 1));
    assert_eq!(vc(-0.001, 1.0), (115, 1));
}

#[test]
fn velocity_commands_general_case() {
    // (0.3, 0.7): R = 428.571 -> 428; speed = (428.571 + 115) * 0.7 = 380.5 -> 380.
    assert_eq!(vc(0.3, 0.7), (380, 428));
    let (s, r) = velocity_commands_unbounded(0.3, 0.7);
    assert!((s - 380.5).abs() < 1e-9 && (r - 300.0 / 0.7).abs() < 1e-9);
    // Sign conventions: R = 1000 vx / wz; speed is the outer wheel's.
    assert_eq!(vc(0.2, 0.5), (257, 400)); // (400 + 115) * 0.5 = 257.5
    assert_eq!(vc(-0.2, 0.5), (-257, -400)); // R = -400: (-400 - 115) * 0.5 = -257.5
    assert_eq!(vc(0.2, -0.5), (257, -400)); // (-400 - 115) * -0.5 = 257.5
    assert_eq!(vc(-0.2, -0.5), (-257, 400)); // (400 + 115) * -0.5 = -257.5
    // Large radii saturate, the speed does not.
    assert_eq!(vc(0.5, 0.001), (500, 32767)); // R = 500000; (500000 + 115) * 0.001 = 500.115
    assert_eq!(vc(0.1, -0.0001), (100, -32768)); // |wz| = 1e-4 is not straight; 100.0115
    assert_eq!(vc(0.1, 0.0001), (100, 32767));
    // Reference quirk kept: a general-case radius in (1, 2) mm truncates to 1 and one in
    // (-2, -1) to -1 (R = 1.1: speed 116.1; R = -1.5: speed (-1.5 - 115) * -1 = 116.5).
    assert_eq!(vc(0.0011, 1.0), (116, 1));
    assert_eq!(vc(0.0015, -1.0), (116, -1));
}

#[test]
fn velocity_commands_non_finite_and_bound() {
    assert_eq!(vc(f64::NAN, 1.0), (0, 0));
    assert_eq!(vc(1.0, f64::NAN), (0, 0));
    assert_eq!(vc(f64::NAN, 0.0), (0, 0));
    assert_eq!(vc(f64::NAN, f64::NAN), (0, 0));
    assert_eq!(vc(f64::INFINITY, 1.0), (32767, 32767));
    assert_eq!(vc(1.0, f64::INFINITY), (32767, 1)); // R = 0 -> rotation at +inf
    assert_eq!(vc(f64::NEG_INFINITY, 0.0), (-32768, 0));
    assert_eq!(bound(32767.9), 32767);
    assert_eq!(bound(32768.0), 32767);
    assert_eq!(bound(-32768.0), -32768);
    assert_eq!(bound(-32768.5), -32768);
    assert_eq!(bound(-0.9), 0);
    assert_eq!(bound(0.9), 0);
    assert_eq!(bound(f64::NAN), 0);
    // f32 inputs convert exactly.
    assert_eq!(
        BaseControl::from_velocity(f64::from(0.2f32), f64::from(0.5f32)),
        velocity_commands(0.2f32.into(), 0.5f32.into())
    );
}

// ---------------------------------------------------------------------------------------------
// Odometry (§4)
// ---------------------------------------------------------------------------------------------

#[test]
fn tick_deltas_wrap() {
    assert_eq!(tick_delta(4, 65530), 10);
    assert_eq!(tick_delta(65530, 4), -10);
    assert_eq!(tick_delta(32767, 0), 32767);
    assert_eq!(tick_delta(32768, 0), -32768);
    assert_eq!(tick_delta(0, 32768), -32768);
    assert_eq!(tick_delta(7, 7), 0);
}

#[test]
#[allow(clippy::excessive_precision)] // the document's digits, quoted verbatim
fn odometry_constants() {
    // §4.1: tick_to_m 0.000085292090497737556558, 11724.4166 ticks/m, 2578.33 ticks/rev.
    assert!(close(TICK_TO_M, 0.000085292090497737556558, 1e-6));
    assert!(close(TICKS_PER_METRE, 11724.4166, 1e-6));
    assert!(close(TICKS_PER_REVOLUTION, 2578.3333, 1e-6));
    assert!(close(TICKS_PER_RADIAN, 410.35458, 1e-6));
    // One wheel revolution of ticks is 2 pi within the float literal's 2.5e-7.
    assert!(close(TICKS_PER_REVOLUTION * odometry::TICK_TO_RAD, core::f64::consts::TAU, 1e-6));
}

#[test]
fn odometry_straight_across_encoder_wrap() {
    let mut odo = Odometry::new();
    let first = odo.update(1000, 65530, 65530);
    assert_eq!((first.left_ticks, first.right_ticks, first.rates, first.dt), (0, 0, None, None));
    assert_eq!(odo.pose(), Pose2D::default());
    // 65530 -> 4 is +10 ticks per wheel: dphi = 10 * 0.0024369168714 = 0.024369168714 rad,
    // ds = 0.035 * 0.024369168714 = 0.00085292090498 m, dtheta = 0; dt = 20 ms,
    // v = 0.00085292090498 / 0.02 = 0.042646045 m/s.
    let s = odo.update(1020, 4, 4);
    assert_eq!((s.left_ticks, s.right_ticks), (10, 10));
    assert!(close(s.update.ds, 0.0008529209049773757, 1e-6));
    assert_eq!(s.update.dtheta, 0.0);
    assert!(close(s.dt.unwrap(), 0.02, 1e-6));
    let rates = s.rates.unwrap();
    assert!(close(rates.v, 0.04264604524886878, 1e-6));
    assert_eq!(rates.omega, 0.0);
    let pose = odo.pose();
    assert!(close(pose.x, 0.0008529209049773757, 1e-6));
    assert_eq!((pose.y, pose.heading), (0.0, 0.0));
    let (l, r) = odo.wheel_angles();
    assert!(close(l, 0.0243691687136393, 1e-6) && close(r, 0.0243691687136393, 1e-6));
    let (wl, wr) = odo.wheel_rates();
    assert!(close(wl, 0.0243691687136393 / 0.02, 1e-6) && close(wr, 0.0243691687136393 / 0.02, 1e-6));
}

#[test]
fn odometry_rotation_then_translation() {
    let mut odo = Odometry::new();
    odo.update(65530, 65530, 4);
    // Timestamp 65530 -> 4 wraps too: dt = 10 ms. Left +10, right -10:
    // ds = 0, dtheta = 0.035 * (-10 - 10) * 0.0024369168714 / 0.23 = -0.0074167035215 rad.
    let s = odo.update(4, 4, 65530);
    assert_eq!((s.left_ticks, s.right_ticks), (10, -10));
    assert_eq!(s.update.ds, 0.0);
    assert!(close(s.update.dtheta, -0.007416703521542395, 1e-6));
    assert!(close(s.dt.unwrap(), 0.010, 1e-6));
    assert!(close(s.rates.unwrap().omega, -0.7416703521542395, 1e-6));
    assert!(close(odo.pose().heading, -0.007416703521542395, 1e-6));
    // Then 100 ticks forward each (right 65530 + 100 wraps to 94): ds = 100 * 0.0024369168714 * 0.035 = 0.0085292090498 m at
    // the heading -0.0074167035: x = cos * ds = 0.0085289744657, y = sin * ds = -0.0000632580348.
    let s = odo.update(24, 104, 94);
    assert_eq!((s.left_ticks, s.right_ticks), (100, 100));
    assert!(close(s.update.ds, 0.008529209049773756, 1e-6));
    let pose = odo.pose();
    assert!(close(pose.x, 0.008528974465653523, 1e-6));
    assert!(close(pose.y, -6.325803484740802e-05, 1e-5));
    assert!(close(pose.heading, -0.007416703521542395, 1e-6));
    // Same timestamp again: the previous dt (20 ms) and wheel rates are kept (reference).
    let rates_before = odo.wheel_rates();
    let s = odo.update(24, 104, 94);
    assert!(close(s.dt.unwrap(), 0.020, 1e-6));
    assert_eq!(s.rates, Some(Twist { v: 0.0, omega: 0.0 }));
    assert_eq!(odo.wheel_rates(), rates_before);
}

#[test]
fn odometry_heading_wraps_and_overrides() {
    // wrap_angle as ecl: [-pi, pi] unchanged, otherwise fmod.
    assert_eq!(wrap_angle(1.0), 1.0);
    assert_eq!(wrap_angle(core::f32::consts::PI), core::f32::consts::PI);
    assert!(close(wrap_angle(4.0), -2.2831853071795862, 1e-6));
    assert!(close(wrap_angle(-4.0), 2.2831853071795862, 1e-6));
    assert!(close(wrap_angle(10.0), -2.5663706143591725, 1e-5));
    assert!(wrap_angle(f32::NAN).is_nan());
    assert!(wrap_angle(f32::INFINITY).is_nan());
    // Turning on the spot a quarter turn per step: the heading stays in [-pi, pi].
    // A quarter turn is dtheta = pi/2 = 0.035 * 2n * TICK_TO_RAD / 0.23 -> n = 2117.9 ticks per wheel.
    let mut odo = Odometry::new();
    let (mut l, mut r) = (0u16, 0u16);
    odo.update(0, l, r);
    for k in 1..=20u16 {
        l = l.wrapping_sub(2118);
        r = r.wrapping_add(2118);
        odo.update(k * 20, l, r);
        let h = odo.pose().heading;
        assert!((-core::f32::consts::PI..=core::f32::consts::PI).contains(&h), "{h}");
    }
    odo.set_heading(7.0);
    assert!(close(odo.pose().heading, 7.0 - core::f64::consts::TAU, 1e-6));
}
