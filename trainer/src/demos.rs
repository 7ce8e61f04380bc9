//! Expert demonstrations: (observation, action) pairs at 5 Hz recorded from the expert, in a
//! versioned, validated dataset file.
//!
//! File: the project's common frame ([`policy_core::frame`], `weights/FORMAT.md`) with the magic
//! `RIDS` around the postcard encoding of [`DatasetBody`]. Loading checks the magic, the version,
//! the length, the CRC, every array length and that every value is finite, so a truncated or
//! corrupted dataset is an error, never silently shorter data. Version 1 (until December 2026)
//! was the same body after the magic and version, without the length, with the CRC after it; it
//! still reads.

use indicatif::{ProgressBar, ProgressStyle};
use navsim::expert::Expert;
use navsim::sim::env::{Env, EpisodeConfig, Outcome, RewardKind};
use navsim::sim::world::World;
use policy_core::crc32::crc32;
use policy_core::frame::{self, FrameError, FrameWriteError};
use policy_core::obs::{ObsConfig, ObsConfigV2};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The paper's demonstration sets (Table II): name, maps, trajectories.
pub const DEMO_RECIPES: [(&str, &[&str], usize); 4] = [
    ("s10", &["simple"], 10),
    ("s1000", &["simple"], 1000),
    ("c1000", &["complex"], 1000),
    ("123_1500", &["tm1", "tm2", "tm3"], 1500),
];

/// First bytes of a dataset file: "RIDS", Reinforced-Imitation Demonstration Set.
pub const DATASET_MAGIC: [u8; 4] = *b"RIDS";
/// Dataset format version: 2 is the common frame, 3 adds the observation's
/// `previous_command` (`policy_core::obs::ObsConfig`).
pub const DATASET_VERSION: u16 = 3;
/// Expert attempts per requested trajectory before giving up (failed attempts are dropped).
const MAX_ATTEMPTS_PER_TRAJECTORY: usize = 3;

/// The serialised body: `O` is [`ObsConfig`] from version 3 on, [`ObsConfigV2`] before.
#[derive(Serialize, Deserialize)]
struct DatasetBody<O> {
    observation: O,
    maps: Vec<String>,
    seed: u64,
    /// Index of the first step of every trajectory.
    episode_starts: Vec<u32>,
    /// steps x observation length.
    observations: Vec<f32>,
    /// steps x 2: (v, omega).
    actions: Vec<f32>,
}

/// A set of demonstrations.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstrations {
    /// Observation pipeline the observations were made with.
    pub observation: ObsConfig,
    /// Maps they were recorded on.
    pub maps: Vec<String>,
    /// Seed of the recording.
    pub seed: u64,
    /// Index of the first step of every trajectory.
    pub episode_starts: Vec<usize>,
    /// steps x observation length.
    pub observations: Vec<f32>,
    /// steps x 2: (v, omega).
    pub actions: Vec<f32>,
}

/// Why a dataset could not be read or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum DatasetError {
    /// Reading or writing failed.
    Io(String, std::io::Error),
    /// The file is not a well-framed demonstrations file: another kind, truncated or damaged.
    Frame(String, FrameError),
    /// A format version this build does not read.
    UnsupportedVersion {
        /// The file.
        file: String,
        /// Its version.
        found: u16,
        /// The newest this build reads.
        supported: u16,
    },
    /// The body does not decode or is inconsistent.
    Invalid(String, String),
    /// The dataset is too large for its frame (4 GiB).
    TooLarge(FrameWriteError),
}

impl std::fmt::Display for DatasetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DatasetError::Io(path, e) => write!(f, "{path}: {e}"),
            DatasetError::Frame(path, e) => write!(f, "{path} is not a valid demonstrations file: {e}"),
            DatasetError::UnsupportedVersion { file, found, supported } => write!(
                f,
                "{file}: demonstrations format version {found}, this trainer reads versions 1 to {supported}: \
                 update the trainer or record them again with `trainer expert`"
            ),
            DatasetError::Invalid(path, why) => write!(f, "{path} is not a valid demonstrations file: {why}"),
            DatasetError::TooLarge(e) => write!(f, "the demonstrations do not fit one file: {e}"),
        }
    }
}

