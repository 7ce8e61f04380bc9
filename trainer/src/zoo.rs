//! The model recipes of the paper's Table II (Pfeiffer et al. 2018) by name, and the pipeline
//! that trains one: expert demonstrations, behaviour cloning, then CPO or TRPO from the IL
//! policy (or from scratch), then export.
//!
//! A recipe's folder holds `demos.rids`, `il.postcard`, `rl/` (a `trainer rl` run folder) and
//! `policy-f32.postcard`. Each stage is skipped when its output exists and the RL stage
//! resumes from its checkpoint, so an interrupted `trainer zoo` continues where it stopped
//! (with `rl/checkpoint.bin` and `rl/metrics.csv` alone, it resumes RL).

use crate::architecture::Architecture;
use crate::demos::DEMO_RECIPES;
use crate::demos::{Demonstrations, record};
use crate::il::{BcConfig, clone_to_weights};
use crate::rl::checkpoint::Checkpoint;
use crate::rl::config::{Algorithm, Reward, RlConfig};
use crate::rl::export::export_checkpoint;
use crate::rl::run::Progress;
use crate::rl::run::{BEST, CHECKPOINT, Run};
use crate::rl::settings::{Setting, apply};
use navsim::files::write_atomically;
use navsim::sim::domain::Domain;
use policy_core::weights::NumericKind;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The RL stage of a recipe.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RlStage {
    /// CPO or TRPO.
    pub algorithm: Algorithm,
    /// Reward shaping.
    pub reward: Reward,
    /// Collision penalty (TRPO).
    pub collision_penalty: f64,
    /// Training maps.
    pub maps: &'static [&'static str],
    /// Domain randomisation of the training episodes.
    pub domain: Domain,
    /// Initial standard deviations of (v, omega) (the seed's 0.5, 0.75 unless said).
    pub initial_std: [f64; 2],
    /// Environment steps per iteration when the recipe fixes them (else the budget's, the
    /// seed's 60,000); `--set steps_per_iteration=N` still changes them.
    pub steps_per_iteration: Option<usize>,
    /// Score the mean action every this many iterations and ship the best checkpoint by it
    /// ([`crate::rl::selection`]) instead of the last.
    pub select_every: Option<usize>,
    /// End training episodes at their first stall ([`RlConfig::end_on_crash`]; the seed's
    /// episodes go on).
    pub end_on_crash: bool,
    /// CPO's limit on the mean discounted cost per episode ([`RlConfig::cost_limit`]).
    pub cost_limit: f64,
}

impl RlStage {
    /// The training maps, short: the list, or its first three and a count.
    pub fn maps_summary(&self) -> String {
        match self.maps {
            maps if maps.len() <= 4 => maps.join(","),
            maps => format!("{} and {} more", maps[..3].join(","), maps.len() - 3),
        }
    }
}

/// A model of Table II.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recipe {
    /// The paper's name.
    pub name: &'static str,
    /// Demonstration set (`trainer demos --recipe`), when the model is pre-trained by IL.
    pub demos: Option<&'static str>,
    /// RL fine-tuning, when there is any.
    pub rl: Option<RlStage>,
    /// The network (the paper's, V2R's 10 sectors and 3 x 512 ReLU, or the paper's reading
    /// its previous command).
    pub architecture: Architecture,
    /// The paper's result on its test maps (success / timeout / crash %),
    /// docs/seed-code-facts.md §7.
    pub paper: &'static str,
}

/// The seed's three training rooms (TM-123).
const TM123: &[&str] = &["tm1", "tm2", "tm3"];

const fn cpo(reward: Reward) -> Option<RlStage> {
    Some(RlStage { reward, ..SEED_STAGE })
}

const fn trpo(reward: Reward, penalty: f64, maps: &'static [&'static str]) -> Option<RlStage> {
    Some(RlStage { algorithm: Algorithm::Trpo, reward, collision_penalty: penalty, maps, ..SEED_STAGE })
}

/// The seed's RL stage: CPO, shortest-path reward, on TM-123, no randomisation, the seed's
/// initial std and batch, the last checkpoint shipped.
const SEED_STAGE: RlStage = RlStage {
    algorithm: Algorithm::Cpo,
    reward: Reward::Shortest,
    collision_penalty: 0.0,
    maps: TM123,
    domain: Domain::OFF,
    // seed `--std_trans_init 0.5`, `--std_rot_init 0.75` (`RlConfig::initial_std`).
    initial_std: [0.5, 0.75],
    steps_per_iteration: None,
    select_every: None,
    end_on_crash: false,
    // seed `--safety_desired_threshold 0.4`
    cost_limit: 0.4,
};

