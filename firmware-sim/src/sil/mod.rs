//! The software-in-the-loop harness: the firmware's controller from `policy-core` between a
//! virtual Kobuki and a virtual Hokuyo in the simulated world, linked by byte streams.

pub mod hokuyo;
pub mod kobuki;
pub mod link;
pub mod pty;
pub mod realtime;
pub mod report;
pub mod run;
