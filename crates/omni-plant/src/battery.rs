//! The flight battery: a 4S LiPo drained by the rotors' shaft power (Eq. 7)
//! through the motor drives. Voltage falls linearly with charge used (3.5 to
//! 4.2 V per cell) and with current through an internal resistance.

/// Cells in series (4S).
pub const CELLS: u32 = 4;
/// Cell voltage full, V.
pub const CELL_FULL: f64 = 4.2;
/// Cell voltage empty, V.
pub const CELL_EMPTY: f64 = 3.5;
/// Capacity of the default battery, mAh.
pub const CAPACITY_MAH: f64 = 5000.0;

/// Battery state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// Capacity, mAh.
    pub capacity_mah: f64,
    /// Efficiency of motors and drives, 0..1.
    pub efficiency: f64,
    /// Charge used, mAh.
    pub used_mah: f64,
    /// Present current, A.
    pub current: f64,
}

impl Default for Battery {
    /// 5000 mAh, 85 % efficient drives, full.
    fn default() -> Self {
        Battery {
            capacity_mah: CAPACITY_MAH,
            efficiency: 0.85,
            used_mah: 0.0,
            current: 0.0,
        }
    }
}

impl Battery {
    /// Remaining charge, 0..1.
    #[inline]
    pub fn remaining(&self) -> f64 {
        (1.0 - self.used_mah / self.capacity_mah).clamp(0.0, 1.0)
    }

    /// Terminal voltage, V.
    #[inline]
    pub fn voltage(&self) -> f64 {
        self.voltage_at(self.remaining())
    }

    /// Terminal voltage with `remaining` (0..1, this pack's
    /// [`Battery::remaining`]) left, V.
    #[inline]
    pub fn voltage_at(&self, remaining: f64) -> f64 {
        f64::from(CELLS) * (CELL_EMPTY + (CELL_FULL - CELL_EMPTY) * remaining) - 0.01 * self.current
    }

    /// Draws shaft power `power` (W) for `dt` s.
    #[inline]
    pub fn drain(&mut self, power: f64, dt: f64) {
        // One division each (this runs every tick): I = P / (eta V), and
        // mAh = A s / 3.6.
        const MAH_PER_AS: f64 = 1.0 / 3.6;
        self.current = power / (self.efficiency * self.voltage().max(1.0));
        self.used_mah += self.current * dt * MAH_PER_AS;
    }

    /// PX4 SITL's simulated drain (SIM_BAT_DRAIN): the charge also falls
    /// from full to `floor` (0..1 remaining) in `period` s, for `dt` s, and
    /// not below `floor` by this drain (a period of 0 is none).
    #[inline]
    pub fn drain_to(&mut self, floor: f64, period: f64, dt: f64) {
        if !(period > 0.0) {
            return;
        }
        let floor_used = (1.0 - floor.clamp(0.0, 1.0)) * self.capacity_mah;
        if self.used_mah < floor_used {
            let step = floor_used * dt / period;
            self.used_mah = (self.used_mah + step).min(floor_used);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charge_is_the_integral_of_current() {
        let mut b = Battery::default();
        let mut integral = 0.0;
        // 500 W of shaft power for 60 s from a full 4S pack (16.8 V).
        for _ in 0..60_000 {
            b.drain(500.0, 0.001);
            integral += b.current * 0.001 / 3.6;
        }
        assert!((b.used_mah - integral).abs() < 1e-9);
        // P / (eta V) with V between 16.8 and the loaded voltage: 35 A.
        assert!((34.0..37.0).contains(&b.current), "{}", b.current);
        assert!((570.0..620.0).contains(&b.used_mah), "{}", b.used_mah);
        assert!((b.remaining() - (1.0 - b.used_mah / 5000.0)).abs() < 1e-12);
        assert!(b.voltage() < 16.8 - 0.7 * 4.0 * (1.0 - b.remaining()) + 1e-9);
    }
}
