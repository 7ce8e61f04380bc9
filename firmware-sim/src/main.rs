//! `firmware-sim`: command-line front end.

use clap::{Parser, Subcommand};
use firmware_sim::{WeightsFile, compare, infer, synthetic};
use std::io;
use std::path::PathBuf;
use std::process::ExitCode;

/// Software-in-the-loop tools around the policy-core firmware.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a policy on JSON lines from stdin: {"scan": [1080 ranges, m], "target": [x, y]} in,
    /// {"v": m/s, "w": rad/s, "obs": [38 values]} out (the deterministic action). A bad line
    /// gets {"line": N, "error": "..."} and the run goes on; null stands for NaN and the
    /// strings "inf", "-inf", "nan" for themselves.
    Infer {
        /// Weights file (policy-core postcard format).
        #[arg(long)]
        weights: PathBuf,
    },
    /// Accuracy of a candidate weights file (e.g. int8) against a reference (e.g. its f32
    /// source) on synthetic scans of random rooms: mean and max |error| of v and omega.
    Compare {
        /// Reference weights file.
        #[arg(long)]
        reference: PathBuf,
        /// Candidate weights file.
        #[arg(long)]
        candidate: PathBuf,
        /// Number of observations.
        #[arg(long, default_value_t = 10_000)]
        observations: usize,
        /// Seed of the synthetic rooms.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.command {
        Command::Infer { weights } => {
            let file = WeightsFile::read(&weights)?;
            let policy = file.policy()?;
            let summary = infer::run(&policy, io::stdin().lock(), io::stdout().lock())?;
            if summary.rejected > 0 {
                eprintln!("firmware-sim: {} lines answered, {} rejected", summary.answered, summary.rejected);
            }
        }
        Command::Compare { reference, candidate, observations, seed, json } => {
            let (rf, cf) = (WeightsFile::read(&reference)?, WeightsFile::read(&candidate)?);
            let samples = synthetic::samples(observations, seed);
            let result = compare::compare(&rf.policy()?, &cf.policy()?, &samples)
                .map_err(|e| format!("comparison failed: {e:?}"))?;
            if json {
                println!("{}", serde_json::to_string(&result)?);
            } else {
                println!(
                    "{} observations (synthetic rooms, seed {seed}), {} vs {}",
                    result.observations, cf.path, rf.path
                );
                for (name, unit, s) in [("v", "m/s", result.v), ("omega", "rad/s", result.w)] {
                    println!(
                        "{name:>5}: mean |err| {:.5} {unit} ({:.3}% of range), max |err| {:.5} {unit} ({:.3}% of range)",
                        s.mean_abs, s.mean_percent_of_range, s.max_abs, s.max_percent_of_range
                    );
                }
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
