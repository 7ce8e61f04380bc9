//! The controller as a state machine: bytes and a clock in, base commands out.

// Test code: a failed expectation should panic loudly.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use controller::{Controller, PERIOD_MS, State};
use kobuki_protocol::{BaseControl, Event, PacketFinder, PacketWriter, SubPayloads};
use policy_core::Policy;
use policy_core::obs::ObsConfig;
use policy_core::weights::{
    ActionRange, Activation, Header, LayerRecord, NumericKind, Provenance, encode, encoded_len,
};

/// A 38-2-2 f32 network whose outputs are constants: v = 0.5 m/s, omega = 0 (all weights 0,
/// output biases atanh(0) for both, with ranges v in [0, 1], omega in [-1, 1]).
fn constant_policy() -> Vec<u8> {
    constant_policy_from(0.0)
}

/// The same network with v in [`v_lo`, 1]: v = (v_lo + 1) / 2.
fn constant_policy_from(v_lo: f32) -> Vec<u8> {
    let header = Header {
        numeric: NumericKind::F32,
        layer_sizes: [38u16, 2, 2].into_iter().collect(),
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::PAPER,
        actions: [ActionRange { lo: v_lo, hi: 1.0 }, ActionRange { lo: -1.0, hi: 1.0 }],
        input_scale: 1.0,
        provenance: Provenance {
            model: "constant",
            recipe: "test",
            iterations: 0,
            seed: 0,
            git_commit: "unknown",
        },
    };
    let (w0, b0, w1, b1) = (vec![0u8; 4 * 76], vec![0u8; 8], vec![0u8; 16], vec![0u8; 8]);
    let layers = [
        LayerRecord { weights: &w0, bias: &b0, weight_scales: &[], requant: &[], output_scale: 1.0 },
        LayerRecord { weights: &w1, bias: &b1, weight_scales: &[], requant: &[], output_scale: 1.0 },
    ];
    let mut out = vec![0; encoded_len(&header, &layers).unwrap()];
    encode(&header, &layers, &mut out).unwrap();
    out
}

/// A basic-sensor-data feedback packet (ID 1, LEN 15).
fn feedback(time_ms: u16, bumper: u8, encoders: (u16, u16)) -> Vec<u8> {
    let mut data = [0u8; 15];
    data[..2].copy_from_slice(&time_ms.to_le_bytes());
    data[2] = bumper;
    data[5..7].copy_from_slice(&encoders.0.to_le_bytes());
    data[7..9].copy_from_slice(&encoders.1.to_le_bytes());
    let mut buf = [0u8; 64];
    let mut writer = PacketWriter::new(&mut buf).unwrap();
    writer.sub_payload(1, &data).unwrap();
    let n = writer.finish().unwrap();
    buf[..n].to_vec()
}

/// A full SCIP 2.0 MD scan message of 1080 steps, every range 5000 mm in the 3-character
/// encoding (6 bits per character, most significant first, plus 0x30), 64-character blocks
/// each with its check character.
fn scan_message() -> Vec<u8> {
    let sum = |b: &[u8]| (b.iter().map(|&c| u32::from(c)).sum::<u32>() & 0x3F) as u8 + 0x30;
    let mut out = b"MD0000107901000\n99b\n".to_vec();
    let ts = [0x30u8, 0x30, 0x31, 0x30];
    out.extend_from_slice(&ts);
    out.push(sum(&ts));
    out.push(b'\n');
    let value = [(5000 >> 12) as u8 + 0x30, ((5000 >> 6) & 0x3F) as u8 + 0x30, (5000 & 0x3F) as u8 + 0x30];
    let data: Vec<u8> = (0..1080).flat_map(|_| value).collect();
    for block in data.chunks(64) {
        out.extend_from_slice(block);
        out.push(sum(block));
        out.push(b'\n');
    }
    out.push(b'\n');
    out
}

/// The base controls in the controller's answer.
fn commands(bytes: &[u8]) -> Vec<(i16, i16)> {
    let mut finder = PacketFinder::default();
    let mut out = Vec::new();
    finder.feed(bytes, |event| {
        if let Event::Packet(p) = event {
            for sub in SubPayloads::new(p.payload()).flatten() {
                if let (1, [a, b, c, d]) = (sub.id, sub.data) {
                    out.push((i16::from_le_bytes([*a, *b]), i16::from_le_bytes([*c, *d])));
                }
            }
        }
    });
    out
}

