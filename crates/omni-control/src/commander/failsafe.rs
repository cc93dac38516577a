//! Failsafes as PX4 names them: offboard loss (hold, then land), ground
//! link loss (NAV_DLL_ACT), geofence (GF_ACTION). Each check says what to
//! do; the controller does it.

use nalgebra::Vector3;

use crate::commander::BatteryLimits;
use crate::geofence::{Fence, FenceLimits};
use crate::topics::{Log, Mode};

/// What a failsafe does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailsafeAction {
    /// Nothing.
    None,
    /// Only warn (the breach is told).
    Warn,
    /// Hold position (AUTO.LOITER).
    Hold,
    /// Return to launch.
    Return,
    /// Land where it is.
    Land,
}

impl FailsafeAction {
    /// PX4's NAV_DLL_ACT: 0 none, 1 hold, 2 return, 3 land.
    pub fn from_nav_dll_act(v: i32) -> FailsafeAction {
        match v {
            1 => FailsafeAction::Hold,
            2 => FailsafeAction::Return,
            3 => FailsafeAction::Land,
            _ => FailsafeAction::None,
        }
    }

    /// PX4's NAV_RCL_ACT: 0 none, 1 hold, 2 return, 3 land (5 terminate
    /// and 6 lockdown are not offered).
    pub fn from_nav_rcl_act(v: i32) -> FailsafeAction {
        FailsafeAction::from_nav_dll_act(v)
    }

    /// PX4's GF_ACTION: 0 none, 1 warn, 2 hold, 3 return, 5 land.
    pub fn from_gf_action(v: i32) -> FailsafeAction {
        match v {
            1 => FailsafeAction::Warn,
            2 => FailsafeAction::Hold,
            3 => FailsafeAction::Return,
            5 => FailsafeAction::Land,
            _ => FailsafeAction::None,
        }
    }

    /// PX4's COM_ACT_FAIL_ACT: 0 none (warn), 1 hold, 2 land, 3 return.
    pub fn from_com_act_fail_act(v: i32) -> FailsafeAction {
        match v {
            1 => FailsafeAction::Hold,
            2 => FailsafeAction::Land,
            3 => FailsafeAction::Return,
            _ => FailsafeAction::Warn,
        }
    }

    /// The mode it flies, if any.
    pub fn mode(self) -> Option<Mode> {
        match self {
            FailsafeAction::Hold => Some(Mode::Loiter),
            FailsafeAction::Return => Some(Mode::Rtl),
            FailsafeAction::Land => Some(Mode::Land),
            FailsafeAction::None | FailsafeAction::Warn => None,
        }
    }
}

/// The failsafes' settings, from parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailsafeLimits {
    /// COM_OF_LOSS_T, s.
    pub offboard_timeout: f64,
    /// COM_OBL_HOLD_T, s.
    pub offboard_hold: f64,
    /// COM_DL_LOSS_T, s.
    pub link_timeout: f64,
    /// NAV_DLL_ACT.
    pub link_action: FailsafeAction,
    /// GF_MAX_HOR_DIST and GF_MAX_VER_DIST.
    pub fence: FenceLimits,
    /// GF_ACTION.
    pub fence_action: FailsafeAction,
    /// COM_POS_FS_DELAY: a fix missed this long is lost, s.
    pub fix_timeout: f64,
    /// COM_RC_LOSS_T, s.
    pub sticks_timeout: f64,
    /// NAV_RCL_ACT.
    pub sticks_action: FailsafeAction,
    /// BAT_*_THR and COM_LOW_BAT_ACT.
    pub battery: BatteryLimits,
}

/// Failsafe state.
#[derive(Debug, Clone, Default)]
pub struct Failsafes {
    /// When offboard was lost and a hold began, s (a landing follows).
    offboard_lost: Option<f64>,
    /// When the ground link was last heard, s.
    link_last: f64,
    link_lost: bool,
    fence_breached: bool,
    /// Sticks have flown POSCTL since they were last lost.
    sticks_flying: bool,
    /// The position fix is missed (told once).
    position_lost: bool,
    /// The attitude fix is missed (told once).
    attitude_lost: bool,
}

