//! The bare floor loop the closed loop is measured against (issue 16's
//! definition): RK4 of the same rigid body with its N rotors as
//! first-order speed lags and a constant thrust coefficient, a PD pose law,
//! the pseudo-inverse and clamping. No sensors, estimator, commander,
//! rotor aerodynamics, rotor momentum, band or QP: what any 1 kHz loop of
//! this vehicle has to pay at least.

use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use omni_model::{AllocationMatrix, Effectiveness, RotorVector, Vehicle, GRAVITY};

/// The state: position (NED, m), velocity (NED, m/s), attitude (body to
/// NED), body rates (FRD, rad/s) and rotor speeds (rad/s).
#[derive(Clone, Copy)]
struct State<const N: usize> {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: nalgebra::Quaternion<f64>,
    w: Vector3<f64>,
    n: RotorVector<N>,
}

/// The loop: the vehicle's constants and its state.
pub struct Floor<const N: usize> {
    y: Effectiveness<N>,
    pinv: AllocationMatrix<N>,
    mass: f64,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// Thrust per squared speed, N s^2 (the propeller's at top speed).
    ct: RotorVector<N>,
    tau: f64,
    limits: (RotorVector<N>, RotorVector<N>),
    state: State<N>,
    /// The position held, NED, m.
    target: Vector3<f64>,
}

impl<const N: usize> Floor<N> {
    /// At rest at `start` (NED, m), holding `target`, rotors at hover speed.
    pub fn new(v: &Vehicle<N>, start: Vector3<f64>, target: Vector3<f64>) -> Floor<N> {
        let top = v.max_speeds();
        let ct = v
            .thrusts_for_speeds(&top)
            .component_div(&top.component_mul(&top));
        let hover = v.pseudo_inverse() * v.hover_wrench(GRAVITY);
        let n =
            RotorVector::<N>::from_fn(|i, _| hover[i].signum() * (hover[i].abs() / ct[i]).sqrt());
        Floor {
            y: *v.effectiveness(),
            pinv: *v.pseudo_inverse(),
            mass: v.mass(),
            inertia: *v.inertia(),
            inertia_inv: *v.inertia_inv(),
            ct,
            tau: v.spec().motor_time_constant,
            limits: v.thrust_limits(),
            state: State {
                p: start,
                v: Vector3::zeros(),
                q: nalgebra::Quaternion::identity(),
                w: Vector3::zeros(),
                n,
            },
            target,
        }
    }

    /// One 1 ms tick: the PD law, the pseudo-inverse clamped, an RK4 step.
    pub fn tick(&mut self) {
        let s = &self.state;
        let att = UnitQuaternion::new_unchecked(s.q);
        let force =
            self.mass * (Vector3::new(0.0, 0.0, -GRAVITY) + (self.target - s.p) * 4.0 - s.v * 3.0);
        let err = s.q.imag() * 2.0 * s.q.w.signum();
        let torque = self.inertia * (-err * 50.0 - s.w * 12.0);
        let body = att.inverse_transform_vector(&force);
        let mut wrench = SVector::<f64, 6>::zeros();
        wrench.fixed_rows_mut::<3>(0).copy_from(&body);
        wrench.fixed_rows_mut::<3>(3).copy_from(&torque);
        let u = (self.pinv * wrench)
            .zip_zip_map(&self.limits.0, &self.limits.1, |x, l, h| x.clamp(l, h));
        let cmd = u.zip_map(&self.ct, |t, c| t.signum() * (t.abs() / c).sqrt());
        self.state = self.rk4(&cmd, 1e-3);
    }

    /// Where it is, NED, m.
    pub fn position(&self) -> Vector3<f64> {
        self.state.p
    }

    fn derivative(&self, s: &State<N>, cmd: &RotorVector<N>) -> State<N> {
        let thrust = s.n.map(|n| n * n.abs()).component_mul(&self.ct);
        let w6 = self.y * thrust;
        let (f, t) = (
            w6.fixed_rows::<3>(0).into_owned(),
            w6.fixed_rows::<3>(3).into_owned(),
        );
        let att = UnitQuaternion::new_unchecked(s.q);
        let wq = nalgebra::Quaternion::from_imag(s.w);
        State {
            p: s.v,
            v: att.transform_vector(&f) / self.mass + Vector3::new(0.0, 0.0, GRAVITY),
            q: s.q * wq * 0.5,
            w: self.inertia_inv * (t - s.w.cross(&(self.inertia * s.w))),
            n: (cmd - s.n) / self.tau,
        }
    }

    fn rk4(&self, cmd: &RotorVector<N>, dt: f64) -> State<N> {
        let s = self.state;
        let add = |a: &State<N>, d: &State<N>, h: f64| State {
            p: a.p + d.p * h,
            v: a.v + d.v * h,
            q: a.q + d.q * h,
            w: a.w + d.w * h,
            n: a.n + d.n * h,
        };
        let k1 = self.derivative(&s, cmd);
        let k2 = self.derivative(&add(&s, &k1, dt / 2.0), cmd);
        let k3 = self.derivative(&add(&s, &k2, dt / 2.0), cmd);
        let k4 = self.derivative(&add(&s, &k3, dt), cmd);
        let sum = State {
            p: k1.p + (k2.p + k3.p) * 2.0 + k4.p,
            v: k1.v + (k2.v + k3.v) * 2.0 + k4.v,
            q: k1.q + (k2.q + k3.q) * 2.0 + k4.q,
            w: k1.w + (k2.w + k3.w) * 2.0 + k4.w,
            n: k1.n + (k2.n + k3.n) * 2.0 + k4.n,
        };
        let mut next = add(&s, &sum, dt / 6.0);
        next.q = next.q.normalize();
        next
    }
}
