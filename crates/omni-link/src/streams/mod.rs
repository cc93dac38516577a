//! Telemetry: one small pure builder per message, from a [`Snapshot`], each
//! in its own file with its unit test (as PX4 keeps one file per stream);
//! and each link's schedule of them, in simulation time.

mod actuator_output_status;
mod attitude;
mod attitude_quaternion;
mod attitude_target;
mod autopilot_version;
mod battery_status;
mod esc_status;
mod extended_sys_state;
mod global_position_int;
mod gps_raw_int;
mod heartbeat;
mod highres_imu;
mod hil_state_quaternion;
mod home_position;
mod local_position_ned;
mod mission_current;
mod odometry;
mod orbit_execution_status;
mod position_target_local_ned;
mod sys_status;

use mavlink::common::*;
use mavlink::MessageData;

use crate::snapshot::Snapshot;

pub use heartbeat::{heartbeat, mav_type};

/// Messages streamed by default, with their rates (Hz).
const DEFAULT_STREAMS: &[(u32, f64)] = &[
    (HEARTBEAT_DATA::ID, 1.0),
    (SYS_STATUS_DATA::ID, 1.0),
    (EXTENDED_SYS_STATE_DATA::ID, 2.0),
    (ATTITUDE_DATA::ID, 20.0),
    (ATTITUDE_QUATERNION_DATA::ID, 20.0),
    (LOCAL_POSITION_NED_DATA::ID, 20.0),
    (GLOBAL_POSITION_INT_DATA::ID, 10.0),
    (GPS_RAW_INT_DATA::ID, 5.0),
    (HOME_POSITION_DATA::ID, 0.5),
    (HIGHRES_IMU_DATA::ID, 10.0),
    (ODOMETRY_DATA::ID, 10.0),
    (ATTITUDE_TARGET_DATA::ID, 10.0),
    (POSITION_TARGET_LOCAL_NED_DATA::ID, 10.0),
    (ESC_STATUS_DATA::ID, 5.0),
    (ACTUATOR_OUTPUT_STATUS_DATA::ID, 5.0),
    (BATTERY_STATUS_DATA::ID, 1.0),
    (MISSION_CURRENT_DATA::ID, 1.0),
    (ORBIT_EXECUTION_STATUS_DATA::ID, 2.0),
];

/// The streams of a viewer feed (PX4's for Hawkeye), with their rates (Hz).
const FEED_STREAMS: &[(u32, f64)] = &[
    (HEARTBEAT_DATA::ID, 1.0),
    (HOME_POSITION_DATA::ID, 1.0),
    (GLOBAL_POSITION_INT_DATA::ID, 50.0),
    (HIL_STATE_QUATERNION_DATA::ID, 50.0),
];

/// The message(s) of id `id` for a snapshot (ESC_STATUS: one per four
/// rotors); None if we do not send it. The streamed messages and
/// AUTOPILOT_VERSION (sent on request only).
pub fn build<const N: usize>(id: u32, s: &Snapshot<N>) -> Option<Vec<MavMessage>> {
    let one = |m: MavMessage| Some(vec![m]);
    match id {
        HEARTBEAT_DATA::ID => one(heartbeat(s)),
        SYS_STATUS_DATA::ID => one(sys_status::build(s)),
        EXTENDED_SYS_STATE_DATA::ID => one(extended_sys_state::build(s)),
        ATTITUDE_DATA::ID => one(attitude::build(s)),
        ATTITUDE_QUATERNION_DATA::ID => one(attitude_quaternion::build(s)),
        LOCAL_POSITION_NED_DATA::ID => one(local_position_ned::build(s)),
        GLOBAL_POSITION_INT_DATA::ID => one(global_position_int::build(s)),
        GPS_RAW_INT_DATA::ID => one(gps_raw_int::build(s)),
        HOME_POSITION_DATA::ID => one(home_position::build(s)),
        HIGHRES_IMU_DATA::ID => one(highres_imu::build(s)),
        HIL_STATE_QUATERNION_DATA::ID => one(hil_state_quaternion::build(s)),
        ODOMETRY_DATA::ID => one(odometry::build(s)),
        ATTITUDE_TARGET_DATA::ID => one(attitude_target::build(s)),
        POSITION_TARGET_LOCAL_NED_DATA::ID => one(position_target_local_ned::build(s)),
        ESC_STATUS_DATA::ID => Some(esc_status::build(s)),
        ACTUATOR_OUTPUT_STATUS_DATA::ID => one(actuator_output_status::build(s)),
        BATTERY_STATUS_DATA::ID => one(battery_status::build(s)),
        MISSION_CURRENT_DATA::ID => one(mission_current::build(s)),
        ORBIT_EXECUTION_STATUS_DATA::ID => Some(orbit_execution_status::build(s)),
        AUTOPILOT_VERSION_DATA::ID => one(autopilot_version::build(s)),
        PROTOCOL_VERSION_DATA::ID => one(protocol_version()),
        _ => None,
    }
}

/// PROTOCOL_VERSION: MAVLink 2 only (QGroundControl asks with
/// MAV_CMD_REQUEST_PROTOCOL_VERSION and falls back to MAVLink 1 without an
/// answer); no spec or library hash is claimed.
fn protocol_version() -> MavMessage {
    MavMessage::PROTOCOL_VERSION(PROTOCOL_VERSION_DATA {
        version: 200,
        min_version: 200,
        max_version: 200,
        spec_version_hash: [0; 8],
        library_version_hash: [0; 8],
    })
}

