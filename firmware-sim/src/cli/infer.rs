//! `firmware-sim infer`: a policy's actions for the observations of JSON lines on stdin.

use crate::{WeightsFile, infer};
use std::io;
use std::path::PathBuf;

/// `firmware-sim infer`.
#[derive(clap::Args)]
pub struct InferArgs {
    /// The policy: a weights file (policy-core postcard format).
    #[arg(long)]
    pub policy: PathBuf,
}

/// Answers every line of stdin on stdout.
pub fn run(args: &InferArgs) -> Result<(), Box<dyn std::error::Error>> {
    let file = WeightsFile::read(&args.policy)?;
    let policy = file.policy()?;
    let summary = infer::run(&policy, io::stdin().lock(), io::stdout().lock())?;
    if summary.rejected > 0 {
        eprintln!("firmware-sim: {} lines answered, {} rejected", summary.answered, summary.rejected);
    }
    Ok(())
}
