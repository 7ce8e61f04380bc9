//! Checkpoints: the whole state of a run between iterations, written atomically (a temporary
//! file, then a rename), so a killed run resumes from the last complete one.
//!
//! The file is the project's common frame ([`policy_core::frame`], `weights/FORMAT.md`) with the
//! magic `RICK` around a postcard body: the configuration, the iterations done, the wall time so
//! far, both networks and the log-stds. Nothing else is needed to resume: every iteration's
//! randomness is derived from the run seed and the iteration number.
//!
//! Versions: 1 and 2 (until December 2026) had a frame of their own ([`legacy`]); 1 also had no
//! domain randomisation in its configuration and migrates with it off, which is what it ran
//! with. 3 is version 2's body in the common frame. 4 adds `end_on_crash` to the
//! configuration; versions 1-3 migrate with it off, as they ran. Only the configuration has
//! changed between versions, so an old body is a [`Checkpoint`] of its frozen configuration
//! layout ([`v1::Config`], [`v3::Config`]). A newer version than this build knows is an
//! error naming both. When the configuration changes, freeze today's as a layout of its own
//! and bump [`VERSION`].

mod legacy;
mod v1;
mod v3;

use super::config::RlConfig;
use super::gaussian::GaussianPolicy;
use crate::nn::{Activation, Mlp};
use crate::params::{Dense, MlpParams};
use policy_core::frame::{self, FrameError};
use policy_core::weights::ActionRange;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The first bytes of a checkpoint: "RICK", Reinforced-Imitation ChecKpoint.
pub const MAGIC: [u8; 4] = *b"RICK";
/// The version this build writes.
pub const VERSION: u16 = 4;

/// A network's shape and parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetState {
    /// Widths, input first.
    pub sizes: Vec<usize>,
    /// ReLU hidden layers (else tanh).
    pub relu: bool,
    /// Parameters in [`Mlp::flat`]'s order.
    pub params: Vec<f32>,
}

impl NetState {
    /// Of a network.
    pub fn of(net: &Mlp) -> Self {
        let mut sizes = vec![net.weights.first().map_or(0, |w| w.ncols())];
        sizes.extend(net.weights.iter().map(|w| w.nrows()));
        NetState {
            sizes,
            relu: net.hidden == Activation::Relu,
            params: net.flat().iter().map(|&v| v as f32).collect(),
        }
    }

    /// The network, with output activation `output`.
    pub fn to_mlp(&self, output: Activation) -> Result<Mlp, CheckpointError> {
        let expected: usize = self.sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum();
        if self.sizes.len() < 2 || expected != self.params.len() {
            return Err(CheckpointError::Shape { sizes: self.sizes.clone(), params: self.params.len() });
        }
        let layers = self.sizes.windows(2).map(|w| Dense {
            inputs: w[0],
            weights: vec![0.0; w[0] * w[1]],
            bias: vec![0.0; w[1]],
        });
        let hidden = if self.relu { Activation::Relu } else { Activation::Tanh };
        let mut net = Mlp::from_params(&MlpParams { layers: layers.collect() }, hidden, output);
        net.set_flat(&self.params.iter().map(|&v| f64::from(v)).collect::<Vec<_>>())
            .map_err(|_| CheckpointError::Shape { sizes: self.sizes.clone(), params: self.params.len() })?;
        Ok(net)
    }
}

/// Everything in a checkpoint; `C` is the layout of its configuration (today's, or an older
/// version's while it is read).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint<C = RlConfig> {
    /// The run's settings.
    pub config: C,
    /// Iterations completed.
    pub iteration: usize,
    /// Wall time of those iterations, seconds.
    pub elapsed_seconds: f64,
    /// The policy's mean network (tanh output).
    pub policy: NetState,
    /// log sigma of (v, omega).
    pub log_std: [f64; 2],
    /// Action ranges of the policy's outputs.
    pub actions: [ActionRange; 2],
    /// The value network (linear output).
    pub value: NetState,
    /// Where the initial policy came from ("he" or the `--init` file and its model name).
    pub init: String,
}

/// Why a checkpoint could not be read or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum CheckpointError {
    /// Reading or writing the file.
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// The file starts with neither [`MAGIC`] nor the older versions' magic.
    NotACheckpoint,
    /// A checkpoint of a format version this build does not read.
    UnsupportedVersion {
        /// The file's version.
        found: u16,
        /// The newest this build reads.
        supported: u16,
    },
    /// The frame is damaged or truncated.
    Frame(FrameError),
    /// The body does not encode or decode: postcard's reason.
    Decode(String),
    /// A network's parameter count does not match its sizes.
    Shape {
        /// Sizes stored.
        sizes: Vec<usize>,
        /// Parameters stored.
        params: usize,
    },
}

