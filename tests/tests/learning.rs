//! Learning end to end on a tiny configuration: expert demonstrations, behaviour cloning,
//! export, then CPO from the IL policy (the paper's reinforced imitation), and a killed run
//! resumed to the same result as an uninterrupted one, with the real robot's imperfections
//! randomised (so that their draws are part of what a resume must reproduce).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use trainer::architecture::{Architecture, IL_ACTIONS};
use trainer::demos::record;
use trainer::export::{ExportSpec, export};
use trainer::il::{BcConfig, train_bc};
use trainer::nn::{Activation, Mlp};
use trainer::params::MlpParams;
use trainer::rl::checkpoint::Checkpoint;
use trainer::rl::config::RlConfig;
use trainer::rl::run::{CHECKPOINT, METRICS, Progress, Run};

use policy_core::obs::ObsConfig;
use policy_core::weights::{Activation as FileActivation, NumericKind, Provenance};

fn tiny(iterations: usize) -> RlConfig {
    RlConfig {
        maps: vec!["simple".into()],
        iterations,
        steps_per_iteration: 1200,
        environments: 8,
        hidden: vec![32, 16],
        fisher_subsample: 2,
        checkpoint_every: 1,
        seed: 9,
        domain: navsim::sim::domain::Domain::REAL_ROBOT,
        ..RlConfig::default()
    }
}

/// IL on a few expert trajectories, written as an f32 weights file.
fn il_policy(path: &Path) {
    let world = navsim::maps::resolve_world("simple").unwrap();
    let (data, _) = record(Arc::new(vec![world]), ObsConfig::PAPER, 4, 3, true).unwrap();
    let mut net =
        Mlp::from_params(&MlpParams::he_init(&[38, 32, 16, 2], 4), Activation::Tanh, Activation::Tanh);
    let log =
        train_bc(&mut net, &data, BcConfig { steps: 300, log_every: 100, ..BcConfig::default() }, IL_ACTIONS);
    assert!(log.last().unwrap().train_l1.is_finite());
    let spec = ExportSpec {
        numeric: NumericKind::F32,
        hidden_activation: FileActivation::Tanh,
        observation: ObsConfig::PAPER,
        actions: IL_ACTIONS,
        provenance: Provenance {
            model: "IL test",
            recipe: "",
            iterations: 300,
            seed: 4,
            git_commit: "unknown",
        },
        calibration: &[],
    };
    std::fs::write(path, export(&net.to_params(), &spec).unwrap()).unwrap();
}

/// The metrics rows without the two timing columns (wall time, steps/s).
fn rows_without_timing(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join(METRICS)).unwrap();
    text.lines().map(|l| l.split(',').take(14).collect::<Vec<_>>().join(",")).collect()
}

