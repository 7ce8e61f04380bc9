//! `firmware-sim`: command-line front end; the command line and each subcommand live in
//! `firmware_sim::cli`.

use clap::Parser;
use firmware_sim::cli::{self, Cli};
use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run(&Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("firmware-sim: {e}");
            ExitCode::FAILURE
        }
    }
}
