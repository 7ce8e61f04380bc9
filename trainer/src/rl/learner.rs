//! One iteration of policy optimisation, top to bottom: sample, estimate advantages, take the
//! CPO (or TRPO) step with a line search, fit the value function (seed `train_cpo.py`
//! l.170-251 and `cpo.py` `Actor.update_weights`).

use super::config::{Algorithm, RlConfig};
use super::cpo::{Case, cpo_step, line_search};
use super::gae::{discounted_to_go, gae};
use super::gaussian::GaussianPolicy;
use super::rollout::{Rollout, collect};
use super::value::{self, Regression, ValueFitConfig, every_kth_column};
use crate::batch::BatchError;
use crate::nn::Mlp;
use nalgebra::DMatrix;
use navsim::rng::stream_seed;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::world::World;
use std::sync::Arc;
use std::time::Instant;

/// Seconds spent in each part of an iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Environments and the policy's forward passes while acting.
    pub sampling: f64,
    /// Returns, the value function's pass over the batch (its predictions, and the gradient
    /// of its squared error that the value fit starts from), GAE, cost-to-go.
    pub advantages: f64,
    /// One forward and backward pass on the batch for the gradients g (loss) and b (cost).
    #[serde(rename = "gradient")]
    pub policy_gradient: f64,
    /// Conjugate gradient on Fisher-vector products (both solves, in lockstep).
    #[serde(rename = "cg")]
    pub conjugate_gradient: f64,
    /// Line search (a forward pass on the batch per candidate).
    pub line_search: f64,
    /// Value-function fit from that gradient: Fisher-vector products, CG, line search.
    pub value_fit: f64,
}

impl Timings {
    /// The parts by name (as in `bench learn --json`), in the order an iteration runs them.
    pub fn parts(&self) -> [(&'static str, f64); 6] {
        [
            ("sampling", self.sampling),
            ("advantages", self.advantages),
            ("gradient", self.policy_gradient),
            ("cg", self.conjugate_gradient),
            ("line_search", self.line_search),
            ("value_fit", self.value_fit),
        ]
    }

    /// Every part times `factor` (e.g. to a per-60,000-step figure).
    pub fn scaled(&self, factor: f64) -> Timings {
        Timings {
            sampling: self.sampling * factor,
            advantages: self.advantages * factor,
            policy_gradient: self.policy_gradient * factor,
            conjugate_gradient: self.conjugate_gradient * factor,
            line_search: self.line_search * factor,
            value_fit: self.value_fit * factor,
        }
    }
}

/// What one iteration measured (one row of `metrics.csv`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationStats {
    /// Episodes in the batch.
    pub episodes: usize,
    /// Steps in the batch.
    pub steps: usize,
    /// Fraction of episodes that reached the target.
    pub success_rate: f64,
    /// Fraction of episodes with at least one stall.
    pub crash_rate: f64,
    /// Mean steps per episode.
    pub episode_length: f64,
    /// Mean undiscounted reward sum per episode.
    pub mean_return: f64,
    /// Mean discounted (gamma) return per episode.
    pub discounted_return: f64,
    /// J_C: mean discounted (gamma_c) cost per episode, the constrained quantity.
    pub discounted_cost: f64,
    /// KL(new || old) of the accepted step (0 when rejected).
    pub kl: f64,
    /// Entropy of the policy after the step.
    pub entropy: f64,
    /// The CPO case.
    pub case: Case,
    /// Accepted step fraction (0 when every backtrack failed).
    pub line_search_fraction: f64,
    /// Value explained variance before its fit (how well V predicted this batch).
    pub value_explained_variance: f64,
    /// Where the time went.
    pub timings: Timings,
}

/// The learner's state: everything a checkpoint holds besides the configuration.
#[derive(Clone, Debug)]
pub struct Learner {
    /// Settings.
    pub config: RlConfig,
    /// The policy.
    pub policy: GaussianPolicy,
    /// The reward value function.
    pub value: Mlp,
    worlds: Arc<Vec<World>>,
}

