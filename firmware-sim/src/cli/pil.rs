//! `firmware-sim pil`: processor in the loop, the policy's Cortex-M4F image in QEMU, measured
//! and checked against the host.

use crate::cortex_m::CortexM;
use crate::pil;
use std::path::PathBuf;

/// `firmware-sim pil`.
#[derive(clap::Args)]
pub struct PilArgs {
    /// The int8 policy: a weights file.
    #[arg(long, default_value = "weights/default-int8.postcard")]
    pub policy: PathBuf,
    /// Its f32 policy, measured too: a weights file.
    #[arg(long, default_value = "weights/default-f32.postcard")]
    pub f32_policy: PathBuf,
    /// Embedded synthetic scans.
    #[arg(long, default_value_t = 8)]
    pub samples: usize,
    /// Seed of the scans.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Builds and runs both images and prints the report; fails when the int8 image is not
/// bit-exact or over a budget.
pub fn run(args: &PilArgs) -> Result<(), Box<dyn std::error::Error>> {
    let report =
        pil::run(&CortexM::default_for_repo(), &args.policy, &args.f32_policy, args.samples, args.seed)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_pil(&report);
    }
    if !report.within_budget {
        return Err("the int8 image is not bit-exact or over a budget".into());
    }
    Ok(())
}

fn print_pil(report: &pil::PilReport) {
    for (name, image) in [("int8", &report.int8), ("f32", &report.f32)] {
        let s = &image.stages;
        println!(
            "{name}: {} instructions per step (observe {}, layers {:?}); decode at boot {}; bit-exact {}",
            s.total, s.observe, s.layers, image.decode_instructions, image.bit_exact
        );
        println!(
            "{name}: flash {} bytes (code + weights), RAM {} bytes ({} of them stack)",
            image.flash_bytes, image.ram_bytes, image.stack_bytes
        );
        let parts = &image.cycle_parts;
        println!(
            "{name}: control cycle {} instructions (max {}): base bytes {}, laser bytes {}, tick {}; commands as the host's: {}",
            image.cycle_instructions,
            image.cycle_instructions_max,
            parts.base_bytes,
            parts.laser_bytes,
            parts.tick,
            image.cycle_bit_exact
        );
    }
    println!(
        "budgets (int8): {} / {} instructions, {} / {} flash bytes, {} / {} RAM bytes: {}",
        report.instructions_per_step_int8,
        pil::STEP_INSTRUCTION_BUDGET,
        report.flash_bytes,
        pil::FLASH_BUDGET,
        report.ram_bytes,
        pil::RAM_BUDGET,
        if report.within_budget { "met" } else { "NOT MET" }
    );
    println!(
        "whole cycle (int8, largest): {} / {} instructions: {}",
        report.int8.cycle_instructions_max,
        pil::CYCLE_INSTRUCTION_BUDGET,
        if report.cycle_within_budget { "met" } else { "NOT MET" }
    );
}
