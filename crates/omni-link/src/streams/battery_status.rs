//! BATTERY_STATUS: one pack: voltage, current, charge used and remaining.

use mavlink::common::*;

use omni_control::commander::battery::Level;

use crate::snapshot::Snapshot;

/// BATTERY_STATUS from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    let v = &s.vitals;
    let mut voltages = [u16::MAX; 10];
    voltages[0] = (v.voltage * 1000.0) as u16;
    MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: v.consumed_mah as i32,
        energy_consumed: -1,
        temperature: i16::MAX,
        voltages,
        current_battery: (v.current * 100.0) as i16,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: (v.remaining * 100.0).round() as i8,
        charge_state: match s.battery_level {
            Level::Fine => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK,
            Level::Low => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_LOW,
            Level::Critical => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_CRITICAL,
            Level::Emergency => MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_EMERGENCY,
        },
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_figures() {
        let mut s = Snapshot::<8>::resting(0.0);
        s.vitals.current = 12.5;
        s.vitals.remaining = 0.456;
        s.vitals.consumed_mah = 99.9;
        let MavMessage::BATTERY_STATUS(m) = build(&s) else {
            panic!()
        };
        assert_eq!(
            (m.current_battery, m.battery_remaining, m.current_consumed),
            (1250, 46, 99)
        );
        assert_eq!((m.voltages[0], m.voltages[1]), (16000, u16::MAX));
        assert_eq!(
            m.charge_state,
            MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK
        );
        s.battery_level = Level::Critical;
        let MavMessage::BATTERY_STATUS(m) = build(&s) else {
            panic!()
        };
        assert_eq!(
            m.charge_state,
            MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_CRITICAL
        );
    }
}
