//! The MPC autopilot: a pure, synchronous, deterministic core inside a thin tokio shell.
//!
//! # Layout
//! - [`control`]: the linear MPC cascade (x, y, z, yaw), terminal sets, observer; the nonlinear MPC.
//! - [`core`]: commander, mission, reference path: pure state machines that take time as an argument.
//! - [`params`]: the parameter table (name, type, default, min, max, unit) and its persistence.
//! - [`io`]: the tokio shell: sockets, timers, MAVLink conversion, telemetry streams.

pub mod control;
pub mod core;
pub mod io;
pub mod params;
