//! `firmware-sim`: command-line front end. Each subcommand lives in `cli`.

mod cli;

use clap::Parser;
use std::process::ExitCode;

/// Software-in-the-loop tools around the policy-core firmware.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: cli::Command,
}

fn main() -> ExitCode {
    match cli::run(&Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
