//! The supply's cap on the drives: the battery's voltage under load
//! limits their top speed (`omni_model::esc::speed_fraction`, as the plant
//! applies it), and the allocation and the hover margin follow it.

use omni_alloc::analysis::hover;
use omni_model::esc::speed_fraction;
use omni_model::sensing::BatteryReading;

use crate::controller::FlightController;
use crate::params::{self, limits};

impl<const N: usize> FlightController<N> {
    /// The hover margin over the allocation's box now (kept if it cannot
    /// be found).
    pub(crate) fn refresh_hover(&mut self) {
        if let Ok(h) = hover(&self.vehicle, &self.alloc) {
            self.hover = h;
        }
    }

    /// The battery's voltage caps the drives' top speed: the allocation
    /// takes the new cap when it moved by SUPPLY_STEP (at most every
    /// SUPPLY_EVERY s; its QP is built again), the hover margin with it.
    pub(crate) fn follow_supply(&mut self, b: BatteryReading) {
        self.battery = b;
        let cells = self.params.get(params::BAT1_N_CELLS) as u32;
        let f = speed_fraction(b.voltage, cells);
        let moved = (f - self.alloc.supply()).abs() >= limits::SUPPLY_STEP;
        if moved && self.t - self.supply_at >= limits::SUPPLY_EVERY {
            self.supply_at = self.t;
            self.alloc.set_supply(f);
            self.refresh_hover();
        }
    }
}