impl Failsafes {
    /// The ground link was heard at `t`, s.
    pub fn link_alive(&mut self, t: f64, log: &mut Log) {
        self.link_last = t;
        if self.link_lost {
            self.link_lost = false;
            log.say(false, "ground link regained");
        }
    }

    /// A new flight at `t`, s: no failsafe of the last one carries over.
    pub fn armed(&mut self, t: f64) {
        self.offboard_lost = None;
        self.link_last = t;
    }

    /// A mode chosen by the user (or a reposition) ends a pending landing.
    pub fn cancel_pending_landing(&mut self) {
        self.offboard_lost = None;
    }

    /// Offboard setpoints stale in OFFBOARD: hold (AUTO.LOITER, as PX4 does
    /// without RC), and remember when.
    #[inline]
    pub fn offboard_loss(
        &mut self,
        mode: Mode,
        fresh: bool,
        t: f64,
        log: &mut Log,
    ) -> Option<Mode> {
        if mode != Mode::Offboard || fresh {
            return None;
        }
        log.say(true, "failsafe: offboard setpoints lost, holding");
        self.offboard_lost = Some(t);
        Some(Mode::Loiter)
    }

    /// Still holding COM_OBL_HOLD_T after offboard loss: land. A hold left
    /// for another mode ends the wait.
    #[inline]
    pub fn offboard_hold(&mut self, mode: Mode, t: f64, hold: f64, log: &mut Log) -> Option<Mode> {
        let since = self.offboard_lost?;
        if mode != Mode::Loiter {
            self.offboard_lost = None;
            return None;
        }
        if t - since < hold {
            return None;
        }
        self.offboard_lost = None;
        log.say(true, "failsafe: offboard still lost, landing");
        Some(Mode::Land)
    }

    /// The ground link silent for COM_DL_LOSS_T: NAV_DLL_ACT (once per loss).
    #[inline]
    pub fn link_loss(&mut self, t: f64, l: &FailsafeLimits, log: &mut Log) -> FailsafeAction {
        if l.link_action == FailsafeAction::None
            || self.link_lost
            || t - self.link_last <= l.link_timeout
        {
            return FailsafeAction::None;
        }
        self.link_lost = true;
        log.say(true, "failsafe: ground link lost");
        l.link_action
    }

    /// Sticks that flew POSCTL gone stale (COM_RC_LOSS_T): NAV_RCL_ACT, once
    /// per loss. Sticks are read in POSCTL only, so only there are they
    /// missed (PX4 also acts in other modes unless COM_RCL_EXCEPT says not).
    #[inline]
    pub fn manual_loss(
        &mut self,
        mode: Mode,
        fresh: bool,
        l: &FailsafeLimits,
        log: &mut Log,
    ) -> FailsafeAction {
        if mode != Mode::Hold {
            self.sticks_flying = false;
            return FailsafeAction::None;
        }
        if fresh {
            self.sticks_flying = true;
            return FailsafeAction::None;
        }
        if !std::mem::take(&mut self.sticks_flying) {
            return FailsafeAction::None;
        }
        log.say(true, "failsafe: manual control lost");
        l.sticks_action
    }

