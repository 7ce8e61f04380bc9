//! `policy-core`: the on-robot runtime of a learned map-less navigation policy
//! (Pfeiffer et al., "Reinforced Imitation", RA-L 2018).
//!
//! `#![no_std]`, no allocator, no panics. Everything here runs unchanged on a Cortex-M4F
//! controller and inside the host trainer, so that training and deployment share one
//! implementation of every step that touches the data:
//!
//! - [`obs`]: 1080-beam laser scan + relative target (+ the previous command) -> the 38- (40-)
//!   value observation (min-pooling into sectors, normalisation to [-1, 1], the rules for bad
//!   readings);
//! - [`action`]: the (v, omega) command and the ranges the network's outputs map to;
//! - [`frame`]: the one framing (magic, version, length, CRC-32) of the weights, demonstration
//!   and checkpoint files;
//! - [`weights`]: the postcard weights file (header, layers, CRC-32), decoded zero-copy from
//!   flash, every defect reported as a distinct [`weights::DecodeError`];
//! - [`quant`]: the int8 arithmetic (per-channel symmetric weights, int32 accumulators,
//!   fixed-point requantisation as in TFLite Micro / CMSIS-NN, tanh by an interpolated table,
//!   the Cortex-M4 dot-product kernel) and the quantiser that produces int8 layers;
//! - [`mlp`]: the f32 and int8 forward passes of a decoded model over static buffers sized at
//!   compile time ([`mlp::Workspace`]);
//! - [`policy`]: a decoded model plus its observation config: scan and target in, (v, omega) out;
//! - [`robot`]: the Kobuki's footprint, speed limits, control period and goal tolerance, and
//!   its laser's geometry, the one source the simulator and the controller share.
//!
//! The device drivers and the control loop are crates of their own, so that the runtime
//! builds without them: `kobuki-protocol` (the base's serial protocol), `scip2` (the laser's
//! SCIP 2.0) and `controller` (the 5 Hz loop that joins them with this runtime, and the CAN
//! mapping).
//!
//! Design goals, in order: (1) never act on bad data: every failure is a typed error,
//! (2) bounded memory and time known at compile time, (3) bit-identical int8 results on every
//! target, (4) speed.
#![no_std]
// Unsafe code is denied everywhere but in the three DSP instructions of `quant::dot`.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod action;
pub mod crc32;
pub mod frame;
pub mod mlp;
pub mod obs;
pub mod policy;
pub mod quant;
pub mod robot;
pub mod weights;

pub use mlp::Workspace;
pub use obs::{ObsConfig, ObsError, ObsReport, Target};
pub use policy::{Action, Policy, StepError};
pub use weights::{DecodeError, Model, NumericKind};
