//! Propeller aerodynamics: the paper's Eq. 6-8 with coefficients that vary
//! linearly with speed over each model's data range (Table 2).
//!
//! Speeds are signed angular speeds in rad/s (SI); the formulas use rev/s
//! internally as the paper does. A positive speed gives thrust along the
//! rotor axis, a negative one (the reversed propeller) against it.

use std::f64::consts::PI;

mod inverse;
pub use inverse::SpeedInverse;

/// Radians per second in one revolution per minute.
pub const RPM: f64 = 2.0 * PI / 60.0;

/// One propeller model: geometry and its C_T, C_P data over a speed range.
#[derive(Debug, Clone, PartialEq)]
pub struct Propeller {
    /// Model name, as vehicle files refer to it.
    pub name: String,
    /// Diameter D, m.
    pub diameter: f64,
    /// Geometric pitch, m (informative only).
    pub pitch: f64,
    /// Lower end of the data range, rpm (coefficients are held constant below).
    pub rpm_min: f64,
    /// Upper end of the data range and the rotor's speed limit, rpm.
    pub rpm_max: f64,
    /// Thrust coefficient C_T at `rpm_min` and at `rpm_max` (dimensionless).
    pub ct: [f64; 2],
    /// Power coefficient C_P at `rpm_min` and at `rpm_max` (dimensionless).
    pub cp: [f64; 2],
    /// Reverse thrust coefficient as a fraction of the forward one (1: equal).
    pub reverse_ct_ratio: f64,
}

/// Why a propeller's data cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PropellerError {
    /// A dimension or coefficient that must be positive is not.
    #[error("`{field}` must be positive, got {value}")]
    NotPositive {
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value beyond what any propeller has.
    #[error("`{field}` must be {bound}, got {value}")]
    Unphysical {
        /// The offending field.
        field: &'static str,
        /// What it must be.
        bound: &'static str,
        /// Its value.
        value: f64,
    },
    /// The speed range is empty or inverted.
    #[error("`rpm_range` must rise: got [{0}, {1}]")]
    BadRange(f64, f64),
    /// Thrust would fall as speed rises somewhere in the range.
    #[error("thrust must rise with speed over the whole range; C_T falls too steeply")]
    NotMonotonic,
}

impl Propeller {
    /// Checks the data: positive sizes and coefficients, a rising range, and
    /// thrust that rises with speed (so that speed <-> thrust is one-to-one).
    pub fn validate(&self) -> Result<(), PropellerError> {
        let positive = [
            ("diameter", self.diameter),
            ("ct_range", self.ct[0].min(self.ct[1])),
            ("cp_range", self.cp[0].min(self.cp[1])),
            ("reverse_ct_ratio", self.reverse_ct_ratio),
            ("rpm_range", self.rpm_min),
        ];
        for (field, value) in positive {
            if !(value > 0.0) {
                return Err(PropellerError::NotPositive { field, value });
            }
        }
        if !(self.pitch >= 0.0) {
            return Err(PropellerError::NotPositive {
                field: "pitch",
                value: self.pitch,
            });
        }
        if !(self.rpm_max > self.rpm_min) {
            return Err(PropellerError::BadRange(self.rpm_min, self.rpm_max));
        }
        let limits = [
            ("diameter", self.diameter, 2.0, "at most 2 m"),
            ("pitch", self.pitch, 2.0, "at most 2 m"),
            ("rpm_range", self.rpm_max, 100_000.0, "at most 100000 rpm"),
            ("ct_range", self.ct[0].max(self.ct[1]), 1.0, "below 1"),
            ("cp_range", self.cp[0].max(self.cp[1]), 1.0, "below 1"),
            (
                "reverse_ct_ratio",
                self.reverse_ct_ratio,
                1.5,
                "at most 1.5",
            ),
        ];
        for (field, value, most, bound) in limits {
            if value > most {
                return Err(PropellerError::Unphysical {
                    field,
                    bound,
                    value,
                });
            }
        }
        // T/k = (a + b n) n^2 on the range; dT/dn = 2 a n + 3 b n^2 > 0 there.
        let (a, b) = self.ct_line();
        let n_hi = self.rpm_max * RPM / (2.0 * PI);
        let n_lo = self.rpm_min * RPM / (2.0 * PI);
        if 2.0 * a + 3.0 * b * n_hi <= 0.0 || 2.0 * a + 3.0 * b * n_lo <= 0.0 {
            return Err(PropellerError::NotMonotonic);
        }
        Ok(())
    }

    /// Largest rotor speed magnitude, rad/s.
    pub fn max_speed(&self) -> f64 {
        self.rpm_max * RPM
    }

