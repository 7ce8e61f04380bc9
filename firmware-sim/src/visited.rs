//! Observations a policy meets on its own: the scans and targets along its deterministic
//! episodes from the fixed evaluation pairs of some maps. Comparing an int8 export with its f32
//! source there (`firmware-sim compare --maps`) weighs the errors where the robot actually is:
//! a trained policy drives many hidden units into saturation along its paths, which random
//! rooms rarely do.

use crate::synthetic::Sample;
use navsim::pairs;
use navsim::sim::env::{Env, EpisodeConfig};
use policy_core::Policy;
use policy_core::mlp::DefaultWorkspace;
use std::error::Error;
use std::sync::Arc;

/// Every step's scan and target while `policy` runs the first `episodes` evaluation pairs of
/// each of `maps` (built-in names or YAML files), in order; a step the policy cannot take
/// stops the robot, as the firmware does.
pub fn visited_states(
    policy: &Policy<'_>,
    maps: &[String],
    episodes: usize,
) -> Result<Vec<Sample>, Box<dyn Error>> {
    let mut samples = Vec::new();
    let mut ws = DefaultWorkspace::new();
    for name in maps {
        let world = navsim::maps::resolve_world(name)?;
        let pairs = pairs::evaluation_set(name, &world)?;
        let mut env = Env::new(Arc::new(vec![world]), EpisodeConfig::evaluation(), 0);
        for pair in pairs.iter().take(episodes) {
            env.reset_to(0, pair.start, pair.target);
            loop {
                let (target, previous) = (env.relative_target(), env.previous_command());
                let scan = env.scan().to_vec();
                let (v, omega) = match policy.step(&scan, target, previous, &mut ws) {
                    Ok((a, _)) => (f64::from(a.v), f64::from(a.omega)),
                    Err(_) => (0.0, 0.0),
                };
                samples.push(Sample { scan, target, previous });
                if env.step(v, omega).outcome.is_some() {
                    break;
                }
            }
        }
    }
    Ok(samples)
}
