//! UDP: one socket per link, as PX4 SITL. Each link sends to its configured remote until a
//! MAVLink datagram arrives, and from then on to every recent sender ([`super::peers`]); each
//! sender has a datagram budget. Runs on a tokio current-thread runtime in its own thread, so
//! the sims never wait on the network: datagrams go to a sim through a bounded channel, frames
//! come back through another; when one is full, data is dropped and counted instead of blocking.

use std::fs::File;
use std::io::BufWriter;
use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use super::peers::{Peers, RateLimit, looks_like_mavlink};
use super::tlog::{TlogWriter, unix_now_us};

/// Longer datagrams are refused: a frame is at most 280 bytes, and routers pack frames into one
/// MTU (1500 bytes); this bounds the memory the inbound queue can hold.
pub const MAX_DATAGRAM_BYTES: usize = 16 * 1024;

/// A datagram for the sim: link index and bytes.
pub type Datagram = (usize, Vec<u8>);

/// Counters shared with the runner.
#[derive(Debug, Default)]
pub struct TransportStats {
    pub datagrams_in: AtomicU64,
    pub datagrams_out: AtomicU64,
    /// Datagrams the sim had no room for (its queue full).
    pub dropped_in: AtomicU64,
    /// Datagrams refused before the sim: over their sender's budget or larger than any
    /// MAVLink datagram ([`MAX_DATAGRAM_BYTES`]).
    pub rate_limited: AtomicU64,
    pub send_errors: AtomicU64,
}

/// One bound link, before the runtime starts.
pub struct BoundLink {
    pub socket: StdUdpSocket,
    pub remote: SocketAddr,
}

/// Binds 127.0.0.1:`port` (0 = any free port).
pub fn bind(port: u16, remote: SocketAddr) -> std::io::Result<BoundLink> {
    let socket = StdUdpSocket::bind(SocketAddr::from(([127, 0, 0, 1], port)))?;
    socket.set_nonblocking(true)?;
    Ok(BoundLink { socket, remote })
}

/// A tlog shared by the links of one vehicle.
pub type SharedTlog = Arc<Mutex<TlogWriter<BufWriter<File>>>>;

/// One link of one vehicle, wired to its sim thread.
pub struct LinkIo {
    pub bound: BoundLink,
    /// Which link of its vehicle this is (the index the sim sees in a [`Datagram`]).
    pub link: usize,
    pub to_sim: SyncSender<Datagram>,
    pub from_sim: mpsc::Receiver<Vec<u8>>,
    pub tlog: Option<SharedTlog>,
    pub stats: Arc<TransportStats>,
}

fn record(tlog: &Option<SharedTlog>, frame: &[u8]) {
    if let Some(t) = tlog
        && let Ok(mut w) = t.lock()
        && let Err(e) = w.record(unix_now_us(), frame)
    {
        tracing::warn!(error = %e, "tlog write failed");
    }
}

async fn serve_link(io: LinkIo) {
    let LinkIo {
        bound,
        link,
        to_sim,
        mut from_sim,
        tlog,
        stats,
    } = io;
    let socket = match UdpSocket::from_std(bound.socket) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!(link, error = %e, "cannot register the UDP socket");
            return;
        }
    };
    let mut peers = Peers::new(bound.remote);
    let mut limit = RateLimit::default();
    let mut buf = vec![0u8; 65_536];
    loop {
        tokio::select! {
            r = socket.recv_from(&mut buf) => match r {
                Ok((n, from)) => {
                    stats.datagrams_in.fetch_add(1, Ordering::Relaxed);
                    let now = Instant::now();
                    if n > MAX_DATAGRAM_BYTES || !limit.allow(from, now) {
                        stats.rate_limited.fetch_add(1, Ordering::Relaxed);
                        continue;
                    }
                    let bytes = &buf[..n];
                    if looks_like_mavlink(bytes) && peers.heard(from, now) {
                        tracing::info!(link, %from, "new peer");
                    }
                    record(&tlog, bytes);
                    match to_sim.try_send((link, bytes.to_vec())) {
                        Ok(()) => {}
                        Err(TrySendError::Full(_)) => { stats.dropped_in.fetch_add(1, Ordering::Relaxed); }
                        Err(TrySendError::Disconnected(_)) => return,
                    }
                }
                // ICMP port unreachable from a peer that went away shows up here: keep serving.
                Err(e) => tracing::debug!(link, error = %e, "recv error"),
            },
            frame = from_sim.recv() => {
                let Some(frame) = frame else { return };
                record(&tlog, &frame);
                stats.datagrams_out.fetch_add(1, Ordering::Relaxed);
                for to in peers.targets(Instant::now()) {
                    if let Err(e) = socket.send_to(&frame, to).await {
                        stats.send_errors.fetch_add(1, Ordering::Relaxed);
                        tracing::trace!(link, %to, error = %e, "send failed");
                    }
                }
            }
        }
    }
}

/// Serves every link (of every vehicle) until all outgoing channels close (the sims stopped),
/// then flushes the tlogs.
pub fn run(links: Vec<LinkIo>) -> std::io::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut tlogs: Vec<SharedTlog> = Vec::new();
    for t in links.iter().filter_map(|l| l.tlog.as_ref()) {
        if !tlogs.iter().any(|u| Arc::ptr_eq(u, t)) {
            tlogs.push(t.clone());
        }
    }
    rt.block_on(async {
        let tasks: Vec<_> = links
            .into_iter()
            .map(|l| tokio::spawn(serve_link(l)))
            .collect();
        for t in tasks {
            let _ = t.await;
        }
    });
    for t in tlogs {
        if let Ok(mut w) = t.lock() {
            w.flush()?;
        }
    }
    Ok(())
}
