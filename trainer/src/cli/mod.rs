//! The `trainer` subcommands: argument definitions (clap) and what they run.

pub mod args;
pub mod eval;
pub mod expert;
pub mod export;
pub mod il;
pub mod import;
pub mod maps;
pub mod plot;
pub mod reproduction;
pub mod rl;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod zoo;
