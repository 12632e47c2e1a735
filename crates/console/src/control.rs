//! Who controls the arm. One client at a time moves it (the others watch; anyone may STOP), and
//! control is a secret: `POST /api/control` issues one to the client that takes it, which sends
//! it as `X-Control` with every command. It is never published: the state names the holder by a
//! label only, so a watcher that reads the state learns nothing it could move the arm with.
//!
//! A page holds control while it reads its event stream: it opens `GET /api/events` with its
//! secret and acknowledges the events it has read (`POST /api/control/ack`). An event it has
//! not acknowledged a second after it was sent — the tab closed, frozen or throttled, the
//! network gone, a client that stopped reading whatever its socket's buffers still take — stops
//! the arm and frees control. A script that never opens a stream holds control for
//! [`SCRIPT_LAPSE`] after its last command.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::Shared;
use crate::error::ApiError;
use crate::gate::{random_hex, same_secret};

/// How long a page's event may go unacknowledged (or its stream be closed) before the arm is
/// stopped and control freed.
pub(crate) const STREAM_LOST: Duration = Duration::from_secs(1);

/// How long a client without an event stream keeps control after its last command.
pub(crate) const SCRIPT_LAPSE: Duration = Duration::from_secs(10);

/// Events kept to match acknowledgements against (at 50 a second, about ten seconds).
const SENT_KEPT: usize = 512;

/// The client in control.
struct Holder {
    secret: String,
    label: String,
    last_command: Instant,
    /// Event streams open with its secret.
    streams: usize,
    /// It has opened such a stream: a page, which must keep reading.
    page: bool,
    /// When its last stream closed.
    closed_at: Option<Instant>,
    /// Events sent on its streams, by id, with when.
    sent: VecDeque<(u64, Instant)>,
    /// When the newest event it acknowledged was sent.
    read_sent_at: Instant,
}

impl Holder {
    /// Why it no longer holds control, at `now`, if it does not.
    fn gone(&self, now: Instant) -> Option<&'static str> {
        if !self.page {
            return (now - self.last_command >= SCRIPT_LAPSE).then_some("lapsed");
        }
        let unread = now - self.read_sent_at >= STREAM_LOST;
        if self.streams == 0 && (unread || self.closed_at.is_some_and(|t| now - t >= STREAM_LOST)) {
            return Some("went away");
        }
        unread.then_some("stopped reading its events")
    }
}

/// What taking control gives.
pub(crate) struct Granted {
    /// The secret that goes with every command (`X-Control`).
    pub(crate) secret: String,
    /// How the state names the holder.
    pub(crate) holder: String,
}

/// The arm's controller, shared by every request.
#[derive(Default)]
pub(crate) struct Control {
    holder: Mutex<Option<Holder>>,
    /// Numbers the holders' labels and the events.
    counter: AtomicU64,
}

