//! `firmware-sim compare`: the accuracy of a policy against a reference policy.

use crate::{WeightsFile, compare, synthetic, visited};
use std::path::PathBuf;

/// `firmware-sim compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// The policy to judge: a weights file.
    #[arg(long)]
    pub policy: PathBuf,
    /// The reference policy: a weights file.
    #[arg(long)]
    pub reference: PathBuf,
    /// Number of observations.
    #[arg(long, default_value_t = 10_000)]
    pub observations: usize,
    /// Seed of the synthetic rooms.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Instead of synthetic rooms, the observations the reference policy meets on the
    /// fixed evaluation pairs of these maps (comma-separated; --observations is ignored).
    #[arg(long, value_delimiter = ',')]
    pub maps: Vec<String>,
    /// With --maps: episodes per map (the first N evaluation pairs).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Compares the two policies and prints the errors.
pub fn run(args: &CompareArgs) -> Result<(), Box<dyn std::error::Error>> {
    let CompareArgs { policy, reference, observations, seed, maps, episodes, json } = args;
    let (rf, cf) = (WeightsFile::read(reference)?, WeightsFile::read(policy)?);
    let (samples, source) = if maps.is_empty() {
        (synthetic::samples(*observations, *seed), format!("synthetic rooms, seed {seed}"))
    } else {
        let states = visited::visited_states(&rf.policy()?, maps, *episodes)?;
        (states, format!("the reference's own steps, {episodes} pairs of each of {}", maps.join(", ")))
    };
    let result = compare::compare(&rf.policy()?, &cf.policy()?, &samples)
        .map_err(|e| format!("comparison failed: {e}"))?;
    if *json {
        println!("{}", serde_json::to_string(&result)?);
    } else {
        println!("{} observations ({source}), {} vs {}", result.observations, cf.path, rf.path);
        for (name, unit, s) in [("v", "m/s", result.v), ("omega", "rad/s", result.w)] {
            println!(
                "{name:>5}: mean |err| {:.5} {unit} ({:.3}% of range), max |err| {:.5} {unit} ({:.3}% of range)",
                s.mean_abs, s.mean_percent_of_range, s.max_abs, s.max_percent_of_range
            );
        }
    }
    Ok(())
}
