//! Expert demonstrations: (observation, action) pairs at 5 Hz recorded from the expert, in a
//! versioned, validated dataset file.
//!
//! File: postcard encoding of [`DatasetFile`] followed by the CRC-32 (little-endian) of those
//! bytes. Loading checks the CRC, the magic, the version, every length and that every value is
//! finite, so a truncated or corrupted dataset is an error, never silently shorter data.

use crate::expert::Expert;
use indicatif::{ProgressBar, ProgressStyle};
use navsim::sim::env::{Env, EpisodeConfig, Outcome, RewardKind};
use navsim::sim::world::World;
use policy_core::crc32::crc32;
use policy_core::obs::ObsConfig;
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
/// Dataset format version.
pub const DATASET_VERSION: u16 = 1;
/// Expert attempts per requested trajectory before giving up (failed attempts are dropped).
const MAX_ATTEMPTS_PER_TRAJECTORY: usize = 3;

/// The serialised form.
#[derive(Serialize, Deserialize)]
struct DatasetFile {
    magic: [u8; 4],
    version: u16,
    observation: ObsConfig,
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
pub enum DatasetError {
    /// Reading or writing failed.
    Io(String, std::io::Error),
    /// The file is corrupted, truncated, of another format or version, or inconsistent.
    Invalid(String, String),
}

impl std::fmt::Display for DatasetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DatasetError::Io(path, e) => write!(f, "{path}: {e}"),
            DatasetError::Invalid(path, why) => write!(f, "{path} is not a valid demonstrations file: {why}"),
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

    /// Encodes the dataset with its trailing CRC.
    pub fn to_bytes(&self) -> Vec<u8> {
        let file = DatasetFile {
            magic: DATASET_MAGIC,
            version: DATASET_VERSION,
            observation: self.observation,
            maps: self.maps.clone(),
            seed: self.seed,
            episode_starts: self.episode_starts.iter().map(|&s| s as u32).collect(),
            observations: self.observations.clone(),
            actions: self.actions.clone(),
        };
        let mut bytes = postcard::to_allocvec(&file).expect("serialising to memory cannot fail");
        let crc = crc32(&bytes);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes
    }

    /// Decodes and validates a dataset; `name` is used in error messages.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self, DatasetError> {
        let invalid = |why: String| DatasetError::Invalid(name.to_string(), why);
        let (content, stored) =
            bytes.split_at_checked(bytes.len().wrapping_sub(4)).ok_or_else(|| invalid("truncated".into()))?;
        let computed = crc32(content);
        if stored != computed.to_le_bytes() {
            return Err(invalid(format!("CRC-32 mismatch (content {computed:08X})")));
        }
        if content.get(..4) != Some(&DATASET_MAGIC[..]) {
            return Err(invalid("wrong magic (not a demonstrations file)".into()));
        }
        let file: DatasetFile =
            postcard::from_bytes(content).map_err(|e| invalid(format!("malformed: {e}")))?;
        if file.version != DATASET_VERSION {
            return Err(invalid(format!("version {}, this build reads {DATASET_VERSION}", file.version)));
        }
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
        navsim::files::write_atomically(path, &self.to_bytes())
            .map_err(|e| DatasetError::Io(path.display().to_string(), e))
    }

    /// Reads and validates a dataset file.
    pub fn load(path: &Path) -> Result<Self, DatasetError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| DatasetError::Io(name.clone(), e))?;
        Self::from_bytes(&bytes, &name)
    }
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
    let config = EpisodeConfig { end_on_crash: true, ..config };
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
        assert_eq!(Demonstrations::from_bytes(&d.to_bytes(), "x").unwrap(), d);
        assert_eq!((d.len(), d.trajectories()), (3, 2));
    }

    #[test]
    fn corruption_truncation_and_inconsistency_are_errors() {
        let bytes = sample().to_bytes();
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
        let err = Demonstrations::from_bytes(&d.to_bytes(), "demo.rids").unwrap_err().to_string();
        assert!(err.contains("demo.rids") && err.contains("not finite"), "{err}");
        let mut d = sample();
        d.episode_starts = vec![0, 5];
        assert!(
            Demonstrations::from_bytes(&d.to_bytes(), "x").unwrap_err().to_string().contains("boundaries")
        );
    }
}