#[test]
fn drives_answers_every_feedback_packet_and_stops_on_a_bumper() {
    let weights = constant_policy();
    let mut c: Controller<'_> = Controller::new(Policy::from_bytes(&weights).unwrap());
    let mut out = [0u8; 256];
    c.set_goal(Some([3.0, 0.0]));
    // Before any scan or feedback: the supervisor holds a stop.
    let cycle = c.tick(0).unwrap();
    assert_eq!((cycle.state, cycle.command), (State::SafetyStop, BaseControl::STOP));
    assert!(cycle.stops.stale_scan && cycle.stops.stale_feedback);

    c.on_laser_bytes(&scan_message(), 100);
    let n = c.on_kobuki_bytes(&feedback(100, 0, (0, 0)), 100, &mut out);
    assert_eq!(commands(&out[..n]), [(0, 0)], "answered before the first driving cycle with a stop");
    assert!(c.tick(150).is_none(), "not due yet");
    let cycle = c.tick(PERIOD_MS).unwrap();
    assert_eq!(cycle.state, State::Driving);
    // v = 0.5 m/s straight: the reference conversion gives speed 500 mm/s, radius 0.
    assert_eq!((cycle.command.speed, cycle.command.radius), (500, 0));

    // Two feedback packets in one read: two answers, each the current command.
    let two = [feedback(120, 0, (10, 10)), feedback(140, 0, (20, 20))].concat();
    let n = c.on_kobuki_bytes(&two, 210, &mut out);
    assert_eq!(commands(&out[..n]), [(500, 0), (500, 0)]);

    // The bumper: the very next answer is a stop, without waiting for a control cycle.
    let n = c.on_kobuki_bytes(&feedback(160, 0x02, (30, 30)), 230, &mut out);
    assert_eq!(commands(&out[..n]), [(0, 0)]);
    let cycle = c.tick(2 * PERIOD_MS).unwrap();
    assert_eq!(cycle.state, State::SafetyStop);
    assert!(cycle.stops.bumper);
}

#[test]
fn stale_inputs_and_goal_reached_stop_the_base() {
    let weights = constant_policy();
    let mut c: Controller<'_> = Controller::new(Policy::from_bytes(&weights).unwrap());
    let mut out = [0u8; 64];
    c.set_goal(Some([0.05, 0.0]));
    c.on_laser_bytes(&scan_message(), 0);
    c.on_kobuki_bytes(&feedback(0, 0, (0, 0)), 0, &mut out);
    assert_eq!(c.tick(0).unwrap().state, State::GoalReached, "5 cm from the goal");
    c.set_goal(Some([3.0, 0.0]));
    c.on_kobuki_bytes(&feedback(150, 0, (0, 0)), 150, &mut out);
    assert_eq!(c.tick(200).unwrap().state, State::Driving);
    // No scan since t = 0: at t = 401 it is older than two periods.
    c.on_kobuki_bytes(&feedback(400, 0, (0, 0)), 400, &mut out);
    let cycle = c.tick(401).unwrap();
    assert!(cycle.stops.stale_scan && cycle.command == BaseControl::STOP);
    // Corrupted bytes are counted and never answered.
    let mut bad = feedback(420, 0, (0, 0));
    bad[8] ^= 0x40;
    assert_eq!(c.on_kobuki_bytes(&bad, 420, &mut out), 0);
    assert!(c.counters().dropped_base_bytes > 0);
}

#[test]
fn a_policy_that_stands_still_gets_the_deadlock_escape_after_two_seconds() {
    // v = 0, omega = 0 every period, with the goal 3 m ahead: stuck.
    let weights = constant_policy_from(-1.0);
    let mut out = [0u8; 256];
    for escape_on in [true, false] {
        let mut c: Controller<'_> = Controller::new(Policy::from_bytes(&weights).unwrap());
        if !escape_on {
            c.set_escape(None).unwrap();
        }
        c.set_goal(Some([3.0, 0.0]));
        let mut escaping = Vec::new();
        for k in 0..15u64 {
            let now = k * PERIOD_MS;
            c.on_laser_bytes(&scan_message(), now);
            c.on_kobuki_bytes(&feedback(now as u16, 0, (0, 0)), now, &mut out);
            let cycle = c.tick(now).unwrap();
            assert_eq!(cycle.state, State::Driving, "period {k}");
            escaping.push(cycle.escaping);
            // Without noise the command is a stop; with it, something else.
            assert_eq!(cycle.command == BaseControl::STOP, !cycle.escaping, "period {k}");
        }
        // Ten periods (2 s) of commands netting nothing, then the escape.
        let expected: Vec<bool> = (0..15).map(|k| escape_on && k >= 10).collect();
        assert_eq!(escaping, expected);
        assert_eq!(c.counters().escapes, if escape_on { 5 } else { 0 });
    }
    let mut c: Controller<'_> = Controller::new(Policy::from_bytes(&weights).unwrap());
    let bad = controller::escape::EscapeConfig { window: 0, ..controller::escape::EscapeConfig::KOBUKI };
    assert!(c.set_escape(Some(bad)).is_err());
}

