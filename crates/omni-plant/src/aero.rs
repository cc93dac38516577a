//! The rotors' aerodynamics for the plant: thrust, drag torque, shaft
//! power and momentum of all rotors at once, from the propeller model.

use nalgebra::Vector3;
use omni_model::{RotorVector, Vehicle};

/// Thrust, drag torque and momentum of all rotors as a few 3xN products:
/// the per-rotor propeller model (`Propeller::thrust`, `drag_torque`)
/// unrolled into arrays, so one pass over the speeds gives force and
/// torque. Tested against the per-rotor model.
#[derive(Debug, Clone)]
pub(crate) struct Aero<const N: usize> {
    /// Speed range of the coefficient data, rad/s (held constant outside).
    lo: RotorVector<N>,
    hi: RotorVector<N>,
    /// C_T and C_P at `lo`, and their slopes per rad/s.
    ct0: RotorVector<N>,
    ct_slope: RotorVector<N>,
    cp0: RotorVector<N>,
    cp_slope: RotorVector<N>,
    /// rho D^4 / (2 pi)^2: T = C_T kt n |n| (forward).
    kt: RotorVector<N>,
    /// rho D^5 / (2 pi)^3: Q = C_P kq n |n|.
    kq: RotorVector<N>,
    /// Reverse thrust ratio.
    reverse: RotorVector<N>,
    /// Rotor axes X_i as columns, body FRD.
    axes: Matrix3xN<N>,
    /// P_i x X_i as columns, m.
    levers: Matrix3xN<N>,
    /// -spin_i X_i as columns (zero when drag torque is off): torque per N m of drag.
    drag_axes: Matrix3xN<N>,
    /// spin_i I_r X_i as columns: rotor momentum per rad/s, kg m^2.
    pub(crate) momentum: Matrix3xN<N>,
}

/// A 3xN matrix: one column per rotor.
type Matrix3xN<const N: usize> = nalgebra::SMatrix<f64, 3, N>;

impl<const N: usize> Aero<N> {
    pub(crate) fn new(v: &Vehicle<N>) -> Aero<N> {
        use std::f64::consts::PI;
        let rho = v.air_density();
        let rotors = v.rotors();
        let each =
            |f: &dyn Fn(&omni_model::Rotor) -> f64| RotorVector::<N>::from_fn(|i, _| f(&rotors[i]));
        let lo = each(&|r| r.propeller.rpm_min * omni_model::RPM);
        let hi = each(&|r| r.propeller.rpm_max * omni_model::RPM);
        let slope = |c: [f64; 2], i: usize| (c[1] - c[0]) / (hi[i] - lo[i]);
        let drag = v.spec().drag_torque;
        let ir = v.spec().rotor_inertia;
        Aero {
            lo,
            hi,
            ct0: each(&|r| r.propeller.ct[0]),
            ct_slope: RotorVector::<N>::from_fn(|i, _| slope(rotors[i].propeller.ct, i)),
            cp0: each(&|r| r.propeller.cp[0]),
            cp_slope: RotorVector::<N>::from_fn(|i, _| slope(rotors[i].propeller.cp, i)),
            kt: each(&|r| rho * r.propeller.diameter.powi(4) / (4.0 * PI * PI)),
            kq: each(&|r| rho * r.propeller.diameter.powi(5) / (8.0 * PI * PI * PI)),
            reverse: each(&|r| r.propeller.reverse_ct_ratio),
            axes: Matrix3xN::<N>::from_fn(|k, i| rotors[i].axis[k]),
            levers: Matrix3xN::<N>::from_fn(|k, i| rotors[i].position.cross(&rotors[i].axis)[k]),
            drag_axes: Matrix3xN::<N>::from_fn(|k, i| {
                if drag {
                    -rotors[i].spin.sign() * rotors[i].axis[k]
                } else {
                    0.0
                }
            }),
            momentum: Matrix3xN::<N>::from_fn(|k, i| {
                rotors[i].spin.sign() * ir * rotors[i].axis[k]
            }),
        }
    }

    /// Signed thrusts (N) and drag torques (N m, signed like the speed) at
    /// signed speeds (rad/s).
    fn thrust_and_drag(&self, n: &RotorVector<N>) -> (RotorVector<N>, RotorVector<N>) {
        let mut thrust = RotorVector::<N>::zeros();
        let mut drag = RotorVector::<N>::zeros();
        for i in 0..N {
            let s = n[i];
            let a = s.abs();
            let x = a.clamp(self.lo[i], self.hi[i]) - self.lo[i];
            let s2 = s * a;
            let ct = self.ct0[i] + x * self.ct_slope[i];
            let cp = self.cp0[i] + x * self.cp_slope[i];
            let t = ct * self.kt[i] * s2;
            thrust[i] = if s >= 0.0 { t } else { self.reverse[i] * t };
            drag[i] = cp * self.kq[i] * s2;
        }
        (thrust, drag)
    }

    /// Total shaft power, W, at speeds (rad/s): the drag torque times the
    /// speed of each rotor, C_P kq |n|^3 (Eq. 7).
    pub(crate) fn power(&self, n: &RotorVector<N>) -> f64 {
        let mut p = 0.0;
        for i in 0..N {
            let a = n[i].abs();
            let x = a.clamp(self.lo[i], self.hi[i]) - self.lo[i];
            p += (self.cp0[i] + x * self.cp_slope[i]) * self.kq[i] * a * a * a;
        }
        p
    }

    /// Rotor force and torque on the body, body FRD (N, N m), at speeds (rad/s).
    pub(crate) fn wrench(&self, n: &RotorVector<N>) -> (Vector3<f64>, Vector3<f64>) {
        let (t, q) = self.thrust_and_drag(n);
        (self.axes * t, self.levers * t + self.drag_axes * q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrolled aerodynamics equal the per-rotor propeller model, over
    /// speeds of both signs, below, inside and above the data range.
    #[test]
    fn unrolled_rotor_wrench_matches_the_propeller_model() {
        let v = Vehicle::paper_default();
        let aero = Aero::<8>::new(&v);
        let rho = v.air_density();
        let max = v.max_speeds();
        for k in 0..200 {
            let n = RotorVector::<8>::from_fn(|i, _| {
                let u = ((k * 37 + i * 11) % 200) as f64 / 100.0 - 1.0;
                1.1 * u * max[i]
            });
            let (mut f, mut t) = (Vector3::zeros(), Vector3::zeros());
            for (i, r) in v.rotors().iter().enumerate() {
                let thrust = r.propeller.thrust(n[i], rho);
                f += r.axis * thrust;
                t += r.position.cross(&r.axis) * thrust;
                t -= r.axis * (r.spin.sign() * r.propeller.drag_torque(n[i], rho));
            }
            let (fa, ta) = aero.wrench(&n);
            let p = v.power(&n);
            assert!((aero.power(&n) - p).abs() < 1e-12 * (1.0 + p), "{k}: power");
            assert!(
                (fa - f).norm() < 1e-12 * (1.0 + f.norm()),
                "{k}: {fa} vs {f}"
            );
            assert!(
                (ta - t).norm() < 1e-12 * (1.0 + t.norm()),
                "{k}: {ta} vs {t}"
            );
        }
    }
}