    /// Thrust coefficient C_T at a signed speed (rad/s); linear in |speed| over
    /// the data range, held at the end values outside it.
    pub fn ct_at(&self, speed: f64) -> f64 {
        lerp_clamped(self.ct, self.rpm_min, self.rpm_max, speed.abs() / RPM)
    }

    /// Power coefficient C_P at a signed speed (rad/s), as `ct_at`.
    pub fn cp_at(&self, speed: f64) -> f64 {
        lerp_clamped(self.cp, self.rpm_min, self.rpm_max, speed.abs() / RPM)
    }

    /// Signed thrust along the rotor axis, N, at a signed speed (rad/s) and air
    /// density rho (kg/m^3): T = C_T rho N^2 D^4 (Eq. 6), N in rev/s.
    pub fn thrust(&self, speed: f64, rho: f64) -> f64 {
        let n = speed / (2.0 * PI);
        let t = self.ct_at(speed) * rho * n * n * self.diameter.powi(4);
        if speed >= 0.0 {
            t
        } else {
            -self.reverse_ct_ratio * t
        }
    }

    /// Drag torque magnitude about the axis, N m, signed like the speed:
    /// Q = C_Q rho N^2 D^5 with C_Q = C_P / (2 pi) (Eq. 8).
    pub fn drag_torque(&self, speed: f64, rho: f64) -> f64 {
        let n = speed / (2.0 * PI);
        self.cp_at(speed) / (2.0 * PI) * rho * n * n.abs() * self.diameter.powi(5)
    }

    /// Shaft power, W, at a signed speed (rad/s): P = C_P rho |N|^3 D^5 (Eq. 7).
    pub fn power(&self, speed: f64, rho: f64) -> f64 {
        let n = (speed / (2.0 * PI)).abs();
        self.cp_at(speed) * rho * n.powi(3) * self.diameter.powi(5)
    }

    /// Drag torque per unit thrust, m: (C_Q / C_T) D at a signed speed (rad/s),
    /// for the reverse direction divided by the reverse ratio.
    pub fn drag_arm(&self, speed: f64) -> f64 {
        let arm = self.cp_at(speed) / (2.0 * PI) / self.ct_at(speed) * self.diameter;
        if speed >= 0.0 {
            arm
        } else {
            arm / self.reverse_ct_ratio
        }
    }

    /// Signed speed (rad/s) that gives a signed thrust (N): the exact inverse
    /// of [`Propeller::thrust`], unbounded (callers clip to `max_speed`).
    pub fn speed_for_thrust(&self, thrust: f64, rho: f64) -> f64 {
        if thrust == 0.0 || !thrust.is_finite() {
            return if thrust.is_nan() { f64::NAN } else { 0.0 };
        }
        let magnitude = if thrust > 0.0 {
            thrust
        } else {
            -thrust / self.reverse_ct_ratio
        };
        let n = self.rev_s_for_forward_thrust(magnitude, rho);
        2.0 * PI * n.copysign(thrust)
    }

    /// Thrust range the rotor can give, N: (most negative, most positive).
    pub fn thrust_limits(&self, rho: f64) -> (f64, f64) {
        let w = self.max_speed();
        (self.thrust(-w, rho), self.thrust(w, rho))
    }

    /// C_T over the range as a line in rev/s: C_T = a + b n.
    fn ct_line(&self) -> (f64, f64) {
        let n0 = self.rpm_min / 60.0;
        let n1 = self.rpm_max / 60.0;
        let b = (self.ct[1] - self.ct[0]) / (n1 - n0);
        (self.ct[0] - b * n0, b)
    }

    /// rev/s giving a positive forward thrust: closed form outside the range,
    /// safeguarded Newton on the cubic (a + b n) n^2 = T/k inside it.
    fn rev_s_for_forward_thrust(&self, thrust: f64, rho: f64) -> f64 {
        let k = rho * self.diameter.powi(4);
        let q = thrust / k;
        let n0 = self.rpm_min / 60.0;
        let n1 = self.rpm_max / 60.0;
        if q <= self.ct[0] * n0 * n0 {
            return (q / self.ct[0]).sqrt();
        }
        if q >= self.ct[1] * n1 * n1 {
            return (q / self.ct[1]).sqrt();
        }
        let (a, b) = self.ct_line();
        let f = |n: f64| (a + b * n) * n * n - q;
        let (mut lo, mut hi) = (n0, n1);
        let mut n = (q / (a + b * 0.5 * (n0 + n1))).sqrt().clamp(lo, hi);
        for _ in 0..100 {
            let fx = f(n);
            if fx == 0.0 {
                return n;
            }
            if fx > 0.0 {
                hi = n;
            } else {
                lo = n;
            }
            let d = 2.0 * a * n + 3.0 * b * n * n;
            let mut next = n - fx / d;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - n).abs() <= 1e-15 * n {
                return next;
            }
            n = next;
        }
        n
    }
}