#[derive(Debug, Clone, Copy)]
struct Stream {
    id: u32,
    period: f64,
    next: f64,
}

/// One link's streams: which message is due when (simulation time).
#[derive(Debug, Clone)]
pub struct Schedule {
    streams: Vec<Stream>,
}

/// How far apart in time a fleet's vehicles' streams fall, s (one tick):
/// vehicle k's first at k ms ([`Schedule::shifted`]), so that a tick sends
/// one vehicle's, not every vehicle's at each multiple of 100 ms. A link's
/// own streams stay together: messages of one instant (LOCAL_POSITION_NED
/// and ATTITUDE_QUATERNION at the same time_boot_ms) are what clients match.
pub const STAGGER_S: f64 = 0.001;

impl Default for Schedule {
    /// Every default stream at its default rate, all due at t = 0.
    fn default() -> Self {
        Schedule::of(DEFAULT_STREAMS)
    }
}

impl Schedule {
    /// The streams of a table of (id, Hz), all due at t = 0.
    fn of(table: &[(u32, f64)]) -> Schedule {
        let streams = table
            .iter()
            .map(|&(id, hz)| Stream {
                id,
                period: 1.0 / hz,
                next: 0.0,
            })
            .collect();
        Schedule { streams }
    }

    /// The same streams, each first due `by` s later (a fleet's vehicles
    /// apart, so that their ticks do not all send at once).
    pub fn shifted(mut self, by: f64) -> Schedule {
        for s in &mut self.streams {
            s.next += by;
        }
        self
    }

    /// A viewer feed's streams (HIL_STATE_QUATERNION and GLOBAL_POSITION_INT
    /// at 50 Hz, HEARTBEAT and HOME_POSITION at 1 Hz), all due at t = 0.
    pub fn feed() -> Schedule {
        Schedule::of(FEED_STREAMS)
    }

    /// The ids due at `t` (s), in table order; each is rescheduled (a stream
    /// more than a period late starts afresh rather than bursting).
    pub fn due(&mut self, t: f64) -> Vec<u32> {
        self.streams
            .iter_mut()
            .filter(|s| s.period > 0.0 && t + 1e-9 >= s.next)
            .map(|s| {
                s.next = if t - s.next > s.period {
                    t + s.period
                } else {
                    s.next + s.period
                };
                s.id
            })
            .collect()
    }

    /// Sets a stream's interval: microseconds, 0 default, -1 off. False
    /// when the message is not one we stream.
    pub fn set_interval(&mut self, id: u32, us: f32) -> bool {
        let Some(default) = DEFAULT_STREAMS
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, hz)| 1.0 / hz)
        else {
            return false;
        };
        let period = match us {
            x if x < 0.0 => 0.0,
            0.0 => default,
            x => f64::from(x) * 1e-6,
        };
        if let Some(s) = self.streams.iter_mut().find(|s| s.id == id) {
            s.period = period;
        }
        true
    }

    /// The current rate of a stream, Hz (0 when off or not streamed).
    pub fn rate(&self, id: u32) -> f64 {
        self.streams.iter().find(|s| s.id == id).map_or(0.0, |s| {
            if s.period > 0.0 {
                1.0 / s.period
            } else {
                0.0
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::Message;

    #[test]
    fn streams_come_at_their_rates_in_simulation_time() {
        let mut s = Schedule::default();
        let mut count = std::collections::HashMap::new();
        for k in 0..10_000 {
            for id in s.due(f64::from(k) * 0.001) {
                *count.entry(id).or_insert(0) += 1;
            }
        }
        assert_eq!(count[&HEARTBEAT_DATA::ID], 10);
        assert_eq!(count[&ATTITUDE_DATA::ID], 200);
        assert_eq!(count[&HOME_POSITION_DATA::ID], 5);
        assert_eq!(count.len(), DEFAULT_STREAMS.len());
    }

    #[test]
    fn intervals_set_default_and_off() {
        let mut s = Schedule::default();
        assert!(s.set_interval(ATTITUDE_DATA::ID, 2000.0));
        assert!((s.rate(ATTITUDE_DATA::ID) - 500.0).abs() < 1e-6);
        assert!(s.set_interval(ATTITUDE_DATA::ID, -1.0));
        assert_eq!(s.rate(ATTITUDE_DATA::ID), 0.0);
        assert!(s.set_interval(ATTITUDE_DATA::ID, 0.0));
        assert!((s.rate(ATTITUDE_DATA::ID) - 20.0).abs() < 1e-9);
        assert!(
            !s.set_interval(AUTOPILOT_VERSION_DATA::ID, 1e5),
            "not streamed"
        );
        assert!(!s.set_interval(12345, 1e5));
    }

    #[test]
    fn every_message_we_send_builds_from_a_snapshot() {
        let snap = Snapshot::<8>::resting(1.5);
        for &(id, _) in DEFAULT_STREAMS {
            let got = build(id, &snap).expect("built");
            // The orbit's status is sent only while orbiting.
            let orbit = id == ORBIT_EXECUTION_STATUS_DATA::ID;
            assert!(
                (orbit || !got.is_empty()) && got.iter().all(|m| m.message_id() == id),
                "{id}"
            );
        }
        assert!(build(AUTOPILOT_VERSION_DATA::ID, &snap).is_some());
        assert!(build(COMMAND_ACK_DATA::ID, &snap).is_none());
    }
}
