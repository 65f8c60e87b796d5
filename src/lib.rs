//! # tiltsim
//!
//! A software-in-the-loop simulator of the variable-tilt hexarotor of the master thesis
//! "Energy-efficient trajectory control for variable-tilt drones by exploiting the aerodynamic
//! proximity effect close to surfaces" (`../shared/reference/thesis.md`).
//!
//! ## Frames and units
//! * World frame **W**: x North, y West, z Up (the thesis frame, z up). Body frame **B**: x
//!   Forward, y Left, z Up. MAVLink's NED and FRD are reached from W and B by
//!   M = diag(1, -1, -1); that conversion is written once, in [`frames`], and used only at the
//!   MAVLink and PX4 ULog boundaries.
//! * SI units everywhere. `omega_sq` is the squared rotor speed Omega = w^2 of eq. 2.8, in
//!   (rad/s)^2; rotor speeds w are in rad/s; tilts alpha in rad.
//! * Time is [`time::SimTime`], integer nanoseconds. Nothing in the core reads the wall clock.
//!
//! ## Using the library
//! ```
//! use tiltsim::config::default_config;
//! use tiltsim::control::{Pose, Trajectory};
//! use tiltsim::model::Vec3;
//! use tiltsim::sim::SimVehicle;
//! use tiltsim::time::SimTime;
//!
//! let config = default_config().unwrap();
//! let start = Pose::level(Vec3::new(0.0, 0.0, 2.0), 0.0);
//! let mut vehicle = SimVehicle::hovering(&config, start).unwrap();
//! // a 1 m rest-to-rest move along x starting at t = 0.5 s, lasting 3 s
//! let goal = Pose::level(Vec3::new(1.0, 0.0, 2.0), 0.0);
//! vehicle.set_trajectory(Trajectory::through(0.5, start, &[(goal, 3.0)])).unwrap();
//! vehicle.run_until(SimTime::from_secs_f64(5.0));
//! let t = vehicle.telemetry();
//! assert!((t.p_w - goal.p).norm() < 0.01);
//! assert!(t.energy_j > 0.0);
//! ```
//!
//! ## Data flow
//! `config` -> `model` (pure equations) -> `physics` (truth) and `control` (the thesis controller,
//! which sees only `msg::StateEstimate`) -> `vehicle` (the two in lockstep) -> `autopilot`
//! (modes, missions, offboard, failsafes; sans-IO) -> `sim` (composition) -> `link` (MAVLink over
//! UDP) -> `bench`. Plain data that crosses stages lives in `msg`; `log` and `plot` read it.
//! `frames` holds the one NED/FRD <-> W/B conversion, used by `link::convert` and the PX4 ULog
//! reader `log::ulog`. Every import points down a layer (docs/architecture.md, checked by
//! `tests/layers.rs`).

pub mod autopilot;
pub mod bench;
pub mod config;
pub mod control;
pub mod frames;
pub mod ident;
pub mod link;
pub mod log;
pub mod model;
pub mod msg;
pub mod physics;
pub mod plot;
pub mod sim;
pub mod time;
pub mod vehicle;
pub mod world;
