//! UDP: one socket per link, as PX4 SITL. Each link sends to its configured remote until a
//! datagram arrives and from then on to the last sender (what PX4 and `udpin` do). Runs on a
//! tokio current-thread runtime in its own thread, so the sim thread never waits on the network:
//! datagrams go to the sim through a bounded channel, frames come back through another; when one
//! is full, data is dropped and counted instead of blocking.

use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};

use tokio::net::UdpSocket;
use tokio::sync::mpsc;

use super::tlog::{TlogWriter, unix_now_us};

/// A datagram for the sim: link index and bytes.
pub type Datagram = (usize, Vec<u8>);

/// Counters shared with the runner.
#[derive(Debug, Default)]
pub struct TransportStats {
    pub datagrams_in: AtomicU64,
    pub datagrams_out: AtomicU64,
    pub dropped_in: AtomicU64,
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

type Tlog = Arc<std::sync::Mutex<TlogWriter<std::io::BufWriter<std::fs::File>>>>;

fn record(tlog: &Option<Tlog>, frame: &[u8]) {
    if let Some(t) = tlog
        && let Ok(mut w) = t.lock()
        && let Err(e) = w.record(unix_now_us(), frame)
    {
        tracing::warn!(error = %e, "tlog write failed");
    }
}

async fn serve_link(
    link: usize,
    bound: BoundLink,
    to_sim: SyncSender<Datagram>,
    mut from_sim: mpsc::Receiver<Vec<u8>>,
    tlog: Option<Tlog>,
    stats: Arc<TransportStats>,
) {
    let socket = match UdpSocket::from_std(bound.socket) {
        Ok(s) => s,
        Err(e) => {
            tracing::error!(link, error = %e, "cannot register the UDP socket");
            return;
        }
    };
    let mut remote = bound.remote;
    let mut buf = vec![0u8; 65_536];
    loop {
        tokio::select! {
            r = socket.recv_from(&mut buf) => match r {
                Ok((n, from)) => {
                    if from != remote {
                        tracing::info!(link, %from, "replying to a new peer");
                        remote = from;
                    }
                    stats.datagrams_in.fetch_add(1, Ordering::Relaxed);
                    record(&tlog, &buf[..n]);
                    match to_sim.try_send((link, buf[..n].to_vec())) {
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
                match socket.send_to(&frame, remote).await {
                    Ok(_) => { stats.datagrams_out.fetch_add(1, Ordering::Relaxed); }
                    Err(e) => {
                        stats.send_errors.fetch_add(1, Ordering::Relaxed);
                        tracing::trace!(link, error = %e, "send failed");
                    }
                }
            }
        }
    }
}

/// Serves every link until all outgoing channels close (the sim stopped).
pub fn run(
    links: Vec<BoundLink>,
    to_sim: SyncSender<Datagram>,
    from_sim: Vec<mpsc::Receiver<Vec<u8>>>,
    tlog: Option<TlogWriter<std::io::BufWriter<std::fs::File>>>,
    stats: Arc<TransportStats>,
) -> std::io::Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let tlog: Option<Tlog> = tlog.map(|t| Arc::new(std::sync::Mutex::new(t)));
    rt.block_on(async {
        let mut tasks = Vec::new();
        for (i, (bound, rx)) in links.into_iter().zip(from_sim).enumerate() {
            tasks.push(tokio::spawn(serve_link(
                i,
                bound,
                to_sim.clone(),
                rx,
                tlog.clone(),
                stats.clone(),
            )));
        }
        drop(to_sim);
        for t in tasks {
            let _ = t.await;
        }
    });
    if let Some(t) = tlog
        && let Ok(mut w) = t.lock()
    {
        w.flush()?;
    }
    Ok(())
}
