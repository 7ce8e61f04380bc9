//! MCAP recordings of closed-loop runs (`--record FILE.mcap`), for Foxglove or any MCAP reader.
//!
//! Every message is JSON (MCAP message encoding `json`) under a JSON Schema (`jsonschema`);
//! where Foxglove has a well-known schema for the thing recorded, its name and fields are used,
//! so that its 3D and plot panels show the run without any setup
//! (<https://docs.foxglove.dev/docs/visualization/message-schemas/introduction>):
//!
//! | topic | schema | what |
//! | --- | --- | --- |
//! | `/map` | `foxglove.Grid` | the occupancy grid, once per episode (int8: 0 free, 100 occupied, -1 unknown, as `nav_msgs/OccupancyGrid`) |
//! | `/tf` | `foxglove.FrameTransforms` | `FRAME -> base_link` (the robot pose) and `base_link -> laser` (its mounting), every period |
//! | `/scan` | `foxglove.LaserScan` | the whole scan in the `laser` frame, every period; a range that is not finite is `null` (JSON has no infinities) |
//! | `/pose` | `foxglove.PoseInFrame` | the robot pose in `FRAME` |
//! | `/target` | `foxglove.PoseInFrame` | the target in `FRAME` |
//! | `/command/policy` | `rinav.Command` | the network's (v, omega), m/s and rad/s, before any layer |
//! | `/command/sent` | `rinav.Command` | what went to the base, after every layer |
//! | `/controller` | `rinav.Controller` | the controller's state and which layer acted |
//! | `/episode` | `rinav.Episode` | the map, start, target and index of each episode, at its start |
//!
//! `FRAME` is `map` for simulated runs and `odom` on a robot, where only odometry is known.
//! Times are the run's own clock: simulated time for a simulation (each episode starting where
//! the previous one ended, plus a second), the controller's clock on a robot.

use crate::sim::grid::{Cell, Grid};
use base64::Engine;
use serde::Serialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Why a recording could not be written.
#[derive(Debug)]
#[non_exhaustive]
pub enum RecordError {
    /// Creating or writing the file.
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// The MCAP writer refused a record (its message).
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's reason.
        error: String,
    },
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            RecordError::Mcap { path, error } => write!(f, "{}: MCAP: {error}", path.display()),
        }
    }
}

impl std::error::Error for RecordError {}

/// Where the laser sits and how its beams are laid out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaserGeometry {
    /// Angle of beam 0, rad (counter-clockwise from straight ahead).
    pub angle_min: f64,
    /// Angle between beams, rad.
    pub angle_increment: f64,
    /// Distance of the laser ahead of the robot centre, m.
    pub forward_offset: f64,
}

/// What the controller did in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ControllerStatus<'a> {
    /// `driving`, `idle`, `goal_reached`, `safety_stop`, or the simulator's `success`,
    /// `timeout`, `crash` on the period that ended an episode.
    pub state: &'a str,
    /// Distance from the robot centre to the target, m.
    pub distance_to_goal: Option<f64>,
    /// The safety field changed the command.
    pub safety_limited: bool,
    /// The deadlock escape added noise.
    pub escaping: bool,
    /// The detour drove instead of the policy.
    pub detouring: bool,
    /// The rear limit stopped a reversing command.
    pub reverse_limited: bool,
}

/// One control period.
#[derive(Clone, Copy, Debug)]
pub struct Period<'a> {
    /// Time of the period, ns on the run's clock.
    pub time_ns: u64,
    /// The whole scan, m, in beam order.
    pub scan: &'a [f32],
    /// Robot centre (x, y, heading) in the recording's frame.
    pub pose: [f64; 3],
    /// The target in the recording's frame, when there is one.
    pub target: Option<[f64; 2]>,
    /// The network's (v, omega), when it ran.
    pub policy: Option<(f32, f32)>,
    /// The command sent to the base, (v, omega).
    pub sent: (f32, f32),
    /// The controller's state.
    pub status: ControllerStatus<'a>,
}

/// The start of an episode.
#[derive(Clone, Debug, Serialize)]
pub struct Episode<'a> {
    /// Index of the episode in the run.
    pub index: usize,
    /// Map name.
    pub map: &'a str,
    /// Start pose (x, y, heading).
    pub start: [f64; 3],
    /// Target (x, y).
    pub target: [f64; 2],
}

/// Topic and schema name of every channel, in [`Channel`] order.
const CHANNELS: [(&str, &str); 9] = [
    ("/map", "foxglove.Grid"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/scan", "foxglove.LaserScan"),
    ("/pose", "foxglove.PoseInFrame"),
    ("/target", "foxglove.PoseInFrame"),
    ("/command/policy", "rinav.Command"),
    ("/command/sent", "rinav.Command"),
    ("/controller", "rinav.Controller"),
    ("/episode", "rinav.Episode"),
];

#[derive(Clone, Copy)]
enum Channel {
    Map,
    Tf,
    Scan,
    Pose,
    Target,
    PolicyCommand,
    SentCommand,
    Controller,
    Episode,
}

/// An MCAP file being written.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; CHANNELS.len()],
    sequence: u32,
    frame: &'static str,
    laser: LaserGeometry,
}