impl Learner {
    /// A learner from its parts.
    pub fn new(config: RlConfig, policy: GaussianPolicy, value: Mlp, worlds: Arc<Vec<World>>) -> Self {
        Learner { config, policy, value, worlds }
    }

    /// The episode rules of training.
    pub fn episode_config(&self) -> EpisodeConfig {
        EpisodeConfig {
            collision_penalty: self.config.collision_penalty,
            observation: self.config.network().0,
            observation_only: true,
            domain: self.config.domain,
            clip_commands: self.config.architecture.clips_commands(),
            end_on_crash: self.config.end_on_crash,
            ..EpisodeConfig::training(self.config.reward.into())
        }
    }

    /// The seed of iteration `i`'s episodes and noise: a function of the run seed and i only,
    /// so a resumed run draws exactly what the uninterrupted one would have.
    fn iteration_seed(&self, i: usize) -> u64 {
        stream_seed(self.config.seed, 1_000_003 + i)
    }

    /// Runs iteration `i` (counting from 0).
    pub fn iterate(&mut self, i: usize) -> Result<IterationStats, BatchError> {
        let c = self.config.clone();
        let mut timings = Timings::default();

        let clock = Instant::now();
        let batch = collect(
            &self.policy,
            &self.worlds,
            self.episode_config(),
            c.environments,
            c.steps_per_iteration,
            self.iteration_seed(i),
        )?;
        timings.sampling = clock.elapsed().as_secs_f64();

        let clock = Instant::now();
        let returns = discounted_returns(&batch, c.gamma);
        // The value function's one pass over the batch: the predictions GAE needs and the
        // gradient its fit starts from (both at the current parameters).
        let regression = Regression::at(&self.value, &batch.observations, &returns);
        let advantages = Advantages::estimate(&batch, &regression.predictions, returns, &self.value, &c);
        timings.advantages = clock.elapsed().as_secs_f64();

        let (case, fraction, kl) = self.update_policy(&batch, &advantages, &mut timings);

        let clock = Instant::now();
        let fit = value::fit(
            &mut self.value,
            &batch.observations,
            &advantages.returns,
            &regression,
            ValueFitConfig {
                max_kl: c.value_max_kl,
                cg_iterations: c.cg_iterations,
                damping: c.damping,
                backtracks: c.backtracks,
                backtrack_ratio: c.backtrack_ratio,
                fisher_subsample: c.fisher_subsample,
            },
        );
        timings.value_fit = clock.elapsed().as_secs_f64();

        let episodes = batch.episodes.len().max(1) as f64;
        let count =
            |f: fn(&super::rollout::Episode) -> bool| batch.episodes.iter().filter(|e| f(e)).count() as f64;
        Ok(IterationStats {
            episodes: batch.episodes.len(),
            steps: batch.len(),
            success_rate: count(|e| e.success) / episodes,
            crash_rate: count(|e| e.crashed) / episodes,
            episode_length: batch.len() as f64 / episodes,
            mean_return: batch.rewards.iter().sum::<f64>() / episodes,
            discounted_return: advantages.discounted_return,
            discounted_cost: advantages.discounted_cost,
            kl,
            entropy: self.policy.entropy(),
            case,
            line_search_fraction: fraction,
            value_explained_variance: fit.explained_variance_before,
            timings,
        })
    }

