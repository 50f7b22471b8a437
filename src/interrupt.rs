//! Ctrl-C and SIGTERM as a request the run loop polls between steps: the current step
//! finishes, a checkpoint and `summary.json` (status `interrupted`) are written, and the CLI
//! exits 130 (SIGINT) or 143 (SIGTERM). A second signal ends the process at once.
//!
//! `signal-hook` rather than `ctrlc`: it tells SIGINT from SIGTERM (two exit codes) and sets
//! a static atomic from the handler, with no helper thread.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicUsize = AtomicUsize::new(0);

/// Install the handlers (once per process; later calls do nothing more).
pub fn watch() -> std::io::Result<()> {
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        for sig in [SIGINT, SIGTERM] {
            // The shutdown goes first: it fires only when a request is already pending.
            flag::register_conditional_shutdown(sig, 128 + sig, &REQUESTED)?;
            flag::register_usize(sig, &SIGNAL, sig as usize)?;
            flag::register(sig, &REQUESTED)?;
        }
    }
    Ok(())
}

/// Whether a stop was requested.
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}

/// The exit code for the signal received: 128 + its number (130 SIGINT, 143 SIGTERM).
pub fn exit_code() -> u8 {
    (128 + SIGNAL.load(Ordering::SeqCst).min(127)) as u8
}
