//! `firmware-sim`: the host-side harness around the `policy-core` firmware.
//!
//! - [`infer`]: the `infer` command, JSON lines of scans and targets in, actions out;
//! - [`synthetic`]: random rooms with walls, boxes and pillars, ray-cast analytically, as
//!   realistic observations for checking the int8 path until the simulator records real ones;
//! - [`compare`]: the accuracy of one weights file against another on such observations;
//! - [`pil`]: the Cortex-M4F image run in QEMU (processor-in-the-loop), against its budgets;
//! - [`hil`]: the flashable board image in QEMU's netduinoplus2 against the virtual robot
//!   (hardware-in-the-loop without hardware);
//! - [`sil`]: the controller against a virtual Kobuki and Hokuyo (software-in-the-loop), in
//!   simulated time or, on pseudo-terminals, in real time;
//! - [`serial`] and [`drive`]: the controller against a real TurtleBot2's serial ports;
//! - [`cli`]: the command line, a thin layer over the above.

pub mod can_bridge;
pub mod cli;
pub mod compare;
pub mod cortex_m;
pub mod drive;
pub mod hil;
pub mod infer;
pub mod pil;
pub mod serial;
pub mod sil;
pub mod synthetic;
pub mod tools;
pub mod visited;

use std::fmt;
use std::path::Path;

/// A weights file read into memory, kept alive for the borrowing [`policy_core::Policy`].
pub struct WeightsFile {
    /// Where it came from.
    pub path: String,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

/// A weights file that could not be used.
#[derive(Debug)]
pub enum WeightsError {
    /// The file could not be read.
    Io(String, std::io::Error),
    /// The file is not a valid weights file.
    Decode(String, policy_core::DecodeError),
}

impl fmt::Display for WeightsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WeightsError::Io(path, e) => write!(f, "cannot read weights file {path}: {e}"),
            WeightsError::Decode(path, e) => write!(f, "{path} is not a valid weights file: {e}"),
        }
    }
}

impl std::error::Error for WeightsError {}

impl WeightsFile {
    /// Reads a file and checks that it decodes.
    pub fn read(path: &Path) -> Result<Self, WeightsError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| WeightsError::Io(name.clone(), e))?;
        let file = WeightsFile { path: name, bytes };
        file.policy()?;
        Ok(file)
    }

    /// The decoded policy.
    pub fn policy(&self) -> Result<policy_core::Policy<'_>, WeightsError> {
        policy_core::Policy::from_bytes(&self.bytes).map_err(|e| WeightsError::Decode(self.path.clone(), e))
    }
}
