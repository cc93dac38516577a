//! Keeping rotors out of the band around zero speed that their drives
//! cannot hold (`omni_model::esc`). A reversible rotor's thrust goes as
//! n|n|: near zero speed it has no thrust gain, and to change sign its drive
//! must stop and restart. With more rotors than degrees of freedom, Y has a
//! null space that can move thrust away from zero without changing the
//! wrench. So each rotor has a sign (the side of zero it runs on, the
//! hysteresis state), and its thrust box is that side only, at least
//! `delta` (the thrust at CA_BAND_MARGIN times the band speed) from zero:
//!
//!   sign +1:  delta+_i <= u_i <= hi_i        sign -1:  lo_i <= u_i <= -delta-_i
//!
//! The allocation problem on that box is the same lexicographic QP (and
//! convex). Signs change only when they must: when the box cannot attain
//! what the full box [lo, hi] attains. This module holds the signs and
//! builds the boxes; the allocator decides.

use omni_model::{RotorVector, Vehicle};

/// The signs of the rotors and the thrust each keeps from zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band<const N: usize> {
    /// Least forward thrust, N, per rotor (0: no band).
    delta_up: RotorVector<N>,
    /// Least reverse thrust magnitude, N, per rotor.
    delta_down: RotorVector<N>,
    /// The side each rotor runs on: +1, -1, or 0 before it was chosen.
    signs: [f64; N],
    /// One-way rotors always run forward.
    one_way: [bool; N],
    /// The drives are not ideal (a band, or a reversal delay).
    active: bool,
    /// Allocations since each rotor last changed side.
    since_flip: [u32; N],
    /// When a change of side is worth it.
    pub hysteresis: Hysteresis,
}

/// When a change of side is worth its cost (a reversal: the rotor gives no
/// thrust for the drive's spin-down and delay): when it gains, and not back
/// again at once. Counted in allocations (ticks). Measured on the
/// attitude-steps scenario: waiting for a shortfall to last (10 to 100
/// allocations) before changing, or a dwell of 600 or more, let the error
/// grow until the vehicle was lost; these defaults keep it within 12 cm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hysteresis {
    /// Allocations a rotor keeps a new side before it may change again.
    pub dwell: u32,
    /// Weighted wrench error norm |W^1/2 (Y u - w)| the sides must lose,
    /// against the full box, for a change.
    pub gain: f64,
    /// A loss this many times `gain` changes sides within the dwell too:
    /// sides that cannot give the demand by that much push the vehicle
    /// the wrong way while the dwell lasts (random full sticks every 0.1 s
    /// kept 20 N of side force opposite to the demand for 2 s and lost
    /// the vehicle; see firmware-sim's sticks test).
    pub urgent: f64,
}

impl Default for Hysteresis {
    /// Dwell 300 allocations (0.3 s at 1 kHz); a gain of 0.5 (0.5 N
    /// sideways, 0.16 N along z or 0.05 N m of torque at the default
    /// weights); urgent at 10 times the gain (5 N sideways).
    fn default() -> Self {
        Hysteresis {
            dwell: 300,
            gain: 0.5,
            urgent: 10.0,
        }
    }
}

impl<const N: usize> Band<N> {
    /// The band of a vehicle's drives, kept `margin` times its speed away
    /// from zero (margin 0: no band).
    pub fn new(v: &Vehicle<N>, margin: f64) -> Band<N> {
        let speed = v.band_speeds() * margin;
        // A one-way rotor never reverses: stopping it costs no reversal,
        // so it may run down to zero (its drive then stops it).
        let one_way_speed = RotorVector::<N>::from_fn(|i, _| {
            if v.rotors()[i].reversible {
                speed[i]
            } else {
                0.0
            }
        });
        let up = v.thrusts_for_speeds(&one_way_speed);
        let down = -v.thrusts_for_speeds(&(-speed));
        let one_way: [bool; N] = std::array::from_fn(|i| !v.rotors()[i].reversible);
        Band {
            delta_up: up,
            delta_down: down,
            signs: std::array::from_fn(|i| if one_way[i] { 1.0 } else { 0.0 }),
            one_way,
            active: margin > 0.0 && (v.spec().esc.band > 0.0 || v.spec().esc.reversal_delay > 0.0),
            since_flip: [u32::MAX; N],
            hysteresis: Hysteresis::default(),
        }
    }

    /// One allocation passed.
    pub fn tick(&mut self) {
        for s in &mut self.since_flip {
            *s = s.saturating_add(1);
        }
    }

    /// Whether the sides matter: the drives have a band or a reversal
    /// delay (with neither, thrust passes through zero freely).
    pub fn active(&self) -> bool {
        self.active
    }

    /// The sides now (+1, -1, 0 undecided).
    pub fn signs(&self) -> &[f64; N] {
        &self.signs
    }

    /// Whether every reversible rotor has a side.
    pub fn decided(&self) -> bool {
        self.signs.iter().all(|s| *s != 0.0)
    }