/// The building recipe's training worlds (issue 12): the seed's three rooms, six seeds of each
/// building family (below the validation set's 9001, `maps::validation`), three of each 10 m
/// family. The failure study of the shipped default (`results/failure-study/`) found two
/// crashes in three on thin obstacles and most timeouts oscillating at doorways, neither of
/// which the seed rooms teach.
const BUILDINGS: [&str; 36] = [
    "tm1",
    "tm2",
    "tm3",
    "house-1",
    "house-2",
    "house-3",
    "house-4",
    "house-5",
    "house-6",
    "shop-1",
    "shop-2",
    "shop-3",
    "shop-4",
    "shop-5",
    "shop-6",
    "warehouse-1",
    "warehouse-2",
    "warehouse-3",
    "warehouse-4",
    "warehouse-5",
    "warehouse-6",
    "hall-1",
    "hall-2",
    "hall-3",
    "hall-4",
    "hall-5",
    "hall-6",
    "rooms-1",
    "rooms-2",
    "rooms-3",
    "clutter-1",
    "clutter-2",
    "clutter-3",
    "maze-1",
    "maze-2",
    "maze-3",
];

/// Every recipe.
pub const RECIPES: &[Recipe] = &[
    Recipe {
        name: "s10+CPO_sparse",
        demos: Some("s10"),
        rl: cpo(Reward::Sparse),
        architecture: Architecture::Paper,
        paper: "67 / 10 / 23",
    },
    Recipe {
        name: "s10+CPO_eucl",
        demos: Some("s10"),
        rl: cpo(Reward::Euclidean),
        architecture: Architecture::Paper,
        paper: "66 / 12 / 22",
    },
    Recipe {
        name: "s10+CPO",
        demos: Some("s10"),
        rl: cpo(Reward::Shortest),
        architecture: Architecture::Paper,
        paper: "68.5 / 11 / 20.5",
    },
    Recipe {
        name: "s1000+CPO",
        demos: Some("s1000"),
        rl: cpo(Reward::Shortest),
        architecture: Architecture::Paper,
        paper: "72.5 / 10.5 / 17",
    },
    Recipe {
        name: "123_1500+CPO",
        demos: Some("123_1500"),
        rl: cpo(Reward::Shortest),
        architecture: Architecture::Paper,
        paper: "75.5 / 9 / 15.5",
    },
    Recipe {
        name: "c1000+CPO",
        demos: Some("c1000"),
        rl: cpo(Reward::Shortest),
        architecture: Architecture::Paper,
        paper: "79 / 8.5 / 12.5",
    },
    Recipe {
        name: "s1000+TRPO_c0.1",
        demos: Some("s1000"),
        rl: trpo(Reward::Shortest, 0.1, TM123),
        architecture: Architecture::Paper,
        paper: "67 / 16 / 17",
    },
    Recipe {
        name: "s1000+TRPO_c1.0",
        demos: Some("s1000"),
        rl: trpo(Reward::Shortest, 1.0, TM123),
        architecture: Architecture::Paper,
        paper: "69.5 / 24 / 6.5",
    },
    Recipe {
        name: "IL_s10",
        demos: Some("s10"),
        rl: None,
        architecture: Architecture::Paper,
        paper: "18 / 8 / 74",
    },
    Recipe {
        name: "IL_c1000",
        demos: Some("c1000"),
        rl: None,
        architecture: Architecture::Paper,
        paper: "44 / 33.5 / 22.5",
    },
    Recipe {
        name: "CPO1",
        demos: None,
        rl: Some(RlStage {
            algorithm: Algorithm::Cpo,
            reward: Reward::Shortest,
            collision_penalty: 0.0,
            maps: &["tm1"],
            ..SEED_STAGE
        }),
        architecture: Architecture::Paper,
        paper: "49.5 / 15.5 / 35",
    },
    Recipe {
        name: "CPO123",
        demos: None,
        rl: cpo(Reward::Shortest),
        architecture: Architecture::Paper,
        paper: "65.5 / 14.5 / 20",
    },
    Recipe {
        name: "CPO123_sparse",
        demos: None,
        rl: cpo(Reward::Sparse),
        architecture: Architecture::Paper,
        paper: "4.5 / 66.5 / 29",
    },
    Recipe {
        name: "TRPO123_c0.1",
        demos: None,
        rl: trpo(Reward::Shortest, 0.1, TM123),
        architecture: Architecture::Paper,
        paper: "19 / 67.5 / 13.5",
    },
    Recipe {
        name: "V2R_1.0",
        demos: None,
        rl: trpo(Reward::Euclidean, 1.0, TM123),
        architecture: Architecture::V2r,
        paper: "59 / 8.5 / 32.5",
    },
    Recipe {
        name: "c1000_V2R+CPO_V2R",
        demos: Some("c1000"),
        rl: cpo(Reward::Shortest),
        architecture: Architecture::V2r,
        paper: "89 / 3.5 / 7.5",
    },
    // Beyond the paper: the project's default for real buildings (issue 12). The paper's
    // c1000+CPO recipe, trained on building families as well as the seed rooms, with the real
    // robot's imperfections randomised (`sim::domain::Domain::REAL_ROBOT`).
    Recipe {
        name: "c1000+CPO_buildings",
        demos: Some("c1000"),
        rl: Some(RlStage {
            algorithm: Algorithm::Cpo,
            reward: Reward::Shortest,
            collision_penalty: 0.0,
            maps: &BUILDINGS,
            domain: Domain::REAL_ROBOT,
            ..SEED_STAGE
        }),
        architecture: Architecture::Paper,
        paper: "not in the paper",
    },
    // Beyond the paper: a policy decisive on its own (issue 29). The building recipe with a
    // network that reads its previous command and never reverses (`Architecture::Command`),
    // post courses among the training worlds, a smaller exploration noise so that the mean
    // action behaves as the samples do, training episodes that end at the first stall (a
    // forward-only robot cannot back out of it), and the checkpoint shipped chosen by its
    // mean action.
    Recipe {
        name: "c1000+CPO_decisive",
        demos: Some("c1000"),
        rl: Some(RlStage {
            algorithm: Algorithm::Cpo,
            reward: Reward::Shortest,
            collision_penalty: 0.0,
            maps: DECISIVE,
            domain: Domain::REAL_ROBOT,
            initial_std: DECISIVE_STD,
            steps_per_iteration: Some(DECISIVE_STEPS),
            select_every: Some(DECISIVE_SELECT_EVERY),
            end_on_crash: true,
            cost_limit: DECISIVE_COST_LIMIT,
        }),
        architecture: Architecture::Command,
        paper: "not in the paper",
    },
];

