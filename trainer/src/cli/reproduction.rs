//! `trainer reproduction`.

use crate::reproduction::{collect, table};
use std::path::PathBuf;

/// `trainer reproduction`.
#[derive(clap::Args)]
pub struct ReproductionArgs {
    /// Folder of `trainer zoo` runs named MODEL-sSEED (what scripts/reproduction.sh trains).
    #[arg(long, default_value = "results/reproduction")]
    pub runs: PathBuf,
    /// Where reproduction.json, reproduction-table.md and reproduction-curves.png go.
    #[arg(long, short, default_value = "results")]
    pub out: PathBuf,
}

/// Collects, writes and prints the table.
pub fn reproduction(args: &ReproductionArgs) -> Result<(), Box<dyn std::error::Error>> {
    let report = collect(&args.runs, &args.out)?;
    print!("{}", table(&report));
    Ok(())
}
