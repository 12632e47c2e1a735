//! The connections open, what each is doing, and which of them makes way for a new one.
//!
//! A connection that is only waiting (for a request's head, between requests, for a body or
//! for its turn at a handler) holds nothing but a slot: when every slot is taken, the oldest
//! such connection of the address that holds the most is closed so the new one is served. A
//! connection whose request is being handled, or whose reply streams, is never closed for
//! another; streams are capped per address and in all, so slots always remain for a request
//! such as STOP, whatever other clients hold open or trickle in.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use tokio::sync::Notify;

/// What a connection is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Waiting: for a request, its body, or its turn. It may be closed for a newcomer.
    Waiting,
    /// Its request is with a handler.
    Handling,
    /// Its reply streams.
    Streaming,
}

/// One open connection.
pub(crate) struct Conn {
    id: u64,
    peer: IpAddr,
    /// Told when the connection must close to make way.
    evicted: Notify,
}

impl Conn {
    /// Until this connection is asked to make way.
    pub(crate) async fn evicted(&self) {
        self.evicted.notified().await;
    }
}

struct Entry {
    conn: Arc<Conn>,
    phase: Phase,
    /// Since when it is in its phase.
    since: Instant,
}

#[derive(Default)]
struct Inner {
    open: HashMap<u64, Entry>,
    streams: HashMap<IpAddr, usize>,
    next_id: u64,
}

/// Every connection of a server.
pub(crate) struct Registry {
    inner: Mutex<Inner>,
    max_connections: usize,
    max_streams: usize,
    max_streams_per_addr: usize,
}

impl Registry {
    pub(crate) fn new(max_connections: usize, max_streams: usize, max_streams_per_addr: usize) -> Registry {
        Registry {
            inner: Mutex::default(),
            max_connections: max_connections.max(1),
            max_streams,
            max_streams_per_addr,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        // Nothing holding the lock panics; a poisoned map is still a whole one.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// A slot for a connection from `peer`: a free one, or one a waiting connection gives up
    /// (the oldest of the address with the most open); `None` when every slot is busy.
    pub(crate) fn admit(&self, peer: IpAddr) -> Option<Arc<Conn>> {
        let mut inner = self.lock();
        if inner.open.len() >= self.max_connections {
            let victim = Self::victim(&inner)?;
            if let Some(gone) = inner.open.remove(&victim) {
                gone.conn.evicted.notify_one();
            }
        }
        let id = inner.next_id;
        inner.next_id += 1;
        let conn = Arc::new(Conn {
            id,
            peer,
            evicted: Notify::new(),
        });
        inner.open.insert(
            id,
            Entry {
                conn: conn.clone(),
                phase: Phase::Waiting,
                since: Instant::now(),
            },
        );
        Some(conn)
    }

    /// The waiting connection to close for a newcomer.
    fn victim(inner: &Inner) -> Option<u64> {
        let mut per_addr: HashMap<IpAddr, usize> = HashMap::new();
        for e in inner.open.values() {
            *per_addr.entry(e.conn.peer).or_default() += 1;
        }
        inner
            .open
            .values()
            .filter(|e| e.phase == Phase::Waiting)
            // The address holding the most first, then the longest waiting.
            .max_by(|a, b| {
                let (na, nb) = (per_addr[&a.conn.peer], per_addr[&b.conn.peer]);
                na.cmp(&nb).then(b.since.cmp(&a.since))
            })
            .map(|e| e.conn.id)
    }

    /// `conn` is now in `phase`.
    pub(crate) fn set(&self, conn: &Conn, phase: Phase) {
        if let Some(e) = self.lock().open.get_mut(&conn.id)
            && e.phase != phase
        {
            e.phase = phase;
            e.since = Instant::now();
        }
    }

    /// `conn` has closed.
    pub(crate) fn leave(&self, conn: &Conn) {
        self.lock().open.remove(&conn.id);
    }

    /// A stream for `conn`, unless its address (or the server) has as many open as it may.
    pub(crate) fn open_stream(self: &Arc<Self>, conn: &Arc<Conn>) -> Option<StreamSlot> {
        let mut inner = self.lock();
        let total: usize = inner.streams.values().sum();
        let mine = inner.streams.get(&conn.peer).copied().unwrap_or(0);
        if total >= self.max_streams || mine >= self.max_streams_per_addr {
            return None;
        }
        *inner.streams.entry(conn.peer).or_default() += 1;
        if let Some(e) = inner.open.get_mut(&conn.id) {
            e.phase = Phase::Streaming;
            e.since = Instant::now();
        }
        Some(StreamSlot {
            registry: self.clone(),
            conn: conn.clone(),
        })
    }

    /// Whether `conn` streams now.
    pub(crate) fn streaming(&self, conn: &Conn) -> bool {
        self.lock()
            .open
            .get(&conn.id)
            .is_some_and(|e| e.phase == Phase::Streaming)
    }
}

/// A stream's place in its address's count; given back when dropped (the stream ended).
pub(crate) struct StreamSlot {
    registry: Arc<Registry>,
    conn: Arc<Conn>,
}

impl Drop for StreamSlot {
    fn drop(&mut self) {
        let mut inner = self.registry.lock();
        if let Some(n) = inner.streams.get_mut(&self.conn.peer) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                inner.streams.remove(&self.conn.peer);
            }
        }
        if let Some(e) = inner.open.get_mut(&self.conn.id) {
            e.phase = Phase::Waiting;
            e.since = Instant::now();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(last: u8) -> IpAddr {
        IpAddr::from([10, 0, 0, last])
    }

    #[test]
    fn past_the_cap_the_oldest_waiting_connection_of_the_busiest_address_makes_way() {
        let r = Arc::new(Registry::new(4, 8, 8));
        let a1 = r.admit(ip(1)).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let b1 = r.admit(ip(2)).unwrap();
        let b2 = r.admit(ip(2)).unwrap();
        let b3 = r.admit(ip(2)).unwrap();
        r.set(&b1, Phase::Handling);
        // Full: the newcomer takes the slot of b2 (address 2 holds three; b1 is busy).
        let c = r.admit(ip(3)).unwrap();
        let open: Vec<u64> = r.lock().open.keys().copied().collect();
        assert!(!open.contains(&b2.id), "{open:?}");
        for kept in [&a1, &b1, &b3, &c] {
            assert!(open.contains(&kept.id), "{open:?}");
        }
        // Only busy ones left: a newcomer is refused.
        for conn in [&a1, &b3, &c] {
            r.set(conn, Phase::Handling);
        }
        assert!(r.admit(ip(4)).is_none());
        r.leave(&a1);
        assert!(r.admit(ip(4)).is_some());
    }

    #[test]
    fn streams_are_capped_per_address_and_in_all_and_their_slots_come_back() {
        let r = Arc::new(Registry::new(100, 3, 2));
        let a: Vec<_> = (0..3).map(|_| r.admit(ip(1)).unwrap()).collect();
        let b = r.admit(ip(2)).unwrap();
        let s1 = r.open_stream(&a[0]).unwrap();
        let _s2 = r.open_stream(&a[1]).unwrap();
        assert!(r.open_stream(&a[2]).is_none(), "two an address");
        assert!(r.streaming(&a[0]));
        let _s3 = r.open_stream(&b).unwrap();
        let c = r.admit(ip(3)).unwrap();
        assert!(r.open_stream(&c).is_none(), "three in all");
        drop(s1);
        assert!(!r.streaming(&a[0]));
        assert!(r.open_stream(&a[2]).is_some());
    }
}
