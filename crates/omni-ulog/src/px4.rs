//! PX4's messages as omni-sitl logs them: the topic names, field names,
//! types and order of PX4's `msg/*.msg` definitions, with the state
//! numbers of PX4 v1.15 (`vehicle_status`: arming_state DISARMED 1 /
//! ARMED 2, nav_state as [`nav_state`] lists them; v1.14 and older number
//! arming states and some navigation states differently). No padding
//! fields: a reader takes the layout from the format definitions.

use crate::message;

/// PX4's release whose message definitions and state numbers these are.
pub const RELEASE: &str = "v1.15";

/// `vehicle_status.nav_state` values (PX4 v1.15).
pub mod nav_state {
    /// Position control (POSCTL).
    pub const POSCTL: u8 = 2;
    /// AUTO.MISSION.
    pub const AUTO_MISSION: u8 = 3;
    /// AUTO.LOITER.
    pub const AUTO_LOITER: u8 = 4;
    /// AUTO.RTL.
    pub const AUTO_RTL: u8 = 5;
    /// OFFBOARD.
    pub const OFFBOARD: u8 = 14;
    /// AUTO.TAKEOFF.
    pub const AUTO_TAKEOFF: u8 = 17;
    /// AUTO.LAND.
    pub const AUTO_LAND: u8 = 18;
    /// Orbit.
    pub const ORBIT: u8 = 21;
}

/// `vehicle_status.arming_state`: disarmed (PX4 v1.15).
pub const ARMING_STATE_DISARMED: u8 = 1;
/// `vehicle_status.arming_state`: armed (PX4 v1.15).
pub const ARMING_STATE_ARMED: u8 = 2;
/// `vehicle_status.vehicle_type`: a multicopter.
pub const VEHICLE_TYPE_ROTARY_WING: u8 = 1;
/// `vehicle_status.failure_detector_status`: a motor failed.
pub const FAILURE_MOTOR: u16 = 128;
/// `esc_report.failures` bit: a generic fault.
pub const ESC_FAILURE_GENERIC: u16 = 1 << 6;
/// `battery_status.warning`: none.
pub const BATTERY_WARNING_NONE: u8 = 0;
/// `battery_status.warning`: low.
pub const BATTERY_WARNING_LOW: u8 = 1;
/// `battery_status.warning`: critical.
pub const BATTERY_WARNING_CRITICAL: u8 = 2;
/// `battery_status.warning`: emergency.
pub const BATTERY_WARNING_EMERGENCY: u8 = 3;

message! {
    /// Fused local position, NED (also `vehicle_local_position_groundtruth`).
    pub struct VehicleLocalPosition = "vehicle_local_position" {
        /// us since boot.
        pub timestamp: u64,
        pub timestamp_sample: u64,
        pub xy_valid: bool,
        pub z_valid: bool,
        pub v_xy_valid: bool,
        pub v_z_valid: bool,
        /// Position, NED, m.
        pub x: f32,
        pub y: f32,
        pub z: f32,
        pub delta_xy: [f32; 2],
        pub xy_reset_counter: u8,
        pub delta_z: f32,
        pub z_reset_counter: u8,
        /// Velocity, NED, m/s.
        pub vx: f32,
        pub vy: f32,
        pub vz: f32,
        pub z_deriv: f32,
        pub delta_vxy: [f32; 2],
        pub vxy_reset_counter: u8,
        pub delta_vz: f32,
        pub vz_reset_counter: u8,
        /// Acceleration, NED, m/s^2.
        pub ax: f32,
        pub ay: f32,
        pub az: f32,
        /// Yaw, rad, -pi..pi.
        pub heading: f32,
        pub heading_var: f32,
        pub unaided_heading: f32,
        pub delta_heading: f32,
        pub heading_reset_counter: u8,
        pub heading_good_for_control: bool,
        pub tilt_var: f32,
        pub xy_global: bool,
        pub z_global: bool,
        pub ref_timestamp: u64,
        /// The NED origin: latitude, longitude (deg), altitude AMSL (m).
        pub ref_lat: f64,
        pub ref_lon: f64,
        pub ref_alt: f32,
        pub dist_bottom: f32,
        pub dist_bottom_var: f32,
        pub dist_bottom_valid: bool,
        pub dist_bottom_sensor_bitfield: u8,
        pub eph: f32,
        pub epv: f32,
        pub evh: f32,
        pub evv: f32,
        pub dead_reckoning: bool,
        pub vxy_max: f32,
        pub vz_max: f32,
        pub hagl_min: f32,
        pub hagl_max: f32,
    }
}

