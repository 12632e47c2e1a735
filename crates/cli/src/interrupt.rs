//! Ctrl-C (SIGINT) and SIGTERM while the arm moves: the first asks every move to stop where the
//! arm is (see `Arm::stop_on`); the command then writes what it has and exits 130. A second
//! one ends the process at once. Written on `sigaction` (nix) because the handler must only set
//! a flag: the stop itself runs on the command's own thread, which owns the link.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The flag the handler sets; made before the handler is installed, never replaced.
static ASKED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The exit status of a command stopped by a signal (128 + SIGINT's 2, as shells report it).
pub const STATUS: u8 = 130;

#[cfg(unix)]
extern "C" fn on_signal(_: nix::libc::c_int) {
    if let Some(flag) = ASKED.get()
        && flag.swap(true, Ordering::SeqCst)
    {
        // The second signal: the user means it. `_exit` is async-signal-safe; `exit` is not.
        // SAFETY: ends the process; nothing after it runs.
        unsafe { nix::libc::_exit(STATUS as nix::libc::c_int) }
    }
}

/// Catch SIGINT and SIGTERM from now on; the flag they set.
pub fn install() -> Arc<AtomicBool> {
    let flag = ASKED.get_or_init(|| Arc::new(AtomicBool::new(false))).clone();
    #[cfg(unix)]
    {
        use nix::sys::signal::{SaFlags, SigAction, SigHandler, SigSet, Signal, sigaction};
        let action = SigAction::new(
            SigHandler::Handler(on_signal),
            SaFlags::SA_RESTART,
            SigSet::empty(),
        );
        for signal in [Signal::SIGINT, Signal::SIGTERM] {
            // SAFETY: the handler only reads a set-once static and swaps an atomic (or calls
            // `_exit`): async-signal-safe. A failure leaves the default (the process ends).
            let _ = unsafe { sigaction(signal, &action) };
        }
    }
    flag
}

/// Whether a signal asked the command to stop.
pub fn asked() -> bool {
    ASKED.get().is_some_and(|f| f.load(Ordering::SeqCst))
}
