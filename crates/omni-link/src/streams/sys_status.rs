//! SYS_STATUS: sensors present and healthy (motors unhealthy once a rotor
//! failed; the prearm bit says whether arming would pass), battery, and the
//! loop's own figures in the error counters.

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// SYS_STATUS from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    use MavSysStatusSensor as S;
    let present = S::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | S::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | S::MAV_SYS_STATUS_SENSOR_GPS
        | S::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | S::MAV_SYS_STATUS_SENSOR_BATTERY
        | S::MAV_SYS_STATUS_PREARM_CHECK;
    // The geofence: present and enabled when set; healthy unless breached
    // (MAVProxy says "fence breach" when the health bit is clear).
    let (fence_set, breached) = s.fence;
    let fence = S::MAV_SYS_STATUS_GEOFENCE;
    let present = if fence_set { present | fence } else { present };
    let mut health = present | fence;
    if breached {
        health.remove(fence);
    }
    if !s.position_fix {
        health.remove(S::MAV_SYS_STATUS_SENSOR_GPS);
    }
    if s.rotor_failed {
        health.remove(S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS);
    }
    if !s.prearm_ok {
        health.remove(S::MAV_SYS_STATUS_PREARM_CHECK);
    }
    let v = &s.vitals;
    let count = |n: u64| n.min(u64::from(u16::MAX)) as u16;
    MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: present,
        onboard_control_sensors_enabled: present,
        onboard_control_sensors_health: health,
        load: (v.load * 1000.0).round().clamp(0.0, 1000.0) as u16,
        errors_comm: count(s.dropped),
        errors_count1: count(v.overruns),
        errors_count2: count(v.late_ticks),
        errors_count3: (v.longest_tick * 1e6).round().clamp(0.0, 65535.0) as u16,
        errors_count4: count(v.stalls),
        voltage_battery: (v.voltage * 1000.0) as u16,
        current_battery: (v.current * 100.0) as i16,
        battery_remaining: (v.remaining * 100.0).round() as i8,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn health_bits_battery_and_loop_figures() {
        let mut s = Snapshot::<8>::resting(1.0);
        s.vitals.load = 0.1234;
        s.vitals.overruns = 70_000;
        s.vitals.longest_tick = 0.000_512;
        s.vitals.voltage = 15.2;
        s.dropped = 3;
        let MavMessage::SYS_STATUS(m) = build(&s) else {
            panic!()
        };
        use MavSysStatusSensor as S;
        // Healthy: everything present, and the geofence (no fence set: not
        // present, yet healthy, as MAVProxy reads a clear bit as a breach).
        assert_eq!(
            m.onboard_control_sensors_health,
            m.onboard_control_sensors_present | S::MAV_SYS_STATUS_GEOFENCE
        );
        let mut fenced = s;
        fenced.fence = (true, true);
        let MavMessage::SYS_STATUS(f) = build(&fenced) else {
            panic!()
        };
        assert!(f
            .onboard_control_sensors_present
            .contains(S::MAV_SYS_STATUS_GEOFENCE));
        assert!(!f
            .onboard_control_sensors_health
            .contains(S::MAV_SYS_STATUS_GEOFENCE));
        assert_eq!(
            (m.load, m.errors_comm, m.errors_count1, m.errors_count3),
            (123, 3, 65535, 512)
        );
        assert_eq!(m.voltage_battery, 15200);
        s.rotor_failed = true;
        s.prearm_ok = false;
        let MavMessage::SYS_STATUS(m) = build(&s) else {
            panic!()
        };
        assert!(!m
            .onboard_control_sensors_health
            .contains(S::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS));
        assert!(!m
            .onboard_control_sensors_health
            .contains(S::MAV_SYS_STATUS_PREARM_CHECK));
        assert!(m
            .onboard_control_sensors_health
            .contains(S::MAV_SYS_STATUS_SENSOR_GPS));
    }
}
