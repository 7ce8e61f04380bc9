//! The CAN mapping end to end: goal, heartbeat and the Kobuki byte tunnel between the host
//! bridge and the controller, over a mock bus; and over Linux vcan where it exists.

use controller::Controller;
use controller::can::tunnel::{Direction, TunnelReceiver, TunnelSender};
use controller::can::{Message, decode, encode};
use embedded_can::{Frame, Id};
use firmware_sim::can_bridge::{HostBridge, is_driving, status_of};
use firmware_sim::sil::kobuki::VirtualKobuki;
use navsim::sim::Grid;
use navsim::sim::raycast::RayCaster;
use policy_core::Policy;
use std::collections::VecDeque;

#[derive(Clone, Debug, PartialEq)]
struct MockFrame {
    id: Id,
    data: Vec<u8>,
}

impl Frame for MockFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        (data.len() <= 8).then(|| MockFrame { id: id.into(), data: data.to_vec() })
    }
    fn new_remote(_: impl Into<Id>, _: usize) -> Option<Self> {
        None
    }
    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }
    fn is_remote_frame(&self) -> bool {
        false
    }
    fn id(&self) -> Id {
        self.id
    }
    fn dlc(&self) -> usize {
        self.data.len()
    }
    fn data(&self) -> &[u8] {
        &self.data
    }
}

/// A shared bus: what anyone transmits, anyone receives next.
#[derive(Default)]
struct Bus(VecDeque<MockFrame>);

impl embedded_can::blocking::Can for Bus {
    type Frame = MockFrame;
    type Error = embedded_can::ErrorKind;
    fn transmit(&mut self, frame: &MockFrame) -> Result<(), Self::Error> {
        self.0.push_back(frame.clone());
        Ok(())
    }
    fn receive(&mut self) -> Result<MockFrame, Self::Error> {
        self.0.pop_front().ok_or(embedded_can::ErrorKind::Other)
    }
}

fn weights() -> Vec<u8> {
    std::fs::read(format!("{}/../weights/example-random-int8.postcard", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn goal_tunnel_and_heartbeat_cross_the_bus() {
    let bytes = weights();
    let mut controller: Controller<'_> = Controller::new(Policy::from_bytes(&bytes).unwrap());
    let mut host = HostBridge::new(Bus::default());
    let caster = RayCaster::new(Grid::free(100, 100, 0.05, [-2.5, -2.5]));
    let mut base = VirtualKobuki::new([0.0, 0.0, 0.0]);

    // Host: a goal, and 60 ms of base feedback (4 packets, 84 bytes, 12 tunnel frames).
    host.send_goal(2.0, -0.5).unwrap();
    base.advance(60, &caster);
    assert_eq!(host.send_from_base(&base.output).unwrap(), 84usize.div_ceil(7));

    // Controller side: decode every frame of the mapping.
    let (mut tunnel_in, mut tunnel_out) = (TunnelReceiver::default(), TunnelSender::default());
    let mut base_bytes = Vec::new();
    let mut goal = None;
    while let Ok(frame) = embedded_can::blocking::Can::receive(host.bus()) {
        match decode(&frame).unwrap() {
            Message::Goal(g) => goal = Some([g.x_mm as f32 / 1000.0, g.y_mm as f32 / 1000.0]),
            Message::TunnelFromBase(chunk) => base_bytes.extend_from_slice(tunnel_in.accept(&chunk)),
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(goal, Some([2.0, -0.5]));
    assert_eq!(base_bytes, base.output, "the Kobuki stream crosses the tunnel unchanged");
    controller.set_goal(goal);
    let mut reply = [0u8; 128];
    let n = controller.on_kobuki_bytes(&base_bytes, 60, &mut reply);
    assert_eq!(n, 4 * 10, "one base control packet per feedback packet");

    // Controller: its answer through the tunnel, and a heartbeat.
    let cycle = controller.tick(60).unwrap();
    let bus = host.bus();
    tunnel_out
        .send(Direction::ToBase, &reply[..n], |f: &MockFrame| embedded_can::blocking::Can::transmit(bus, f))
        .unwrap();
    let status = status_of(&cycle, 1, 0.8);
    let frame: MockFrame = encode(&Message::Status(status)).unwrap();
    embedded_can::blocking::Can::transmit(host.bus(), &frame).unwrap();

    let (mut to_base, mut heartbeat) = (Vec::new(), None);
    let mut receiver = TunnelReceiver::default();
    while let Ok(frame) = embedded_can::blocking::Can::receive(host.bus()) {
        match decode(&frame).unwrap() {
            Message::TunnelToBase(chunk) => to_base.extend_from_slice(receiver.accept(&chunk)),
            Message::Status(s) => heartbeat = Some(s),
            other => panic!("unexpected {other:?}"),
        }
    }
    assert_eq!(to_base, &reply[..n]);
    let heartbeat = heartbeat.unwrap();
    // No scan has arrived: the controller holds a safety stop and says why (bit 4).
    assert!(!is_driving(&heartbeat));
    assert_eq!(heartbeat.safety & 0b1_0000, 0b1_0000);
    assert_eq!(heartbeat.distance_to_goal_cm, 206, "hypot(2.0, 0.5) = 2.06 m");
    assert_eq!(heartbeat.cycle_time_100us, 8);
}

/// Reported as ignored unless asked for: it needs a vcan0 interface (`modprobe vcan; ip link
/// add vcan0 type vcan; ip link set up vcan0`); `.ci/run` runs it where vcan0 exists.
#[cfg(feature = "socketcan")]
#[test]
#[ignore = "needs a vcan0 interface"]
fn a_goal_over_vcan0() {
    use embedded_can::blocking::Can;
    assert!(
        std::path::Path::new("/sys/class/net/vcan0").exists(),
        "no vcan0 interface on this machine (the vcan kernel module is not loaded)"
    );
    let tx = firmware_sim::can_bridge::open_socketcan("vcan0").unwrap();
    let mut rx = firmware_sim::can_bridge::open_socketcan("vcan0").unwrap();
    let mut host = HostBridge::new(tx);
    host.send_goal(1.25, -3.0).unwrap();
    let frame = rx.receive().unwrap();
    match decode(&frame).unwrap() {
        Message::Goal(g) => assert_eq!((g.x_mm, g.y_mm), (1250, -3000)),
        other => panic!("unexpected {other:?}"),
    }
}
