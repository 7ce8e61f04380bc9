//! One result type for every closed-loop evaluator: the simulator's (`trainer eval`, `trainer
//! study`), the SIL's (`firmware-sim run`), the HIL's (`firmware-sim hil`) and a drive's
//! summary. Each runs its episodes its own way (the rollout, byte links, QEMU, a robot) and
//! describes each finished one as an [`Episode`]; [`Report::of`] summarises them per map, per
//! family of generated maps and overall, with the same JSON keys everywhere.
//!
//! The path length and time are compared with the expert planner's on the same pair
//! ([`ExpertReference`]): the paper's lambda_d and lambda_t against move_base (Pfeiffer et al.
//! 2018, Sec. IV), over the episodes both finished.

use crate::expert::Expert;
use crate::maps::episodes::EpisodeTrace;
use crate::maps::generate::family_of;
use crate::pairs::Pair;
use crate::sim::env::{Env, EpisodeConfig, Outcome};
use crate::sim::robot::PERIOD;
use crate::sim::world::World;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::AddAssign;
use std::sync::Arc;

/// How often each of the controller's layers acted, in control periods: the periods in which
/// the driving was not the policy's own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LayerCounts {
    /// Periods in which the laser safety field changed the command.
    #[serde(default)]
    pub safety_interventions: usize,
    /// Periods in which the deadlock escape added noise to it.
    #[serde(default)]
    pub escapes: usize,
    /// Periods in which the detour drove instead of the policy.
    #[serde(default)]
    pub detours: usize,
    /// Periods in which the rear limit stopped a reversing command.
    #[serde(default)]
    pub reverse_limits: usize,
}

impl AddAssign for LayerCounts {
    fn add_assign(&mut self, other: LayerCounts) {
        self.safety_interventions += other.safety_interventions;
        self.escapes += other.escapes;
        self.detours += other.detours;
        self.reverse_limits += other.reverse_limits;
    }
}

impl From<&controller::Counters> for LayerCounts {
    /// The layer counts of a controller's counters (the SIL's, a drive's, the ROS node's).
    fn from(c: &controller::Counters) -> Self {
        LayerCounts {
            safety_interventions: c.safety_interventions as usize,
            escapes: c.escapes as usize,
            detours: c.detours as usize,
            reverse_limits: c.reverse_limits as usize,
        }
    }
}

/// What a classical planner's recovery behaviours did in an episode (nothing for a policy).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Recoveries {
    /// Recovery behaviours started.
    pub started: usize,
    /// Control periods spent in them.
    pub steps: usize,
    /// Whether the planner gave the goal up after its last recovery (the episode then ends
    /// as a timeout).
    pub aborted: bool,
}

/// One finished episode, whatever ran it.
#[derive(Clone, Debug, PartialEq)]
pub struct Episode {
    /// How it ended.
    pub outcome: Outcome,
    /// Control periods driven.
    pub steps: usize,
    /// Distance driven, m.
    pub path_length: f64,
    /// Time driven, s.
    pub seconds: f64,
    /// The expert's path length (m) and time (s) on the same pair, when it succeeded.
    pub expert: Option<(f64, f64)>,
    /// The layers' actions.
    pub layers: LayerCounts,
    /// The recoveries of a classical planner.
    pub recoveries: Recoveries,
    /// The trajectory.
    pub trace: EpisodeTrace,
}

impl Episode {
    /// The episode of `trace` driven for `steps` control periods (0.2 s each; the path length
    /// summed along the trace), with the layers' `layers`; no expert measure, no recoveries.
    pub fn from_trace(trace: EpisodeTrace, steps: usize, layers: LayerCounts) -> Episode {
        let path_length = trace.path.windows(2).map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1])).sum();
        Episode {
            outcome: trace.outcome,
            steps,
            path_length,
            seconds: steps as f64 * PERIOD,
            expert: None,
            layers,
            recoveries: Recoveries::default(),
            trace,
        }
    }
}

/// Results of a set of episodes: one map, one family, or all.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Episodes.
    pub episodes: usize,
    /// Fraction of 1.
    pub success: f64,
    /// Fraction of 1.
    pub timeout: f64,
    /// Fraction of 1.
    pub crash: f64,
    /// Mean of (path length / the expert's) over the successful episodes the expert finished.
    pub lambda_d: Option<f64>,
    /// Mean of (time / the expert's) over the same episodes.
    pub lambda_t: Option<f64>,
    /// Control periods driven, all episodes together: what the layer counts are shares of.
    #[serde(default)]
    pub steps: usize,
    /// The layers' actions, all episodes together (zero where they were off).
    #[serde(flatten)]
    pub layers: LayerCounts,
    /// Recovery behaviours started (a classical planner's; 0 for a policy).
    #[serde(default)]
    pub recoveries: usize,
    /// Time spent in recoveries, s.
    #[serde(default)]
    pub recovery_seconds: f64,
    /// Episodes whose goal the planner gave up on; they count as timeouts.
    #[serde(default)]
    pub aborted: usize,
}