/// Linear interpolation of `v` between x0 and x1, held constant outside.
fn lerp_clamped(v: [f64; 2], x0: f64, x1: f64, x: f64) -> f64 {
    let s = ((x - x0) / (x1 - x0)).clamp(0.0, 1.0);
    v[0] + s * (v[1] - v[0])
}

/// The APC models of the paper's Table 2, as shipped in `data/apc-propellers.toml`.
pub fn apc_models() -> Vec<Propeller> {
    crate::file::builtin_propellers()
}

#[cfg(test)]
mod tests {
    use super::*;

    const RHO: f64 = 1.225;

    #[test]
    fn apc_models_are_valid() {
        for p in apc_models() {
            p.validate().unwrap();
        }
    }

    #[test]
    fn coefficients_are_linear_over_the_range_and_held_outside() {
        let p = &apc_models()[1];
        assert_eq!(p.ct_at(1000.0 * RPM), 0.0644);
        assert!((p.ct_at(35000.0 * RPM) - 0.0685).abs() < 1e-15);
        assert!((p.ct_at(18000.0 * RPM) - (0.0644 + 0.5 * 0.0041)).abs() < 1e-15);
        assert_eq!(p.ct_at(100.0 * RPM), 0.0644);
        assert_eq!(p.ct_at(-50000.0 * RPM), 0.0685);
        assert!((p.cp_at(-18000.0 * RPM) - 0.0295).abs() < 1e-15);
    }

    #[test]
    fn thrust_matches_eq6_by_hand() {
        // APC 2 at 20,000 rpm: C_T = 0.0644 + 0.0041 * 19/34.
        let p = &apc_models()[1];
        let ct = 0.0644 + 0.0041 * 19.0 / 34.0;
        let n: f64 = 20000.0 / 60.0;
        let t = ct * RHO * n * n * 0.1524_f64.powi(4);
        assert!((p.thrust(20000.0 * RPM, RHO) - t).abs() < 1e-12);
        assert!((p.thrust(-20000.0 * RPM, RHO) + t).abs() < 1e-12);
        let power = (0.0306 - 0.0022 * 19.0 / 34.0) * RHO * n.powi(3) * 0.1524_f64.powi(5);
        assert!((p.power(20000.0 * RPM, RHO) - power).abs() < 1e-9);
        let q = p.drag_torque(20000.0 * RPM, RHO);
        assert!((q * 20000.0 * RPM - power).abs() < 1e-9, "P = Q omega");
    }

    #[test]
    fn speed_and_thrust_convert_exactly_both_ways() {
        for mut p in apc_models() {
            for ratio in [1.0, 0.8] {
                p.reverse_ct_ratio = ratio;
                let w_max = p.max_speed();
                for i in -200..=200 {
                    // Speeds inside, at and beyond the data range, both senses.
                    let w = w_max * 1.2 * f64::from(i) / 200.0;
                    let t = p.thrust(w, RHO);
                    let back = p.speed_for_thrust(t, RHO);
                    assert!(
                        (back - w).abs() <= 1e-9 * w_max,
                        "{} at {w}: got {back}",
                        p.name
                    );
                    assert!((p.thrust(back, RHO) - t).abs() <= 1e-12 * t.abs().max(1.0));
                    if w != 0.0 {
                        assert_eq!(t.signum(), w.signum(), "thrust has the sign of speed");
                    }
                }
            }
        }
    }

    #[test]
    fn reverse_ratio_scales_negative_thrust_only() {
        let mut p = apc_models()[1].clone();
        let w = 30000.0 * RPM;
        let forward = p.thrust(w, RHO);
        p.reverse_ct_ratio = 0.7;
        assert_eq!(p.thrust(w, RHO), forward);
        assert!((p.thrust(-w, RHO) + 0.7 * forward).abs() < 1e-12);
        let (lo, hi) = p.thrust_limits(RHO);
        assert!((lo + 0.7 * hi).abs() < 1e-12);
    }

    #[test]
    fn bad_data_is_refused() {
        let mut p = apc_models()[0].clone();
        p.diameter = 0.0;
        assert!(matches!(
            p.validate(),
            Err(PropellerError::NotPositive {
                field: "diameter",
                ..
            })
        ));
        let mut p = apc_models()[0].clone();
        p.rpm_max = 500.0;
        assert_eq!(p.validate(), Err(PropellerError::BadRange(1000.0, 500.0)));
        let mut p = apc_models()[0].clone();
        p.ct = [0.09, 0.0001];
        assert_eq!(p.validate(), Err(PropellerError::NotMonotonic));
    }
}