impl fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CheckpointError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            CheckpointError::NotACheckpoint => write!(f, "not a checkpoint (no \"RICK\" magic)"),
            CheckpointError::UnsupportedVersion { found, supported } if found > supported => write!(
                f,
                "checkpoint format version {found} is newer than this trainer reads (versions 1 to {supported}): \
                 update the trainer"
            ),
            CheckpointError::UnsupportedVersion { found, supported } => write!(
                f,
                "checkpoint format version {found} in a \"RICK\" frame: no trainer writes that (this one \
                 reads versions 1 to {supported})"
            ),
            CheckpointError::Frame(e) => write!(f, "checkpoint {e}"),
            CheckpointError::Decode(e) => write!(f, "checkpoint body does not decode: {e}"),
            CheckpointError::Shape { sizes, params } => {
                write!(f, "checkpoint network of sizes {sizes:?} holds {params} parameters")
            }
        }
    }
}

impl std::error::Error for CheckpointError {}

impl<C: Into<RlConfig>> Checkpoint<C> {
    /// The checkpoint with its configuration migrated to today's layout.
    fn migrate(self) -> Checkpoint {
        Checkpoint {
            config: self.config.into(),
            iteration: self.iteration,
            elapsed_seconds: self.elapsed_seconds,
            policy: self.policy,
            log_std: self.log_std,
            actions: self.actions,
            value: self.value,
            init: self.init,
        }
    }
}

/// Decodes a postcard body whose configuration has the layout `C`.
fn decode_body<C: Into<RlConfig> + for<'de> Deserialize<'de>>(
    body: &[u8],
) -> Result<Checkpoint, CheckpointError> {
    let old: Checkpoint<C> =
        postcard::from_bytes(body).map_err(|e| CheckpointError::Decode(e.to_string()))?;
    Ok(old.migrate())
}

