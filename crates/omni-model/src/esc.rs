//! Bidirectional ESCs as they behave. A sensorless drive of a reversible
//! rotor cannot hold a speed in a band around zero (it needs back-EMF to
//! commutate): a command inside the band is a stop, and the motor coasts
//! down with its lag. To reverse, the drive first lets the motor spin down
//! to a standstill, waits the reversal delay (it must stop, choose the new
//! commutation sense and start again), then drives the new sense. Outside
//! the band, and in its own sense, it follows the command as an ideal drive.
//!
//! [`Esc::drive`] turns the speed commands into the speeds each motor is
//! driven towards over the next step (held over the step, which the
//! plant's first-order motor then follows). The same model predicts, in the
//! flight controller, what a working motor does.

use crate::vehicle::{EscSpec, RotorVector};

/// Cell voltage at which a drive still reaches its rotor's rated top
/// speed, V: the rating holds down to a pack near empty (the simulated
/// pack's cell reaches 3.6 V at 14 % remaining), and below it, or under a
/// heavy load's sag, the top speed falls with the voltage.
pub const CELL_NOMINAL: f64 = 3.6;

/// The share (0..1) of its rated top speed a drive reaches on a supply of
/// `voltage` (V, under load) from `cells` cells: a motor's top speed goes
/// with its voltage (Kv), capped at the rating, so a full pack gives the
/// rating and a sagging one less.
#[inline]
pub fn speed_fraction(voltage: f64, cells: u32) -> f64 {
    let rated = f64::from(cells) * CELL_NOMINAL;
    if voltage >= rated {
        return 1.0; // the common case, without a division (every tick)
    }
    let f = voltage / rated;
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// A motor spinning slower than this share of its band counts as stopped.
pub const STOPPED_SHARE_OF_BAND: f64 = 0.1;

/// The drives of `N` rotors and their state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Esc<const N: usize> {
    /// Half-width of each drive's band, rad/s.
    band: RotorVector<N>,
    /// Time at standstill before a reversed start, s.
    delay: f64,
    /// The sense each motor turns (or last turned): +1 or -1; 0 before it
    /// first ran (a first start goes either way at once).
    sense: [f64; N],
    /// Time still to wait at standstill before reversing, s.
    wait: [f64; N],
    /// Whether a drive is reversing (spinning down, or waiting to restart).
    reversing: [bool; N],
}

impl<const N: usize> Esc<N> {
    /// Drives for rotors of speed limits `max` (rad/s), not yet run.
    pub fn new(spec: &EscSpec, max: &RotorVector<N>) -> Esc<N> {
        Esc {
            band: max * spec.band,
            delay: spec.reversal_delay,
            sense: [0.0; N],
            wait: [spec.reversal_delay; N],
            reversing: [false; N],
        }
    }

    /// Whether the drives hold any speed and reverse at once (no band, no delay).
    pub fn ideal(&self) -> bool {
        self.delay == 0.0 && self.band.iter().all(|b| *b == 0.0)
    }

    /// Which drives are reversing now.
    pub fn reversing(&self) -> &[bool; N] {
        &self.reversing
    }

    /// The sense each motor turns (or last turned): +1 or -1 (0: never ran).
    pub fn senses(&self) -> &[f64; N] {
        &self.sense
    }

    /// The speeds (rad/s) the motors are driven towards over the next step
    /// of `dt` s, for speed commands `cmd` and the motors' speeds now.
    #[inline]
    pub fn drive(
        &mut self,
        cmd: &RotorVector<N>,
        speed: &RotorVector<N>,
        dt: f64,
    ) -> RotorVector<N> {
        if self.ideal() {
            return *cmd;
        }
        RotorVector::<N>::from_fn(|i, _| self.drive_one(i, cmd[i], speed[i], dt))
    }

