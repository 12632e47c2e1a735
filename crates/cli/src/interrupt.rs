//! Ctrl-C (SIGINT) and SIGTERM while the arm moves: the first asks every move to stop where the
//! arm is (see `Arm::stop_on`); the command then writes what it has and exits 130. A second
//! one ends the process at once. On `signal-hook`'s flags: the handler only sets a flag, and
//! the stop itself runs on the command's own thread, which owns the link.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The flag the handlers set; made, and the handlers registered, once.
static ASKED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The exit status of a command stopped by a signal (128 + SIGINT's 2, as shells report it).
pub const STATUS: u8 = 130;

/// Catch SIGINT and SIGTERM from now on; the flag they set.
pub fn install() -> Arc<AtomicBool> {
    ASKED
        .get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            #[cfg(unix)]
            for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                // The shutdown first: it ends the process only once the flag is already set,
                // i.e. on the second signal. A failure leaves the default (the process ends).
                let _ = signal_hook::flag::register_conditional_shutdown(signal, STATUS.into(), flag.clone());
                let _ = signal_hook::flag::register(signal, flag.clone());
            }
            flag
        })
        .clone()
}

/// Whether a signal asked the command to stop.
pub fn asked() -> bool {
    ASKED.get().is_some_and(|f| f.load(Ordering::SeqCst))
}