    /// Fixes missed for COM_POS_FS_DELAY (ages in s, as the estimator
    /// says): without the position fix, in flight, PX4 descends (here:
    /// AUTO.LAND, level, on the dead-reckoned estimate); without the
    /// attitude fix the attitude integrates the gyro, told once. A fix
    /// regained is told too (the mode stays).
    pub fn fix_loss(
        &mut self,
        (attitude_age, position_age): (f64, f64),
        flying: bool,
        l: &FailsafeLimits,
        log: &mut Log,
    ) -> FailsafeAction {
        if attitude_age > l.fix_timeout && !self.attitude_lost {
            self.attitude_lost = true;
            log.say(true, "attitude fix lost: the attitude integrates the gyro");
        } else if attitude_age <= l.fix_timeout && self.attitude_lost {
            self.attitude_lost = false;
            log.say(false, "attitude fix regained");
        }
        if position_age <= l.fix_timeout {
            if std::mem::take(&mut self.position_lost) {
                log.say(false, "position fix regained");
            }
            return FailsafeAction::None;
        }
        if self.position_lost || !flying {
            return FailsafeAction::None;
        }
        self.position_lost = true;
        log.say(true, "failsafe: position fix lost, descending");
        FailsafeAction::Land
    }

    /// Whether the vehicle is outside the geofence now (as last checked).
    pub fn fence_breached(&self) -> bool {
        self.fence_breached
    }