    /// The CPO / TRPO step. Returns the case, the accepted fraction and the KL.
    fn update_policy(
        &mut self,
        batch: &Rollout,
        adv: &Advantages,
        timings: &mut Timings,
    ) -> (Case, f64, f64) {
        let c = &self.config;
        let clock = Instant::now();
        let n = batch.len().max(1) as f64;
        let n_episodes = batch.episodes.len().max(1) as f64;
        let weights: Vec<f64> = adv.reward.iter().map(|a| -a / n).collect();
        let cost_weights: Vec<f64> = adv.cost.iter().map(|a| a / n_episodes).collect();
        // g and (for CPO) b share one pass over the batch.
        let weight_sets: &[&[f64]] = match c.algorithm {
            Algorithm::Cpo => &[&weights, &cost_weights],
            Algorithm::Trpo => &[&weights],
        };
        let (outputs, gradients) =
            self.policy.weighted_log_prob_gradients(&batch.observations, &batch.actions, weight_sets);
        let mut gradients = gradients.into_iter();
        let (g, b) = (gradients.next().unwrap_or_default(), gradients.next());
        let old_means = self.policy.means(&outputs);
        let old_log_probs = self.policy.log_probs(&old_means, &batch.actions);
        // The seed's loss, mean(-log pi(a|s) A) (cpo.py l.110-119), and its cost surrogate,
        // sum(ratio A_C) / episodes; at the old parameters the ratio is 1.
        let loss_of = |lp: &[f64]| -lp.iter().zip(&adv.reward).map(|(l, a)| l * a).sum::<f64>() / n;
        let cost_of = |ratio: &mut dyn Iterator<Item = f64>| {
            ratio.zip(&adv.cost).map(|(r, a)| r * a).sum::<f64>() / n_episodes
        };
        let old_loss = loss_of(&old_log_probs);
        let old_cost = cost_of(&mut std::iter::repeat_n(1.0, batch.len()));
        timings.policy_gradient = clock.elapsed().as_secs_f64();

        let clock = Instant::now();
        let fisher_forwards =
            self.policy.net.forward_chunks(&every_kth_column(&batch.observations, c.fisher_subsample));
        let policy = &self.policy;
        let step = cpo_step(
            |vs| policy.fisher_vector_products(&fisher_forwards, vs, c.damping),
            &g,
            b.as_deref(),
            adv.discounted_cost - c.cost_limit,
            2.0 * c.max_kl,
            c.cg_iterations,
        );
        drop(fisher_forwards);
        timings.conjugate_gradient = clock.elapsed().as_secs_f64();

        let clock = Instant::now();
        // The bound on the new cost surrogate (seed cpo.py l.193).
        let threshold = (c.cost_limit - adv.discounted_cost).max(0.0) + old_cost;
        let theta = self.policy.flat();
        let mut trial = self.policy.clone();
        let mut accepted_kl = 0.0;
        let found = line_search(&theta, &step.direction, c.backtracks, c.backtrack_ratio, |candidate| {
            trial.set_flat(candidate).expect("a line-search candidate has the policy's parameter count");
            let means = trial.means(&trial.net.predict_chunks(&batch.observations));
            let kl = trial.mean_kl(&means, policy, &old_means);
            let log_probs = trial.log_probs(&means, &batch.actions);
            let loss_ok = !step.case.checks_loss() || loss_of(&log_probs) < old_loss;
            let cost_ok = c.algorithm == Algorithm::Trpo
                || cost_of(&mut log_probs.iter().zip(&old_log_probs).map(|(l, o)| (l - o).exp()))
                    <= threshold;
            let ok = loss_ok && kl < c.max_kl && cost_ok && kl.is_finite();
            if ok {
                accepted_kl = kl;
            }
            ok
        });
        timings.line_search = clock.elapsed().as_secs_f64();
        match found {
            Some((theta, fraction)) => {
                self.policy.set_flat(&theta).expect("the accepted step has the policy's parameter count");
                (step.case, fraction, accepted_kl)
            }
            None => (step.case, 0.0, 0.0),
        }
    }
}