    fn drive_one(&mut self, i: usize, c: f64, n: f64, dt: f64) -> f64 {
        if c.abs() < self.band[i] {
            // Inside the band: the drive cannot hold it; the motor coasts.
            self.reversing[i] = false;
            return 0.0;
        }
        if self.sense[i] == 0.0 {
            self.sense[i] = c.signum();
        }
        if c.signum() == self.sense[i] {
            self.reversing[i] = false;
            self.wait[i] = self.delay;
            return c;
        }
        self.reversing[i] = true;
        if n.abs() > STOPPED_SHARE_OF_BAND * self.band[i] {
            self.wait[i] = self.delay;
            return 0.0;
        }
        if self.wait[i] > 0.5 * dt {
            self.wait[i] -= dt;
            return 0.0;
        }
        self.sense[i] = c.signum();
        self.reversing[i] = false;
        self.wait[i] = self.delay;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first-order motor (time constant `tau`) driven one step exactly.
    fn follow(n: f64, target: f64, dt: f64, tau: f64) -> f64 {
        target + (n - target) * (-dt / tau).exp()
    }

    #[test]
    fn an_ideal_drive_passes_the_command_through() {
        let spec = EscSpec {
            band: 0.0,
            reversal_delay: 0.0,
        };
        let mut esc = Esc::<2>::new(&spec, &RotorVector::<2>::repeat(1000.0));
        assert!(esc.ideal());
        let cmd = RotorVector::<2>::new(-300.0, 5.0);
        assert_eq!(
            esc.drive(&cmd, &RotorVector::<2>::new(200.0, 0.0), 0.001),
            cmd
        );
    }

    #[test]
    fn a_command_in_the_band_stops_the_motor() {
        let spec = EscSpec::default();
        let mut esc = Esc::<1>::new(&spec, &RotorVector::<1>::repeat(1000.0));
        let target = |esc: &mut Esc<1>, c: f64, n: f64| {
            esc.drive(&RotorVector::<1>::new(c), &RotorVector::<1>::new(n), 0.001)[0]
        };
        assert_eq!(target(&mut esc, 99.0, 500.0), 0.0);
        assert_eq!(target(&mut esc, 101.0, 500.0), 101.0);
        assert_eq!(
            target(&mut esc, -99.0, 500.0),
            0.0,
            "within the band either way"
        );
    }

    /// A reversal from +500 to -500 rad/s (limit 1000, band 100, delay
    /// 50 ms, lag 20 ms, 1 ms steps): the motor coasts down, e^(-t/tau),
    /// until it is below 10 rad/s, which takes tau ln(50) = 78.2 ms; then
    /// it waits 50 ms; then it runs up towards -500 as 1 - e^(-t/tau).
    #[test]
    fn a_reversal_spins_down_waits_at_standstill_then_starts_the_other_way() {
        let (dt, tau) = (0.001, 0.02);
        let spec = EscSpec {
            band: 0.1,
            reversal_delay: 0.05,
        };
        let mut esc = Esc::<1>::new(&spec, &RotorVector::<1>::repeat(1000.0));
        // A first start goes either way at once.
        let first = esc.drive(
            &RotorVector::<1>::new(500.0),
            &RotorVector::<1>::zeros(),
            dt,
        );
        assert_eq!((first[0], esc.senses()[0]), (500.0, 1.0));
        let cmd = RotorVector::<1>::new(-500.0);
        let mut n = 500.0;
        let mut stopped_at = None;
        let mut started_at = None;
        for k in 0..400 {
            let target = esc.drive(&cmd, &RotorVector::<1>::new(n), dt)[0];
            if target == 0.0 && n.abs() <= 10.0 && stopped_at.is_none() {
                stopped_at = Some(k);
            }
            if target != 0.0 && started_at.is_none() {
                started_at = Some(k);
                assert!(!esc.reversing()[0] && esc.senses()[0] == -1.0);
            }
            if started_at.is_none() {
                assert!(esc.reversing()[0]);
            }
            n = follow(n, target, dt, tau);
        }
        let (stop, start) = (stopped_at.unwrap(), started_at.unwrap());
        let spin_down = tau * (500.0f64 / 10.0).ln();
        assert_eq!(stop, (spin_down / dt).ceil() as usize, "spin-down");
        assert_eq!(start - stop, 50, "the reversal delay, in steps");
        let t = (400 - start) as f64 * dt;
        assert!(
            (n - (-500.0 * (1.0 - (-t / tau).exp()))).abs() < 1e-6 * 500.0,
            "{n}"
        );
    }

    #[test]
    fn a_command_back_in_the_old_sense_cancels_the_reversal() {
        let mut esc = Esc::<1>::new(&EscSpec::default(), &RotorVector::<1>::repeat(1000.0));
        let one = |esc: &mut Esc<1>, c: f64, n: f64| {
            esc.drive(&RotorVector::<1>::new(c), &RotorVector::<1>::new(n), 0.001)[0]
        };
        assert_eq!(one(&mut esc, 300.0, 0.0), 300.0);
        assert_eq!(one(&mut esc, -300.0, 400.0), 0.0);
        assert!(esc.reversing()[0]);
        assert_eq!(one(&mut esc, 300.0, 380.0), 300.0);
        assert!(!esc.reversing()[0] && esc.senses()[0] == 1.0);
    }
}
