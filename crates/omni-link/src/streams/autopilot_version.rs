//! AUTOPILOT_VERSION: the capabilities we serve, a PX4-like version number.

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// AUTOPILOT_VERSION (the same at any time).
pub fn build<const N: usize>(_: &Snapshot<N>) -> MavMessage {
    use MavProtocolCapability as C;
    MavMessage::AUTOPILOT_VERSION(AUTOPILOT_VERSION_DATA {
        capabilities: C::MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | C::MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            | C::MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
            | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | C::MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
            | C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | C::MAV_PROTOCOL_CAPABILITY_FTP
            | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
            | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
        uid: 0x6f6d_6e69,
        flight_sw_version: (1 << 24) | (15 << 16) | 0xff,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mavlink2_mission_int_and_bytewise_params() {
        let MavMessage::AUTOPILOT_VERSION(m) = build(&Snapshot::<8>::resting(0.0)) else {
            panic!()
        };
        use MavProtocolCapability as C;
        assert!(m.capabilities.contains(
            C::MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_INT
                | C::MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | C::MAV_PROTOCOL_CAPABILITY_FTP
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | C::MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
        ));
    }
}