    /// The box of `signs` inside `full` (fixed rotors stay so; undecided
    /// ones keep the full range; all of `full` when the band is not active).
    pub fn bounds(
        &self,
        full: &(RotorVector<N>, RotorVector<N>),
        signs: &[f64; N],
    ) -> (RotorVector<N>, RotorVector<N>) {
        let (mut lo, mut hi) = *full;
        if !self.active {
            return (lo, hi);
        }
        for i in 0..N {
            if lo[i] == hi[i] {
                continue; // fixed: failed, or held while reversing
            }
            if signs[i] > 0.0 {
                lo[i] = self.delta_up[i].min(hi[i]);
            } else if signs[i] < 0.0 {
                hi[i] = (-self.delta_down[i]).max(lo[i]);
            }
        }
        (lo, hi)
    }

    /// The sides a thrust vector runs on (zero counts as forward); one-way
    /// rotors stay forward.
    pub fn sides_of(&self, u: &RotorVector<N>) -> [f64; N] {
        std::array::from_fn(|i| {
            if self.one_way[i] || u[i] >= 0.0 {
                1.0
            } else {
                -1.0
            }
        })
    }

    /// The sides of `u` where it is clear of the band, the current sides
    /// elsewhere and (unless `urgent`) for rotors that changed side less
    /// than the dwell ago: the sides that would let a thrust like `u` run.
    pub fn proposal(&self, u: &RotorVector<N>, urgent: bool) -> [f64; N] {
        std::array::from_fn(|i| {
            let clear = u[i] >= self.delta_up[i] || u[i] <= -self.delta_down[i];
            let may = urgent || self.may_change(i);
            if self.one_way[i] {
                1.0
            } else if (clear && may) || self.signs[i] == 0.0 {
                if u[i] >= 0.0 {
                    1.0
                } else {
                    -1.0
                }
            } else {
                self.signs[i]
            }
        })
    }

    /// Takes these sides (a rotor that changes side starts its dwell).
    pub fn set_signs(&mut self, signs: [f64; N]) {
        for ((new, old), since) in signs.iter().zip(&self.signs).zip(&mut self.since_flip) {
            if new != old && *old != 0.0 {
                *since = 0;
            }
        }
        self.signs = signs;
    }

    /// Each rotor at `scale` times its band thrust on its side `signs`
    /// (one-way rotors forward), N; zero when the band is not active.
    pub fn target(&self, signs: &[f64; N], scale: f64) -> RotorVector<N> {
        RotorVector::<N>::from_fn(|i, _| {
            if !self.active {
                0.0
            } else if signs[i] < 0.0 {
                -scale * self.delta_down[i]
            } else if signs[i] > 0.0 || self.one_way[i] {
                scale * self.delta_up[i]
            } else {
                0.0
            }
        })
    }

    /// The least forward and reverse thrust magnitudes clear of the band,
    /// per rotor, N (zero for one-way rotors' forward edge).
    pub fn edges(&self) -> (RotorVector<N>, RotorVector<N>) {
        (self.delta_up, self.delta_down)
    }

    /// The speed (rad/s) of rotor `i` at its band's edge on its side.
    pub fn edge_speed(&self, i: usize, v: &Vehicle<N>) -> f64 {
        let mut u = RotorVector::<N>::zeros();
        u[i] = if self.signs[i] < 0.0 {
            -self.delta_down[i]
        } else {
            self.delta_up[i]
        };
        v.speeds_for_thrusts(&u)[i]
    }

    /// Whether rotor `i` may change side now: reversible, and its dwell
    /// since the last change is over.
    pub fn may_change(&self, i: usize) -> bool {
        !self.one_way[i] && self.since_flip[i] >= self.hysteresis.dwell
    }

    /// Whether rotor `i`'s thrust `u` (N) lies strictly inside its band.
    pub fn inside(&self, i: usize, u: f64) -> bool {
        u < self.delta_up[i] && u > -self.delta_down[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_keep_each_side_clear_of_the_band() {
        let v = Vehicle::paper_default();
        let mut b = Band::new(&v, 1.25);
        assert!(b.active() && !b.decided());
        let (lo, hi) = v.thrust_limits();
        let full = (lo, hi);
        let u = RotorVector::<8>::from_fn(|i, _| if i % 2 == 0 { 3.0 } else { -0.01 });
        let sides = b.proposal(&u, false);
        assert_eq!(sides, [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]);
        b.set_signs(sides);
        let (blo, bhi) = b.bounds(&full, b.signs());
        // 1.25 x 10 % of 35,000 rpm = 4,375 rpm: C_T rho n^2 D^4 with the
        // C_T of that speed (0.0646, against 0.0685 at full speed).
        let n = 4375.0 / 60.0;
        let p = &v.rotors()[0].propeller;
        let ct = p.ct[0] + (p.ct[1] - p.ct[0]) * (4375.0 - p.rpm_min) / (p.rpm_max - p.rpm_min);
        let edge = ct * v.air_density() * n * n * p.diameter.powi(4);
        assert!(
            (blo[0] - edge).abs() < 1e-9 && (edge - 0.2277).abs() < 1e-4,
            "{} {edge}",
            blo[0]
        );
        assert_eq!((bhi[0], blo[1]), (hi[0], lo[1]));
        assert!((bhi[1] + edge).abs() < 1e-9);
        // Where u is inside the band the current side is kept.
        let near = RotorVector::<8>::repeat(0.1);
        assert_eq!(b.proposal(&near, false), sides);
        assert!(b.inside(0, 0.1) && !b.inside(0, 0.3));
    }
}