/// Per-sample advantages and per-batch summaries.
struct Advantages {
    /// GAE reward advantages (centred when configured).
    reward: Vec<f64>,
    /// Cost advantages: (gamma_c lambda_c)-discounted cost-to-go (centred when configured).
    cost: Vec<f64>,
    /// Monte-Carlo discounted returns, the value targets.
    returns: Vec<f64>,
    /// Mean discounted return from t = 0.
    discounted_return: f64,
    /// J_C: mean discounted cost from t = 0 (seed train_cpo.py l.183, 219).
    discounted_cost: f64,
}

/// Monte-Carlo discounted returns of every step, episode by episode: the value targets.
fn discounted_returns(batch: &Rollout, gamma: f64) -> Vec<f64> {
    let mut returns = vec![0.0; batch.len()];
    for episode in &batch.episodes {
        let range = episode.start..episode.start + episode.len;
        returns[range.clone()].copy_from_slice(&discounted_to_go(&batch.rewards[range], gamma));
    }
    returns
}

impl Advantages {
    fn estimate(batch: &Rollout, values: &[f64], returns: Vec<f64>, value: &Mlp, c: &RlConfig) -> Self {
        let obs_len = batch.observations.nrows();
        let last =
            DMatrix::from_fn(obs_len, batch.episodes.len(), |i, j| batch.episodes[j].last_observation[i]);
        let last_values: Vec<f64> = if batch.episodes.is_empty() {
            Vec::new()
        } else {
            value.forward(&last).output().iter().map(|&v| f64::from(v)).collect()
        };
        let n = batch.len();
        let (mut reward, mut cost) = (vec![0.0; n], vec![0.0; n]);
        let (mut discounted_return, mut discounted_cost) = (0.0, 0.0);
        for (e, episode) in batch.episodes.iter().enumerate() {
            let range = episode.start..episode.start + episode.len;
            let r = &batch.rewards[range.clone()];
            let a = gae(r, &values[range.clone()], last_values[e], c.gamma, c.lambda);
            let k = discounted_to_go(&batch.costs[range.clone()], c.cost_gamma * c.cost_lambda);
            discounted_return += returns.get(episode.start).copied().unwrap_or(0.0);
            discounted_cost +=
                discounted_to_go(&batch.costs[range.clone()], c.cost_gamma).first().copied().unwrap_or(0.0);
            reward[range.clone()].copy_from_slice(&a);
            cost[range].copy_from_slice(&k);
        }
        if c.center_advantages {
            for x in [&mut reward, &mut cost] {
                let mean = x.iter().sum::<f64>() / n.max(1) as f64;
                x.iter_mut().for_each(|v| *v -= mean);
            }
        }
        let episodes = batch.episodes.len().max(1) as f64;
        Advantages {
            reward,
            cost,
            returns,
            discounted_return: discounted_return / episodes,
            discounted_cost: discounted_cost / episodes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::setup::{Start, initial_networks, training_worlds};

    /// KL(new || old) of diagonal Gaussians written out in f64 from the networks' outputs,
    /// independent of `GaussianPolicy::mean_kl`.
    fn reference_kl(new: &GaussianPolicy, old: &GaussianPolicy, x: &DMatrix<f32>) -> f64 {
        let (on, oo) = (new.net.forward(x), old.net.forward(x));
        let mut total = 0.0;
        for j in 0..x.ncols() {
            for k in 0..2 {
                let r = &new.actions[k];
                let half = f64::from(r.hi - r.lo) / 2.0;
                let d = half * (f64::from(on.output()[(k, j)]) - f64::from(oo.output()[(k, j)]));
                let (s1, s0) = (new.log_std[k].exp(), old.log_std[k].exp());
                total += (s0 / s1).ln() + (s1 * s1 + d * d) / (2.0 * s0 * s0) - 0.5;
            }
        }
        total / x.ncols() as f64
    }

    #[test]
    fn trpo_and_cpo_steps_respect_the_kl_bound_on_their_batch() {
        for algorithm in [Algorithm::Trpo, Algorithm::Cpo] {
            let config = RlConfig {
                algorithm,
                maps: vec!["simple".into()],
                steps_per_iteration: 1500,
                environments: 6,
                hidden: vec![24, 12],
                fisher_subsample: 1,
                collision_penalty: if algorithm == Algorithm::Trpo { 1.0 } else { 0.0 },
                ..RlConfig::default()
            };
            let Start { policy, value, .. } = initial_networks(&config, None).unwrap();
            let mut learner = Learner::new(config.clone(), policy, value, training_worlds(&config).unwrap());
            let mut moved = false;
            for i in 0..3 {
                let batch =
                    collect(&learner.policy, &learner.worlds, learner.episode_config(), 6, 1500, 77 + i)
                        .unwrap();
                let returns = discounted_returns(&batch, config.gamma);
                let values = Regression::at(&learner.value, &batch.observations, &returns).predictions;
                let adv = Advantages::estimate(&batch, &values, returns, &learner.value, &config);
                let old = learner.policy.clone();
                let (case, fraction, kl) = learner.update_policy(&batch, &adv, &mut Timings::default());
                if algorithm == Algorithm::Trpo {
                    assert_eq!(case, Case::NoCostGradient);
                }
                let reference = reference_kl(&learner.policy, &old, &batch.observations);
                assert!(reference < config.max_kl, "{algorithm:?}: KL {reference}");
                if fraction > 0.0 {
                    moved = true;
                    assert!((reference - kl).abs() < 1e-6 * (1.0 + kl), "{reference} vs {kl}");
                    // A full step sits near the edge of the trust region.
                    assert!(
                        reference > 0.05 * config.max_kl,
                        "{algorithm:?}: KL {reference} at fraction {fraction}"
                    );
                }
            }
            assert!(moved, "{algorithm:?}: some step accepted");
        }
    }

    #[test]
    fn with_end_on_crash_a_training_episode_ends_at_its_first_stall() {
        // A forward-only He-initialised network in a small room: it stalls often.
        let config = RlConfig {
            maps: vec!["simple".into()],
            hidden: vec![24, 12],
            architecture: crate::architecture::Architecture::Command,
            ..RlConfig::default()
        };
        let stalled_steps = |end_on_crash: bool| {
            let config = RlConfig { end_on_crash, ..config.clone() };
            let Start { policy, value, .. } = initial_networks(&config, None).unwrap();
            let learner = Learner::new(config.clone(), policy, value, training_worlds(&config).unwrap());
            let batch =
                collect(&learner.policy, &learner.worlds, learner.episode_config(), 6, 3000, 5).unwrap();
            let crashed: Vec<_> = batch.episodes.iter().filter(|e| e.crashed).collect();
            assert!(crashed.len() >= 3, "{} crashes", crashed.len());
            crashed
                .iter()
                .map(|e| batch.costs[e.start..e.start + e.len].iter().sum::<f64>())
                .collect::<Vec<_>>()
        };
        // The seed's episodes go on against the obstacle; these end with the one stalled step.
        assert!(stalled_steps(false).iter().any(|&c| c > 1.0));
        assert!(stalled_steps(true).iter().all(|&c| c == 1.0));
    }

    #[test]
    fn an_iteration_does_not_depend_on_the_thread_count() {
        let config = RlConfig {
            maps: vec!["simple".into()],
            steps_per_iteration: 3000,
            // Three groups of environments in the rollout, the last one partial.
            environments: 40,
            hidden: vec![40, 20],
            fisher_subsample: 3,
            ..RlConfig::default()
        };
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let Start { policy, value, .. } = initial_networks(&config, None).unwrap();
                let mut learner =
                    Learner::new(config.clone(), policy, value, training_worlds(&config).unwrap());
                let stats = learner.iterate(0).unwrap();
                (learner.policy.flat(), learner.value.flat(), stats.steps, stats.kl)
            })
        };
        let one = run(1);
        assert!(one.2 >= 3000);
        assert_eq!(one, run(2));
        assert_eq!(one, run(3));
    }
}
