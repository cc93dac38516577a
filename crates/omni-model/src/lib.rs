//! omni-model: the omnidirectional octorotor as data.
//!
//! A [`Vehicle`] is rotor geometry, mass properties and propellers, loaded
//! from a TOML vehicle file ([`Vehicle::from_toml`]) or the embedded paper
//! vehicle ([`Vehicle::paper_default`]). Its effectiveness matrix Y (body FRD,
//! SI) is computed from the geometry. No I/O beyond reading the file the
//! caller names; no global state.

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod checks;
pub mod esc;
pub mod file;
pub mod frame;
pub mod propeller;
pub mod px4;
pub mod sensing;
pub mod vehicle;

pub use file::{FileError, Finite, VehicleFile};
pub use frame::Frame;
pub use propeller::{Propeller, PropellerError, RPM};
pub use vehicle::{
    effectiveness_matrix, pseudo_inverse, AirframeDrag, AllocationMatrix, Effectiveness, EscSpec,
    ModelError, Rotor, RotorSpec, RotorVector, Spin, Vehicle, VehicleSpec, Wrench, GRAVITY,
    MAX_ROTORS, MIN_ROTORS,
};

/// Runs `$body` with the const generic `$n` bound to a rotor count known
/// only at run time (read from a vehicle file): the core is compiled for
/// each count from [`MIN_ROTORS`] to [`MAX_ROTORS`]; `$other` is the value
/// for any other count.
///
/// ```
/// let count = 6;
/// let twice = omni_model::with_rotor_count!(count, N => Some(2 * N), None);
/// assert_eq!(twice, Some(12));
/// ```
#[macro_export]
macro_rules! with_rotor_count {
    ($count:expr, $n:ident => $body:expr, $other:expr) => {
        match $count {
            6 => {
                const $n: usize = 6;
                $body
            }
            7 => {
                const $n: usize = 7;
                $body
            }
            8 => {
                const $n: usize = 8;
                $body
            }
            9 => {
                const $n: usize = 9;
                $body
            }
            10 => {
                const $n: usize = 10;
                $body
            }
            11 => {
                const $n: usize = 11;
                $body
            }
            12 => {
                const $n: usize = 12;
                $body
            }
            _ => $other,
        }
    };
}
