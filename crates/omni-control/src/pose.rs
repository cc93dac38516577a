//! The pose controller: position PID to a world force (mass, gravity and the
//! reference acceleration fed forward), attitude PID on SO(3) to a torque
//! (quaternion error the shortest way; omega x J omega and the reference
//! angular acceleration fed forward). Position and attitude are independent:
//! the force is turned into the body frame at whatever attitude the vehicle
//! has. Output: a body wrench for the allocator.

use nalgebra::{Matrix3, Vector3};
use omni_model::Wrench;

use crate::estimator::Estimate;
use crate::reference::{clamp_norm, log, AttitudeRef, PositionRef};

/// PID gains and integral limits (per unit mass and per unit inertia).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseGains {
    /// Position P, 1/s^2.
    pub pos_kp: f64,
    /// Position D (on velocity error), 1/s.
    pub pos_kd: f64,
    /// Position I, 1/s^3.
    pub pos_ki: f64,
    /// Largest integral acceleration, m/s^2.
    pub pos_i_max: f64,
    /// Largest acceleration demanded, gravity aside, m/s^2.
    pub pos_acc_max: f64,
    /// Attitude P, 1/s^2.
    pub att_kp: f64,
    /// Attitude D (on rate error), 1/s.
    pub att_kd: f64,
    /// Attitude I, 1/s^3.
    pub att_ki: f64,
    /// Largest integral angular acceleration, rad/s^2.
    pub att_i_max: f64,
}

/// Where the translational demand comes from this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceDemand {
    /// Track the position reference.
    Track(PositionRef),
    /// A fixed body force, N (no position loop).
    Body(Vector3<f64>),
}

/// Integrator state of the pose controller.
#[derive(Debug, Clone, Default)]
pub struct PoseController {
    pos_int: Vector3<f64>,
    att_int: Vector3<f64>,
    /// The force the position loop last asked for, world NED, N (None
    /// before it ran, or when the force was given in body axes).
    pub world_force: Option<Vector3<f64>>,
}

impl PoseController {
    /// Clears the integrators (on arming, or when the loops are not in use).
    pub fn reset(&mut self) {
        *self = PoseController::default();
    }

    /// The body wrench (FRD, N and N m) for one tick of `dt` s.
    /// `saturated` says whether the allocator could not give the last demand;
    /// the integrators then hold (anti-windup from what was really achieved).
    #[allow(clippy::too_many_arguments)]
    pub fn wrench(
        &mut self,
        est: &Estimate,
        force: &ForceDemand,
        att: &AttitudeRef,
        g: &PoseGains,
        mass: f64,
        inertia: &Matrix3<f64>,
        gravity: f64,
        dt: f64,
        saturated: bool,
    ) -> Wrench {
        let q = est.attitude;
        let f_body = match force {
            ForceDemand::Track(r) => {
                let ep = r.position - est.position;
                let ev = r.velocity - est.velocity;
                if !saturated {
                    self.pos_int += ep * dt;
                }
                let limit = if g.pos_ki > 0.0 {
                    g.pos_i_max / g.pos_ki
                } else {
                    0.0
                };
                self.pos_int = clamp_norm(self.pos_int, limit);
                let a = r.acceleration + ep * g.pos_kp + ev * g.pos_kd + self.pos_int * g.pos_ki;
                // Beyond what the rotors can give, a larger demand only
                // saturates the allocation (and chooses the band's sides).
                let a = clamp_norm(a, g.pos_acc_max);
                let f_world = (a - Vector3::new(0.0, 0.0, gravity)) * mass;
                self.world_force = Some(f_world);
                q.inverse_transform_vector(&f_world)
            }
            ForceDemand::Body(f) => {
                self.world_force = None;
                *f
            }
        };
        // Attitude error and reference rates, both in the current body frame.
        let to_ref = q.inverse() * att.attitude;
        let e = log(&to_ref);
        let w_ref = to_ref * att.rates;
        let a_ref = to_ref * att.acceleration;
        let ew = w_ref - est.rates;
        if !saturated {
            self.att_int += e * dt;
        }
        let limit = if g.att_ki > 0.0 {
            g.att_i_max / g.att_ki
        } else {
            0.0
        };
        self.att_int = clamp_norm(self.att_int, limit);
        let alpha = a_ref + e * g.att_kp + ew * g.att_kd + self.att_int * g.att_ki;
        let w = est.rates;
        let torque = inertia * alpha + w.cross(&(inertia * w));
        Wrench::new(f_body.x, f_body.y, f_body.z, torque.x, torque.y, torque.z)
    }
}
