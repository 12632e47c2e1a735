//! Who controls the arm. One client at a time moves it (the others watch; anyone may STOP). A
//! page holds control while its event stream is open: the stream lost for a second (the tab
//! closed, the network gone) stops the arm and frees control. A script that never opens a
//! stream holds control for a while after its last command.

use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::{ApiError, Shared};

/// How long a page's event stream may be gone before the arm is stopped.
pub(crate) const STREAM_LOST: Duration = Duration::from_secs(1);

/// How long a client without an event stream keeps control after its last command.
pub(crate) const SCRIPT_LAPSE: Duration = Duration::from_secs(10);

#[derive(Default)]
struct Holder {
    /// The client in control.
    id: Option<String>,
    /// It has had an event stream open.
    had_stream: bool,
    /// Since when it has none open.
    lost_since: Option<Instant>,
    /// Its last command.
    last_seen: Option<Instant>,
    /// Event streams open, by client.
    streams: HashMap<String, usize>,
}

/// The arm's controller, shared by every request.
#[derive(Default)]
pub(crate) struct Control(Mutex<Holder>);

/// An open event stream; closed when dropped.
pub(crate) struct Stream {
    control: Arc<Control>,
    client: String,
}

impl Drop for Stream {
    fn drop(&mut self) {
        if let Ok(mut h) = self.control.0.lock() {
            let open = h.streams.entry(self.client.clone()).or_default();
            *open = open.saturating_sub(1);
            if *open == 0 {
                h.streams.remove(&self.client);
                if h.id.as_deref() == Some(&self.client) {
                    h.lost_since = Some(Instant::now());
                }
            }
        }
    }
}

impl Control {
    /// `client` controls the arm from now on, unless another does.
    pub(crate) fn claim(&self, client: &str) -> Result<(), ApiError> {
        let mut h = self
            .0
            .lock()
            .map_err(|_| ApiError::new(500, "the console stopped"))?;
        let now = Instant::now();
        if let Some(holder) = h.id.clone()
            && holder != client
        {
            let streaming = h.streams.get(&holder).is_some_and(|n| *n > 0);
            let lapsed = !streaming
                && if h.had_stream {
                    h.lost_since.is_some_and(|t| now - t >= STREAM_LOST)
                } else {
                    h.last_seen.is_none_or(|t| now - t >= SCRIPT_LAPSE)
                };
            if !lapsed {
                return Err(ApiError::new(
                    409,
                    &format!("another client ({holder}) controls the arm; you can watch, and STOP"),
                ));
            }
        }
        if h.id.as_deref() != Some(client) {
            h.id = Some(client.to_owned());
            h.had_stream = h.streams.get(client).is_some_and(|n| *n > 0);
            h.lost_since = None;
        }
        h.last_seen = Some(now);
        Ok(())
    }

    /// `client` gives control up (if it has it).
    pub(crate) fn release(&self, client: &str) {
        if let Ok(mut h) = self.0.lock()
            && h.id.as_deref() == Some(client)
        {
            h.id = None;
        }
    }

    /// The client in control.
    pub(crate) fn holder(&self) -> Option<String> {
        self.0.lock().ok()?.id.clone()
    }

    /// `client` opens an event stream.
    pub(crate) fn stream(self: &Arc<Self>, client: &str) -> Stream {
        if let Ok(mut h) = self.0.lock() {
            *h.streams.entry(client.to_owned()).or_default() += 1;
            if h.id.as_deref() == Some(client) {
                h.had_stream = true;
                h.lost_since = None;
            }
        }
        Stream {
            control: self.clone(),
            client: client.to_owned(),
        }
    }

    /// The holder whose page has been gone for [`STREAM_LOST`]: control freed, its id given.
    fn lost(&self) -> Option<String> {
        let mut h = self.0.lock().ok()?;
        let gone = h.had_stream && h.lost_since.is_some_and(|t| t.elapsed() >= STREAM_LOST);
        if gone {
            h.lost_since = None;
            h.had_stream = false;
            return h.id.take();
        }
        None
    }
}

/// Until the console ends: a controlling page gone stops the arm.
pub(crate) fn watch(shared: &Shared) {
    while !shared.shutdown.load(Ordering::SeqCst) {
        if let Some(client) = shared.control.lost() {
            shared.stop.store(true, Ordering::SeqCst);
            shared.published.say(format!(
                "the controlling page ({client}) went away: the arm stopped"
            ));
        }
        let holder = shared.control.holder();
        if shared.published.now().is_some_and(|s| s.control != holder) {
            shared.published.update(|s| s.control = holder);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
