//! The limits a flight controller flies under now: the reference models'
//! by mode (POSCTL's accelerations or the auto modes'), a failure's on the
//! position reference, and the failover's settings (a landing's, a
//! touchdown's, a sinking vehicle's).

use super::FlightController;
use crate::estimator::Estimate;
use crate::failover::{FailoverSettings, FAILED_STOP, SINK_ALT, TOUCHDOWN_LEVEL_ALT};
use crate::reference::Shaping;
use crate::topics::{LandedState, Mode};

impl<const N: usize> FlightController<N> {
    /// The failover's settings now: FD_* as set; while a landing (AUTO.LAND,
    /// a return's or a mission's) descends, the descent's
    /// ([`FailoverSettings::descent`]); the touchdown's from when it comes
    /// within [`TOUCHDOWN_LEVEL_ALT`] of home to its end (latched: the
    /// estimate's noise about that height does not switch the attitude
    /// back and forth); else, once the vehicle sank [`SINK_ALT`] below its
    /// position reference going down, the sinking one's
    /// ([`FailoverSettings::sinking`], latched while rotors stay failed).
    pub(super) fn failover_settings(&mut self, e: &Estimate) -> FailoverSettings {
        let landing = self.land.state() == LandedState::Landing
            && matches!(self.commander.mode, Mode::Land | Mode::Rtl | Mode::Mission);
        let low = self.commander.home.z - e.position.z < TOUCHDOWN_LEVEL_ALT;
        self.touchdown = landing && (self.touchdown || low);
        // Below the reference and going down (a climb the vehicle lags is
        // not a sink).
        let below = e.position.z - self.pos_ref.position.z;
        let sinks = below > SINK_ALT && e.velocity.z > 0.0;
        let sinking = self.failover.active() && (self.sinking || sinks);
        if sinking && !self.sinking {
            self.log.say(
                true,
                format!("sinking {below:.1} m below the reference: turning to more lift"),
            );
        }
        self.sinking = sinking;
        let s = self.gains.failover;
        if self.touchdown {
            s.touchdown()
        } else if landing {
            s.descent()
        } else if self.sinking {
            s.sinking()
        } else {
            s
        }
    }

    /// The reference models' limits in this mode: (position, attitude).
    pub(super) fn shaping(&self) -> (Shaping, Shaping) {
        let g = &self.gains;
        let mut pos = g.pos;
        if self.commander.mode == Mode::Mission {
            pos.rate_max = self.navigator.mission.cruise().unwrap_or(pos.rate_max);
        } else if let Some(v) = self.speed_override {
            pos.rate_max = v;
        }
        let mut att = g.att;
        // POSCTL accelerates as PX4's (MPC_ACC_HOR), and turns gently:
        // sticks change what they ask at any moment, by any amount; so do
        // OFFBOARD's streamed setpoints and a mission's attitude items, and
        // a landing or return levels from any attitude while it moves. An
        // orbit keeps REF_ACC_MAX (it bounds its centripetal acceleration)
        // but turns gently too: a tilted vehicle yaws round its circle. Not
        // the turn a failover makes (nor its landing).
        let (mode, free) = (self.commander.mode, !self.failover.active());
        let gentle = mode == Mode::Hold
            || (free
                && matches!(
                    mode,
                    Mode::Offboard | Mode::Mission | Mode::Land | Mode::Rtl
                ));
        if gentle {
            pos.accel_max = pos.accel_max.min(g.nav.sticks.accel);
        }
        if gentle || (free && mode == Mode::Orbit) {
            att.accel_max = att.accel_max.min(g.nav.sticks.angular_accel);
        }
        (pos, att)
    }

    /// Failed rotors: the position reference asks no more than the held
    /// attitude can give, at a speed it stops from within FAILED_STOP at
    /// that share; a faster reference (the failure's) first slows at the
    /// mode's own limit.
    pub(super) fn limit_failed(&self, pos: &mut Shaping) {
        let Some(a) = self.failover.accel_limit(&self.gains.failover) else {
            return;
        };
        let (cruise, speed) = ((a * FAILED_STOP).sqrt(), self.pos_ref.velocity.norm());
        if speed > cruise {
            pos.rate_max = pos
                .rate_max
                .min((speed - pos.accel_max * self.dt).max(cruise));
        } else {
            pos.rate_max = pos.rate_max.min(cruise);
            pos.accel_max = pos.accel_max.min(a);
        }
    }
}