impl Recorder {
    /// Creates `path`; poses are in `frame` (`map` or `odom`).
    pub fn create(path: &Path, frame: &'static str, laser: LaserGeometry) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|error| RecordError::Io { path: path.into(), error })?;
        let mcap_error = |e: mcap::McapError| RecordError::Mcap { path: path.into(), error: e.to_string() };
        let options = mcap::WriteOptions::new().compression(None).profile("").library("rinav");
        let mut writer = options.create(BufWriter::new(file)).map_err(mcap_error)?;
        let mut channels = [0u16; CHANNELS.len()];
        let mut schemas = BTreeMap::new();
        for (slot, (topic, name)) in channels.iter_mut().zip(CHANNELS) {
            let id = match schemas.get(name) {
                Some(&id) => id,
                None => {
                    let data = schema(name).to_string();
                    let id = writer.add_schema(name, "jsonschema", data.as_bytes()).map_err(mcap_error)?;
                    schemas.insert(name, id);
                    id
                }
            };
            *slot = writer.add_channel(id, topic, "json", &BTreeMap::new()).map_err(mcap_error)?;
        }
        Ok(Recorder { path: path.into(), writer, channels, sequence: 0, frame, laser })
    }

    fn write(&mut self, channel: Channel, time_ns: u64, message: &Value) -> Result<(), RecordError> {
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel as usize],
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        let bytes = serde_json::to_vec(message).map_err(|e| RecordError::Mcap {
            path: self.path.clone(),
            error: format!("a message does not serialise: {e}"),
        })?;
        self.writer
            .write_to_known_channel(&header, &bytes)
            .map_err(|e| RecordError::Mcap { path: self.path.clone(), error: e.to_string() })
    }

    /// The occupancy grid, in the recording's frame.
    pub fn map(&mut self, time_ns: u64, grid: &Grid) -> Result<(), RecordError> {
        let cells: Vec<u8> = grid
            .cells()
            .iter()
            .map(|c| match c {
                Cell::Free => 0u8,
                Cell::Occupied => 100,
                Cell::Unknown => (-1i8) as u8,
            })
            .collect();
        let [x, y] = grid.origin();
        let message = json!({
            "timestamp": stamp(time_ns),
            "frame_id": self.frame,
            "pose": pose_json([x, y, 0.0]),
            "column_count": grid.width(),
            "cell_size": {"x": grid.resolution(), "y": grid.resolution()},
            "row_stride": grid.width(),
            "cell_stride": 1,
            // foxglove.NumericType INT8 = 2.
            "fields": [{"name": "occupancy", "offset": 0, "type": 2}],
            "data": base64::engine::general_purpose::STANDARD.encode(&cells),
        });
        self.write(Channel::Map, time_ns, &message)
    }

    /// The start of an episode.
    pub fn episode(&mut self, time_ns: u64, episode: &Episode<'_>) -> Result<(), RecordError> {
        let message = serde_json::to_value(episode).unwrap_or(Value::Null);
        self.write(Channel::Episode, time_ns, &message)
    }

    /// One control period: transforms, scan, pose, target, commands and state.
    pub fn period(&mut self, p: &Period<'_>) -> Result<(), RecordError> {
        let t = p.time_ns;
        let laser = self.laser;
        let transforms = json!({"transforms": [
            transform(t, self.frame, "base_link", p.pose),
            transform(t, "base_link", "laser", [laser.forward_offset, 0.0, 0.0]),
        ]});
        self.write(Channel::Tf, t, &transforms)?;
        let ranges: Vec<Value> =
            p.scan.iter().map(|&r| if r.is_finite() { json!(f64::from(r)) } else { Value::Null }).collect();
        let end_angle = laser.angle_min + laser.angle_increment * p.scan.len().saturating_sub(1) as f64;
        let scan = json!({
            "timestamp": stamp(t),
            "frame_id": "laser",
            "pose": pose_json([0.0, 0.0, 0.0]),
            "start_angle": laser.angle_min,
            "end_angle": end_angle,
            "ranges": ranges,
            "intensities": [],
        });
        self.write(Channel::Scan, t, &scan)?;
        let frame = self.frame;
        let in_frame =
            |pose: [f64; 3]| json!({"timestamp": stamp(t), "frame_id": frame, "pose": pose_json(pose)});
        self.write(Channel::Pose, t, &in_frame(p.pose))?;
        if let Some([x, y]) = p.target {
            self.write(Channel::Target, t, &in_frame([x, y, 0.0]))?;
        }
        if let Some((v, omega)) = p.policy {
            self.write(Channel::PolicyCommand, t, &json!({"v": v, "omega": omega}))?;
        }
        self.write(Channel::SentCommand, t, &json!({"v": p.sent.0, "omega": p.sent.1}))?;
        let status = serde_json::to_value(p.status).unwrap_or(Value::Null);
        self.write(Channel::Controller, t, &status)
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<(), RecordError> {
        let path = self.path.clone();
        self.writer.finish().map_err(|e| RecordError::Mcap { path: path.clone(), error: e.to_string() })?;
        let mut file = self.writer.into_inner();
        std::io::Write::flush(&mut file).map_err(|error| RecordError::Io { path, error })
    }
}

