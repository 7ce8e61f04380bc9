//! The simulator against recordings of real Stage 4.1.1 running the seed's world
//! (`tests/data/stage/`, recorded by `tools/stage-reference`; provenance in its README). Stage
//! is not needed here: the recordings are the independent reference.

use navsim::maps::resolve_map;
use navsim::sim::LaserSpec;
use navsim::sim::robot::Integrator;
use navsim::sim::world::World;
use serde_json::Value;

fn recording(name: &str) -> Vec<Value> {
    let path = format!("{}/tests/data/stage/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    text.lines().map(|line| serde_json::from_str(line).unwrap()).collect()
}

fn numbers(value: &Value) -> Vec<f64> {
    value.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()
}

fn seed_world() -> World {
    World::new("tm123", resolve_map("tm123").unwrap().grid)
}

/// Fraction of beams whose range is within `tolerance` of Stage's, over all recorded poses.
fn scan_agreement(world: &World, tolerance: f64) -> f64 {
    let laser = LaserSpec::STAGE_SEED;
    let (mut close, mut total) = (0usize, 0usize);
    let mut ranges = vec![0.0f32; laser.beams];
    for record in recording("scans.jsonl") {
        let pose = numbers(&record["pose"]);
        let stage = numbers(&record["ranges_mm"]);
        laser.scan(world.caster(), [pose[0], pose[1], pose[2]], &mut ranges);
        for (ours, theirs) in ranges.iter().zip(&stage) {
            close += usize::from((f64::from(*ours) - theirs / 1000.0).abs() <= tolerance);
            total += 1;
        }
    }
    close as f64 / total as f64
}

#[test]
fn scans_match_stage_on_the_seed_world() {
    let world = seed_world();
    let within_5cm = scan_agreement(&world, 0.05);
    let within_1cm = scan_agreement(&world, 0.01);
    println!("beams within 5 cm of Stage: {within_5cm:.4}, within 1 cm: {within_1cm:.4}");
    assert!(within_5cm >= 0.98, "{within_5cm}");
}

#[test]
fn the_earlier_npy_drawing_is_measurably_further_from_stage() {
    let npy = World::new("tm123-npy", resolve_map("tm123-npy").unwrap().grid);
    let within_5cm = scan_agreement(&npy, 0.05);
    println!("tm123-npy beams within 5 cm of Stage: {within_5cm:.4}");
    assert!(within_5cm < 0.9, "{within_5cm}");
}

/// Replays every recorded command from Stage's pose before it: the worst position error
/// over commands neither side stalled, and the fraction of commands whose stall flags agree.
fn motion_agreement(world: &World, integrator: Integrator) -> (f64, f64) {
    let (mut worst, mut stalls_agree, mut commands, mut stage_stalls) = (0.0f64, 0usize, 0usize, 0usize);
    for record in recording("motion.jsonl") {
        let mut pose = numbers(&record["start"]);
        for (command, after) in
            record["commands"].as_array().unwrap().iter().zip(record["poses"].as_array().unwrap())
        {
            let [v, w] = numbers(command)[..] else { panic!("command") };
            let after = numbers(after);
            let ours = integrator.drive(world.caster(), [pose[0], pose[1], pose[2]], v, w);
            let stalled = after[3] == 1.0;
            stage_stalls += usize::from(stalled);
            stalls_agree += usize::from(ours.stalled == stalled);
            commands += 1;
            if !stalled && !ours.stalled {
                let error = (ours.pose[0] - after[0]).hypot(ours.pose[1] - after[1]);
                worst = worst.max(error);
            }
            // Each command starts from Stage's pose, so errors do not accumulate.
            pose = after;
        }
    }
    let agreement = stalls_agree as f64 / commands as f64;
    println!(
        "{integrator:?}: {commands} commands, {stage_stalls} stalled in Stage; stall agreement {agreement:.4}; \
         worst position error {worst:.2e} m"
    );
    (worst, agreement)
}

#[test]
fn stage_integration_matches_stage_to_rounding_and_stalls_agree() {
    let (worst, agreement) = motion_agreement(&seed_world(), Integrator::Stage);
    assert!(worst < 1e-12, "{worst}");
    assert!(agreement >= 0.98, "{agreement}");
}

#[test]
fn exact_arcs_differ_from_stage_by_at_most_2_5_cm_per_command() {
    // Euler's lag behind the arc: about v·omega·dt^2/2 per update, 2.2 cm at 0.7 m/s, pi rad/s.
    let (worst, agreement) = motion_agreement(&seed_world(), Integrator::Arc);
    assert!(worst > 0.01 && worst < 0.025, "{worst}");
    assert!(agreement >= 0.98, "{agreement}");
}

/// One step of a recorded Stage episode: pose before, command, pose after, stalled.
type Step = ([f64; 3], [f64; 2], [f64; 3], bool);

/// A recorded Stage episode.
fn episode(name: &str) -> Vec<Step> {
    recording(name)
        .iter()
        .map(|step| {
            let (p, c, a) = (numbers(&step["pose"]), numbers(&step["command"]), numbers(&step["after"]));
            ([p[0], p[1], p[2]], [c[0], c[1]], [a[0], a[1], a[2]], a[3] == 1.0)
        })
        .collect()
}

#[test]
fn stage_episodes_replay_step_by_step_and_end_as_in_stage() {
    let world = seed_world();
    for name in ["episode-default-tm2-3.jsonl", "episode-office-actor1000-tm2-0.jsonl"] {
        let steps = episode(name);
        for (k, (before, [v, w], after, stalled)) in steps.iter().enumerate() {
            let ours = Integrator::Stage.drive(world.caster(), *before, *v, *w);
            let error = (ours.pose[0] - after[0]).hypot(ours.pose[1] - after[1]);
            // Free driving is exact; in the contact step our disc and Stage's 16-gon stall in
            // different updates of the period, so the pose there agrees to a centimetre.
            let tolerance = if *stalled { 0.01 } else { 1e-12 };
            assert!(
                ours.stalled == *stalled && error < tolerance,
                "{name} step {k}: {ours:?} vs {after:?} {stalled}"
            );
        }
    }
    // The authors' actor drives into a wall of tm2 at its 277th step; ours reaches the target.
    assert!(episode("episode-office-actor1000-tm2-0.jsonl").last().unwrap().3);
    assert!(!episode("episode-default-tm2-3.jsonl").iter().any(|s| s.3));
}

#[test]
fn the_c1000_cpo_policy_commands_what_it_commanded_in_stage() {
    // Recorded with weights/c1000+CPO-f32.postcard (c1000+CPO, 450 iterations; the default
    // until c1000+CPO_buildings); another policy needs its own recording (tools/stage-reference/README.md).
    let bytes =
        std::fs::read(format!("{}/../weights/c1000+CPO-f32.postcard", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let policy = policy_core::Policy::from_bytes(&bytes).unwrap();
    let provenance = policy.model().header().provenance;
    assert_eq!((provenance.model, provenance.iterations), ("c1000+CPO", 450), "re-record the Stage episode");
    let world = seed_world();
    let laser = LaserSpec::STAGE_SEED;
    let pairs = format!("{}/../maps/pairs/tm2.jsonl", env!("CARGO_MANIFEST_DIR"));
    let target = navsim::pairs::read(std::path::Path::new(&pairs)).unwrap()[3].target;
    let mut ranges = vec![0.0f32; laser.beams];
    let mut ws = policy_core::mlp::DefaultWorkspace::new();
    let steps = episode("episode-default-tm2-3.jsonl");
    let mut close = 0;
    // Stage's own previous command (this network does not read it; one that did would).
    let mut previous = policy_core::Action::STOP;
    for (pose, [v, w], _, _) in &steps {
        laser.scan(world.caster(), *pose, &mut ranges);
        let relative = navsim::sim::env::target_in_robot_frame(*pose, target);
        let (action, _) = policy.step(&ranges, relative, previous, &mut ws).unwrap();
        previous = policy_core::Action { v: *v as f32, omega: *w as f32 };
        close +=
            usize::from((f64::from(action.v) - v).abs() < 0.05 && (f64::from(action.omega) - w).abs() < 0.05);
    }
    // Scans differ by up to a centimetre (Stage's 1 cm raster), which moves a sector's minimum;
    // near the target, where the bearing swings fast, a command can differ more.
    println!("{close} of {} commands within 0.05 m/s and 0.05 rad/s of Stage's", steps.len());
    assert!(close * 10 >= steps.len() * 9, "{close} of {}", steps.len());
}
