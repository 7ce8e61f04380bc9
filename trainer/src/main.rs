//! `trainer`: command-line front end; the command line and each subcommand live in
//! `trainer::cli`.

use clap::Parser;
use std::process::ExitCode;
use trainer::cli::{Cli, run};

fn main() -> ExitCode {
    match run(&Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("trainer: {e}");
            ExitCode::FAILURE
        }
    }
}
