//! Stopping a long run cleanly: SIGTERM (`scancel`, a shutdown), SIGINT (Ctrl-C) and SIGUSR1
//! (Slurm's `--signal` warning before the time limit) set a flag that the training loop reads
//! after each iteration, so the run ends with a checkpoint instead of losing the iterations
//! since the last one.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// A flag that these signals set. A second Ctrl-C ends the process at once, so an impatient
/// user is never stuck; a second SIGTERM does not, because Slurm's `scancel` signals every
/// process of a job and the batch script forwards the signal once more.
pub fn on_signals() -> std::io::Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
    let stop = Arc::new(AtomicBool::new(false));
    // Registered first, so it acts only once the flag is already set.
    signal_hook::flag::register_conditional_shutdown(SIGINT, 130, stop.clone())?;
    for signal in [SIGINT, SIGTERM, SIGUSR1] {
        signal_hook::flag::register(signal, stop.clone())?;
    }
    Ok(stop)
}
