//! The tick as PX4's messages: pure functions from the simulated vehicle
//! (the controller's estimate, references, demand and commands; the plant's
//! truth; the sensors and the battery) to the `omni_ulog::px4` topics.

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::commander::battery::Level;
use omni_control::params::{BAT1_CAPACITY, BAT1_N_CELLS, OFF_F_MAX, OFF_T_MAX};
use omni_control::{FlightController, Mode};
use omni_link::geo::Origin;
use omni_model::RPM;
use omni_sim::Tick;
use omni_ulog::px4::*;

/// Time since boot, us, of simulation time `t`, s.
pub fn us(t: f64) -> u64 {
    (t * 1e6).round() as u64
}

/// PX4 v1.15's nav_state of a mode.
pub fn nav_state(mode: Mode) -> u8 {
    match mode {
        Mode::Hold => nav_state::POSCTL,
        Mode::Loiter => nav_state::AUTO_LOITER,
        Mode::Takeoff => nav_state::AUTO_TAKEOFF,
        Mode::Land => nav_state::AUTO_LAND,
        Mode::Rtl => nav_state::AUTO_RTL,
        Mode::Mission => nav_state::AUTO_MISSION,
        Mode::Offboard => nav_state::OFFBOARD,
        Mode::Orbit => nav_state::ORBIT,
    }
}

/// The nav_state bits of every mode this stack flies.
fn nav_states_mask() -> u32 {
    use Mode::*;
    [Hold, Loiter, Takeoff, Land, Rtl, Mission, Offboard, Orbit]
        .into_iter()
        .fold(0, |m, mode| m | 1 << nav_state(mode))
}

