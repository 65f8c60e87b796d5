//! Who a link talks to, and how much each sender may say. Sans-IO (times passed in), used by
//! [`super::transport`].
//!
//! * [`Peers`]: PX4 answers only the last sender of a link, so a second client on the same
//!   port (or a flood) steals the first one's telemetry. Here every recent sender of MAVLink
//!   bytes is a peer and gets every frame, up to [`MAX_PEERS`]; until one is heard, frames go to
//!   the configured remote.
//! * [`RateLimit`]: a token bucket per sender, so one flooding client cannot crowd out the
//!   others; beyond the budget its datagrams are dropped and counted.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// Peers per link; the least recently heard goes first.
pub const MAX_PEERS: usize = 8;
/// A peer silent this long is dropped.
pub const PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// Datagrams per second one sender may send on one link, sustained, and in a burst. A GCS sends
/// tens per second; a mission or parameter transfer a few hundred in a burst.
pub const PEER_RATE_HZ: f64 = 1000.0;
pub const PEER_BURST: f64 = 500.0;
/// Senders tracked by the rate limiter per link; the least recent is forgotten.
const MAX_TRACKED: usize = 64;

/// Whether a datagram starts like a MAVLink frame (v2 0xFD or v1 0xFE): only those make their
/// sender a peer, so random noise does not get telemetry.
pub fn looks_like_mavlink(bytes: &[u8]) -> bool {
    matches!(bytes.first(), Some(0xFD | 0xFE))
}

#[derive(Clone, Debug)]
pub struct Peers {
    fallback: SocketAddr,
    heard: Vec<(SocketAddr, Instant)>,
}

impl Peers {
    pub fn new(fallback: SocketAddr) -> Peers {
        Peers {
            fallback,
            heard: Vec::new(),
        }
    }

    /// Records a datagram from `from`; returns true if it is a new peer.
    pub fn heard(&mut self, from: SocketAddr, now: Instant) -> bool {
        if let Some(p) = self.heard.iter_mut().find(|p| p.0 == from) {
            p.1 = now;
            return false;
        }
        if self.heard.len() >= MAX_PEERS
            && let Some(oldest) = (0..self.heard.len()).min_by_key(|&i| self.heard[i].1)
        {
            self.heard.swap_remove(oldest);
        }
        self.heard.push((from, now));
        true
    }

    /// Where a frame goes now: every peer heard within [`PEER_TIMEOUT`], or the configured
    /// remote if there is none.
    /// Called once per frame sent, so it allocates nothing.
    pub fn targets(&mut self, now: Instant) -> impl Iterator<Item = SocketAddr> + '_ {
        self.heard
            .retain(|p| now.saturating_duration_since(p.1) < PEER_TIMEOUT);
        let fallback = self.heard.is_empty().then_some(self.fallback);
        self.heard.iter().map(|p| p.0).chain(fallback)
    }
}

#[derive(Clone, Debug)]
struct Bucket {
    from: SocketAddr,
    tokens: f64,
    at: Instant,
}

#[derive(Clone, Debug)]
pub struct RateLimit {
    rate_hz: f64,
    burst: f64,
    buckets: Vec<Bucket>,
}

impl Default for RateLimit {
    fn default() -> Self {
        RateLimit::new(PEER_RATE_HZ, PEER_BURST)
    }
}

impl RateLimit {
    pub fn new(rate_hz: f64, burst: f64) -> RateLimit {
        RateLimit {
            rate_hz,
            burst,
            buckets: Vec::new(),
        }
    }

    /// Whether a datagram from `from` at `now` is within its sender's budget.
    pub fn allow(&mut self, from: SocketAddr, now: Instant) -> bool {
        let i = match self.buckets.iter().position(|b| b.from == from) {
            Some(i) => i,
            None => {
                if self.buckets.len() >= MAX_TRACKED
                    && let Some(oldest) =
                        (0..self.buckets.len()).min_by_key(|&i| self.buckets[i].at)
                {
                    self.buckets.swap_remove(oldest);
                }
                self.buckets.push(Bucket {
                    from,
                    tokens: self.burst,
                    at: now,
                });
                self.buckets.len() - 1
            }
        };
        let b = &mut self.buckets[i];
        let dt = now.saturating_duration_since(b.at).as_secs_f64();
        b.tokens = (b.tokens + dt * self.rate_hz).min(self.burst);
        b.at = now;
        if b.tokens >= 1.0 {
            b.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from(([127, 0, 0, 1], port))
    }

    #[test]
    fn frames_go_to_the_remote_until_someone_speaks_then_to_every_recent_peer() {
        let t0 = Instant::now();
        let mut p = Peers::new(addr(14550));
        assert_eq!(p.targets(t0).collect::<Vec<_>>(), vec![addr(14550)]);
        assert!(p.heard(addr(1), t0));
        assert!(!p.heard(addr(1), t0));
        assert!(p.heard(addr(2), t0 + Duration::from_secs(5)));
        assert_eq!(
            p.targets(t0 + Duration::from_secs(6)).collect::<Vec<_>>(),
            vec![addr(1), addr(2)]
        );
        // addr(1) silent for 10 s: dropped; addr(2) stays.
        assert_eq!(
            p.targets(t0 + Duration::from_secs(11)).collect::<Vec<_>>(),
            vec![addr(2)]
        );
        assert_eq!(
            p.targets(t0 + Duration::from_secs(16)).collect::<Vec<_>>(),
            vec![addr(14550)]
        );
    }

    #[test]
    fn a_ninth_peer_replaces_the_least_recent() {
        let t0 = Instant::now();
        let mut p = Peers::new(addr(14550));
        for k in 0..MAX_PEERS as u16 {
            p.heard(addr(100 + k), t0 + Duration::from_millis(k as u64));
        }
        p.heard(addr(100), t0 + Duration::from_millis(50));
        p.heard(addr(999), t0 + Duration::from_millis(60));
        let t = p
            .targets(t0 + Duration::from_millis(70))
            .collect::<Vec<_>>();
        assert_eq!(t.len(), MAX_PEERS);
        assert!(t.contains(&addr(999)) && t.contains(&addr(100)));
        assert!(!t.contains(&addr(101)), "the least recently heard went");
    }

    #[test]
    fn a_sender_gets_its_burst_then_its_rate() {
        let t0 = Instant::now();
        let mut r = RateLimit::new(1000.0, 500.0);
        let allowed = (0..2000).filter(|_| r.allow(addr(1), t0)).count();
        assert_eq!(allowed, 500);
        // Another sender has its own budget.
        assert!(r.allow(addr(2), t0));
        // 0.1 s later: 100 more for the first.
        let t1 = t0 + Duration::from_millis(100);
        let allowed = (0..2000).filter(|_| r.allow(addr(1), t1)).count();
        assert_eq!(allowed, 100);
    }

    #[test]
    fn only_mavlink_magic_makes_a_peer() {
        assert!(looks_like_mavlink(&[0xFD, 9]));
        assert!(looks_like_mavlink(&[0xFE]));
        assert!(!looks_like_mavlink(&[0x00, 0xFD]));
        assert!(!looks_like_mavlink(&[]));
    }
}
