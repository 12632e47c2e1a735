//! Ctrl-C (SIGINT) and SIGTERM at the bench: the first asks every move to stop where the arm is
//! (the flag [`open_arm`](crate::open_arm) takes); the job then reports what it has. A second
//! one ends the process at once. On `signal-hook`'s flags: the handler only sets a flag, and the
//! stop itself runs on the job's own thread, which owns the link.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The flag the handlers set; made, and the handlers registered, once.
static ASKED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The exit status of a process stopped by a signal (128 + SIGINT's 2, as shells report it).
pub const STOPPED_STATUS: u8 = 130;

/// Catch SIGINT and SIGTERM from now on; the flag they set.
pub fn stop_on_signals() -> Arc<AtomicBool> {
    ASKED
        .get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            #[cfg(unix)]
            for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                // The shutdown first: it ends the process only once the flag is already set,
                // i.e. on the second signal. A failure leaves the default (the process ends).
                let _ = signal_hook::flag::register_conditional_shutdown(
                    signal,
                    STOPPED_STATUS.into(),
                    flag.clone(),
                );
                let _ = signal_hook::flag::register(signal, flag.clone());
            }
            flag
        })
        .clone()
}

/// Whether a signal asked the job to stop.
pub fn signalled() -> bool {
    ASKED.get().is_some_and(|f| f.load(Ordering::SeqCst))
}
