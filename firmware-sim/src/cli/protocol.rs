//! `firmware-sim kobuki` and `firmware-sim scip`: the Kobuki and Hokuyo SCIP 2.0 protocol tools.

use crate::tools;
use clap::Subcommand;
use std::io;
use std::io::Read;

#[derive(Subcommand)]
pub enum KobukiCommand {
    /// Print the base control packet for (v, omega) as hex, converted as the reference
    /// driver's DiffDrive::velocityCommands does.
    Encode {
        /// Linear velocity, m/s.
        #[arg(long, allow_hyphen_values = true)]
        v: f64,
        /// Angular velocity, rad/s (counter-clockwise positive).
        #[arg(long, allow_hyphen_values = true)]
        w: f64,
    },
    /// Decode a robot-to-host byte stream from stdin (hex with any whitespace, or raw bytes
    /// with --raw): one JSON line per packet with every decoded field, and one per discarded
    /// byte run.
    Decode {
        /// Read raw bytes instead of hex.
        #[arg(long)]
        raw: bool,
    },
}

#[derive(Subcommand)]
pub enum ScipCommand {
    /// Decode SCIP 2.0 replies from stdin (raw bytes): JSON with the timestamp and ranges in
    /// metres (null for invalid readings, "inf" for no return) for every scan, and the status
    /// of every other reply.
    Decode,
}

/// Runs `firmware-sim kobuki encode` or `decode`.
pub fn kobuki(command: &KobukiCommand) -> Result<(), Box<dyn std::error::Error>> {
    match *command {
        KobukiCommand::Encode { v, w } => {
            let (control, bytes) = tools::kobuki_encode(v, w);
            println!("{}", tools::hex(&bytes));
            eprintln!("speed {} mm/s, radius {} mm", control.speed, control.radius);
        }
        KobukiCommand::Decode { raw } => {
            let input = stdin_bytes()?;
            let bytes = if raw { input } else { tools::parse_hex(&input)? };
            for value in tools::kobuki_decode(&bytes) {
                println!("{value}");
            }
        }
    }
    Ok(())
}

/// Runs `firmware-sim scip decode`.
pub fn scip(command: &ScipCommand) -> Result<(), Box<dyn std::error::Error>> {
    match command {
        ScipCommand::Decode => {
            for value in tools::scip_decode(&stdin_bytes()?) {
                println!("{value}");
            }
        }
    }
    Ok(())
}

fn stdin_bytes() -> Result<Vec<u8>, std::io::Error> {
    let mut bytes = Vec::new();
    io::stdin().lock().read_to_end(&mut bytes)?;
    Ok(bytes)
}
