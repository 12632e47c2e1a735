//! Time as the link and the arm see it: the wall clock on hardware, a virtual clock in the
//! simulator so a minute of arm time passes in milliseconds.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A source of time that can also wait.
pub trait Clock: Send + Sync {
    /// Time since the clock's epoch.
    fn now(&self) -> Duration;
    /// Wait until `t` (returns at once when it has passed).
    fn sleep_until(&self, t: Duration);
}

/// A clock shared between the arm, its link and a simulator.
pub type SharedClock = Arc<dyn Clock>;

/// Real time from the moment of creation.
#[derive(Debug, Clone, Copy)]
pub struct WallClock {
    epoch: Instant,
}

impl WallClock {
    /// A clock reading from now.
    pub fn new() -> Self {
        WallClock {
            epoch: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }

    fn sleep_until(&self, t: Duration) {
        let now = self.now();
        if t > now {
            std::thread::sleep(t - now);
        }
    }
}

/// Time that moves only when someone waits: `sleep_until` jumps straight to the deadline.
/// With one driver (the control loop) this makes a simulated run exact and fast.
#[derive(Debug, Default)]
pub struct VirtualClock {
    nanos: AtomicU64,
    /// Pace to the wall clock: waits also sleep for real (`--realtime`).
    realtime: std::sync::atomic::AtomicBool,
}

impl VirtualClock {
    /// A clock at zero.
    pub fn new() -> Self {
        Self::default()
    }

    /// Make waits take real time too, so a run can be watched.
    pub fn set_realtime(&self, on: bool) {
        self.realtime.store(on, Ordering::SeqCst);
    }

    /// Move time forward by `by`.
    pub fn advance(&self, by: Duration) {
        self.nanos.fetch_add(by.as_nanos() as u64, Ordering::SeqCst);
    }
}

impl Clock for VirtualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::SeqCst))
    }

    fn sleep_until(&self, t: Duration) {
        let before = self.nanos.fetch_max(t.as_nanos() as u64, Ordering::SeqCst);
        if self.realtime.load(Ordering::Relaxed) && (t.as_nanos() as u64) > before {
            std::thread::sleep(Duration::from_nanos(t.as_nanos() as u64 - before));
        }
    }
}
