//! `firmware-sim run`: SIL episodes on the evaluation pairs of a set of maps, summarised.

use super::run::{SilConfig, SilEpisode, run_recorded_episode};
use navsim::evaluation::{Episode, ExpertReference, Report};
use navsim::maps::resolve_map;
use navsim::pairs;
use navsim::rollout::Recording;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::world::World;
use navsim::stats::percentile;
use policy_core::Policy;
use serde::Serialize;

/// Timing of the control cycles against the 200 ms period.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Timing {
    /// Cycles measured.
    pub cycles: usize,
    /// Median compute time, ms.
    pub p50_ms: f64,
    /// 99th percentile, ms.
    pub p99_ms: f64,
    /// Longest, ms.
    pub max_ms: f64,
    /// Cycles longer than the period.
    pub deadline_misses: usize,
}

/// The whole run: the episodes as every evaluator reports them (outcomes, path and time
/// against the expert, the layers' actions; `overall`, `maps`, `families`), then what only
/// the SIL measures.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SilReport {
    /// The episodes.
    #[serde(flatten)]
    pub evaluation: Report,
    /// Control-cycle compute time.
    pub timing: Timing,
    /// Control cycles that ended in a safety stop.
    pub safety_stops: u64,
    /// Episodes in which the base moved while a stop held (must be 0).
    pub unsafe_episodes: usize,
    /// Bytes the links corrupted and dropped.
    pub corrupted_bytes: u64,
    /// Bytes the links dropped.
    pub dropped_bytes: u64,
    /// Base bytes the controller discarded (bad checksums, garbage).
    pub rejected_base_bytes: u64,
    /// Scans the controller rejected.
    pub rejected_scans: u64,
}

/// Runs `episodes` pairs per map, every episode into `recording` when given, each compared
/// with the expert on its pair.
pub fn run(
    policy: &Policy<'_>,
    maps: &[String],
    episodes: usize,
    config: SilConfig,
    mut recording: Option<&mut Recording>,
) -> Result<SilReport, Box<dyn std::error::Error>> {
    let mut evaluated: Vec<(String, Episode)> = Vec::new();
    let mut all: Vec<SilEpisode> = Vec::new();
    for name in maps {
        let map = resolve_map(name)?;
        let world = World::new(map.name.clone(), map.grid);
        let pairs = pairs::evaluation_set(name, &world)?;
        let mut expert = ExpertReference::new(world.clone(), EpisodeConfig::evaluation());
        for (k, &pair) in pairs.iter().take(episodes).enumerate() {
            let config = SilConfig { seed: config.seed.wrapping_add(k as u64), ..config };
            let sil = run_recorded_episode(policy, &world, pair, config, recording.as_deref_mut())?;
            let episode = Episode { expert: expert.measure(pair), ..sil.evaluated(pair) };
            evaluated.push((name.clone(), episode));
            all.push(sil);
        }
    }
    let mut times: Vec<f64> = all.iter().flat_map(|e| e.cycle_times_us.iter().map(|t| t / 1000.0)).collect();
    times.sort_by(f64::total_cmp);
    Ok(SilReport {
        evaluation: Report::of(&evaluated),
        timing: Timing {
            cycles: times.len(),
            p50_ms: percentile(&times, 0.5),
            p99_ms: percentile(&times, 0.99),
            max_ms: times.last().copied().unwrap_or(0.0),
            deadline_misses: times.iter().filter(|&&t| t > controller::PERIOD_MS as f64).count(),
        },
        safety_stops: all.iter().map(|e| u64::from(e.safety_stops)).sum(),
        unsafe_episodes: all.iter().filter(|e| e.moved_while_stopped).count(),
        corrupted_bytes: all.iter().map(|e| e.links.corrupted).sum(),
        dropped_bytes: all.iter().map(|e| e.links.dropped).sum(),
        rejected_base_bytes: all.iter().map(|e| u64::from(e.dropped_base_bytes)).sum(),
        rejected_scans: all.iter().map(|e| u64::from(e.rejected_scans)).sum(),
    })
}
