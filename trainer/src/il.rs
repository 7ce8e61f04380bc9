//! Imitation learning by behaviour cloning (the paper's pre-training, Sec. III-B): an L1 loss
//! in physical units between the network's (v, omega) and the expert's, Adam, dropout after
//! the first hidden layer, a validation split by trajectory (docs/seed-code-facts.md §6).

use crate::architecture::Architecture;
use crate::demos::Demonstrations;
use crate::nn::{Mlp, dropout_mask};
use crate::optim::{Adam, AdamConfig};
use nalgebra::DMatrix;
use policy_core::weights::ActionRange;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Behaviour-cloning settings; defaults and their sources.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BcConfig {
    /// Adam step size: 1e-4 (seed IL graph, ExponentialDecay that stays at 1e-4).
    pub learning_rate: f32,
    /// Batch size: 128 (seed IL graph's dequeue size).
    pub batch: usize,
    /// Optimisation steps: about 100,000 in the seed's run.
    pub steps: usize,
    /// Probability of keeping a unit of the first hidden layer: the seed feeds it through a
    /// placeholder whose value is not stored [absent]; 0.9 here.
    pub keep_probability: f32,
    /// Fraction of trajectories held out for validation.
    pub validation_fraction: f64,
    /// Validation every this many steps.
    pub log_every: usize,
    /// Seed of the split, the batches and the dropout masks.
    pub seed: u64,
    /// Show a progress bar with an ETA on a terminal (elsewhere, print each log line as it
    /// is made).
    pub progress: bool,
}

impl Default for BcConfig {
    fn default() -> Self {
        BcConfig {
            learning_rate: 1e-4,
            batch: 128,
            steps: 100_000,
            keep_probability: 0.9,
            validation_fraction: 0.1,
            log_every: 1000,
            seed: 1,
            progress: false,
        }
    }
}

/// One line of the training log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BcLog {
    /// Steps done.
    pub step: usize,
    /// Mean L1 of the last training batch, physical units (mean over samples and both outputs).
    pub train_l1: f64,
    /// Mean L1 on the validation set.
    pub validation_l1: f64,
}

/// Sum of |prediction - target| in physical units, and the gradient of that sum divided by
/// `values` (the number of values in the whole batch) with respect to the network's tanh
/// outputs.
fn l1(
    output: &DMatrix<f32>,
    targets: &DMatrix<f32>,
    actions: &[ActionRange; 2],
    values: usize,
) -> (f64, DMatrix<f32>) {
    let n = values.max(1) as f32;
    let mut loss = 0.0f64;
    let grad = DMatrix::from_fn(output.nrows(), output.ncols(), |k, j| {
        let r = &actions[k];
        let prediction = r.denormalise(output[(k, j)]);
        let error = prediction - targets[(k, j)];
        loss += f64::from(error.abs());
        error.signum() * (r.hi - r.lo) / 2.0 / n
    });
    (loss, grad)
}

/// Columns `indices` of the dataset as (observations, actions) matrices.
fn gather(data: &Demonstrations, indices: &[usize]) -> (DMatrix<f32>, DMatrix<f32>) {
    let d = data.observation.observation_len();
    let x = DMatrix::from_fn(d, indices.len(), |i, j| data.observations[indices[j] * d + i]);
    let y = DMatrix::from_fn(2, indices.len(), |k, j| data.actions[indices[j] * 2 + k]);
    (x, y)
}