impl Summary {
    /// Summarises `episodes`.
    pub fn of<'a>(episodes: impl IntoIterator<Item = &'a Episode>) -> Summary {
        let mut summary = Summary::default();
        let mut outcomes = [0usize; 3];
        let mut ratios: Vec<(f64, f64)> = Vec::new();
        for e in episodes {
            summary.episodes += 1;
            outcomes[match e.outcome {
                Outcome::Success => 0,
                Outcome::Timeout => 1,
                Outcome::Crash => 2,
            }] += 1;
            if let (Outcome::Success, Some((d, t))) = (e.outcome, e.expert) {
                ratios.push((e.path_length / d.max(1e-9), e.seconds / t.max(1e-9)));
            }
            summary.steps += e.steps;
            summary.layers += e.layers;
            summary.recoveries += e.recoveries.started;
            summary.recovery_seconds += e.recoveries.steps as f64 * PERIOD;
            summary.aborted += usize::from(e.recoveries.aborted);
        }
        let n = summary.episodes.max(1) as f64;
        [summary.success, summary.timeout, summary.crash] = outcomes.map(|k| k as f64 / n);
        let mean = |pick: fn(&(f64, f64)) -> f64| {
            (!ratios.is_empty()).then(|| ratios.iter().map(pick).sum::<f64>() / ratios.len() as f64)
        };
        (summary.lambda_d, summary.lambda_t) = (mean(|r| r.0), mean(|r| r.1));
        summary
    }
}

/// The results of an evaluation, as every tool's `--json` prints them: `{"overall": S,
/// "maps": {"NAME": S, ...}}`, and `"families": {"NAME": S, ...}` when generated maps of one
/// family were evaluated together (e.g. `--maps validation`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// All maps together.
    pub overall: Summary,
    /// Per map.
    #[serde(default)]
    pub maps: BTreeMap<String, Summary>,
    /// Per family of generated maps ([`family_of`]), for the families of more than one map.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub families: BTreeMap<String, Summary>,
}

impl Report {
    /// The report of `episodes`, each with the name of its map.
    pub fn of(episodes: &[(String, Episode)]) -> Report {
        let mut by_map: BTreeMap<&str, Vec<&Episode>> = BTreeMap::new();
        for (map, episode) in episodes {
            by_map.entry(map).or_default().push(episode);
        }
        let mut by_family: BTreeMap<&str, (usize, Vec<&Episode>)> = BTreeMap::new();
        for (map, of_map) in &by_map {
            let family = by_family.entry(family_of(map)).or_default();
            family.0 += 1;
            family.1.extend(of_map);
        }
        Report {
            overall: Summary::of(episodes.iter().map(|(_, e)| e)),
            maps: by_map.iter().map(|(map, e)| (map.to_string(), Summary::of(e.iter().copied()))).collect(),
            families: by_family
                .into_iter()
                .filter(|(_, (maps, _))| *maps > 1)
                .map(|(family, (_, e))| (family.to_string(), Summary::of(e)))
                .collect(),
        }
    }
}

impl Summary {
    /// One line of a text report: the outcomes in %, the ratios to the expert, the layers'
    /// shares of the periods driven, and a planner's recoveries when it made any.
    pub fn line(&self, name: &str) -> String {
        let ratio = |r: Option<f64>| r.map_or("-".to_string(), |r| format!("{r:.2}"));
        let share = |n: usize| 100.0 * n as f64 / self.steps.max(1) as f64;
        let l = &self.layers;
        let mut line = format!(
            "{name:>14}: {} episodes, success {:.1}%, timeout {:.1}%, crash {:.1}%, lambda_d {}, lambda_t {}; of {} periods: detour {:.1}%, escape {:.1}%, field {:.1}%, rear limit {:.1}%",
            self.episodes,
            100.0 * self.success,
            100.0 * self.timeout,
            100.0 * self.crash,
            ratio(self.lambda_d),
            ratio(self.lambda_t),
            self.steps,
            share(l.detours),
            share(l.escapes),
            share(l.safety_interventions),
            share(l.reverse_limits),
        );
        if self.recoveries > 0 || self.aborted > 0 {
            line += &format!(
                "; {} recoveries ({:.0} s), {} aborted",
                self.recoveries, self.recovery_seconds, self.aborted
            );
        }
        line
    }
}

impl Report {
    /// The text report: a [`Summary::line`] per map, per family, then overall.
    pub fn lines(&self) -> Vec<String> {
        let maps = self.maps.iter().chain(&self.families);
        maps.map(|(name, s)| s.line(name)).chain([self.overall.line("overall")]).collect()
    }
}

