//! HEARTBEAT: the multirotor type by rotor count, PX4, armed flag, PX4
//! custom mode.

use mavlink::common::*;
use omni_control::Mode;

use crate::identity::custom_mode;
use crate::snapshot::Snapshot;

/// MAV_TYPE of a multirotor of `n` rotors: HEXAROTOR, OCTOROTOR and
/// DODECAROTOR where the count fits, GENERIC_MULTIROTOR otherwise.
pub fn mav_type(n: usize) -> MavType {
    match n {
        6 => MavType::MAV_TYPE_HEXAROTOR,
        8 => MavType::MAV_TYPE_OCTOROTOR,
        12 => MavType::MAV_TYPE_DODECAROTOR,
        _ => MavType::MAV_TYPE_GENERIC_MULTIROTOR,
    }
}

/// HEARTBEAT of the vehicle as it is now.
pub fn heartbeat<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
    if s.armed {
        base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    match s.mode {
        // PX4's ORBIT is a guided position mode, not AUTO.
        Mode::Offboard | Mode::Orbit => base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED,
        Mode::Hold => {}
        _ => {
            base |=
                MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
        }
    }
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: custom_mode(s.mode),
        mavtype: mav_type(N),
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: if s.armed {
            MavState::MAV_STATE_ACTIVE
        } else {
            MavState::MAV_STATE_STANDBY
        },
        mavlink_version: 3,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn px4_octorotor_with_mode_and_armed_bits() {
        let mut s = Snapshot::<8>::resting(0.0);
        let MavMessage::HEARTBEAT(h) = heartbeat(&s) else {
            panic!()
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_OCTOROTOR);
        assert_eq!(h.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
        assert_eq!(h.custom_mode, 3 << 16);
        assert_eq!(h.system_status, MavState::MAV_STATE_STANDBY);
        assert!(!h
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
        s.armed = true;
        s.mode = Mode::Mission;
        let MavMessage::HEARTBEAT(h) = heartbeat(&s) else {
            panic!()
        };
        assert!(h.base_mode.contains(
            MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED | MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
        ));
        assert_eq!(h.custom_mode, (4 << 16) | (4 << 24));
        assert_eq!(h.system_status, MavState::MAV_STATE_ACTIVE);
    }

    #[test]
    fn the_type_follows_the_rotor_count() {
        let MavMessage::HEARTBEAT(h) = heartbeat(&Snapshot::<6>::resting(0.0)) else {
            panic!()
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_HEXAROTOR);
        let MavMessage::HEARTBEAT(h) = heartbeat(&Snapshot::<12>::resting(0.0)) else {
            panic!()
        };
        assert_eq!(h.mavtype, MavType::MAV_TYPE_DODECAROTOR);
        assert_eq!(mav_type(7), MavType::MAV_TYPE_GENERIC_MULTIROTOR);
    }
}
