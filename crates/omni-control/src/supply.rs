//! The supply's cap on the drives: the battery's voltage under load
//! limits their top speed (`omni_model::esc::speed_fraction`, as the plant
//! applies it), and the allocation, the hover margin and the failover's
//! feasible set follow it.

use omni_alloc::analysis::hover;
use omni_model::esc::speed_fraction;
use omni_model::sensing::BatteryReading;

use crate::controller::FlightController;
use crate::params::{self, limits};

/// The load's sag (V) the failover plans with is low-passed over this, s:
/// a failure's transient (full current while it turns) passes, the sag of
/// flying on stays.
pub const SAG_TAU: f64 = 10.0;

/// The supply the failover's feasible set is scaled to: the pack's resting
/// voltage (its charge, by BAT1_V_CHARGED and BAT1_V_EMPTY) less the load's
/// sag low-passed over [`SAG_TAU`]. (Scaled by the voltage of the moment,
/// a failure's own transient shrank the set it was turning into, the
/// clamp's target moved on, and one case of the failure table crashed.)
#[derive(Debug, Clone, Copy)]
pub struct SupplyPlan {
    /// Low-passed sag, V.
    sag: f64,
    /// The fraction the set was last scaled to.
    fraction: f64,
    /// When, s.
    at: f64,
}

impl Default for SupplyPlan {
    fn default() -> Self {
        SupplyPlan {
            sag: 0.0,
            fraction: 1.0,
            at: f64::NEG_INFINITY,
        }
    }
}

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
        self.plan_supply(b, cells);
    }

    /// The failover's set follows [`SupplyPlan`]'s supply, by the same
    /// step and at most as often as the allocation's cap.
    fn plan_supply(&mut self, b: BatteryReading, cells: u32) {
        let p = &self.params;
        let cell = p.get(params::BAT1_V_EMPTY)
            + b.remaining.clamp(0.0, 1.0)
                * (p.get(params::BAT1_V_CHARGED) - p.get(params::BAT1_V_EMPTY));
        let rest = f64::from(cells) * cell;
        let plan = &mut self.supply_plan;
        let sag = (rest - b.voltage).max(0.0);
        if sag.is_finite() {
            plan.sag += (sag - plan.sag) * (self.dt / SAG_TAU).min(1.0);
        }
        let f = speed_fraction(rest - plan.sag, cells);
        if (f - plan.fraction).abs() >= limits::SUPPLY_STEP
            && self.t - plan.at >= limits::SUPPLY_EVERY
        {
            plan.fraction = f;
            plan.at = self.t;
            self.failover.set_supply(f);
        }
    }
}