/// The decisive recipe's training worlds: the building recipe's and three post courses
/// (seeds 1-3 of `posts`, below the held-out 9001-9010 and the selection's 8001-8002), which
/// teach thin obstacles with gaps from 0.5 m in open space.
const DECISIVE: &[&str] = &with_posts(BUILDINGS);

/// `maps` and the post courses `posts-1` to `posts-3`.
const fn with_posts(maps: [&'static str; 36]) -> [&'static str; 39] {
    let mut out = [""; 39];
    let mut i = 0;
    while i < maps.len() {
        out[i] = maps[i];
        i += 1;
    }
    out[36] = "posts-1";
    out[37] = "posts-2";
    out[38] = "posts-3";
    out
}

/// The decisive recipe's initial std of (v, omega): 0.15 m/s is 21% of the forward range
/// [0, 0.7] and 0.4 rad/s 13% of omega's, where the seed's 0.5 and 0.75 are 45% and 24% of
/// the IL ranges: with less noise, what the samples learn to do is what the mean does.
const DECISIVE_STD: [f64; 2] = [0.15, 0.4];

/// The decisive recipe's batch: 30,000 steps (half the seed's 60,000), so that its 1000
/// iterations take about half the seed's wall time on two cores.
const DECISIVE_STEPS: usize = 30_000;

/// The decisive recipe's cost limit. Its episodes end at the first stall, so J_C is the
/// discounted probability of a crash: at its first iterations J_C 0.29 came with 53% crashes
/// in training, so the seed's 0.4 (set for stalled steps that go on counting) does not bind.
/// 0.05 asks for about 9% crashes in training (with its noise and randomisation), the
/// reduction of J_C (about 80%) that the building recipe's CPO steps reached mostly through
/// their recoverable case 1.
const DECISIVE_COST_LIMIT: f64 = 0.05;

/// Iterations between two scores of the decisive recipe's mean action (120 episodes, about
/// the time of one iteration).
const DECISIVE_SELECT_EVERY: usize = 10;

/// The recipe called `name`.
pub fn find(name: &str) -> Option<&'static Recipe> {
    RECIPES.iter().find(|r| r.name == name)
}

