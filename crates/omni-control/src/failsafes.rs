//! The failsafes' step: each check of `commander::failsafe` asked in turn
//! (offboard loss and its hold, a rotor failure's action, the fixes, the
//! sticks, the ground link, the geofence, the battery) and the mode a
//! triggered one flies.

use crate::commander::FailsafeAction;
use crate::controller::FlightController;
use crate::topics::Mode;

impl<const N: usize> FlightController<N> {
    pub(crate) fn failsafes(&mut self) {
        let (t, l) = (self.t, self.gains.failsafe);
        let c = &mut self.commander;
        let fresh = c.offboard_fresh(t, l.offboard_timeout);
        if let Some(m) = c.failsafes.offboard_loss(c.mode, fresh, t, &mut self.log) {
            self.enter(m);
        }
        let c = &mut self.commander;
        if let Some(m) = c
            .failsafes
            .offboard_hold(c.mode, t, l.offboard_hold, &mut self.log)
        {
            self.enter(m);
        }
        if let Some((due, action)) = self.failure_action {
            if t >= due {
                self.failure_action = None;
                self.failsafe(action, "rotor failure");
            }
        }
        let action = self.commander.failsafes.link_loss(t, &l, &mut self.log);
        self.failsafe(action, "link loss");
        let ages = self.estimator.fix_ages();
        let flying = self.commander.armed && !self.land.on_ground();
        let c = &mut self.commander;
        let action = c.failsafes.fix_loss(ages, flying, &l, &mut self.log);
        self.failsafe(action, "position fix loss");
        let c = &mut self.commander;
        let fresh = c.sticks_fresh(t, l.sticks_timeout).is_some();
        let action = c.failsafes.manual_loss(c.mode, fresh, &l, &mut self.log);
        self.failsafe(action, "manual control loss");
        let (position, c) = (self.estimator.estimate().position, &mut self.commander);
        let action = c
            .failsafes
            .geofence(&position, &c.home, &c.fence, &l, &mut self.log);
        self.failsafe(action, "geofence");
        let (remaining, c) = (self.battery.remaining, &mut self.commander);
        let action = c.battery.check(remaining, &l.battery, &mut self.log);
        self.failsafe(action, "battery");
    }

    /// A failsafe's mode, unless on the ground, in it already, or landing.
    pub(crate) fn failsafe(&mut self, action: FailsafeAction, why: &str) {
        let Some(mode) = action.mode() else { return };
        let c = &self.commander;
        if !self.land.on_ground() && c.mode != mode && c.mode != Mode::Land {
            self.log.say(true, format!("failsafe ({why}): {mode:?}"));
            self.enter(mode);
        }
    }
}
