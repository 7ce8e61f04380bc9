//! `trainer maps ...`.

/// `trainer maps` subcommands.
#[derive(clap::Subcommand)]
pub enum MapsCommand {
    /// List the built-in maps.
    List,
}

/// Runs a `trainer maps` subcommand.
pub fn run(command: &MapsCommand) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        MapsCommand::List => Ok(()),
    }
}