message! {
    /// Attitude, body FRD to NED, q = (w, x, y, z) (also `vehicle_attitude_groundtruth`).
    pub struct VehicleAttitude = "vehicle_attitude" {
        pub timestamp: u64,
        pub timestamp_sample: u64,
        pub q: [f32; 4],
        pub delta_q_reset: [f32; 4],
        pub quat_reset_counter: u8,
    }
}

message! {
    /// Body rates, FRD, rad/s (also `vehicle_angular_velocity_groundtruth`).
    pub struct VehicleAngularVelocity = "vehicle_angular_velocity" {
        pub timestamp: u64,
        pub timestamp_sample: u64,
        pub xyz: [f32; 3],
        pub xyz_derivative: [f32; 3],
        pub dynamic_range: f32,
    }
}

message! {
    /// The position reference, NED (NaN: not controlled).
    pub struct TrajectorySetpoint = "trajectory_setpoint" {
        pub timestamp: u64,
        pub position: [f32; 3],
        pub velocity: [f32; 3],
        pub acceleration: [f32; 3],
        pub jerk: [f32; 3],
        pub yaw: f32,
        pub yawspeed: f32,
    }
}

message! {
    /// The position controller's setpoint, NED, with its normalised thrust.
    pub struct VehicleLocalPositionSetpoint = "vehicle_local_position_setpoint" {
        pub timestamp: u64,
        pub x: f32,
        pub y: f32,
        pub z: f32,
        pub yaw: f32,
        pub yawspeed: f32,
        pub vx: f32,
        pub vy: f32,
        pub vz: f32,
        pub acceleration: [f32; 3],
        pub jerk: [f32; 3],
        /// Thrust, NED, normalised by OFF_F_MAX.
        pub thrust: [f32; 3],
    }
}

message! {
    /// The attitude reference, body FRD to NED, and the body thrust.
    pub struct VehicleAttitudeSetpoint = "vehicle_attitude_setpoint" {
        pub timestamp: u64,
        pub roll_body: f32,
        pub pitch_body: f32,
        pub yaw_body: f32,
        pub yaw_sp_move_rate: f32,
        pub q_d: [f32; 4],
        /// Thrust, body FRD, normalised by OFF_F_MAX.
        pub thrust_body: [f32; 3],
        pub reset_integral: bool,
        pub fw_control_yaw_wheel: bool,
    }
}

message! {
    /// Force demanded of the allocation, body FRD, normalised to -1..1 by OFF_F_MAX.
    pub struct VehicleThrustSetpoint = "vehicle_thrust_setpoint" {
        pub timestamp: u64,
        pub timestamp_sample: u64,
        pub xyz: [f32; 3],
    }
}

message! {
    /// Torque demanded of the allocation, body FRD, normalised to -1..1 by OFF_T_MAX.
    pub struct VehicleTorqueSetpoint = "vehicle_torque_setpoint" {
        pub timestamp: u64,
        pub timestamp_sample: u64,
        pub xyz: [f32; 3],
    }
}

message! {
    /// Motor commands, -1..1 (NaN: stopped, or no such motor).
    pub struct ActuatorMotors = "actuator_motors" {
        pub timestamp: u64,
        pub timestamp_sample: u64,
        /// Bit i: motor i is reversible.
        pub reversible_flags: u16,
        pub control: [f32; 12],
    }
}

message! {
    /// One ESC's telemetry.
    pub struct EscReport = "esc_report" {
        pub timestamp: u64,
        pub esc_errorcount: u32,
        /// Signed speed, rpm.
        pub esc_rpm: i32,
        pub esc_voltage: f32,
        pub esc_current: f32,
        pub esc_temperature: f32,
        pub motor_temperature: f32,
        pub esc_address: u8,
        pub esc_cmdcount: u8,
        pub esc_state: u8,
        pub actuator_function: u8,
        pub failures: u16,
        pub esc_power: i8,
    }
}

