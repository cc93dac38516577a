//! firmware-sim: the shell around the pure core. It owns time and I/O; this
//! library part holds what the `omni-sitl` binary and its tests share.

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod campaign;
pub mod failure_sweep;
pub mod flight_log;
pub mod harness;
pub mod plot;
pub mod report;
pub mod run;
pub mod scenario;
pub mod signals;
pub mod sweep;