impl Checkpoint {
    /// The encoded file.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointError> {
        let body = postcard::to_allocvec(self).map_err(|e| CheckpointError::Decode(e.to_string()))?;
        let too_large = |e: frame::FrameWriteError| CheckpointError::Decode(e.to_string());
        let mut out = vec![0; frame::frame_len(VERSION, body.len()).map_err(too_large)?];
        frame::write(MAGIC, VERSION, &body, &mut out).map_err(too_large)?;
        Ok(out)
    }

    /// Decodes a file's bytes, migrating older versions.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointError> {
        let checkpoint = if legacy::is_legacy(bytes) {
            legacy::from_bytes(bytes)?
        } else if !bytes.starts_with(&MAGIC) {
            return Err(CheckpointError::NotACheckpoint);
        } else {
            let opened = frame::open(bytes, MAGIC).map_err(CheckpointError::Frame)?;
            let version = opened.version();
            if !(3..=VERSION).contains(&version) {
                return Err(CheckpointError::UnsupportedVersion { found: version, supported: VERSION });
            }
            let body = opened.body().map_err(CheckpointError::Frame)?;
            if version == 3 { decode_body::<v3::Config>(body)? } else { decode_body::<RlConfig>(body)? }
        };
        checkpoint.policy.to_mlp(Activation::Tanh)?;
        checkpoint.value.to_mlp(Activation::Linear)?;
        Ok(checkpoint)
    }

    /// Reads a file.
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|error| CheckpointError::Io { path: path.into(), error })?;
        Self::from_bytes(&bytes)
    }

    /// Writes atomically: to `path.tmp`, flushed to disk, then renamed over `path`.
    pub fn save(&self, path: &Path) -> Result<(), CheckpointError> {
        navsim::files::write_atomically(path, &self.to_bytes()?)
            .map_err(|error| CheckpointError::Io { path: path.into(), error })
    }

    /// The policy.
    pub fn gaussian_policy(&self) -> Result<GaussianPolicy, CheckpointError> {
        Ok(GaussianPolicy {
            net: self.policy.to_mlp(Activation::Tanh)?,
            log_std: self.log_std,
            actions: self.actions,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::architecture::Architecture;
    use navsim::sim::domain::Domain;

    fn checkpoint() -> Checkpoint {
        let net = Mlp::from_params(&MlpParams::he_init(&[4, 3, 2], 1), Activation::Tanh, Activation::Tanh);
        let value =
            Mlp::from_params(&MlpParams::he_init(&[4, 3, 1], 2), Activation::Tanh, Activation::Linear);
        Checkpoint {
            config: RlConfig::default(),
            iteration: 7,
            elapsed_seconds: 12.5,
            policy: NetState::of(&net),
            log_std: [-0.69, -0.29],
            actions: [ActionRange { lo: 0.0, hi: 1.0 }, ActionRange { lo: -1.0, hi: 1.0 }],
            value: NetState::of(&value),
            init: "he".into(),
        }
    }

    #[test]
    fn round_trips_exactly_and_rejects_every_damaged_byte() {
        let c = checkpoint();
        let bytes = c.to_bytes().unwrap();
        let back = Checkpoint::from_bytes(&bytes).unwrap();
        assert_eq!(back, c);
        let net = Mlp::from_params(&MlpParams::he_init(&[4, 3, 2], 1), Activation::Tanh, Activation::Tanh);
        assert_eq!(back.gaussian_policy().unwrap().net, net);
        for k in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[k] ^= 0x10;
            assert!(Checkpoint::from_bytes(&bad).is_err(), "byte {k}");
        }
        assert!(matches!(Checkpoint::from_bytes(&bytes[..3]), Err(CheckpointError::NotACheckpoint)));
        assert!(matches!(
            Checkpoint::from_bytes(&bytes[..9]),
            Err(CheckpointError::Frame(FrameError::Truncated { .. }))
        ));
    }

    #[test]
    fn a_newer_version_is_refused_naming_both_versions() {
        let bytes = checkpoint().to_bytes().unwrap();
        assert_eq!(&bytes[..5], b"RICK\x04");
        for newer in [b"RICK\x07".to_vec(), b"RINAVCK7".to_vec()] {
            let mut bad = bytes.clone();
            bad.splice(..5, newer);
            let error = Checkpoint::from_bytes(&bad).unwrap_err();
            assert!(
                matches!(error, CheckpointError::UnsupportedVersion { found: 7, supported: 4 }),
                "{error:?}"
            );
            let message = error.to_string();
            assert!(message.contains("version 7") && message.contains("1 to 4"), "{message}");
        }
    }

    /// A version 2 or 3 body from its specification: today's with the configuration's last
    /// field, `end_on_crash` (false: one zero byte in postcard), taken out.
    fn version_3_body(c: &Checkpoint) -> Vec<u8> {
        assert!(!c.config.end_on_crash);
        let mut body = postcard::to_allocvec(c).unwrap();
        let config_len = postcard::to_allocvec(&c.config).unwrap().len();
        assert_eq!(body.remove(config_len - 1), 0);
        body
    }

    #[test]
    fn a_version_2_file_written_from_its_specification_still_reads() {
        // Version 2: "RINAVCK2", the CRC-32 of the body (little-endian), the postcard body.
        let c = Checkpoint {
            config: RlConfig { domain: Domain::REAL_ROBOT, ..RlConfig::default() },
            ..checkpoint()
        };
        let body = version_3_body(&c);
        let mut bytes = b"RINAVCK2".to_vec();
        bytes.extend_from_slice(&policy_core::crc32::crc32(&body).to_le_bytes());
        bytes.extend_from_slice(&body);
        assert_eq!(Checkpoint::from_bytes(&bytes).unwrap(), c);
        let last = bytes.len() - 1;
        bytes[last] ^= 1;
        assert!(matches!(
            Checkpoint::from_bytes(&bytes),
            Err(CheckpointError::Frame(FrameError::ChecksumMismatch { .. }))
        ));
    }

    #[test]
    fn a_version_3_file_reads_with_its_episodes_going_on_after_stalls() {
        let c = Checkpoint {
            config: RlConfig {
                domain: Domain::REAL_ROBOT,
                architecture: Architecture::Command,
                ..RlConfig::default()
            },
            ..checkpoint()
        };
        let body = version_3_body(&c);
        let mut bytes = vec![0; frame::frame_len(3, body.len()).unwrap()];
        frame::write(MAGIC, 3, &body, &mut bytes).unwrap();
        assert_eq!(Checkpoint::from_bytes(&bytes).unwrap(), c);
        // Read as version 4, the same body is one byte short.
        frame::write(MAGIC, VERSION, &body, &mut bytes).unwrap();
        assert!(matches!(Checkpoint::from_bytes(&bytes), Err(CheckpointError::Decode(_))));
    }

    #[test]
    fn version_4_keeps_end_on_crash() {
        let c = Checkpoint { config: RlConfig { end_on_crash: true, ..RlConfig::default() }, ..checkpoint() };
        assert_eq!(Checkpoint::from_bytes(&c.to_bytes().unwrap()).unwrap(), c);
    }
}