#[test]
fn il_then_cpo_runs_and_a_resumed_run_equals_an_uninterrupted_one() {
    let scratch = std::env::temp_dir().join(format!("rinav-learning-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch).unwrap();
    let il = scratch.join("il.postcard");
    il_policy(&il);

    let whole = scratch.join("whole");
    let mut run = Run::start(&whole, tiny(3), Some(&il)).unwrap();
    assert_eq!(run.learner.policy.actions, IL_ACTIONS, "RL keeps the IL action ranges");
    assert_eq!(run.train(&AtomicBool::new(false)).unwrap(), Progress::Finished);

    // The same run killed after one iteration (its checkpoint), then resumed.
    let killed = scratch.join("killed");
    let mut first = Run::start(&killed, tiny(1), Some(&il)).unwrap();
    first.train(&AtomicBool::new(false)).unwrap();
    let mut resumed = Run::resume(&killed).unwrap();
    resumed.learner.config.iterations = 3;
    resumed.train(&AtomicBool::new(false)).unwrap();

    // The same run asked to stop (SIGTERM) during its first iteration: it stops after it with
    // a checkpoint, and resumes to the same end.
    let stopped = scratch.join("stopped");
    let mut first = Run::start(&stopped, tiny(3), Some(&il)).unwrap();
    assert_eq!(first.train(&AtomicBool::new(true)).unwrap(), Progress::Stopped { iteration: 1 });
    assert_eq!(Checkpoint::load(&stopped.join(CHECKPOINT)).unwrap().iteration, 1);
    let mut resumed = Run::resume(&stopped).unwrap();
    assert_eq!(resumed.train(&AtomicBool::new(false)).unwrap(), Progress::Finished);
    let c = Checkpoint::load(&stopped.join(CHECKPOINT)).unwrap();

    let a = Checkpoint::load(&whole.join(CHECKPOINT)).unwrap();
    let b = Checkpoint::load(&killed.join(CHECKPOINT)).unwrap();
    assert_eq!(a.iteration, 3);
    assert_eq!((a.policy.clone(), a.value.clone(), a.log_std), (b.policy, b.value, b.log_std));
    assert_eq!((a.policy.clone(), a.value.clone(), a.log_std), (c.policy, c.value, c.log_std));
    let rows = rows_without_timing(&whole);
    assert_eq!(rows, rows_without_timing(&killed));
    assert_eq!(rows, rows_without_timing(&stopped));
    assert_eq!(rows.len(), 4);
    // The columns of `metrics.csv` (`trainer::rl::run`), in order (the last two, timing, are
    // cut off).
    let documented = "iteration,episodes,steps,success_rate,crash_rate,episode_length,return,\
        discounted_return,discounted_cost,kl,entropy,cpo_case,line_search_fraction,value_explained_variance";
    assert_eq!(rows[0], documented);
    for row in &rows[1..] {
        let values: Vec<f64> = row.split(',').map(|v| v.parse().unwrap()).collect();
        assert!(values.iter().all(|v| v.is_finite()), "{row}");
        assert!(values[2] >= 1200.0, "whole episodes past the step budget: {row}");
        assert!((0.0..=1.0).contains(&values[3]) && (0.0..=1.0).contains(&values[4]));
        assert!(values[9] < 0.002, "accepted steps keep KL < 0.002: {row}");
    }
    std::fs::remove_dir_all(&scratch).unwrap();
}

/// The V2R-style variant (10 sectors + target = 12 inputs, ReLU trunk) trains from scratch
/// with TRPO and a collision penalty, and its checkpoint exports to an int8 file calibrated on
/// simulator observations, which policy-core runs close to the host network.
#[test]
fn the_v2r_variant_trains_and_exports_to_a_calibrated_int8_file() {
    use policy_core::Policy;
    use policy_core::mlp::DefaultWorkspace;
    use trainer::rl::config::Algorithm;
    use trainer::rl::export::{calibration_observations, export_checkpoint};

    let dir = std::env::temp_dir().join(format!("rinav-v2r-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = RlConfig {
        algorithm: Algorithm::Trpo,
        collision_penalty: 1.0,
        architecture: Architecture::V2r,
        hidden: vec![24, 24, 24],
        iterations: 1,
        ..tiny(1)
    };
    let mut run = Run::start(&dir, config, None).unwrap();
    assert_eq!(run.learner.policy.net.weights[0].ncols(), 12);
    run.train(&AtomicBool::new(false)).unwrap();
    let checkpoint = Checkpoint::load(&dir.join(CHECKPOINT)).unwrap();
    let int8 = export_checkpoint(&checkpoint, NumericKind::Int8, "V2R test", "unknown").unwrap();
    let policy = Policy::from_bytes(&int8).unwrap();
    let host = checkpoint.policy.to_mlp(Activation::Tanh).unwrap();
    let observations = calibration_observations(&checkpoint).unwrap();
    let mut ws = DefaultWorkspace::new();
    let (mut worst, mut sum, mut count) = (0.0f32, 0.0f64, 0usize);
    for o in observations.iter().step_by(10) {
        let x = nalgebra::DMatrix::from_column_slice(12, 1, o);
        let reference = host.forward(&x);
        let raw = policy.raw_output(o, &mut ws).unwrap();
        for (k, r) in raw.iter().enumerate() {
            let e = (r - reference.output()[k]).abs();
            worst = worst.max(e);
            sum += f64::from(e);
            count += 1;
        }
    }
    let mean = sum / count as f64;
    println!(
        "V2R int8 vs host f32 on its calibration states, tanh outputs: mean |difference| {mean:.4}, max {worst:.4}"
    );
    // As a share of the [-1, 1] range: a mean under 1% (issue 2 measured 0.6% on the 3 x 512
    // trunk), no single output off by more than 5%.
    assert!(mean < 0.02, "{mean}");
    assert!(worst < 0.1, "{worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A Table II recipe end to end on a tiny budget: demonstrations, IL, CPO from the IL policy,
/// export; a second call with more iterations resumes instead of starting over.
#[test]
fn a_zoo_recipe_trains_end_to_end_and_resumes() {
    use trainer::zoo::{Budget, find};
    let dir = std::env::temp_dir().join(format!("rinav-zoo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let recipe = find("s10+CPO").unwrap();
    let budget = Budget { il_steps: 30, iterations: 1, steps_per_iteration: 600, seed: 2 };
    recipe.train(&dir, budget, &[], &AtomicBool::new(false)).unwrap();
    let il = std::fs::read(dir.join("il.postcard")).unwrap();
    let first = std::fs::read(dir.join("policy-f32.postcard")).unwrap();
    let model = policy_core::Model::from_bytes(&first).unwrap();
    assert_eq!(model.header().provenance.model, "s10+CPO");
    assert_eq!(model.header().provenance.iterations, 1);
    recipe.train(&dir, Budget { iterations: 2, ..budget }, &[], &AtomicBool::new(false)).unwrap();
    assert_eq!(std::fs::read(dir.join("il.postcard")).unwrap(), il, "IL is not redone");
    let second = std::fs::read(dir.join("policy-f32.postcard")).unwrap();
    assert_eq!(policy_core::Model::from_bytes(&second).unwrap().header().provenance.iterations, 2);
    assert_eq!(std::fs::read_to_string(dir.join("rl").join(METRICS)).unwrap().lines().count(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}
