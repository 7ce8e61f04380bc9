//! The SIL harness (firmware controller, byte protocols, virtual base and laser) and
//! `trainer eval` (the simulator stepping the policy directly) judge a policy alike on the
//! same pairs. The policy is the laser-blind homing baseline, which succeeds on some pairs and
//! crashes on others, so that agreement is not trivial.

use controller::escape::EscapeConfig;
use firmware_sim::sil::run::{SilConfig, run_episode};
use navsim::evaluation::Summary;
use navsim::maps::resolve_map;
use navsim::pairs;
use navsim::sim::env::EpisodeConfig;
use navsim::sim::world::World;
use policy_core::Policy;
use trainer::eval::{Driver, evaluate_map};

#[test]
fn sil_and_trainer_eval_agree_on_the_same_pairs() {
    let bytes = trainer::export::homing_weights().unwrap();
    let policy = Policy::from_bytes(&bytes).unwrap();
    let map = resolve_map("simple").unwrap();
    let world = World::new(map.name.clone(), map.grid.clone());
    let path = format!("{}/../maps/pairs/simple.jsonl", env!("CARGO_MANIFEST_DIR"));
    let pairs = &pairs::read(std::path::Path::new(&path)).unwrap()[..40];

    // Without the controller's layers, and with the safety field and the deadlock escape
    // (the firmware's default), the same on both sides.
    let laser = EpisodeConfig::evaluation().laser;
    let field = controller::safety::SafetyConfig::KOBUKI.with_laser(
        laser.angle_min as f32,
        laser.angle_increment as f32,
        laser.forward_offset as f32,
    );
    let cases =
        [(false, false, "without the layers"), (false, true, "with the field"), (true, true, "with both")];
    for (escape, safety, name) in cases {
        let escape_config = escape.then_some(EscapeConfig::KOBUKI);
        let config = controller::layers::LayerConfig {
            escape: escape_config,
            safety_field: safety.then_some(controller::safety::SafetyConfig::KOBUKI),
            ..controller::layers::LayerConfig::OFF
        };
        let layers = navsim::rollout::layers_for(&laser, config).unwrap();
        let eval = evaluate_map(
            Driver::Policy { policy: &policy, layers: layers.as_ref() },
            World::new(map.name.clone(), map.grid.clone()),
            pairs,
            EpisodeConfig::evaluation(),
            None,
        );
        let config = SilConfig {
            layers: controller::layers::LayerConfig {
                safety_field: safety.then_some(field),
                escape: escape_config,
                ..controller::layers::LayerConfig::OFF
            },
            ..SilConfig::default()
        };
        let sil: Vec<_> = pairs.iter().map(|&p| run_episode(&policy, &world, p, config).unwrap()).collect();
        let same = eval.iter().zip(&sil).filter(|(e, s)| e.outcome == s.outcome).count();
        let (e, s) = (
            Summary::of(&eval),
            sil.iter().filter(|s| s.outcome == navsim::sim::env::Outcome::Success).count(),
        );
        println!(
            "{name}: trainer eval success {:.3} crash {:.3}, SIL success {:.3}, same outcome on {same} of 40 pairs",
            e.success,
            e.crash,
            s as f64 / 40.0
        );
        if !safety {
            assert!(e.success > 0.1 && e.crash > 0.1, "a non-trivial baseline: {e:?}");
        }
        // Binomial noise at n = 40 is about 0.075 in a fraction; allow two of it.
        assert!((e.success - s as f64 / 40.0).abs() <= 0.15, "{name}");
        assert!(same >= 34, "{name}: same outcome on {same} of 40 pairs");
    }
}
