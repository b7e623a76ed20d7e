//! SIGINT / SIGTERM: a run (or `hotbed cosim`) in its stepping loop stops at the next macro
//! step, writes a final checkpoint and its outputs and exits non-zero; a macro step still
//! running [`STOP_GRACE`] after the signal is cut short by its units (hotbed's gas and DEM
//! poll [`fmi2_shell::stop`], in process and inside the FMUs the master loaded), which end the
//! step with an error naming the signal; a bed being settled or fluidised stops at its
//! next step with a checkpoint beside the bed cache; anywhere else (exporting) the temporary
//! folders this process made are removed and the process exits at once.
//!
//! [`install`] is called by the CLI only: a library user keeps their own signal handling.
//! Temporary folders are [`TempDir`]s: unpredictable names (the `tempfile` crate), removed on
//! drop (every error path) and by the signal watcher.

use std::sync::atomic::{AtomicI32, AtomicUsize, Ordering};

/// How long a step running when the first signal arrives may go on before its units are asked
/// to end it at once ([`fmi2_shell::stop`]): steps shorter than this end as they would (the
/// loop then stops at the next macro step with its checkpoint); a longer one (an fmi2DoStep
/// of a million internal steps) ends with an error about this long after the signal.
pub const STOP_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// The signal received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// How many stepping loops poll [`requested`] (then a signal stops them at the next step):
/// a count, since a run's loop may hold a guard while a bed is prepared inside it.
static POLLED: AtomicUsize = AtomicUsize::new(0);

/// Install the SIGINT/SIGTERM watcher (idempotent enough: call once, from `main`).
pub fn install() -> std::io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("hotbed-signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                let first = SIGNAL.swap(sig, Ordering::SeqCst) == 0;
                if first && POLLED.load(Ordering::SeqCst) > 0 {
                    eprintln!(
                        "hotbed: {} received: stopping after this step (a run writes a final \
                         checkpoint and its outputs; a step still running in {} s is cut short; \
                         send it again to stop at once)",
                        name(sig),
                        STOP_GRACE.as_secs()
                    );
                    // A step still running after the grace is cut short (the units poll
                    // the flag in their internal loops): the loop sees an error, not a hang.
                    let _ = std::thread::Builder::new()
                        .name("hotbed-stop-grace".into())
                        .spawn(move || {
                            std::thread::sleep(STOP_GRACE);
                            fmi2_shell::stop::raise(sig);
                        });
                    continue;
                }
                fmi2_master::tempdir::remove_all();
                eprintln!("hotbed: {} received: stopped", name(sig));
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}

/// The signal that asked the run to stop, if any.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The name of the signal received, if any (a [`crate::dem::bed::StageCheckpoints::signal`]).
pub fn requested_name() -> Option<&'static str> {
    requested().map(name)
}

/// Name of a signal number.
pub fn name(sig: i32) -> &'static str {
    match sig {
        signal_hook::consts::SIGINT => "SIGINT",
        signal_hook::consts::SIGTERM => "SIGTERM",
        _ => "signal",
    }
}

/// While alive, a signal stops the stepping loop gracefully instead of the process.
pub struct PollGuard(());

impl PollGuard {
    pub fn new() -> PollGuard {
        POLLED.fetch_add(1, Ordering::SeqCst);
        PollGuard(())
    }
}

impl Default for PollGuard {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for PollGuard {
    fn drop(&mut self) {
        POLLED.fetch_sub(1, Ordering::SeqCst);
    }
}

pub use fmi2_master::tempdir::{sweep_dead_temp, temp_prefix, TempDir};
