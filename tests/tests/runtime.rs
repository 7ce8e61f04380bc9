//! The policy runtime end to end: exported parameters -> weights file -> policy-core, against
//! independent references (the trainer's f64 forward pass on the original parameters).

use firmware_sim::compare::compare;
use firmware_sim::synthetic;
use policy_core::mlp::{DefaultWorkspace, InferError, Workspace};
use policy_core::obs::{self, ObsConfig};
use policy_core::weights::{Activation, NumericKind, Provenance};
use policy_core::{Action, Policy, StepError, Target};
use trainer::export::{ExportSpec, SEED_RL_ACTIONS, export};
use trainer::params::MlpParams;

fn read(name: &str) -> Vec<u8> {
    std::fs::read(format!("{}/../weights/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn spec(
    numeric: NumericKind,
    activation: Activation,
    observation: ObsConfig,
    calibration: &[Vec<f32>],
) -> ExportSpec<'_> {
    ExportSpec {
        numeric,
        hidden_activation: activation,
        observation,
        actions: SEED_RL_ACTIONS,
        provenance: Provenance { model: "t", recipe: "test", iterations: 0, seed: 5, git_commit: "unknown" },
        calibration,
    }
}

fn observations(config: &ObsConfig, count: usize, seed: u64) -> Vec<Vec<f32>> {
    synthetic::samples(count, seed)
        .iter()
        .map(|s| {
            let mut out = vec![0.0; config.observation_len()];
            obs::observe(config, &s.scan, s.target, s.previous, &mut out).unwrap();
            out
        })
        .collect()
}

/// The action the f64 reference computes from the parameters themselves.
fn reference_action(params: &MlpParams, observation: &[f32], relu: bool) -> [f64; 2] {
    let out = params.forward_f64(observation, relu).pop().unwrap();
    let ranges = SEED_RL_ACTIONS;
    [0, 1].map(|k| f64::from(ranges[k].lo) + f64::from(ranges[k].hi - ranges[k].lo) * (out[k] + 1.0) / 2.0)
}

#[test]
fn int8_tracks_f32_on_10000_synthetic_observations() {
    let (f32_file, int8_file) = (read("example-random-f32.postcard"), read("example-random-int8.postcard"));
    let reference = Policy::from_bytes(&f32_file).unwrap();
    let candidate = Policy::from_bytes(&int8_file).unwrap();
    let result = compare(&reference, &candidate, &synthetic::samples(10_000, 1)).unwrap();
    println!("int8 vs f32 on {} observations: {result:?}", result.observations);
    // The goal: mean |error| below 0.5% of each output's range.
    assert!(result.v.mean_percent_of_range < 0.5, "{:?}", result.v);
    assert!(result.w.mean_percent_of_range < 0.5, "{:?}", result.w);
    assert!(result.v.max_percent_of_range < 5.0 && result.w.max_percent_of_range < 5.0);
}

#[test]
fn exported_f32_weights_are_the_parameters_bit_for_bit() {
    let params = MlpParams::he_init(&[12, 7, 5, 2], 11);
    let file = export(&params, &spec(NumericKind::F32, Activation::Tanh, ObsConfig::V2R, &[])).unwrap();
    let policy = Policy::from_bytes(&file).unwrap();
    for (layer, record) in params.layers.iter().zip(policy.model().layers()) {
        let decoded: Vec<f32> =
            record.weights.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        assert_eq!(decoded, layer.weights);
    }
    assert_eq!(trainer::export::import_f32(policy.model()).unwrap(), params, "import inverts export");
    let calibration = observations(&ObsConfig::V2R, 50, 2);
    let int8 =
        export(&params, &spec(NumericKind::Int8, Activation::Tanh, ObsConfig::V2R, &calibration)).unwrap();
    let int8 = Policy::from_bytes(&int8).unwrap();
    assert_eq!(trainer::export::import_f32(int8.model()), Err(trainer::export::NotF32));
}

#[test]
fn paper_network_matches_the_f64_reference_from_its_parameters() {
    let params = MlpParams::he_init(&trainer::params::PAPER_LAYER_SIZES, 21);
    let file = export(&params, &spec(NumericKind::F32, Activation::Tanh, ObsConfig::PAPER, &[])).unwrap();
    let policy = Policy::from_bytes(&file).unwrap();
    let mut ws = DefaultWorkspace::new();
    let mut worst = 0.0f64;
    for observation in observations(&ObsConfig::PAPER, 200, 2) {
        let a = policy.act(&observation, &mut ws).unwrap();
        let r = reference_action(&params, &observation, false);
        worst = worst.max((f64::from(a.v) - r[0]).abs()).max((f64::from(a.omega) - r[1]).abs());
    }
    println!("paper network, f32 runtime vs f64 reference: max |error| {worst:e}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn relu_variant_in_f32_and_calibrated_int8() {
    let config = ObsConfig::V2R;
    let params = MlpParams::he_init(&[12, 512, 512, 512, 2], 3);
    let calibration = observations(&config, 500, 4);
    let f32_file = export(&params, &spec(NumericKind::F32, Activation::Relu, config, &[])).unwrap();
    let int8_file =
        export(&params, &spec(NumericKind::Int8, Activation::Relu, config, &calibration)).unwrap();
    let (f, q) = (Policy::from_bytes(&f32_file).unwrap(), Policy::from_bytes(&int8_file).unwrap());
    let mut ws = DefaultWorkspace::new();
    let (mut worst_f32, mut sum_int8) = (0.0f64, [0.0f64; 2]);
    let test = observations(&config, 1000, 5);
    for observation in &test {
        let r = reference_action(&params, observation, true);
        let a = f.act(observation, &mut ws).unwrap();
        let b = q.act(observation, &mut ws).unwrap();
        worst_f32 = worst_f32.max((f64::from(a.v) - r[0]).abs()).max((f64::from(a.omega) - r[1]).abs());
        sum_int8[0] += (f64::from(b.v) - r[0]).abs();
        sum_int8[1] += (f64::from(b.omega) - r[1]).abs();
    }
    let mean = sum_int8.map(|s| s / test.len() as f64);
    println!("ReLU 12-512x3-2: f32 max |error| {worst_f32:e}; int8 mean |error| v {} w {}", mean[0], mean[1]);
    assert!(worst_f32 < 1e-5);
    // Ranges are 1 m/s and 2 rad/s. A random He-initialised ReLU trunk measured 0.58% and
    // 0.64% of range (the tanh network: 0.26% and 0.44%); the bound is 1% of range.
    assert!(mean[0] < 0.01 && mean[1] < 0.02, "{mean:?}");
    assert!(matches!(
        export(&params, &spec(NumericKind::Int8, Activation::Relu, config, &[])),
        Err(trainer::export::ExportError::NeedsCalibration { layer: 0 })
    ));
}

#[test]
fn bad_inputs_are_errors_and_bad_beams_still_give_a_finite_action() {
    let file = read("example-random-int8.postcard");
    let policy = Policy::from_bytes(&file).unwrap();
    let mut ws = DefaultWorkspace::new();
    let mut observation = vec![0.0f32; 38];
    assert_eq!(
        policy.act(&observation[..37], &mut ws),
        Err(InferError::InputLength { expected: 38, found: 37 })
    );
    observation[3] = f32::NAN;
    assert_eq!(policy.act(&observation, &mut ws), Err(InferError::NonFiniteInput));
    let mut small = Workspace::<512>::new();
    assert_eq!(
        policy.act(&[0.0; 38], &mut small),
        Err(InferError::WorkspaceTooSmall { needed: 1000, capacity: 512 })
    );

    let mut scan = vec![3.0f32; 1080];
    scan[500] = f32::NAN;
    scan[501] = 0.001;
    scan[502] = f32::INFINITY;
    let (action, report) = policy.step(&scan, Target { x: 2.0, y: 1.0 }, Action::STOP, &mut ws).unwrap();
    assert!(action.v.is_finite() && action.omega.is_finite());
    assert_eq!((report.invalid_beams, report.no_return_beams), (2, 1));
    assert_eq!(ws.observation(38).unwrap()[16], 1.0, "the sector holding the NaN reads as touching");
    assert!(matches!(
        policy.step(&scan, Target { x: f32::NAN, y: 0.0 }, Action::STOP, &mut ws),
        Err(StepError::Observation(obs::ObsError::TargetNotFinite))
    ));
}

#[test]
fn runtime_memory_is_fixed_at_compile_time() {
    let bytes = std::mem::size_of::<DefaultWorkspace>();
    println!("DefaultWorkspace (widest layer 1024): {bytes} bytes of RAM");
    assert_eq!(bytes, 4 * 64 + 2 * 4 * 1024 + 2 * 1024 + 2 * 1024);
}

#[test]
fn host_network_forward_agrees_with_the_policy_core_runtime() {
    use trainer::nn::{Activation as Act, Mlp};
    let params = MlpParams::he_init(&trainer::params::PAPER_LAYER_SIZES, 8);
    let net = Mlp::from_params(&params, Act::Tanh, Act::Tanh);
    let file =
        export(&net.to_params(), &spec(NumericKind::F32, Activation::Tanh, ObsConfig::PAPER, &[])).unwrap();
    let policy = Policy::from_bytes(&file).unwrap();
    let obs = observations(&ObsConfig::PAPER, 64, 6);
    let batch = nalgebra::DMatrix::from_fn(38, obs.len(), |i, j| obs[j][i]);
    let host = net.forward(&batch);
    let mut ws = DefaultWorkspace::new();
    let mut worst = 0.0f32;
    for (j, o) in obs.iter().enumerate() {
        let raw = policy.raw_output(o, &mut ws).unwrap();
        for (k, r) in raw.iter().enumerate() {
            worst = worst.max((r - host.output()[(k, j)]).abs());
        }
    }
    println!("host nalgebra forward vs policy-core f32: max |difference| {worst:e}");
    assert!(worst < 1e-5, "{worst}");
}