impl std::error::Error for DatasetError {}

impl Demonstrations {
    /// Number of (observation, action) pairs.
    pub fn len(&self) -> usize {
        self.actions.len() / 2
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Number of trajectories.
    pub fn trajectories(&self) -> usize {
        self.episode_starts.len()
    }

    /// Encodes the dataset in its frame.
    pub fn to_bytes(&self) -> Result<Vec<u8>, DatasetError> {
        let body = DatasetBody {
            observation: self.observation,
            maps: self.maps.clone(),
            seed: self.seed,
            episode_starts: self.episode_starts.iter().map(|&s| s as u32).collect(),
            observations: self.observations.clone(),
            actions: self.actions.clone(),
        };
        let body = postcard::to_allocvec(&body)
            .map_err(|e| DatasetError::Invalid("the demonstrations".into(), e.to_string()))?;
        let mut out = vec![0; frame::frame_len(DATASET_VERSION, body.len()).map_err(DatasetError::TooLarge)?];
        frame::write(DATASET_MAGIC, DATASET_VERSION, &body, &mut out).map_err(DatasetError::TooLarge)?;
        Ok(out)
    }

    /// Decodes and validates a dataset; `name` is used in error messages.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self, DatasetError> {
        let invalid = |why: String| DatasetError::Invalid(name.to_string(), why);
        let framing = |e: FrameError| DatasetError::Frame(name.to_string(), e);
        let opened = frame::open(bytes, DATASET_MAGIC).map_err(framing)?;
        let malformed = |e: postcard::Error| invalid(format!("malformed: {e}"));
        let file: DatasetBody<ObsConfig> = match opened.version() {
            1 => postcard::from_bytes::<DatasetBody<ObsConfigV2>>(version_1_body(bytes).map_err(framing)?)
                .map_err(malformed)?
                .into(),
            2 => postcard::from_bytes::<DatasetBody<ObsConfigV2>>(opened.body().map_err(framing)?)
                .map_err(malformed)?
                .into(),
            DATASET_VERSION => postcard::from_bytes(opened.body().map_err(framing)?).map_err(malformed)?,
            found => {
                return Err(DatasetError::UnsupportedVersion {
                    file: name.to_string(),
                    found,
                    supported: DATASET_VERSION,
                });
            }
        };
        file.observation.plan().map_err(|e| invalid(format!("observation config: {e}")))?;
        let obs_len = file.observation.observation_len();
        let steps = file.actions.len() / 2;
        if !file.actions.len().is_multiple_of(2) || file.observations.len() != steps * obs_len {
            return Err(invalid(format!(
                "{} observation values and {} action values do not make whole steps of {obs_len} + 2",
                file.observations.len(),
                file.actions.len()
            )));
        }
        let starts_ok = file.episode_starts.first().is_none_or(|&s| s == 0)
            && file.episode_starts.windows(2).all(|w| w[0] < w[1])
            && file.episode_starts.last().is_none_or(|&s| (s as usize) < steps.max(1));
        if !starts_ok {
            return Err(invalid("trajectory boundaries are not increasing from 0 within the data".into()));
        }
        if let Some(i) = file.observations.iter().chain(&file.actions).position(|x| !x.is_finite()) {
            return Err(invalid(format!("value {i} is not finite")));
        }
        Ok(Demonstrations {
            observation: file.observation,
            maps: file.maps,
            seed: file.seed,
            episode_starts: file.episode_starts.iter().map(|&s| s as usize).collect(),
            observations: file.observations,
            actions: file.actions,
        })
    }

    /// Writes the dataset atomically (a temporary file, then a rename).
    pub fn save(&self, path: &Path) -> Result<(), DatasetError> {
        navsim::files::write_atomically(path, &self.to_bytes()?)
            .map_err(|e| DatasetError::Io(path.display().to_string(), e))
    }

    /// Reads and validates a dataset file.
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| DatasetError::Io(name.clone(), e))?;
        Self::from_bytes(&bytes, &name)
    }
}