/// The expert planner on the pairs of one world, for the path and time every episode there is
/// compared with.
pub struct ExpertReference {
    env: Env,
    expert: Expert,
}

impl ExpertReference {
    /// The expert on `world` under the episode rules `config`.
    pub fn new(world: World, config: EpisodeConfig) -> Self {
        ExpertReference { env: Env::new(Arc::new(vec![world]), config, 0), expert: Expert::default() }
    }

    /// The expert's path length (m) and time (s) on `pair`, when it reaches the target.
    pub fn measure(&mut self, pair: Pair) -> Option<(f64, f64)> {
        self.env.reset_to(0, pair.start, pair.target);
        let run = self.expert.run(&mut self.env, |_, _| {});
        (run.outcome == Outcome::Success).then_some((run.path_length, run.steps as f64 * PERIOD))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(outcome: Outcome, path_length: f64, steps: usize, expert: Option<(f64, f64)>) -> Episode {
        Episode {
            outcome,
            steps,
            path_length,
            seconds: steps as f64 * PERIOD,
            expert,
            layers: LayerCounts { escapes: steps / 10, ..LayerCounts::default() },
            recoveries: Recoveries::default(),
            trace: EpisodeTrace {
                start: [0.0; 3],
                target: [1.0, 0.0],
                path: Vec::new(),
                outcome,
                crashes: Vec::new(),
            },
        }
    }

    #[test]
    fn shares_and_ratios_by_hand() {
        let episodes = [
            // 4 m in 20 s against the expert's 2 m in 10 s: ratios 2 and 2.
            episode(Outcome::Success, 4.0, 100, Some((2.0, 10.0))),
            // 3 m in 30 s against 3 m and 15 s: ratios 1 and 2.
            episode(Outcome::Success, 3.0, 150, Some((3.0, 15.0))),
            // Succeeded where the expert did not: no ratio.
            episode(Outcome::Success, 9.0, 50, None),
            episode(Outcome::Timeout, 1.0, 1500, Some((2.0, 10.0))),
        ];
        let s = Summary::of(&episodes);
        assert_eq!((s.episodes, s.success, s.timeout, s.crash), (4, 0.75, 0.25, 0.0));
        assert_eq!((s.lambda_d, s.lambda_t), (Some(1.5), Some(2.0)));
        assert_eq!(s.steps, 1800);
        assert_eq!(s.layers.escapes, 10 + 15 + 5 + 150);
        let none = Summary::of(&[]);
        assert_eq!((none.episodes, none.success, none.lambda_d), (0, 0.0, None));
    }

    #[test]
    fn a_report_has_its_maps_and_the_families_of_more_than_one_map() {
        let named = |map: &str, outcome| (map.to_string(), episode(outcome, 1.0, 10, None));
        let episodes = [
            named("office-3", Outcome::Success),
            named("office-4", Outcome::Crash),
            named("maze", Outcome::Success),
            named("maze", Outcome::Timeout),
        ];
        let report = Report::of(&episodes);
        assert_eq!(report.maps.keys().collect::<Vec<_>>(), ["maze", "office-3", "office-4"]);
        assert_eq!(report.maps["maze"].timeout, 0.5);
        assert_eq!(report.families.keys().collect::<Vec<_>>(), ["office"]);
        assert_eq!((report.families["office"].success, report.families["office"].crash), (0.5, 0.5));
        assert_eq!((report.overall.episodes, report.overall.success), (4, 0.5));
    }

    #[test]
    fn the_json_keys_are_flat_and_older_reports_without_layer_counts_still_read() {
        let s = Summary::of(&[episode(Outcome::Success, 1.0, 20, None)]);
        let json = serde_json::to_value(&s).unwrap();
        for key in
            ["episodes", "success", "steps", "safety_interventions", "escapes", "detours", "reverse_limits"]
        {
            assert!(json.get(key).is_some(), "{key} in {json}");
        }
        let old = r#"{"episodes": 2, "success": 1.0, "timeout": 0.0, "crash": 0.0, "lambda_d": 1.1, "lambda_t": null}"#;
        let read: Summary = serde_json::from_str(old).unwrap();
        assert_eq!((read.episodes, read.lambda_d, read.layers), (2, Some(1.1), LayerCounts::default()));
    }

    #[test]
    fn a_trace_s_path_length_is_the_sum_of_its_segments() {
        let trace = EpisodeTrace {
            start: [0.0; 3],
            target: [3.0, 4.0],
            path: vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]],
            outcome: Outcome::Success,
            crashes: Vec::new(),
        };
        let e = Episode::from_trace(trace, 10, LayerCounts::default());
        assert_eq!((e.path_length, e.seconds, e.outcome), (7.0, 2.0, Outcome::Success));
    }
}
