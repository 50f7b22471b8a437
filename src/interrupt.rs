//! Ctrl-C and SIGTERM as a request the run loop polls between steps: the current step
//! finishes, a checkpoint and `summary.json` (status `interrupted`) are written, and the CLI
//! exits 130 (SIGINT) or 143 (SIGTERM). A second signal ends the process at once, unless it
//! comes within [`REPEAT_NS`] of the first: then it is the same request delivered twice, as
//! GNU `timeout` does (it signals its child, then its own process group, child included),
//! and ending at once there would lose the checkpoint of every run a batch script stops so.
//!
//! `signal-hook` rather than `ctrlc`: it tells SIGINT from SIGTERM (two exit codes) and sets
//! a static atomic from the handler, with no helper thread.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicUsize = AtomicUsize::new(0);
/// When the first signal came (monotonic clock, ns; 0: none yet).
static FIRST_NS: AtomicU64 = AtomicU64::new(0);

/// A signal this soon after the first is a repeat of it, not a second Ctrl-C (half a second:
/// far longer than a program takes to signal a process and then its group, and shorter than
/// a person takes to decide that the run is not stopping).
pub const REPEAT_NS: u64 = 500_000_000;

/// The monotonic clock in ns (`clock_gettime` is async-signal-safe).
#[cfg(unix)]
fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec to write. CLOCK_MONOTONIC always exists on Linux and
    // the BSDs; were the call to fail, every signal would read as a repeat of the first (the
    // run still stops after its step, only a second Ctrl-C would not cut it short).
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    (ts.tv_sec as u64)
        .wrapping_mul(1_000_000_000)
        .wrapping_add(ts.tv_nsec as u64)
}

/// What a signal does: the first sets the request, a repeat within [`REPEAT_NS`] does
/// nothing, a later one ends the process with 128 + its number. Only atomics, the clock and
/// `_exit`: all async-signal-safe.
#[cfg(unix)]
fn on_signal(sig: i32) {
    let now = monotonic_ns().max(1);
    if REQUESTED.load(Ordering::SeqCst) {
        let first = FIRST_NS.load(Ordering::SeqCst);
        if now.saturating_sub(first) > REPEAT_NS {
            signal_hook::low_level::exit(128 + sig);
        }
        return;
    }
    FIRST_NS.store(now, Ordering::SeqCst);
    SIGNAL.store(sig as usize, Ordering::SeqCst);
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Install the handlers (once per process; later calls do nothing more).
pub fn watch() -> std::io::Result<()> {
    static INSTALLED: AtomicBool = AtomicBool::new(false);
    if INSTALLED.swap(true, Ordering::SeqCst) {
        return Ok(());
    }
    #[cfg(unix)]
    {
        use signal_hook::consts::{SIGINT, SIGTERM};
        for sig in [SIGINT, SIGTERM] {
            // SAFETY: `on_signal` does only async-signal-safe work (its doc).
            unsafe { signal_hook::low_level::register(sig, move || on_signal(sig))? };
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