/// Trains `net` on `data` and returns the log. The split is by trajectory, so validation
/// episodes are never seen in training.
pub fn train_bc(
    net: &mut Mlp,
    data: &Demonstrations,
    config: BcConfig,
    actions: [ActionRange; 2],
) -> Vec<BcLog> {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let bounds: Vec<(usize, usize)> = data
        .episode_starts
        .iter()
        .enumerate()
        .map(|(k, &s)| (s, data.episode_starts.get(k + 1).copied().unwrap_or(data.len())))
        .collect();
    let (mut train, mut validation) = (Vec::new(), Vec::new());
    for (k, &(s, e)) in bounds.iter().enumerate() {
        let held_out = k > 0 && rng.random::<f64>() < config.validation_fraction;
        (if held_out { &mut validation } else { &mut train }).extend(s..e);
    }
    if validation.is_empty() {
        // Too few trajectories to hold any out: validate on the training data (and say so in
        // the numbers, which then measure fit, not generalisation).
        validation = train.clone();
    }
    let (vx, vy) = gather(data, &validation);
    let mut adam =
        Adam::new(net, AdamConfig { learning_rate: config.learning_rate, ..AdamConfig::default() });
    let mut log = Vec::new();
    let terminal = config.progress && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if terminal {
        indicatif::ProgressBar::new(config.steps as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} ETA {eta} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    let units = net.weights[0].nrows();
    for step in 1..=config.steps {
        let batch: Vec<usize> = (0..config.batch).map(|_| train[rng.random_range(0..train.len())]).collect();
        // Each half of the batch draws its dropout masks from its own ChaCha8 stream of this
        // step's seed, inside its task: the masks do not depend on the thread count.
        let mask_seed = rng.random::<u64>();
        let values = 2 * batch.len();
        // Two halves of the batch in parallel; the loss gradient is normalised by the whole
        // batch, so the summed gradients equal one pass over it.
        let (first, second) = batch.split_at(batch.len().div_ceil(2));
        let pass = |half: &[usize], stream: u64| {
            let (x, y) = gather(data, half);
            let mut mask_rng = ChaCha8Rng::seed_from_u64(mask_seed);
            mask_rng.set_stream(stream);
            let mask = dropout_mask(units, x.ncols(), config.keep_probability, &mut mask_rng);
            let forward = net.forward_with_dropout(&x, Some((0, mask)));
            let (loss, grad) = l1(forward.output(), &y, &actions, values);
            (loss, net.backward(&forward, &grad))
        };
        let ((loss_a, gradients), (loss_b, rest)) = rayon::join(|| pass(first, 0), || pass(second, 1));
        let loss = (loss_a + loss_b) / values as f64;
        adam.step(net, &[&gradients, &rest]);
        if step % config.log_every.max(1) == 0 || step == config.steps {
            let (sum, _) = l1(&net.predict_chunks(&vx), &vy, &actions, vy.len());
            let validation_l1 = sum / vy.len().max(1) as f64;
            let entry = BcLog { step, train_l1: loss, validation_l1 };
            let line = format!("step {step}: train L1 {loss:.4}, validation L1 {validation_l1:.4}");
            if config.progress && !terminal {
                eprintln!("{line}");
            }
            bar.set_message(line);
            log.push(entry);
        }
        bar.inc(1);
    }
    bar.finish();
    log
}

/// For an observation that reads the previous command: `data` with those inputs at 0 and
/// `net`'s first-layer weights on them set to 0, which then stay 0 (their gradient is the
/// input, 0), so that the cloned network ignores the previous command and RL alone learns to
/// use it. Cloned with it, a network copies the expert's last command instead of reading the
/// scan, since the expert's commands are smooth and the last one predicts the next best (the
/// "copycat" form of causal confusion: de Haan et al., NeurIPS 2019; Wen et al., NeurIPS
/// 2020). Measured on 20 clutter episodes, the network cloned with it crashed in 80% of them,
/// the paper's network cloned from the same kind of demonstrations in 40%
/// (`results/c1000+CPO_decisive/README.md`). `None` when the observation has no previous
/// command.
fn blind_to_previous_command(data: &Demonstrations, net: &mut Mlp) -> Option<Demonstrations> {
    data.observation.previous_command?;
    let len = data.observation.observation_len();
    let command = len - 2..len;
    let mut blind = data.clone();
    for observation in blind.observations.chunks_exact_mut(len) {
        observation[command.clone()].fill(0.0);
    }
    if let Some(first) = net.weights.first_mut() {
        for column in command {
            first.column_mut(column).fill(0.0);
        }
    }
    Some(blind)
}

/// Behaviour cloning from scratch and export, the whole IL stage: a He-initialised network of
/// `architecture` (its activation and output ranges, `hidden` widths) on `data`'s observation
/// pipeline, trained by [`train_bc`], returned as an f32 weights file with its training log.
/// The recipe string and the name go into the file's provenance.
pub fn clone_to_weights(
    data: &Demonstrations,
    architecture: Architecture,
    hidden: &[usize],
    config: BcConfig,
    name: &str,
    recipe: &str,
) -> Result<(Vec<u8>, Vec<BcLog>), crate::export::ExportError> {
    use crate::export::{ExportSpec, export};
    use crate::nn::Activation;
    use crate::params::MlpParams;
    use policy_core::weights::{ACTIONS, NumericKind, Provenance};
    let mut sizes = vec![data.observation.observation_len()];
    sizes.extend(hidden);
    sizes.push(ACTIONS);
    let activation = architecture.hidden_activation();
    let mut net = Mlp::from_params(&MlpParams::he_init(&sizes, config.seed), activation, Activation::Tanh);
    let blind = blind_to_previous_command(data, &mut net);
    let log = train_bc(&mut net, blind.as_ref().unwrap_or(data), config, architecture.actions());
    let spec = ExportSpec {
        numeric: NumericKind::F32,
        hidden_activation: architecture.file_activation(),
        observation: data.observation,
        actions: architecture.actions(),
        provenance: Provenance {
            model: name,
            recipe,
            iterations: config.steps as u32,
            seed: config.seed,
            git_commit: "unknown",
        },
        calibration: &[],
    };
    Ok((export(&net.to_params(), &spec)?, log))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::Activation;
    use crate::params::MlpParams;
    use policy_core::obs::ObsConfig;

    /// A simple expert: v = 0.35 + 0.3 x_37, omega = 1.2 x_36 (within the IL ranges), on
    /// random observations in [-1, 1]: 40 trajectories of 50 steps.
    fn expert_data() -> Demonstrations {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut observations, mut actions, mut starts) = (Vec::new(), Vec::new(), Vec::new());
        for t in 0..40 {
            starts.push(t * 50);
            for _ in 0..50 {
                let obs: Vec<f32> = (0..38).map(|_| rng.random_range(-1.0..1.0)).collect();
                actions.extend([0.35 + 0.3 * obs[37], 1.2 * obs[36]]);
                observations.extend(obs);
            }
        }
        Demonstrations {
            observation: ObsConfig::PAPER,
            maps: vec![],
            seed: 5,
            episode_starts: starts,
            observations,
            actions,
        }
    }

    #[test]
    fn behaviour_cloning_reproduces_a_simple_expert() {
        let data = expert_data();
        let mut net =
            Mlp::from_params(&MlpParams::he_init(&[38, 64, 32, 2], 3), Activation::Tanh, Activation::Tanh);
        let config = BcConfig { learning_rate: 3e-3, steps: 1500, log_every: 500, ..BcConfig::default() };
        let log = train_bc(&mut net, &data, config, crate::architecture::IL_ACTIONS);
        let (first, last) = (log[0], *log.last().unwrap());
        println!(
            "validation L1: {:.4} after {} steps, {:.4} after {}",
            first.validation_l1, first.step, last.validation_l1, last.step
        );
        // The expert's actions span 0.6 m/s in v and 2.4 rad/s in omega: a mean error of
        // 0.05 is a few percent of that.
        assert!(last.validation_l1 < 0.05, "{log:?}");
        assert!(last.validation_l1 < first.validation_l1);
        // Reproducible.
        let mut again =
            Mlp::from_params(&MlpParams::he_init(&[38, 64, 32, 2], 3), Activation::Tanh, Activation::Tanh);
        assert_eq!(train_bc(&mut again, &data, config, crate::architecture::IL_ACTIONS), log);
    }

    #[test]
    fn a_network_that_reads_its_previous_command_is_cloned_blind_to_it() {
        // An expert whose command is exactly its previous one: a copycat would learn that alone.
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let (mut observations, mut actions) = (Vec::new(), Vec::new());
        for _ in 0..400 {
            let mut obs: Vec<f32> = (0..40).map(|_| rng.random_range(-1.0..1.0)).collect();
            let (v, omega) = (rng.random_range(0.0..0.7f32), rng.random_range(-1.5..1.5f32));
            (obs[38], obs[39]) = (2.0 * v / 0.7 - 1.0, omega / core::f32::consts::FRAC_PI_2);
            actions.extend([v, omega]);
            observations.extend(obs);
        }
        let data = Demonstrations {
            observation: Architecture::Command.observation(),
            maps: vec![],
            seed: 6,
            episode_starts: vec![0, 200],
            observations,
            actions,
        };
        let config = BcConfig { steps: 200, learning_rate: 3e-3, ..BcConfig::default() };
        let (file, _) = clone_to_weights(&data, Architecture::Command, &[16], config, "t", "t").unwrap();
        let policy = policy_core::Policy::from_bytes(&file).unwrap();
        let mut ws = policy_core::mlp::DefaultWorkspace::new();
        let mut obs = data.observations[..40].to_vec();
        let first = policy.act(&obs, &mut ws).unwrap();
        for previous in [(-1.0, -1.0), (1.0, 1.0), (0.3, -0.7)] {
            (obs[38], obs[39]) = previous;
            assert_eq!(policy.act(&obs, &mut ws).unwrap(), first, "the output moved with {previous:?}");
        }
        // The data the caller gave is untouched.
        assert_ne!((data.observations[38], data.observations[39]), (0.0, 0.0));
    }
}