impl From<DatasetBody<ObsConfigV2>> for DatasetBody<ObsConfig> {
    fn from(old: DatasetBody<ObsConfigV2>) -> Self {
        DatasetBody {
            observation: old.observation.into(),
            maps: old.maps,
            seed: old.seed,
            episode_starts: old.episode_starts,
            observations: old.observations,
            actions: old.actions,
        }
    }
}

/// The body of a version-1 file: `RIDS`, the version varint (one byte, 1), the postcard body,
/// then the CRC-32 (little-endian) of everything before it.
fn version_1_body(bytes: &[u8]) -> Result<&[u8], FrameError> {
    const BODY_START: usize = 5;
    let truncated = FrameError::Truncated { needed: BODY_START + frame::CRC_BYTES, available: bytes.len() };
    let (content, stored) =
        bytes.split_at_checked(bytes.len().wrapping_sub(frame::CRC_BYTES)).ok_or(truncated)?;
    let body = content.get(BODY_START..).ok_or(truncated)?;
    let stored = u32::from_le_bytes(stored.try_into().map_err(|_| truncated)?);
    let computed = crc32(content);
    if stored != computed {
        return Err(FrameError::ChecksumMismatch { stored, computed });
    }
    Ok(body)
}

/// Records `trajectories` successful expert trajectories on `worlds` (a uniform map choice per
/// episode, evaluation rules: a crash ends the episode). Failed attempts are dropped and
/// counted; a progress bar shows the recording unless `quiet`.
pub fn record(
    worlds: Arc<Vec<World>>,
    observation: ObsConfig,
    trajectories: usize,
    seed: u64,
    quiet: bool,
) -> Result<(Demonstrations, usize), navsim::sim::world::SpawnError> {
    let maps = worlds.iter().map(|w| w.name().to_string()).collect();
    let config = EpisodeConfig { observation, ..EpisodeConfig::training(RewardKind::Sparse) };
    // A layout that reads the previous command records the expert within the policy's ranges
    // (`EpisodeConfig::clip_commands`; no effect on the paper's layouts).
    let config = EpisodeConfig { end_on_crash: true, clip_commands: true, ..config };
    let mut env = Env::new(worlds, config, seed);
    let expert = Expert::default();
    let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(trajectories as u64) };
    bar.set_style(
        ProgressStyle::with_template(
            "{msg} [{bar:40}] {pos}/{len} trajectories, {elapsed} elapsed, ETA {eta}",
        )
        .expect("valid template"),
    );
    bar.set_message("recording");
    let mut data = Demonstrations {
        observation,
        maps,
        seed,
        episode_starts: Vec::new(),
        observations: Vec::new(),
        actions: Vec::new(),
    };
    let mut failed = 0;
    let mut attempts = 0;
    while data.trajectories() < trajectories && attempts < trajectories * MAX_ATTEMPTS_PER_TRAJECTORY {
        attempts += 1;
        env.reset()?;
        let (mut observations, mut actions) = (Vec::new(), Vec::new());
        let episode = expert.run(&mut env, |obs, (v, w)| {
            observations.extend_from_slice(obs);
            actions.extend_from_slice(&[v as f32, w as f32]);
        });
        if episode.outcome == Outcome::Success && !actions.is_empty() {
            data.episode_starts.push(data.len());
            data.observations.extend(observations);
            data.actions.extend(actions);
            bar.inc(1);
        } else {
            failed += 1;
        }
    }
    bar.finish_and_clear();
    Ok((data, failed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Demonstrations {
        let observation = ObsConfig::V2R;
        Demonstrations {
            observation,
            maps: vec!["simple".into()],
            seed: 4,
            episode_starts: vec![0, 2],
            observations: (0..36).map(|i| i as f32 / 36.0).collect(),
            actions: vec![0.1, 0.2, 0.3, -0.4, 0.5, 0.0],
        }
    }

    #[test]
    fn round_trip() {
        let d = sample();
        assert_eq!(Demonstrations::from_bytes(&d.to_bytes().unwrap(), "x").unwrap(), d);
        assert_eq!((d.len(), d.trajectories()), (3, 2));
    }

    #[test]
    fn corruption_truncation_and_inconsistency_are_errors() {
        let bytes = sample().to_bytes().unwrap();
        for cut in [0, 3, bytes.len() / 2, bytes.len() - 1] {
            assert!(Demonstrations::from_bytes(&bytes[..cut], "x").is_err(), "cut {cut}");
        }
        for i in 0..bytes.len() {
            let mut bad = bytes.clone();
            bad[i] ^= 0x10;
            assert!(Demonstrations::from_bytes(&bad, "x").is_err(), "byte {i}");
        }
        let mut d = sample();
        d.actions.push(1.0);
        d.actions.push(f32::NAN);
        d.observations.extend([0.0; 12]);
        let err = Demonstrations::from_bytes(&d.to_bytes().unwrap(), "demo.rids").unwrap_err().to_string();
        assert!(err.contains("demo.rids") && err.contains("not finite"), "{err}");
        let mut d = sample();
        d.episode_starts = vec![0, 5];
        assert!(
            Demonstrations::from_bytes(&d.to_bytes().unwrap(), "x")
                .unwrap_err()
                .to_string()
                .contains("boundaries")
        );
    }

    #[test]
    fn a_version_1_file_written_as_version_1_wrote_it_still_reads() {
        // Version 1's writer: postcard of this struct (magic and version first), then the
        // CRC-32 of those bytes.
        #[derive(Serialize)]
        struct Version1 {
            magic: [u8; 4],
            version: u16,
            observation: ObsConfigV2,
            maps: Vec<String>,
            seed: u64,
            episode_starts: Vec<u32>,
            observations: Vec<f32>,
            actions: Vec<f32>,
        }
        let d = sample();
        let mut bytes = postcard::to_allocvec(&Version1 {
            magic: *b"RIDS",
            version: 1,
            observation: v2r_as_version_2(),
            maps: d.maps.clone(),
            seed: d.seed,
            episode_starts: vec![0, 2],
            observations: d.observations.clone(),
            actions: d.actions.clone(),
        })
        .unwrap();
        let crc = crc32(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(Demonstrations::from_bytes(&bytes, "old.rids").unwrap(), d);
        bytes[7] ^= 1;
        assert!(matches!(
            Demonstrations::from_bytes(&bytes, "old.rids"),
            Err(DatasetError::Frame(_, FrameError::ChecksumMismatch { .. }))
        ));
    }

    /// [`sample`]'s observation (V2R's) as versions 1 and 2 wrote it (FORMAT.md §3, fields 4-9).
    fn v2r_as_version_2() -> ObsConfigV2 {
        ObsConfigV2 {
            scan_beams: 1080,
            scan_fov_deg: 270,
            pooled_fov_deg: 180,
            sectors: 10,
            range_max: 10.0,
            target_cap: 10.0,
        }
    }

    #[test]
    fn a_version_2_file_reads_as_its_observation_without_a_previous_command() {
        let d = sample();
        assert_eq!(d.observation.previous_command, None);
        let body = DatasetBody {
            observation: v2r_as_version_2(),
            maps: d.maps.clone(),
            seed: d.seed,
            episode_starts: vec![0, 2],
            observations: d.observations.clone(),
            actions: d.actions.clone(),
        };
        let body = postcard::to_allocvec(&body).unwrap();
        let mut bytes = vec![0; frame::frame_len(2, body.len()).unwrap()];
        frame::write(DATASET_MAGIC, 2, &body, &mut bytes).unwrap();
        assert_eq!(Demonstrations::from_bytes(&bytes, "v2.rids").unwrap(), d);
        // Read as version 3 the same body lacks the option's tag: an error, not a guess.
        bytes[4] = 3;
        let crc_at = bytes.len() - 4;
        let crc = crc32(&bytes[..crc_at]);
        bytes[crc_at..].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(Demonstrations::from_bytes(&bytes, "v2.rids"), Err(DatasetError::Invalid(..))));
    }

    #[test]
    fn a_newer_version_names_both() {
        let mut bytes = sample().to_bytes().unwrap();
        bytes[4] = 9;
        let message = Demonstrations::from_bytes(&bytes, "new.rids").unwrap_err().to_string();
        assert!(message.contains("version 9") && message.contains("1 to 3"), "{message}");
    }
}
