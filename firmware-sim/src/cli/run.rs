//! `firmware-sim run`: software in the loop, the controller against the simulator's virtual
//! Kobuki and Hokuyo over byte links.

use crate::WeightsFile;
use crate::sil::link::Faults;
use crate::sil::report;
use crate::sil::run::{LinkKind, SilConfig};
use controller::layers::LayerSelection;
use std::path::PathBuf;

/// `firmware-sim run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The policy: a weights file.
    #[arg(long)]
    pub policy: PathBuf,
    /// Maps (built-in names or YAML files), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "maze,clutter")]
    pub maps: Vec<String>,
    /// Episodes per map (the first N evaluation pairs).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Link faults, e.g. corrupt=0.001,drop=0.001,latency=5,jitter=3 (probabilities per
    /// byte, milliseconds).
    #[arg(long, default_value = "", value_parser = Faults::parse)]
    pub faults: Faults,
    /// Seed of the fault randomness.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Byte links: in memory, or real pseudo-terminal pairs set up as 115200 8N1 lines.
    #[arg(long, value_enum, default_value = "memory")]
    pub link: Link,
    /// Exit non-zero when the 99th-percentile cycle compute time exceeds this, ms.
    #[arg(long)]
    pub budget_ms: Option<f64>,
    /// The controller's layers.
    #[arg(long, default_value = "all", value_name = "LAYERS", help = controller::layers::selection::HELP)]
    pub layers: LayerSelection,
    /// Record every episode as MCAP (the map, the scan the controller decoded, the base's
    /// true pose, the target, the command before and after the layers, the state).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Link {
    /// In-memory byte queues.
    Memory,
    /// Pseudo-terminal pairs (raw 115200 8N1).
    Pty,
}

/// Runs the episodes and prints the report; fails on an unsafe episode or over the budget.
pub fn run(args: &RunArgs) -> Result<(), Box<dyn std::error::Error>> {
    let file = WeightsFile::read(&args.policy)?;
    let link = match args.link {
        Link::Memory => LinkKind::Memory,
        Link::Pty => LinkKind::Pty,
    };
    let layers = args.layers.config();
    let config = SilConfig { faults: args.faults, seed: args.seed, link, layers };
    let mut recording = super::recording(args.record.as_deref())?;
    let r = report::run(&file.policy()?, &args.maps, args.episodes, config, recording.as_mut())?;
    if let Some(recording) = recording {
        recording.finish()?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&r)?);
    } else {
        r.evaluation.lines().iter().for_each(|line| println!("{line}"));
        let t = &r.timing;
        println!(
            "cycle compute time over {} cycles: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms (period 200 ms, {} deadline misses)",
            t.cycles, t.p50_ms, t.p99_ms, t.max_ms, t.deadline_misses
        );
        println!(
            "safety stops {}, unsafe episodes {}; links corrupted {} and dropped {} bytes; controller rejected {} base bytes and {} scans",
            r.safety_stops,
            r.unsafe_episodes,
            r.corrupted_bytes,
            r.dropped_bytes,
            r.rejected_base_bytes,
            r.rejected_scans
        );
    }
    if r.unsafe_episodes > 0 {
        return Err("the base moved while a safety stop held".into());
    }
    if let Some(budget) = args.budget_ms
        && r.timing.p99_ms > budget
    {
        return Err(
            format!("p99 cycle time {:.3} ms exceeds the budget of {budget} ms", r.timing.p99_ms).into()
        );
    }
    Ok(())
}