/// What may be shortened for a quick run (defaults: the seed's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Behaviour-cloning steps (seed: about 100,000).
    pub il_steps: usize,
    /// RL iterations (seed: 1000).
    pub iterations: usize,
    /// Environment steps per iteration (seed: 60,000).
    pub steps_per_iteration: usize,
    /// Seed of every stage.
    pub seed: u64,
}

impl Default for Budget {
    fn default() -> Self {
        let rl = RlConfig::default();
        Budget {
            il_steps: BcConfig::default().steps,
            iterations: rl.iterations,
            steps_per_iteration: rl.steps_per_iteration,
            seed: rl.seed,
        }
    }
}

impl Recipe {
    /// The RL settings of this recipe, before any `--set`.
    pub fn rl_config(&self, stage: RlStage, budget: Budget) -> RlConfig {
        RlConfig {
            algorithm: stage.algorithm,
            reward: stage.reward,
            collision_penalty: stage.collision_penalty,
            maps: stage.maps.iter().map(|m| m.to_string()).collect(),
            domain: stage.domain,
            initial_std: stage.initial_std,
            iterations: budget.iterations,
            steps_per_iteration: stage.steps_per_iteration.unwrap_or(budget.steps_per_iteration),
            hidden: self.architecture.hidden(),
            architecture: self.architecture,
            seed: budget.seed,
            end_on_crash: stage.end_on_crash,
            cost_limit: stage.cost_limit,
            ..RlConfig::default()
        }
    }

    /// Trains the recipe into `dir`, resuming whatever is there.
    ///
    /// `settings` change the RL configuration (`trainer zoo --set`); a resumed run keeps the
    /// settings it started with, which are in its checkpoint. Once `stop` is set, RL ends after
    /// its current iteration with a checkpoint and no policy is exported.
    pub fn train(
        &self,
        dir: &Path,
        budget: Budget,
        settings: &[Setting],
        stop: &AtomicBool,
    ) -> Result<Progress, Box<dyn std::error::Error>> {
        std::fs::create_dir_all(dir)?;
        let observation = self.architecture.observation();
        let il = dir.join("il.postcard");
        let run_dir = dir.join("rl");
        // Once RL has a checkpoint, the earlier stages are done (and their files may be gone).
        let resuming = run_dir.join(CHECKPOINT).exists();
        if let Some(set) = self.demos.filter(|_| !resuming) {
            let demos = dir.join("demos.rids");
            if !demos.exists() {
                let (_, maps, n) =
                    DEMO_RECIPES.iter().find(|r| r.0 == set).ok_or("unknown demonstration set")?;
                let worlds =
                    maps.iter().map(|m| navsim::maps::resolve_world(m)).collect::<Result<Vec<_>, _>>()?;
                eprintln!("{}: recording {n} expert trajectories ({set})", self.name);
                let (data, _) = record(Arc::new(worlds), observation, *n, budget.seed, false)?;
                data.save(&demos)?;
            }
            let recipe = format!("zoo {} il steps={}", self.name, budget.il_steps);
            if il.exists() {
                check_stale_il(&il, &recipe)?;
            } else {
                let data = Demonstrations::load(&demos)?;
                eprintln!(
                    "{}: behaviour cloning, {} steps on {} pairs",
                    self.name,
                    budget.il_steps,
                    data.len()
                );
                let config = BcConfig {
                    steps: budget.il_steps,
                    seed: budget.seed,
                    progress: true,
                    ..BcConfig::default()
                };
                let name = format!("IL {set}");
                let (file, log) = clone_to_weights(
                    &data,
                    self.architecture,
                    &self.architecture.hidden(),
                    config,
                    &name,
                    &recipe,
                )?;
                if let Some(last) = log.last() {
                    eprintln!("{}: validation L1 {:.4}", self.name, last.validation_l1);
                }
                write_atomically(&il, &file)?;
            }
        }
        let out = dir.join("policy-f32.postcard");
        let Some(stage) = self.rl else {
            std::fs::copy(&il, &out)?;
            return Ok(Progress::Finished);
        };
        let mut run = if resuming {
            let mut run = Run::resume(&run_dir)?;
            run.learner.config.iterations = run.learner.config.iterations.max(budget.iterations);
            run
        } else {
            let config = apply(&self.rl_config(stage, budget), settings)?;
            Run::start(&run_dir, config, self.demos.map(|_| il.as_path()))?
        };
        if let Some(every) = stage.select_every {
            run = run.select_every(every)?;
        }
        if let stopped @ Progress::Stopped { .. } = run.train(stop)? {
            return Ok(stopped);
        }
        let shipped = if stage.select_every.is_some() { BEST } else { CHECKPOINT };
        let checkpoint = Checkpoint::load(&run_dir.join(shipped))?;
        let file =
            export_checkpoint(&checkpoint, NumericKind::F32, self.name, &crate::export::current_commit())?;
        write_atomically(&out, &file)?;
        eprintln!("{}: wrote {}", self.name, out.display());
        Ok(Progress::Finished)
    }
}