fn f3(v: Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn quat(q: &UnitQuaternion<f64>) -> [f32; 4] {
    let c = q.coords; // (x, y, z, w)
    [c.w as f32, c.x as f32, c.y as f32, c.z as f32]
}

fn yaw(q: &UnitQuaternion<f64>) -> f32 {
    q.euler_angles().2 as f32
}

/// A local position (NED, m and m/s) at time `ts`, us, about `origin`.
fn local_position(
    ts: u64,
    p: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
    q: &UnitQuaternion<f64>,
    origin: &Origin,
) -> VehicleLocalPosition {
    VehicleLocalPosition {
        timestamp: ts,
        timestamp_sample: ts,
        x: p.x as f32,
        y: p.y as f32,
        z: p.z as f32,
        vx: v.x as f32,
        vy: v.y as f32,
        vz: v.z as f32,
        z_deriv: v.z as f32,
        ax: a.x as f32,
        ay: a.y as f32,
        az: a.z as f32,
        heading: yaw(q),
        unaided_heading: yaw(q),
        heading_good_for_control: true,
        xy_global: true,
        z_global: true,
        ref_lat: origin.lat,
        ref_lon: origin.lon,
        ref_alt: origin.alt as f32,
        dist_bottom: -p.z as f32,
        dist_bottom_valid: true,
        eph: f32::NAN,
        epv: f32::NAN,
        evh: f32::NAN,
        evv: f32::NAN,
        ..Default::default()
    }
}

/// The controller's estimate (`vehicle_local_position`, `vehicle_attitude`,
/// `vehicle_angular_velocity`); the acceleration is the accelerometer's
/// specific force turned into NED, plus gravity.
pub fn estimate<const N: usize>(
    tick: &Tick<N>,
    ts: u64,
) -> (
    VehicleLocalPosition,
    VehicleAttitude,
    VehicleAngularVelocity,
) {
    let fc = tick.controller();
    let e = fc.estimate();
    let g = tick.plant().config().gravity;
    let a = e.attitude * tick.reading().imu.accel + Vector3::new(0.0, 0.0, g);
    let origin = Origin::of(fc.params());
    let mut lp = local_position(ts, e.position, e.velocity, a, &e.attitude, &origin);
    lp.timestamp_sample = us(e.t);
    let fresh = fc.fix_ages().1 < 0.5;
    (lp.xy_valid, lp.z_valid, lp.v_xy_valid, lp.v_z_valid) = (fresh, fresh, fresh, fresh);
    let (mut att, mut w) = (attitude(ts, &e.attitude), rates(ts, e.rates));
    (att.timestamp_sample, w.timestamp_sample) = (lp.timestamp_sample, lp.timestamp_sample);
    (lp, att, w)
}

/// The plant's truth (the `_groundtruth` topics PX4's SITL logs).
pub fn truth<const N: usize>(
    tick: &Tick<N>,
    ts: u64,
) -> (
    VehicleLocalPosition,
    VehicleAttitude,
    VehicleAngularVelocity,
) {
    let s = tick.plant().state();
    let origin = Origin::of(tick.controller().params());
    let a = s.attitude * tick.plant().specific_force()
        + Vector3::new(0.0, 0.0, tick.plant().config().gravity);
    let mut lp = local_position(ts, s.position, s.velocity_ned(), a, &s.attitude, &origin);
    (lp.xy_valid, lp.z_valid, lp.v_xy_valid, lp.v_z_valid) = (true, true, true, true);
    (lp.eph, lp.epv, lp.evh, lp.evv) = (0.0, 0.0, 0.0, 0.0);
    (lp, attitude(ts, &s.attitude), rates(ts, s.rates))
}

fn attitude(ts: u64, q: &UnitQuaternion<f64>) -> VehicleAttitude {
    VehicleAttitude {
        timestamp: ts,
        timestamp_sample: ts,
        q: quat(q),
        ..Default::default()
    }
}

fn rates(ts: u64, w: Vector3<f64>) -> VehicleAngularVelocity {
    VehicleAngularVelocity {
        timestamp: ts,
        timestamp_sample: ts,
        xyz: f3(w),
        ..Default::default()
    }
}

/// The references the loops follow and the force demanded, normalised by
/// OFF_F_MAX (`trajectory_setpoint`, `vehicle_local_position_setpoint`,
/// `vehicle_attitude_setpoint`). Jerk and yaw speed are not references
/// here: NaN, as PX4 writes what is not controlled.
pub fn setpoints<const N: usize>(
    fc: &FlightController<N>,
    ts: u64,
) -> (
    TrajectorySetpoint,
    VehicleLocalPositionSetpoint,
    VehicleAttitudeSetpoint,
) {
    let (p, a) = fc.references();
    let force_body =
        fc.output().demand.fixed_rows::<3>(0).into_owned() / fc.params().get(OFF_F_MAX);
    let force_ned = fc.estimate().attitude * force_body;
    let nan3 = [f32::NAN; 3];
    let trajectory = TrajectorySetpoint {
        timestamp: ts,
        position: f3(p.position),
        velocity: f3(p.velocity),
        acceleration: f3(p.acceleration),
        jerk: nan3,
        yaw: yaw(&a.attitude),
        yawspeed: f32::NAN,
    };
    let position = VehicleLocalPositionSetpoint {
        timestamp: ts,
        x: p.position.x as f32,
        y: p.position.y as f32,
        z: p.position.z as f32,
        yaw: yaw(&a.attitude),
        yawspeed: f32::NAN,
        vx: p.velocity.x as f32,
        vy: p.velocity.y as f32,
        vz: p.velocity.z as f32,
        acceleration: f3(p.acceleration),
        jerk: nan3,
        thrust: f3(force_ned),
    };
    let (r, pi, y) = a.attitude.euler_angles();
    let attitude = VehicleAttitudeSetpoint {
        timestamp: ts,
        roll_body: r as f32,
        pitch_body: pi as f32,
        yaw_body: y as f32,
        q_d: quat(&a.attitude),
        thrust_body: f3(force_body),
        ..Default::default()
    };
    (trajectory, position, attitude)
}

/// The wrench demanded of the allocation, body FRD, normalised by
/// OFF_F_MAX and OFF_T_MAX (not clamped: a demand beyond them reads > 1).
pub fn wrench<const N: usize>(
    fc: &FlightController<N>,
    ts: u64,
) -> (VehicleThrustSetpoint, VehicleTorqueSetpoint) {
    let w = fc.output().demand;
    let f = w.fixed_rows::<3>(0).into_owned() / fc.params().get(OFF_F_MAX);
    let t = w.fixed_rows::<3>(3).into_owned() / fc.params().get(OFF_T_MAX);
    (
        VehicleThrustSetpoint {
            timestamp: ts,
            timestamp_sample: ts,
            xyz: f3(f),
        },
        VehicleTorqueSetpoint {
            timestamp: ts,
            timestamp_sample: ts,
            xyz: f3(t),
        },
    )
}

/// Rotor speed commands over each rotor's top speed, signed (reversible
/// motors); NaN while disarmed and past the last rotor (PX4 carries 12).
pub fn motors<const N: usize>(tick: &Tick<N>, ts: u64) -> ActuatorMotors {
    let fc = tick.controller();
    let max = tick.plant().vehicle().max_speeds();
    let mut control = [f32::NAN; 12];
    if fc.armed() {
        for (i, c) in control.iter_mut().enumerate().take(N) {
            *c = (fc.output().speeds[i] / max[i]) as f32;
        }
    }
    ActuatorMotors {
        timestamp: ts,
        timestamp_sample: ts,
        reversible_flags: ((1u32 << N.min(16)) - 1) as u16,
        control,
    }
}

/// The ESCs' telemetry now (the first 8 rotors: PX4's esc_status carries
/// 8): the motors' speeds; a rotor the controller found failed reports a
/// generic fault.
pub fn escs<const N: usize>(tick: &Tick<N>, ts: u64, counter: u16) -> EscStatus {
    let fc = tick.controller();
    let shown = N.min(8);
    let bits = ((1u32 << shown) - 1) as u8;
    let mut s = EscStatus {
        timestamp: ts,
        counter,
        esc_count: shown as u8,
        esc_online_flags: bits,
        esc_armed_flags: if fc.armed() { bits } else { 0 },
        ..Default::default()
    };
    for (i, e) in s.esc.iter_mut().enumerate().take(shown) {
        *e = EscReport {
            timestamp: ts,
            esc_rpm: (tick.plant().state().rotor_speeds[i] / RPM).round() as i32,
            esc_voltage: tick.battery().voltage() as f32,
            esc_address: i as u8 + 1,
            actuator_function: 101 + i as u8,
            failures: if fc.failed_rotors()[i] {
                ESC_FAILURE_GENERIC
            } else {
                0
            },
            ..Default::default()
        };
    }
    s
}

/// When the vehicle last armed, took off and changed mode, us.
#[derive(Debug, Clone, Copy, Default)]
pub struct Since {
    /// Armed at.
    pub armed: u64,
    /// Left the ground at.
    pub takeoff: u64,
    /// The mode began at.
    pub nav_state: u64,
}

/// Arming and navigation state, as PX4 v1.15 numbers them.
pub fn status<const N: usize>(fc: &FlightController<N>, ts: u64, since: &Since) -> VehicleStatus {
    let armed = fc.armed();
    let nav = nav_state(fc.mode());
    let mask = nav_states_mask();
    VehicleStatus {
        timestamp: ts,
        armed_time: if armed { since.armed } else { 0 },
        takeoff_time: if armed { since.takeoff } else { 0 },
        arming_state: if armed {
            ARMING_STATE_ARMED
        } else {
            ARMING_STATE_DISARMED
        },
        nav_state_timestamp: since.nav_state,
        nav_state_user_intention: nav,
        nav_state: nav,
        valid_nav_states_mask: mask,
        can_set_nav_states_mask: mask,
        failure_detector_status: if fc.failed_rotors().iter().any(|f| *f) {
            FAILURE_MOTOR
        } else {
            0
        },
        vehicle_type: VEHICLE_TYPE_ROTARY_WING,
        system_type: omni_link::streams::mav_type(N) as u8,
        system_id: fc.params().get(omni_control::params::MAV_SYS_ID) as u8,
        component_id: omni_link::COMPONENT_ID,
        safety_off: true,
        power_input_valid: true,
        pre_flight_checks_pass: !armed && fc.preflight().is_none(),
        ..Default::default()
    }
}

/// The battery: voltage under load, current, charge used and left, warning.
pub fn battery<const N: usize>(tick: &Tick<N>, ts: u64) -> BatteryStatus {
    let (b, p) = (tick.battery(), tick.controller().params());
    let cells = p.get(BAT1_N_CELLS).clamp(0, 14) as usize;
    let v = b.voltage() as f32;
    let mut per_cell = [0.0f32; 14];
    per_cell[..cells].fill(v / cells.max(1) as f32);
    let warning = match tick.controller().battery_level() {
        Level::Fine => BATTERY_WARNING_NONE,
        Level::Low => BATTERY_WARNING_LOW,
        Level::Critical => BATTERY_WARNING_CRITICAL,
        Level::Emergency => BATTERY_WARNING_EMERGENCY,
    };
    BatteryStatus {
        timestamp: ts,
        connected: true,
        voltage_v: v,
        voltage_filtered_v: v,
        current_a: b.current as f32,
        current_filtered_a: b.current as f32,
        current_average_a: b.current as f32,
        discharged_mah: b.used_mah as f32,
        remaining: b.remaining() as f32,
        scale: 1.0,
        time_remaining_s: f32::NAN,
        temperature: f32::NAN,
        cell_count: cells as u8,
        capacity: p.get(BAT1_CAPACITY) as u16,
        id: 1,
        voltage_cell_v: per_cell,
        warning,
        ..Default::default()
    }
}

/// The IMU as last sampled (noise and bias included; stamped with the
/// time of its sample, a tick before the state it is logged with), body FRD.
pub fn imu<const N: usize>(tick: &Tick<N>, dt_us: u32) -> SensorCombined {
    let imu = &tick.reading().imu;
    SensorCombined {
        timestamp: us(tick.reading().t),
        gyro_rad: f3(imu.gyro),
        gyro_integral_dt: dt_us,
        accelerometer_m_s2: f3(imu.accel),
        accelerometer_integral_dt: dt_us,
        ..Default::default()
    }
}
