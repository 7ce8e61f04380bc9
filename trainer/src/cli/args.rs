//! Argument types more than one subcommand takes, so that each concept has one name and one
//! meaning across the CLI.

pub use crate::architecture::Architecture;
