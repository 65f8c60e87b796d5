//! An independent truth plant for benchmarking `tiltsim identify`.
//!
//! Everything here is derived from the documents (thesis eq. 2.1-2.14, 3.4, 5.1-5.10,
//! `docs/model.md`, `../shared/flight-log.md`), never from the simulator's source: the point
//! is that a wrong formula in the simulator must not appear on both sides of a test.
//! No `tiltsim::` item is used. SI units everywhere; every random stream is a seeded ChaCha.

#![allow(dead_code)]

pub mod cases;
pub mod control;
pub mod effects;
pub mod log;
pub mod plant;
pub mod proximity;
pub mod trajectory;
pub mod vehicle;
