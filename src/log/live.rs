//! The live view: the recording's channels ([`FlightChannels`]) served over the Foxglove
//! WebSocket protocol, so Foxglove or Lichtblick connected to `ws://ADDR` show the flight as it
//! flies. Publishing is thinned to [`LIVE_RATE_HZ`] of sim time: a viewer needs no more, and the
//! vehicle's step stays cheap.

use foxglove::{WebSocketServer, WebSocketServerHandle};

use super::mcap::{FlightChannels, McapSample, RecordingError};
use crate::model::Geometry;
use crate::msg::Telemetry;

/// Samples per second of sim time sent to viewers.
pub const LIVE_RATE_HZ: f64 = 30.0;

/// A running live view.
pub struct LiveView {
    channels: FlightChannels,
    server: WebSocketServerHandle,
    rotors: usize,
    next_s: f64,
}

impl LiveView {
    /// Serves on `host:port` (port 0: any free one; see [`LiveView::port`]).
    pub fn start(host: &str, port: u16, geom: &Geometry) -> Result<LiveView, RecordingError> {
        let channels = FlightChannels::new(geom)?;
        let server = WebSocketServer::new()
            .name("tiltsim")
            .bind(host, port)
            .context(channels.context())
            .start_blocking()?;
        Ok(LiveView {
            channels,
            server,
            rotors: geom.rotor_count(),
            next_s: 0.0,
        })
    }

    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.server.port()
    }

    /// Whether a sample is due at sim time `t_s` (ask before building the telemetry).
    pub fn due(&self, t_s: f64) -> bool {
        t_s + 1e-9 >= self.next_s
    }

    /// Sends `tel` to the viewers and schedules the next sample.
    pub fn publish(&mut self, tel: &Telemetry) {
        self.next_s = tel.time.as_secs_f64() + 1.0 / LIVE_RATE_HZ;
        self.channels
            .publish(&McapSample::of_telemetry(tel, self.rotors));
    }

    /// Stops the server (clients are disconnected).
    pub fn stop(self) {
        self.server.stop().wait_blocking();
    }
}