    /// Outside the fence (its regions and the limits around home):
    /// GF_ACTION, once per breach, the breach told.
    #[inline]
    pub fn geofence(
        &mut self,
        position: &Vector3<f64>,
        home: &Vector3<f64>,
        fence: &Fence,
        l: &FailsafeLimits,
        log: &mut Log,
    ) -> FailsafeAction {
        let Some(breach) = fence.breach(position, home, &l.fence) else {
            self.fence_breached = false;
            return FailsafeAction::None;
        };
        if self.fence_breached {
            return FailsafeAction::None;
        }
        self.fence_breached = true;
        log.say(true, format!("geofence breached: {breach}"));
        l.fence_action
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> FailsafeLimits {
        FailsafeLimits {
            offboard_timeout: 0.5,
            offboard_hold: 5.0,
            link_timeout: 10.0,
            link_action: FailsafeAction::Return,
            fence: FenceLimits {
                horizontal: 5.0,
                vertical: 10.0,
            },
            fence_action: FailsafeAction::Land,
            fix_timeout: 1.0,
            sticks_timeout: 0.5,
            sticks_action: FailsafeAction::Return,
            battery: BatteryLimits {
                thresholds: [0.15, 0.07, 0.05],
                action: 0,
            },
        }
    }

    #[test]
    fn a_lost_position_fix_lands_once_in_flight_and_its_return_is_told() {
        let (mut f, mut log, l) = (Failsafes::default(), Log::default(), limits());
        assert_eq!(
            f.fix_loss((0.0, 5.0), false, &l, &mut log),
            FailsafeAction::None,
            "on the ground"
        );
        assert_eq!(
            f.fix_loss((0.0, 0.5), true, &l, &mut log),
            FailsafeAction::None
        );
        assert_eq!(
            f.fix_loss((0.0, 1.1), true, &l, &mut log),
            FailsafeAction::Land
        );
        assert_eq!(
            f.fix_loss((0.0, 2.0), true, &l, &mut log),
            FailsafeAction::None
        );
        assert_eq!(
            f.fix_loss((3.0, 0.0), true, &l, &mut log),
            FailsafeAction::None
        );
        let said: Vec<_> = log.take().into_iter().map(|e| e.text).collect();
        assert_eq!(
            said,
            [
                "failsafe: position fix lost, descending",
                "attitude fix lost: the attitude integrates the gyro",
                "position fix regained",
            ]
        );
    }

    #[test]
    fn stale_sticks_that_flew_posctl_return_once() {
        let (mut f, mut log, l) = (Failsafes::default(), Log::default(), limits());
        // Never flown by sticks: nothing to lose.
        assert_eq!(
            f.manual_loss(Mode::Hold, false, &l, &mut log),
            FailsafeAction::None
        );
        assert_eq!(
            f.manual_loss(Mode::Hold, true, &l, &mut log),
            FailsafeAction::None
        );
        assert_eq!(
            f.manual_loss(Mode::Hold, false, &l, &mut log),
            FailsafeAction::Return
        );
        assert_eq!(
            f.manual_loss(Mode::Hold, false, &l, &mut log),
            FailsafeAction::None
        );
        // Sticks streaming in another mode are not flying it.
        f.manual_loss(Mode::Loiter, true, &l, &mut log);
        assert_eq!(
            f.manual_loss(Mode::Loiter, false, &l, &mut log),
            FailsafeAction::None
        );
        assert!(log
            .take()
            .iter()
            .any(|e| e.text.contains("manual control lost")));
    }

    #[test]
    fn px4_action_numbers_map_onto_actions() {
        use FailsafeAction::*;
        let dll: Vec<_> = (0..5).map(FailsafeAction::from_nav_dll_act).collect();
        assert_eq!(dll, [None, Hold, Return, Land, None]);
        let gf: Vec<_> = (0..7).map(FailsafeAction::from_gf_action).collect();
        assert_eq!(gf, [None, Warn, Hold, Return, None, Land, None]);
        assert_eq!(Warn.mode(), Option::None);
        assert_eq!(Return.mode(), Some(Mode::Rtl));
    }

    #[test]
    fn link_loss_acts_once_per_loss_and_the_fence_once_per_breach() {
        let (mut f, mut log, l) = (Failsafes::default(), Log::default(), limits());
        f.armed(0.0);
        assert_eq!(f.link_loss(10.0, &l, &mut log), FailsafeAction::None);
        assert_eq!(f.link_loss(10.1, &l, &mut log), FailsafeAction::Return);
        assert_eq!(f.link_loss(20.0, &l, &mut log), FailsafeAction::None);
        f.link_alive(21.0, &mut log);
        assert_eq!(f.link_loss(31.5, &l, &mut log), FailsafeAction::Return);
        let (home, fence) = (Vector3::zeros(), Fence::default());
        let out = Vector3::new(4.0, 3.1, 0.0);
        assert_eq!(
            f.geofence(&out, &home, &fence, &l, &mut log),
            FailsafeAction::Land
        );
        assert_eq!(
            f.geofence(&out, &home, &fence, &l, &mut log),
            FailsafeAction::None
        );
        assert_eq!(
            f.geofence(&home, &home, &fence, &l, &mut log),
            FailsafeAction::None
        );
        let high = Vector3::new(0.0, 0.0, -10.5);
        assert_eq!(
            f.geofence(&high, &home, &fence, &l, &mut log),
            FailsafeAction::Land
        );
        let said: Vec<_> = log.take().into_iter().map(|e| e.text).collect();
        assert_eq!(
            said,
            [
                "failsafe: ground link lost",
                "ground link regained",
                "failsafe: ground link lost",
                "geofence breached: farther from home than GF_MAX_HOR_DIST",
                "geofence breached: higher above home than GF_MAX_VER_DIST"
            ]
        );
    }

    #[test]
    fn offboard_loss_holds_then_lands_unless_another_mode_was_chosen() {
        let (mut f, mut log) = (Failsafes::default(), Log::default());
        assert_eq!(f.offboard_loss(Mode::Offboard, true, 1.0, &mut log), None);
        assert_eq!(f.offboard_loss(Mode::Loiter, false, 1.0, &mut log), None);
        assert_eq!(
            f.offboard_loss(Mode::Offboard, false, 1.0, &mut log),
            Some(Mode::Loiter)
        );
        assert_eq!(f.offboard_hold(Mode::Loiter, 5.9, 5.0, &mut log), None);
        assert_eq!(
            f.offboard_hold(Mode::Loiter, 6.0, 5.0, &mut log),
            Some(Mode::Land)
        );
        assert_eq!(f.offboard_hold(Mode::Loiter, 7.0, 5.0, &mut log), None);
        f.offboard_loss(Mode::Offboard, false, 10.0, &mut log);
        assert_eq!(f.offboard_hold(Mode::Mission, 11.0, 5.0, &mut log), None);
        assert_eq!(f.offboard_hold(Mode::Loiter, 20.0, 5.0, &mut log), None);
    }
}