impl Control {
    fn lock(&self) -> Result<MutexGuard<'_, Option<Holder>>, ApiError> {
        self.holder.lock().map_err(|_| ApiError::Stopped)
    }

    /// The holder if `presented` is its secret.
    fn mine<'h>(holder: &'h mut Option<Holder>, presented: Option<&str>) -> Option<&'h mut Holder> {
        let h = holder.as_mut()?;
        presented.is_some_and(|p| same_secret(p, &h.secret)).then_some(h)
    }

    /// Control for the client presenting `presented` (its own again, when it holds it), unless
    /// another holds it; `name` (letters, digits, `-`) begins its label.
    pub(crate) fn take(&self, presented: Option<&str>, name: Option<&str>) -> Result<Granted, ApiError> {
        let mut holder = self.lock()?;
        let now = Instant::now();
        if let Some(h) = Self::mine(&mut holder, presented) {
            h.last_command = now;
            return Ok(Granted {
                secret: h.secret.clone(),
                holder: h.label.clone(),
            });
        }
        if let Some(h) = holder.as_ref()
            && h.gone(now).is_none()
        {
            return Err(ApiError::NotInControl {
                holder: Some(h.label.clone()),
            });
        }
        let secret = random_hex(16).map_err(|_| ApiError::Stopped)?;
        let name: String = name
            .unwrap_or("client")
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
            .take(24)
            .collect();
        let n = self.counter.fetch_add(1, Ordering::SeqCst) + 1;
        let label = format!("{}-{n}", if name.is_empty() { "client" } else { &name });
        *holder = Some(Holder {
            secret: secret.clone(),
            label: label.clone(),
            last_command: now,
            streams: 0,
            page: false,
            closed_at: None,
            sent: VecDeque::new(),
            read_sent_at: now,
        });
        Ok(Granted {
            secret,
            holder: label,
        })
    }

    /// Whether `presented` is the controller's secret (its command counts as it being there).
    pub(crate) fn check(&self, presented: Option<&str>) -> Result<(), ApiError> {
        let mut holder = self.lock()?;
        if let Some(h) = Self::mine(&mut holder, presented) {
            h.last_command = Instant::now();
            return Ok(());
        }
        let now = Instant::now();
        Err(ApiError::NotInControl {
            holder: holder
                .as_ref()
                .filter(|h| h.gone(now).is_none())
                .map(|h| h.label.clone()),
        })
    }

    /// The controller gives control up.
    pub(crate) fn release(&self, presented: Option<&str>) -> Result<(), ApiError> {
        self.check(presented)?;
        *self.lock()? = None;
        Ok(())
    }

    /// The holder's label.
    pub(crate) fn holder(&self) -> Option<String> {
        Some(self.holder.lock().ok()?.as_ref()?.label.clone())
    }

    /// An event stream, the controller's when `presented` is its secret.
    pub(crate) fn stream(self: &Arc<Self>, presented: Option<&str>) -> Stream {
        let mut bound = None;
        if let Ok(mut holder) = self.holder.lock()
            && let Some(h) = Self::mine(&mut holder, presented)
        {
            h.streams += 1;
            if !h.page {
                // Its first stream: the first event is waited for from now.
                h.page = true;
                h.read_sent_at = Instant::now();
            }
            h.closed_at = None;
            bound = Some(h.secret.clone());
        }
        Stream {
            control: self.clone(),
            bound,
        }
    }

    /// The controller has read every event up to `id`.
    pub(crate) fn ack(&self, presented: Option<&str>, id: u64) -> Result<(), ApiError> {
        let mut holder = self.lock()?;
        let Some(h) = Self::mine(&mut holder, presented) else {
            drop(holder);
            return self.check(presented);
        };
        // The newest event at or before `id` that its streams were sent: an id never sent
        // acknowledges nothing.
        if let Some(&(_, at)) = h.sent.iter().rev().find(|(sent, _)| *sent <= id)
            && at > h.read_sent_at
        {
            h.read_sent_at = at;
        }
        h.last_command = Instant::now();
        Ok(())
    }

    /// The holder that is gone, freed: its label and why, when it was a page (its arm must
    /// stop); a script's lapsed control is freed quietly.
    fn lost(&self) -> Option<(String, &'static str)> {
        let mut holder = self.holder.lock().ok()?;
        let why = holder.as_ref()?.gone(Instant::now())?;
        let gone = holder.take()?;
        gone.page.then_some((gone.label, why))
    }
}

/// An open event stream; closed when dropped.
pub(crate) struct Stream {
    control: Arc<Control>,
    /// The controller's secret, when it is the controller's stream.
    bound: Option<String>,
}

impl Stream {
    /// The id of the event about to be sent on it (recorded, on the controller's stream, for
    /// its acknowledgement).
    pub(crate) fn next_event(&self) -> u64 {
        let id = self.control.counter.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(secret) = &self.bound
            && let Ok(mut holder) = self.control.holder.lock()
            && let Some(h) = Control::mine(&mut holder, Some(secret))
        {
            h.sent.push_back((id, Instant::now()));
            if h.sent.len() > SENT_KEPT {
                h.sent.pop_front();
            }
        }
        id
    }
}

