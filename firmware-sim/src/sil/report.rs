//! `firmware-sim run`: SIL episodes on the evaluation pairs of a set of maps, summarised.

use super::run::{SilConfig, SilEpisode, run_recorded_episode};
use navsim::maps::resolve_map;
use navsim::pairs;
use navsim::rollout::Recording;
use navsim::sim::env::Outcome;
use navsim::sim::world::World;
use navsim::stats::percentile;
use policy_core::Policy;
use serde::Serialize;
use std::collections::BTreeMap;

/// Results on one map (or overall).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MapResult {
    /// Episodes run.
    pub episodes: usize,
    /// Fractions of 1.
    pub success: f64,
    /// Fractions of 1.
    pub timeout: f64,
    /// Fractions of 1.
    pub crash: f64,
}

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

/// The whole run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SilReport {
    /// All maps together.
    pub overall: MapResult,
    /// Per map.
    pub maps: BTreeMap<String, MapResult>,
    /// Control-cycle compute time.
    pub timing: Timing,
    /// Control cycles that ended in a safety stop.
    pub safety_stops: u64,
    /// Control cycles in which the laser safety field slowed the policy's command.
    pub safety_interventions: u64,
    /// Control cycles in which the deadlock escape added noise to the policy's command.
    pub escapes: u64,
    /// Control cycles in which the detour drove instead of the policy.
    pub detours: u64,
    /// Control cycles in which the rear limit stopped a reversing command.
    pub reverse_limits: u64,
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

/// The shares of each outcome among `outcomes`.
pub fn shares(outcomes: &[Outcome]) -> MapResult {
    let n = outcomes.len().max(1) as f64;
    let share = |o: Outcome| outcomes.iter().filter(|&&x| x == o).count() as f64 / n;
    MapResult {
        episodes: outcomes.len(),
        success: share(Outcome::Success),
        timeout: share(Outcome::Timeout),
        crash: share(Outcome::Crash),
    }
}

fn summarise(episodes: &[SilEpisode]) -> MapResult {
    shares(&episodes.iter().map(|e| e.outcome).collect::<Vec<_>>())
}

/// Runs `episodes` pairs per map, every episode into `recording` when given.
pub fn run(
    policy: &Policy<'_>,
    maps: &[String],
    episodes: usize,
    config: SilConfig,
    mut recording: Option<&mut Recording>,
) -> Result<SilReport, Box<dyn std::error::Error>> {
    let mut report = SilReport::default();
    let mut all = Vec::new();
    for name in maps {
        let map = resolve_map(name)?;
        let world = World::new(map.name.clone(), map.grid);
        let pairs = pairs::evaluation_set(name, &world)?;
        let results: Vec<SilEpisode> = pairs
            .iter()
            .take(episodes)
            .enumerate()
            .map(|(k, &pair)| {
                let config = SilConfig { seed: config.seed.wrapping_add(k as u64), ..config };
                run_recorded_episode(policy, &world, pair, config, recording.as_deref_mut())
            })
            .collect::<Result<_, _>>()?;
        report.maps.insert(name.clone(), summarise(&results));
        all.extend(results);
    }
    report.overall = summarise(&all);
    let mut times: Vec<f64> = all.iter().flat_map(|e| e.cycle_times_us.iter().map(|t| t / 1000.0)).collect();
    times.sort_by(f64::total_cmp);
    report.timing = Timing {
        cycles: times.len(),
        p50_ms: percentile(&times, 0.5),
        p99_ms: percentile(&times, 0.99),
        max_ms: times.last().copied().unwrap_or(0.0),
        deadline_misses: times.iter().filter(|&&t| t > controller::PERIOD_MS as f64).count(),
    };
    report.safety_stops = all.iter().map(|e| u64::from(e.safety_stops)).sum();
    report.safety_interventions = all.iter().map(|e| u64::from(e.safety_interventions)).sum();
    report.escapes = all.iter().map(|e| u64::from(e.escapes)).sum();
    report.detours = all.iter().map(|e| u64::from(e.detours)).sum();
    report.reverse_limits = all.iter().map(|e| u64::from(e.reverse_limits)).sum();
    report.unsafe_episodes = all.iter().filter(|e| e.moved_while_stopped).count();
    report.corrupted_bytes = all.iter().map(|e| e.links.corrupted).sum();
    report.dropped_bytes = all.iter().map(|e| e.links.dropped).sum();
    report.rejected_base_bytes = all.iter().map(|e| u64::from(e.dropped_base_bytes)).sum();
    report.rejected_scans = all.iter().map(|e| u64::from(e.rejected_scans)).sum();
    Ok(report)
}