/// An `il.postcard` left by an earlier run is reused only if it was made by the same recipe
/// and budget (its provenance's recipe, `zoo NAME il steps=N`); otherwise reusing it would
/// silently train from a different network than the one asked for.
fn check_stale_il(il: &Path, recipe: &str) -> Result<(), Box<dyn std::error::Error>> {
    let bytes = std::fs::read(il).map_err(|e| format!("{}: {e}", il.display()))?;
    let model =
        policy_core::weights::Model::from_bytes(&bytes).map_err(|e| format!("{}: {e}", il.display()))?;
    let found = model.header().provenance.recipe;
    if found == recipe {
        Ok(())
    } else {
        Err(format!(
            "{} was made by `{found}`, this run asks for `{recipe}`: remove it to clone again, or give the budget it was made with",
            il.display()
        )
        .into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_leftover_il_network_of_another_budget_is_refused_not_reused() {
        use crate::export::{ExportSpec, SEED_RL_ACTIONS, export};
        use policy_core::weights::{Activation, Provenance};
        let recipe = "zoo c1000+CPO il steps=3000";
        let spec = ExportSpec {
            numeric: NumericKind::F32,
            hidden_activation: Activation::Tanh,
            observation: policy_core::obs::ObsConfig::PAPER,
            actions: SEED_RL_ACTIONS,
            provenance: Provenance {
                model: "IL c1000",
                recipe,
                iterations: 0,
                seed: 1,
                git_commit: "unknown",
            },
            calibration: &[],
        };
        let file = export(&crate::params::MlpParams::he_init(&[38, 4, 2], 1), &spec).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let il = dir.path().join("il.postcard");
        std::fs::write(&il, &file).unwrap();
        assert!(check_stale_il(&il, recipe).is_ok());
        let error = check_stale_il(&il, "zoo c1000+CPO il steps=100").unwrap_err().to_string();
        assert!(error.contains("steps=3000") && error.contains("steps=100"), "{error}");
        std::fs::write(&il, b"not a weights file").unwrap();
        assert!(check_stale_il(&il, recipe).unwrap_err().to_string().contains("il.postcard"));
    }

    #[test]
    fn every_table_ii_model_is_there_once_with_a_valid_demonstration_set() {
        let names = [
            "s10+CPO_sparse",
            "s10+CPO_eucl",
            "s10+CPO",
            "s1000+CPO",
            "123_1500+CPO",
            "c1000+CPO",
            "s1000+TRPO_c0.1",
            "s1000+TRPO_c1.0",
            "IL_s10",
            "IL_c1000",
            "CPO1",
            "CPO123",
            "CPO123_sparse",
            "TRPO123_c0.1",
            "V2R_1.0",
            "c1000_V2R+CPO_V2R",
            "c1000+CPO_buildings",
            "c1000+CPO_decisive",
        ];
        assert_eq!(RECIPES.len(), names.len());
        for name in names {
            let r = find(name).unwrap_or_else(|| panic!("{name}"));
            assert!(r.demos.is_some() || r.rl.is_some(), "{name} trains something");
            if let Some(set) = r.demos {
                assert!(DEMO_RECIPES.iter().any(|d| d.0 == set), "{name}: {set}");
            }
            if let Some(stage) = r.rl {
                assert_eq!(stage.algorithm == Algorithm::Trpo, stage.collision_penalty > 0.0, "{name}");
            }
        }
    }
}