impl Drop for Stream {
    fn drop(&mut self) {
        if let Some(secret) = &self.bound
            && let Ok(mut holder) = self.control.holder.lock()
            && let Some(h) = Control::mine(&mut holder, Some(secret))
        {
            h.streams = h.streams.saturating_sub(1);
            if h.streams == 0 {
                h.closed_at = Some(Instant::now());
            }
        }
    }
}

/// Until the console ends: a controlling page gone (or no longer reading) stops the arm.
pub(crate) fn watch(shared: &Shared) {
    while !shared.shutdown.load(Ordering::SeqCst) {
        if let Some((client, why)) = shared.control.lost() {
            shared.stop.store(true, Ordering::SeqCst);
            shared
                .published
                .say(format!("the controlling page ({client}) {why}: the arm stopped"));
        }
        let holder = shared.control.holder();
        if shared.published.now().is_some_and(|s| s.control != holder) {
            shared.published.update(|s| s.control = holder);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_is_a_secret_only_its_holder_has() {
        let control = Arc::new(Control::default());
        let a = control.take(None, Some("page")).unwrap();
        assert_eq!(a.secret.len(), 32);
        assert!(a.holder.starts_with("page-"), "{}", a.holder);
        control.check(Some(&a.secret)).unwrap();
        // The label the state publishes moves nothing; nor does a guess.
        for wrong in [None, Some(a.holder.as_str()), Some("0".repeat(32).as_str())] {
            assert!(matches!(
                control.check(wrong),
                Err(ApiError::NotInControl { holder: Some(_) })
            ));
            assert!(control.take(wrong, None).is_err());
        }
        // Taking it again gives the holder its own secret back.
        assert_eq!(control.take(Some(&a.secret), None).unwrap().secret, a.secret);
        control.release(Some(&a.secret)).unwrap();
        let b = control.take(None, None).unwrap();
        assert_ne!(b.secret, a.secret);
        assert!(control.check(Some(&a.secret)).is_err());
    }

    #[test]
    fn a_stream_without_the_secret_holds_nothing_and_unacknowledged_events_lose_control() {
        let control = Arc::new(Control::default());
        let a = control.take(None, None).unwrap();
        let watcher = control.stream(None);
        let mine = control.stream(Some(&a.secret));
        let first = mine.next_event();
        watcher.next_event();
        control.ack(Some(&a.secret), first).unwrap();
        assert!(control.lost().is_none());
        // An event read half a second later keeps it; then events go on, none acknowledged.
        std::thread::sleep(Duration::from_millis(500));
        let later = mine.next_event();
        control.ack(Some(&a.secret), later).unwrap();
        std::thread::sleep(Duration::from_millis(700));
        mine.next_event();
        assert!(control.lost().is_none(), "the last event read was sent 0.7 s ago");
        std::thread::sleep(Duration::from_millis(400));
        let (who, why) = control.lost().expect("lost");
        assert_eq!(who, a.holder);
        assert!(why.contains("reading"), "{why}");
        assert!(control.holder().is_none());
        // An acknowledgement of an event never sent counts for nothing.
        let b = control.take(None, None).unwrap();
        let s = control.stream(Some(&b.secret));
        control.ack(Some(&b.secret), 1 << 40).unwrap();
        std::thread::sleep(Duration::from_millis(1100));
        assert!(control.lost().is_some());
        drop(s);
    }

    #[test]
    fn a_closed_stream_frees_control_after_a_second() {
        let control = Arc::new(Control::default());
        let a = control.take(None, None).unwrap();
        let s = control.stream(Some(&a.secret));
        let id = s.next_event();
        control.ack(Some(&a.secret), id).unwrap();
        drop(s);
        std::thread::sleep(Duration::from_millis(500));
        assert!(control.lost().is_none());
        // Another client cannot take it yet.
        assert!(control.take(None, None).is_err());
        std::thread::sleep(Duration::from_millis(600));
        assert!(control.take(None, None).is_ok());
    }
}