message! {
    /// The ESCs' telemetry (PX4 carries at most 8).
    pub struct EscStatus = "esc_status" {
        pub timestamp: u64,
        pub counter: u16,
        pub motor_temperature_counter: u16,
        pub esc_count: u8,
        pub esc_connectiontype: u8,
        pub esc_online_flags: u8,
        pub esc_armed_flags: u8,
        pub esc: [EscReport; 8],
    }
}

message! {
    /// Arming and navigation state, as PX4 v1.15 numbers them.
    pub struct VehicleStatus = "vehicle_status" {
        pub timestamp: u64,
        pub armed_time: u64,
        pub takeoff_time: u64,
        pub arming_state: u8,
        pub latest_arming_reason: u8,
        pub latest_disarming_reason: u8,
        pub nav_state_timestamp: u64,
        pub nav_state_user_intention: u8,
        pub nav_state: u8,
        pub executor_in_charge: u8,
        pub valid_nav_states_mask: u32,
        pub can_set_nav_states_mask: u32,
        pub failure_detector_status: u16,
        pub hil_state: u8,
        pub vehicle_type: u8,
        pub failsafe: bool,
        pub failsafe_and_user_took_over: bool,
        pub failsafe_defer_state: u8,
        pub emergency_declared: bool,
        pub gcs_connection_lost: bool,
        pub gcs_connection_lost_counter: u8,
        pub high_latency_data_link_lost: bool,
        pub is_vtol: bool,
        pub is_vtol_tailsitter: bool,
        pub in_transition_mode: bool,
        pub in_transition_to_fw: bool,
        pub system_type: u8,
        pub system_id: u8,
        pub component_id: u8,
        pub safety_button_available: bool,
        pub safety_off: bool,
        pub power_input_valid: bool,
        pub usb_connected: bool,
        pub open_drone_id_system_present: bool,
        pub open_drone_id_system_healthy: bool,
        pub parachute_system_present: bool,
        pub parachute_system_healthy: bool,
        pub avoidance_system_required: bool,
        pub avoidance_system_valid: bool,
        pub rc_calibration_in_progress: bool,
        pub calibration_enabled: bool,
        pub pre_flight_checks_pass: bool,
    }
}

message! {
    /// The battery: voltage (V), current (A), charge.
    pub struct BatteryStatus = "battery_status" {
        pub timestamp: u64,
        pub connected: bool,
        pub voltage_v: f32,
        pub voltage_filtered_v: f32,
        pub current_a: f32,
        pub current_filtered_a: f32,
        pub current_average_a: f32,
        pub discharged_mah: f32,
        /// 0..1.
        pub remaining: f32,
        pub scale: f32,
        pub time_remaining_s: f32,
        pub temperature: f32,
        pub cell_count: u8,
        pub source: u8,
        pub priority: u8,
        pub capacity: u16,
        pub cycle_count: u16,
        pub average_time_to_empty: u16,
        pub serial_number: u16,
        pub manufacture_date: u16,
        pub state_of_health: u16,
        pub max_error: u16,
        pub id: u8,
        pub interface_error: u16,
        pub voltage_cell_v: [f32; 14],
        pub max_cell_voltage_delta: f32,
        pub is_powering_off: bool,
        pub is_required: bool,
        pub faults: u16,
        pub custom_faults: u32,
        /// None 0, low 1, critical 2, emergency 3.
        pub warning: u8,
        pub mode: u8,
    }
}

message! {
    /// The IMU: gyro (rad/s) and specific force (m/s^2), body FRD.
    pub struct SensorCombined = "sensor_combined" {
        pub timestamp: u64,
        pub gyro_rad: [f32; 3],
        pub gyro_integral_dt: u32,
        pub accelerometer_timestamp_relative: i32,
        pub accelerometer_m_s2: [f32; 3],
        pub accelerometer_integral_dt: u32,
        pub accelerometer_clipping: u8,
        pub gyro_clipping: u8,
        pub accel_calibration_count: u8,
        pub gyro_calibration_count: u8,
    }
}