/// A 40-2-2 f32 network that reads its previous command (v in [0, 0.7], omega in [-1.5, 1.5]):
/// hidden unit j is tanh of input 38 + j (the previous v, then omega, each mapped onto [-1, 1]),
/// output j is tanh of hidden unit j, so each output is tanh(tanh(its previous value)).
fn echo_policy() -> Vec<u8> {
    let ranges = [ActionRange { lo: 0.0, hi: 0.7 }, ActionRange { lo: -1.5, hi: 1.5 }];
    let header = Header {
        numeric: NumericKind::F32,
        layer_sizes: [40u16, 2, 2].into_iter().collect(),
        hidden_activation: Activation::Tanh,
        observation: ObsConfig::PAPER.with_previous_command(ranges),
        actions: ranges,
        input_scale: 1.0,
        provenance: Provenance {
            model: "echo",
            recipe: "test",
            iterations: 0,
            seed: 0,
            git_commit: "unknown",
        },
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut w0 = vec![0.0f32; 2 * 40];
    (w0[38], w0[40 + 39]) = (1.0, 1.0);
    let (w0, b0, w1, b1) = (f32s(&w0), f32s(&[0.0; 2]), f32s(&[1.0, 0.0, 0.0, 1.0]), f32s(&[0.0; 2]));
    let layers = [
        LayerRecord { weights: &w0, bias: &b0, weight_scales: &[], requant: &[], output_scale: 1.0 },
        LayerRecord { weights: &w1, bias: &b1, weight_scales: &[], requant: &[], output_scale: 1.0 },
    ];
    let mut out = vec![0; encoded_len(&header, &layers).unwrap()];
    encode(&header, &layers, &mut out).unwrap();
    out
}

#[test]
fn a_policy_that_reads_its_previous_command_is_given_the_last_one_sent_and_a_stop_after_a_stop() {
    // The echo network in f64: the previous (v, omega) -> the next, through [-1, 1].
    let next = |(v, w): (f64, f64)| {
        let (tv, tw) = ((2.0 * v / 0.7 - 1.0).tanh().tanh(), (w / 1.5).tanh().tanh());
        (0.7 * (tv + 1.0) / 2.0, 1.5 * tw)
    };
    let weights = echo_policy();
    let mut c: Controller<'_> = Controller::new(Policy::from_bytes(&weights).unwrap());
    c.set_layers(controller::layers::LayerConfig::OFF).unwrap();
    c.set_goal(Some([3.0, 0.0]));
    let mut out = [0u8; 256];
    let mut expected = next((0.0, 0.0));
    let mut states = Vec::new();
    for k in 0..9u64 {
        let now = k * PERIOD_MS;
        if !(3..=5).contains(&k) {
            // No scan in periods 3-5: a stale-scan stop once the last is more than two periods
            // old (period 5), after which the previous command is (0, 0).
            c.on_laser_bytes(&scan_message(), now);
        }
        c.on_kobuki_bytes(&feedback(now as u16, 0, (0, 0)), now, &mut out);
        let cycle = c.tick(now).unwrap();
        states.push(cycle.state);
        if cycle.state == State::SafetyStop {
            expected = next((0.0, 0.0));
            continue;
        }
        let a = cycle.action.unwrap();
        assert!((f64::from(a.v) - expected.0).abs() < 1e-6, "period {k}: v {} vs {}", a.v, expected.0);
        assert!((f64::from(a.omega) - expected.1).abs() < 1e-6, "period {k}: omega {}", a.omega);
        expected = next((f64::from(a.v), f64::from(a.omega)));
    }
    let stopped: Vec<bool> = states.iter().map(|&s| s == State::SafetyStop).collect();
    assert_eq!(stopped, [false, false, false, false, false, true, false, false, false]);
}
