//! What the flight controller can be asked to hold. A fully actuated vehicle
//! takes a translational and a rotational setpoint independently; the open
//! loop takes a body wrench directly.

use nalgebra::{UnitQuaternion, Vector3};
use omni_model::Wrench;

/// Translational part of a setpoint (world NED unless said).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Translation {
    /// Go to and hold a position, m, with velocity (m/s) and acceleration
    /// (m/s^2) fed forward.
    Position {
        /// Target position, NED, m.
        position: Vector3<f64>,
        /// Velocity feed-forward, NED, m/s.
        velocity: Vector3<f64>,
        /// Acceleration feed-forward, NED, m/s^2.
        acceleration: Vector3<f64>,
    },
    /// Fly at a velocity, NED, m/s.
    Velocity(Vector3<f64>),
    /// Push with a body force, body FRD, N (no position loop).
    BodyForce(Vector3<f64>),
    /// Hold where the vehicle is when this begins.
    Hold,
}

impl Translation {
    /// Go to and hold a position (NED, m), nothing fed forward.
    pub fn hold_at(position: Vector3<f64>) -> Translation {
        Translation::Position {
            position,
            velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
        }
    }
}

/// Rotational part of a setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rotation {
    /// Hold an attitude (body FRD to NED), independent of the translation.
    Attitude(UnitQuaternion<f64>),
    /// Turn at body rates, rad/s.
    Rates(Vector3<f64>),
    /// Follow an attitude (body FRD to NED) that turns at body rates
    /// (rad/s, in its own body frame), the rates fed forward.
    Turning {
        /// Body FRD to NED.
        attitude: UnitQuaternion<f64>,
        /// rad/s, body.
        rates: Vector3<f64>,
    },
    /// Hold the attitude the vehicle has when this begins.
    Hold,
}

/// A setpoint's vectors with their length bounds, and its quaternion.
type Parts = ([(Vector3<f64>, f64); 4], Option<UnitQuaternion<f64>>);

/// A complete setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Closed loop: a translation and a rotation, flown independently.
    Pose {
        /// Translational part.
        translation: Translation,
        /// Rotational part.
        rotation: Rotation,
    },
    /// Open loop: a body wrench straight to the allocator, body FRD, N / N m.
    Wrench(Wrench),
}

impl Setpoint {
    /// A position and an attitude, nothing fed forward.
    pub fn pose(position: Vector3<f64>, attitude: UnitQuaternion<f64>) -> Setpoint {
        Setpoint::Pose {
            translation: Translation::hold_at(position),
            rotation: Rotation::Attitude(attitude),
        }
    }

    /// Its vectors, each with the largest length allowed, and its attitude
    /// quaternion if any (unused slots: zero with bound 1).
    fn parts(&self) -> Parts {
        let none = (Vector3::zeros(), 1.0);
        let mut v = [none; 4];
        let mut quaternion = None;
        match self {
            Setpoint::Wrench(w) => {
                v[0] = (w.fixed_rows::<3>(0).into_owned(), 1e4);
                v[1] = (w.fixed_rows::<3>(3).into_owned(), 1e3);
            }
            Setpoint::Pose {
                translation,
                rotation,
            } => {
                match *translation {
                    Translation::Position {
                        position,
                        velocity,
                        acceleration,
                    } => {
                        v[0] = (position, 1e4);
                        v[1] = (velocity, 100.0);
                        v[2] = (acceleration, 100.0);
                    }
                    Translation::Velocity(x) => v[0] = (x, 100.0),
                    Translation::BodyForce(x) => v[0] = (x, 1e4),
                    Translation::Hold => {}
                }
                match *rotation {
                    Rotation::Attitude(q) => quaternion = Some(q),
                    Rotation::Rates(x) => v[3] = (x, 50.0),
                    Rotation::Turning { attitude, rates } => {
                        quaternion = Some(attitude);
                        v[3] = (rates, 50.0);
                    }
                    Rotation::Hold => {}
                }
            }
        }
        (v, quaternion)
    }

    /// Why the setpoint is refused, or None: every number finite and inside
    /// broad physical bounds (position within 10 km, speed 100 m/s,
    /// acceleration 100 m/s^2, rates 50 rad/s, force 10 kN, torque 1 kN m, a
    /// unit quaternion). The vehicle's own limits shape what it then flies.
    pub fn refusal(&self) -> Option<&'static str> {
        if !self.is_finite() {
            return Some("not finite");
        }
        let (v, q) = self.parts();
        let ok = v.iter().all(|(x, max)| x.norm() <= *max)
            && q.is_none_or(|q| (q.coords.norm() - 1.0).abs() < 1e-6);
        (!ok).then_some("out of range")
    }

    /// Whether every number in it is finite (non-finite setpoints are refused).
    pub fn is_finite(&self) -> bool {
        let (v, q) = self.parts();
        v.iter().all(|(x, _)| x.iter().all(|c| c.is_finite()))
            && q.is_none_or(|q| q.coords.iter().all(|c| c.is_finite()))
    }
}
