//! MAVLink 2 over UDP: the simulated vehicle as PX4 SITL presents itself to MAVSDK, pymavlink,
//! MAVProxy and QGroundControl (`../shared/reference/mavlink-compat.md`, docs/mavlink.md).
//!
//! * [`convert`]: the only place that knows NED, FRD and MAVLink's scaled units.
//! * Sans-IO protocol logic, driven by sim time: [`params`], [`mission_proto`], [`commands`],
//!   [`streams`], [`ftp`], composed per vehicle in [`vehicle::MavVehicle`], which turns frames
//!   into [`crate::autopilot::VehicleCommand`]s for the [`crate::sim::Runner`] and its events
//!   and telemetry back into frames.
//! * IO: [`transport`] (one UDP socket per link, tokio) and [`sitl`] (threads, pacing, logs).
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]
// Real clients still send SET_MODE, PING, MISSION_SET_CURRENT and the *_INT frame names that
// common.xml marks deprecated; this vehicle has to speak them.
#![allow(deprecated)]

pub mod codec;
pub mod commands;
pub mod convert;
pub mod ftp;
pub mod identity;
pub mod mission_file;
pub mod mission_items;
pub mod mission_proto;
pub mod offboard;
pub mod params;
pub mod peers;
pub mod run_stats;
pub mod signing;
pub mod sitl;
pub mod streams;
mod swarm;
pub mod telemetry;
pub mod tlog;
pub mod transport;
pub mod vehicle;

pub use run_stats::{RunStats, SwarmStats};
pub use sitl::{Sitl, SitlError, SitlOptions};
pub use vehicle::{MavVehicle, Outgoing, Piloted};