/// `{sec, nsec}` of a time in ns.
fn stamp(time_ns: u64) -> Value {
    json!({"sec": time_ns / 1_000_000_000, "nsec": time_ns % 1_000_000_000})
}

/// A planar pose as foxglove.Pose: position and the quaternion of a rotation about z.
fn pose_json([x, y, heading]: [f64; 3]) -> Value {
    let (s, c) = (heading / 2.0).sin_cos();
    json!({"position": {"x": x, "y": y, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": s, "w": c}})
}

fn transform(time_ns: u64, parent: &str, child: &str, [x, y, heading]: [f64; 3]) -> Value {
    let (s, c) = (heading / 2.0).sin_cos();
    json!({
        "timestamp": stamp(time_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": x, "y": y, "z": 0.0},
        "rotation": {"x": 0.0, "y": 0.0, "z": s, "w": c},
    })
}

// The JSON Schemas: the fields each message has, named and typed as in Foxglove's schemas
// (foxglove/schemas, `schemas/jsonschema`) for the `foxglove.` ones.

fn object(title: &str, properties: Value) -> Value {
    json!({"title": title, "type": "object", "properties": properties})
}

fn number() -> Value {
    json!({"type": "number"})
}

fn integer() -> Value {
    json!({"type": "integer", "minimum": 0})
}

fn time_schema() -> Value {
    object("time", json!({"sec": integer(), "nsec": integer()}))
}

fn vector3_schema() -> Value {
    object("foxglove.Vector3", json!({"x": number(), "y": number(), "z": number()}))
}

fn quaternion_schema() -> Value {
    object("foxglove.Quaternion", json!({"x": number(), "y": number(), "z": number(), "w": number()}))
}

fn pose_schema() -> Value {
    object("foxglove.Pose", json!({"position": vector3_schema(), "orientation": quaternion_schema()}))
}

/// The JSON Schema of `name`.
fn schema(name: &str) -> Value {
    let string = json!({"type": "string"});
    let boolean = json!({"type": "boolean"});
    let numbers = json!({"type": "array", "items": number()});
    match name {
        "foxglove.Grid" => object(
            name,
            json!({
                "timestamp": time_schema(), "frame_id": string, "pose": pose_schema(),
                "column_count": integer(),
                "cell_size": object("foxglove.Vector2", json!({"x": number(), "y": number()})),
                "row_stride": integer(), "cell_stride": integer(),
                "fields": {"type": "array", "items": object("foxglove.PackedElementField",
                    json!({"name": string, "offset": integer(), "type": integer()}))},
                "data": {"type": "string", "contentEncoding": "base64"},
            }),
        ),
        "foxglove.FrameTransforms" => object(
            name,
            json!({"transforms": {"type": "array", "items": object("foxglove.FrameTransform", json!({
                "timestamp": time_schema(), "parent_frame_id": string, "child_frame_id": string,
                "translation": vector3_schema(), "rotation": quaternion_schema(),
            }))}}),
        ),
        "foxglove.LaserScan" => object(
            name,
            json!({
                "timestamp": time_schema(), "frame_id": string, "pose": pose_schema(),
                "start_angle": number(), "end_angle": number(),
                "ranges": {"type": "array", "items": {"type": ["number", "null"]}},
                "intensities": numbers,
            }),
        ),
        "foxglove.PoseInFrame" => {
            object(name, json!({"timestamp": time_schema(), "frame_id": string, "pose": pose_schema()}))
        }
        "rinav.Command" => object(name, json!({"v": number(), "omega": number()})),
        "rinav.Controller" => object(
            name,
            json!({
                "state": string, "distance_to_goal": {"type": ["number", "null"]},
                "safety_limited": boolean, "escaping": boolean, "detouring": boolean,
                "reverse_limited": boolean,
            }),
        ),
        _ => object(name, json!({"index": integer(), "map": string, "start": numbers, "target": numbers})),
    }
}
