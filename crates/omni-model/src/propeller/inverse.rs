//! Thrust to speed for all rotors at once, in lockstep (the allocator's
//! last step every tick): the exact inverse of [`Propeller::thrust`].

use super::Propeller;

/// Thrust to speed for several rotors at once: the same exact inverse as
/// [`Propeller::speed_for_thrust`], written branch-free with a fixed number
/// of Newton steps so that the rotors go in lockstep
/// and the compiler can vectorise them. Agrees with the safeguarded scalar
/// inverse to 1e-12 (tested).
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedInverse<const N: usize> {
    /// 1 / (rho D^4), 1/(kg m).
    inv_k: [f64; N],
    /// 1 / reverse thrust ratio.
    inv_reverse: [f64; N],
    /// 1 / a, and sqrt(a / C_T) at the two ends of the range.
    inv_a: [f64; N],
    scale0: [f64; N],
    scale1: [f64; N],
    /// C_T = a + b n (rev/s) inside the range.
    a: [f64; N],
    b: [f64; N],
    /// T/k at the ends of the range.
    q0: [f64; N],
    q1: [f64; N],
    /// Speed limit, rad/s.
    max: [f64; N],
    /// Newton steps, or 0 for one Halley step (enough when C_T varies by
    /// under 10 %).
    steps: usize,
}

impl<const N: usize> SpeedInverse<N> {
    /// Precomputes the inverse for N propellers at air density rho (kg/m^3).
    pub fn new(props: [&Propeller; N], rho: f64) -> Self {
        let f = |g: &dyn Fn(&Propeller) -> f64| std::array::from_fn(|i| g(props[i]));
        SpeedInverse {
            inv_k: f(&|p| 1.0 / (rho * p.diameter.powi(4))),
            inv_reverse: f(&|p| 1.0 / p.reverse_ct_ratio),
            inv_a: f(&|p| 1.0 / p.ct_line().0),
            scale0: f(&|p| (p.ct_line().0 / p.ct[0]).sqrt()),
            scale1: f(&|p| (p.ct_line().0 / p.ct[1]).sqrt()),
            a: f(&|p| p.ct_line().0),
            b: f(&|p| p.ct_line().1),
            q0: f(&|p| p.ct[0] * (p.rpm_min / 60.0).powi(2)),
            q1: f(&|p| p.ct[1] * (p.rpm_max / 60.0).powi(2)),
            max: f(&|p| p.max_speed()),
            steps: if props
                .iter()
                .all(|p| (p.ct[1] - p.ct[0]).abs() < 0.1 * p.ct[0].min(p.ct[1]))
            {
                0
            } else {
                8
            },
        }
    }

    /// Signed speeds (rad/s) for signed thrusts (N), unclipped.
    #[inline]
    pub fn speeds(&self, thrust: &[f64; N]) -> [f64; N] {
        if self.steps == 0 {
            self.speeds_with::<0>(thrust)
        } else {
            self.speeds_with::<8>(thrust)
        }
    }

    /// One pass per step over all rotors (structure of arrays), so that
    /// each pass is a plain loop the compiler turns into packed SIMD.
    #[inline(always)]
    fn speeds_with<const STEPS: usize>(&self, thrust: &[f64; N]) -> [f64; N] {
        let mut q = [0.0; N];
        for i in 0..N {
            let t = thrust[i];
            let k = if t >= 0.0 { 1.0 } else { self.inv_reverse[i] };
            q[i] = t.abs() * k * self.inv_k[i];
        }
        // The speed if C_T were a; below the range C_T = ct0, above it ct1,
        // each a fixed factor away.
        let mut root = [0.0; N];
        for i in 0..N {
            root[i] = (q[i] * self.inv_a[i]).sqrt();
        }
        // Inside, C_T = a + b n: n = root g with g = (1 + x g)^-1/2, x = b
        // root / a, whose series to third order is 1 - x/2 + 5/8 x^2 - x^3
        // (error ~x^4, 1e-5 when C_T varies by 6 %); then one Halley step
        // (cubic convergence) reaches rounding, or, for a C_T that varies by
        // more than 10 %, Newton steps.
        let mut n = [0.0; N];
        for i in 0..N {
            let x = self.b[i] * self.inv_a[i] * root[i];
            n[i] = root[i] * (1.0 - x * (0.5 - x * (0.625 - x)));
        }
        if STEPS == 0 {
            // The step's numerator and denominator first, then the
            // division alone: a plain loop that packs two rotors a divide.
            let mut num = [0.0; N];
            let mut den = [0.0; N];
            for i in 0..N {
                let (a, b, m) = (self.a[i], self.b[i], n[i]);
                let f = (a + b * m) * m * m - q[i];
                let d1 = m * (2.0 * a + 3.0 * b * m);
                let d2 = 2.0 * a + 6.0 * b * m;
                num[i] = 2.0 * f * d1;
                den[i] = 2.0 * d1 * d1 - f * d2;
            }
            for i in 0..N {
                n[i] -= num[i] / den[i];
            }
        }
        for _ in 0..STEPS {
            for i in 0..N {
                let (a, b, m) = (self.a[i], self.b[i], n[i]);
                let f = (a + b * m) * m * m - q[i];
                n[i] = m - f / (m * (2.0 * a + 3.0 * b * m));
            }
        }
        let mut out = [0.0; N];
        for i in 0..N {
            let low = root[i] * self.scale0[i];
            let high = root[i] * self.scale1[i];
            // Selected bitwise, not by branches: with branches the
            // compiler sinks the whole inverse into them, rotor by rotor.
            let v = select(
                q[i] <= self.q0[i],
                low,
                select(q[i] >= self.q1[i], high, n[i]),
            );
            out[i] = 2.0 * std::f64::consts::PI * v.copysign(thrust[i]);
        }
        out
    }

    /// Speed limits, rad/s.
    pub fn max_speeds(&self) -> &[f64; N] {
        &self.max
    }
}

/// `a` where `c`, else `b`, by bit masks (no branch to sink code into).
#[inline(always)]
fn select(c: bool, a: f64, b: f64) -> f64 {
    let mask = 0u64.wrapping_sub(u64::from(c));
    f64::from_bits((a.to_bits() & mask) | (b.to_bits() & !mask))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::propeller::apc_models;

    const RHO: f64 = 1.225;

    #[test]
    fn batched_inverse_agrees_with_the_safeguarded_one() {
        let mut models = apc_models();
        models[2].reverse_ct_ratio = 0.75;
        // And a made-up one whose C_T falls by a fifth over its range.
        let mut falling = models[1].clone();
        falling.ct = [0.08, 0.064];
        falling.validate().unwrap();
        let props = [&models[0], &models[1], &models[2], &falling];
        let inv = SpeedInverse::new(props, RHO);
        for k in -500..=500 {
            let thrust: [f64; 4] = std::array::from_fn(|i| {
                let (lo, hi) = props[i].thrust_limits(RHO);
                let x = f64::from(k) / 400.0; // beyond the limits too
                if x >= 0.0 {
                    x * hi
                } else {
                    -x * lo
                }
            });
            let fast = inv.speeds(&thrust);
            for i in 0..4 {
                let slow = props[i].speed_for_thrust(thrust[i], RHO);
                assert!(
                    (fast[i] - slow).abs() <= 1e-12 * props[i].max_speed(),
                    "{} at {} N: {} vs {}",
                    props[i].name,
                    thrust[i],
                    fast[i],
                    slow
                );
            }
        }
    }
}
