//! The one table of the flight controller's parameters (name, type,
//! default, range, unit, meaning) and of its fixed thresholds. Each
//! parameter is a typed handle (`POS_KP: Key<f64>`), read as
//! `params.get(POS_KP)`: a misspelt name does not compile.

use super::{Key, Kind, ParamSpec};

/// Declares the parameters: one constant [`Key`] each, in table order (their
/// MAVLink indices), and [`SPECS`].
macro_rules! parameters {
    ($( $name:ident: $ty:ty = $default:expr, [$min:expr, $max:expr], $unit:literal, $what:literal; )*) => {
        #[allow(non_camel_case_types, clippy::upper_case_acronyms)]
        #[repr(usize)]
        enum Slot { $($name),* }
        $(
            #[doc = concat!($what, " (", $unit, ")")]
            pub const $name: Key<$ty> = Key::at(Slot::$name as usize);
        )*
        /// Every parameter, in a fixed order (their MAVLink indices).
        pub const SPECS: &[ParamSpec] = &[$(
            ParamSpec {
                name: stringify!($name),
                ty: <$ty as Kind>::TYPE,
                default: $default as f64,
                min: $min as f64,
                max: $max as f64,
                unit: $unit,
                description: $what,
            },
        )*];
    };
}

parameters! {
    POS_KP: f64 = 108.0, [0.0, 1000.0], "1/s^2", "position error to acceleration";
    POS_KD: f64 = 18.0, [0.0, 200.0], "1/s", "velocity error to acceleration";
    POS_KI: f64 = 216.0, [0.0, 5000.0], "1/s^3", "integral of position error to acceleration";
    POS_I_MAX: f64 = 4.0, [0.0, 20.0], "m/s^2", "largest integral acceleration";
    POS_ACC_MAX: f64 = 8.0, [0.5, 100.0], "m/s^2", "largest acceleration the position loop asks for, gravity aside";
    ATT_KP: f64 = 144.0, [0.0, 2000.0], "1/s^2", "attitude error to angular acceleration";
    ATT_KD: f64 = 24.0, [0.0, 200.0], "1/s", "rate error to angular acceleration";
    ATT_KI: f64 = 40.0, [0.0, 5000.0], "1/s^3", "integral of attitude error to angular acceleration";
    ATT_I_MAX: f64 = 3.0, [0.0, 50.0], "rad/s^2", "largest integral angular acceleration";
    REF_POS_W: f64 = 3.0, [0.1, 20.0], "rad/s", "bandwidth of the position reference (critically damped)";
    REF_VEL_MAX: f64 = 3.0, [0.1, 20.0], "m/s", "largest reference speed";
    REF_ACC_MAX: f64 = 6.0, [0.1, 30.0], "m/s^2", "largest reference acceleration in AUTO.TAKEOFF, AUTO.LOITER (and goto), orbits and a failover's turn (MPC_ACC_HOR in the other modes)";
    REF_ATT_W: f64 = 4.0, [0.1, 40.0], "rad/s", "bandwidth of the attitude reference (critically damped)";
    REF_RATE_MAX: f64 = 3.0, [0.1, 20.0], "rad/s", "largest reference angular rate";
    REF_ANGACC_MAX: f64 = 8.0, [0.1, 200.0], "rad/s^2", "largest reference angular acceleration in AUTO.TAKEOFF, AUTO.LOITER (and goto) and a failover's turn (REF_MAN_ANGACC in the other modes)";
    EST_ATT_GAIN: f64 = 0.05, [0.0, 1.0], "", "fraction of an attitude fix's error corrected";
    EST_BIAS_GAIN: f64 = 0.002, [0.0, 0.1], "", "fraction of an attitude fix's error taken as gyro bias";
    EST_POS_GAIN: f64 = 0.2, [0.0, 1.0], "", "fraction of a position fix's error corrected";
    EST_VEL_GAIN: f64 = 0.2, [0.0, 1.0], "", "fraction of a velocity fix's error corrected";
    MIS_TAKEOFF_ALT: f64 = 2.0, [0.3, 100.0], "m", "takeoff altitude above home";
    MPC_LAND_SPEED: f64 = 0.5, [0.1, 3.0], "m/s", "descent speed when landing";
    LNDMC_TRIG_TIME: f64 = 0.5, [0.1, 5.0], "s", "time without descent that means touchdown";
    LNDMC_FFALL_THR: f64 = 2.0, [0.1, 10.0], "m/s^2", "specific force below which the vehicle is falling";
    LNDMC_FFALL_TTRI: f64 = 0.05, [0.02, 5.0], "s", "time falling that means in the air, not on the ground";
    RTL_RETURN_ALT: f64 = 5.0, [0.5, 200.0], "m", "altitude above home to return at";
    RTL_TYPE: i32 = 0, [0, 1], "", "return to: 0 the nearest of home and the rally points, 1 the nearest rally point (home if none), as PX4";
    COM_ARM_MAX_VEL: f64 = 0.2, [0.01, 5.0], "m/s", "largest speed at which arming is allowed";
    COM_OF_LOSS_T: f64 = 0.5, [0.05, 60.0], "s", "offboard setpoints older than this are lost";
    COM_OBL_HOLD_T: f64 = 5.0, [0.0, 600.0], "s", "hold after offboard loss before landing";
    COM_DL_LOSS_T: f64 = 10.0, [1.0, 600.0], "s", "ground link silent this long is lost";
    NAV_DLL_ACT: i32 = 0, [0, 3], "", "on ground link loss: 0 none, 1 hold, 2 return, 3 land";
    GF_MAX_HOR_DIST: f64 = 0.0, [0.0, 10000.0], "m", "geofence: largest horizontal distance from home (0: none, as PX4)";
    GF_MAX_VER_DIST: f64 = 0.0, [0.0, 10000.0], "m", "geofence: largest altitude above home (0: none, as PX4)";
    GF_ACTION: i32 = 1, [0, 5], "", "on geofence breach: 0 none, 1 warn (PX4's default), 2 hold, 3 return, 5 land";
    SYS_FAILURE_EN: i32 = 0, [0, 1], "", "1 allows MAV_CMD_INJECT_FAILURE (motor off/on) as in PX4";
    FD_ROTOR_TOL: f64 = 0.25, [0.01, 1.0], "", "rotor speed error (of the limit) that counts as a failure";
    FD_ROTOR_T: f64 = 0.05, [0.005, 2.0], "s", "how long the error must last";
    CA_W_FXY: f64 = 1.0, [1e-6, 1e6], "1/N^2", "allocation weight of horizontal body force error";
    CA_W_FZ: f64 = 10.0, [1e-6, 1e6], "1/N^2", "allocation weight of body z force error";
    CA_W_TORQUE: f64 = 100.0, [1e-6, 1e6], "1/(N m)^2", "allocation weight of torque error";
    FD_W_TORQUE: f64 = 600.0, [1e-6, 1e6], "1/(N m)^2", "allocation weight of torque error while rotors are failed";
    FD_W_UP: f64 = 20.0, [1e-6, 1e6], "1/N^2", "allocation weight of world-vertical force error while rotors are failed";
    FD_W_HOR: f64 = 10.0, [1e-6, 1e6], "1/N^2", "allocation weight of world-horizontal force error while rotors are failed";
    CA_BAND_MARGIN: f64 = 1.5, [0.0, 3.0], "", "rotor speeds kept this many times the drive's band from zero (0: no band)";
    CA_BAND_TARGET: f64 = 3.0, [0.0, 20.0], "", "the null space holds rotors near this many times their band thrust";
    OFF_F_MAX: f64 = 50.0, [1.0, 1000.0], "N", "body force of a normalised offboard force of 1";
    OFF_T_MAX: f64 = 16.0, [0.1, 100.0], "N m", "body torque of a normalised offboard torque of 1";
    // Integers of 1e-7 degree: a REAL32 latitude would be 0.1 m coarse.
    HOME_LAT: i32 = 473977420, [-900000000, 900000000], "1e-7 deg", "latitude of the local NED origin";
    HOME_LON: i32 = 85455940, [-1800000000, 1800000000], "1e-7 deg", "longitude of the local NED origin";
    HOME_ALT: f64 = 488.0, [-500.0, 9000.0], "m", "altitude (AMSL) of the local NED origin, the ground";
    FD_ATT_MARGIN: f64 = 0.04, [0.0, 2.0], "", "after a rotor failure: hover margin (share of the weight) a commanded attitude must have to be held";
    FD_ATT_TARGET: f64 = 0.15, [0.0, 2.0], "", "after a rotor failure: hover margin of the attitude held instead of one without FD_ATT_MARGIN";
    FD_ATT_MODE: i32 = 0, [0, 1], "", "after a rotor failure, an attitude without the margin becomes: 0 the nearest with it, 1 the one of largest margin";
    FD_TORQUE_MAX: f64 = 4.0, [0.1, 1000.0], "N m", "largest torque the controller asks for while rotors are failed";
    FD_BAND_CLEAR: f64 = 1.0, [0.0, 10.0], "N", "after a rotor failure: least band clearance (thrust kept from every working rotor's band) of an attitude held (0: not judged)";
    FD_ACC_SHARE: f64 = 1.0, [0.0, 1.0], "", "after a rotor failure: share of the held attitude's force margin a position reference accelerates with (0: no limit)";
    COM_ACT_FAIL_ACT: i32 = 2, [0, 3], "", "after a double rotor failure, once turned: 0 none, 1 hold, 2 land, 3 return";
    MC_ORBIT_RAD_MAX: f64 = 1000.0, [1.0, 10000.0], "m", "largest orbit radius (DO_ORBIT's are clipped to it, as PX4)";
    MC_ORBIT_YAW_MOD: i32 = 0, [0, 4], "", "yaw of an orbit that gives none: 0 front to centre, 1 initial heading, 2 uncontrolled, 3 front tangent, 4 yaw stick (none here: kept)";
    COM_POS_FS_DELAY: f64 = 1.0, [0.5, 10.0], "s", "a position or attitude fix missed this long is lost (position: land)";
    COM_RC_LOSS_T: f64 = 0.5, [0.0, 35.0], "s", "stick input (MANUAL_CONTROL) older than this is lost";
    NAV_RCL_ACT: i32 = 2, [0, 3], "", "on stick input lost in POSCTL: 0 none, 1 hold, 2 return, 3 land";
    MPC_Z_VEL_MAX_UP: f64 = 3.0, [0.5, 8.0], "m/s", "climb rate at full throttle stick (POSCTL)";
    MPC_Z_VEL_MAX_DN: f64 = 1.5, [0.5, 4.0], "m/s", "descent rate at zero throttle stick (POSCTL)";
    // POSCTL's own accelerations (MPC_ACC_HOR is PX4's, at its default):
    // sticks on every axis at once, drawn anew every 0.1 s, at the auto
    // modes' REF_ACC_MAX and REF_ANGACC_MAX drove 8 of 30 draws 1-30 m off
    // the reference (one into the ground), and with the extension axes too
    // lost all 30 (saturated 90-99 % of the time); at these, 60 such draws
    // stay within 0.53 m (firmware-sim's tests/all/sticks.rs). OFFBOARD
    // takes them too (its streamed setpoints jump as sticks do): 60 draws
    // of random poses and attitudes at the auto modes' went up to 9.6 m
    // from the reference and onto the ground; at these they stay within
    // 0.36 m (tests/all/offboard.rs). So do missions (PX4 flies them at
    // MPC_ACC_HOR too): 60 draws of the same poses as attitude items and
    // waypoints went up to 5.7 m from the reference and onto the ground at
    // REF_ACC_MAX and REF_ANGACC_MAX; at these they stay within 0.19 m
    // (tests/all/mission_poses.rs). And landings and returns, which level
    // from wherever they find the vehicle: from 30 random poses each they
    // went up to 0.83 and 1.8 m from the reference at REF_*, 0.11 m at
    // these (tests/all/landing_poses.rs). Orbits turn at REF_MAN_ANGACC
    // (a tilted vehicle yawing round the circle: 5.0 m -> 0.45 m over 30
    // draws, tests/all/orbit_poses.rs) and accelerate at REF_ACC_MAX, the
    // bound of their centripetal acceleration. A failover's own turn and
    // landing are REF_*'s.
    MPC_ACC_HOR: f64 = 3.0, [0.5, 15.0], "m/s^2", "largest reference acceleration in POSCTL (with sticks or holding), OFFBOARD, AUTO.MISSION, AUTO.LAND and AUTO.RTL";
    REF_MAN_ANGACC: f64 = 3.0, [0.1, 200.0], "rad/s^2", "largest reference angular acceleration in POSCTL, OFFBOARD, AUTO.MISSION, AUTO.LAND, AUTO.RTL and orbits";
    // PX4's 150: with POSCTL's accelerations above, random full sticks
    // at 150 deg/s stay within 0.53 m of the reference (firmware-sim's tests/all/sticks.rs,
    // 300 draws); at REF_ACC_MAX and REF_ANGACC_MAX 114 of 200 draws of
    // MAVSDK's manual_control.py's sticks left those bounds (up to 22 m/s),
    // and the default was 45 for it.
    MPC_MAN_Y_MAX: f64 = 150.0, [0.0, 400.0], "deg/s", "yaw rate at full yaw stick (POSCTL)";
    MPC_MAN_TILT_MAX: f64 = 35.0, [0.0, 90.0], "deg", "body roll or pitch at full extension axis (MANUAL_CONTROL s, t)";
    // What QGroundControl's PX4 plugin reads at connect to show a vehicle
    // set up, fixed at what this SITL is (a range of one value: a set to
    // another is refused, and the text says why).
    SYS_AUTOSTART: i32 = 22001, [22001, 22001], "", "airframe id: none of PX4's (the vehicle file is the airframe); not 0, so QGroundControl counts the airframe set up";
    SYS_AUTOCONFIG: i32 = 0, [0, 0], "", "airframe reset at boot: none (no airframe scripts here)";
    SYS_HITL: i32 = 0, [0, 0], "", "hardware in the loop: no (software in the loop)";
    SYS_HAS_MAG: i32 = 0, [0, 0], "", "magnetometers required: none simulated (the heading comes from the attitude fix)";
    MAV_SYS_ID: i32 = 1, [1, 254], "", "MAVLink system id, read at start (as PX4 after a reboot); `run --instance I` sets I + 1";
    COM_RC_IN_MODE: i32 = 1, [1, 1], "", "stick input: 1 MAVLink joystick only (there is no RC receiver)";
    CAL_ACC0_ID: i32 = 1310988, [1310988, 1310988], "", "device id of the simulated accelerometer (PX4 SITL's): nothing to calibrate";
    CAL_GYRO0_ID: i32 = 1310988, [1310988, 1310988], "", "device id of the simulated gyroscope (PX4 SITL's): nothing to calibrate";
    CAL_MAG0_ID: i32 = 0, [0, 0], "", "device id of magnetometer 0: none";
    SENS_BOARD_ROT: i32 = 0, [0, 0], "", "rotation of the sensor board: none";
    BAT1_SOURCE: i32 = 0, [0, 0], "", "battery 1 measured by its power module (the simulated one)";
    BAT1_N_CELLS: i32 = 4, [4, 4], "", "cells of the simulated battery (4S LiPo)";
    BAT1_V_CHARGED: f64 = 4.2, [4.2, 4.2], "V", "cell voltage of the simulated battery, full";
    BAT1_V_EMPTY: f64 = 3.5, [3.5, 3.5], "V", "cell voltage of the simulated battery, empty";
    BAT1_CAPACITY: f64 = 5000.0, [5000.0, 5000.0], "mAh", "capacity of the simulated battery";
    BAT_LOW_THR: f64 = 0.15, [0.12, 0.5], "", "battery remaining below which it is low (a warning), as PX4";
    BAT_CRIT_THR: f64 = 0.07, [0.05, 0.5], "", "battery remaining below which it is critical (COM_LOW_BAT_ACT), as PX4";
    BAT_EMERGEN_THR: f64 = 0.05, [0.03, 0.5], "", "battery remaining below which it is an emergency (COM_LOW_BAT_ACT), as PX4";
    COM_LOW_BAT_ACT: i32 = 0, [0, 3], "", "on a low battery: 0 warn, 1 return at critical (PX4's older return), 2 land at critical, 3 return at critical and land at emergency (PX4's)";
    SIM_BAT_DRAIN: f64 = 0.0, [0.0, 100000.0], "s", "PX4 SITL's battery drain: while armed, the charge also drains from full to SIM_BAT_MIN_PCT in this time (0: only what the rotors draw)";
    SIM_BAT_MIN_PCT: f64 = 50.0, [0.0, 100.0], "%", "PX4 SITL's floor of the drain of SIM_BAT_DRAIN, percent remaining";
}

/// Fixed thresholds of the commander and navigator: not tuned per vehicle,
/// so constants, but named and kept here beside the parameters.
pub mod limits {
    /// The allocation takes the supply's top speed when it moved by this
    /// share of the rating (0..1) ...
    pub const SUPPLY_STEP: f64 = 0.005;
    /// ... at most once in this long, s (a sagging voltage under a changing
    /// load would otherwise rebuild the QP every tick).
    pub const SUPPLY_EVERY: f64 = 0.5;
    /// Takeoff is complete within this of the target altitude, m ...
    pub const TAKEOFF_ALT_TOL: f64 = 0.05;
    /// ... and below this speed, m/s.
    pub const TAKEOFF_SPEED_TOL: f64 = 0.2;
    /// A position target this far above home means "take off", m.
    pub const TAKEOFF_INTENT_ALT: f64 = 0.1;
    /// An upward velocity target above this means "take off", m/s.
    pub const TAKEOFF_INTENT_SPEED: f64 = 0.05;
    /// Above home by this much, a vehicle that was taking off is in the air, m.
    pub const AIRBORNE_ALT: f64 = 0.2;
    /// A return leg is reached within this distance, m ...
    pub const RETURN_ARRIVED: f64 = 0.3;
    /// ... and (before descending) below this speed, m/s.
    pub const RETURN_SETTLED_SPEED: f64 = 0.3;
    /// A mission landing point is reached within this distance, m ...
    pub const LAND_POINT_ARRIVED: f64 = 0.1;
    /// ... and below this speed, m/s.
    pub const LAND_POINT_SPEED: f64 = 0.2;
    /// The landing target leads the vehicle down by at most this, m.
    pub const LAND_TARGET_LEAD: f64 = 1.0;
    /// Touchdown: sinking slower than this, m/s ...
    pub const TOUCHDOWN_SPEED: f64 = 0.1;
    /// ... while the landing target is this far below the vehicle, m.
    pub const TOUCHDOWN_LAG: f64 = 0.25;
    /// Arming is refused while the body turns faster than this, rad/s.
    pub const ARM_MAX_RATE: f64 = 0.2;
    /// A mission yaw item is reached within this angle, rad (2 degrees).
    pub const YAW_TOL: f64 = 2.0 * (std::f64::consts::PI / 180.0);
    /// Acceptance radius of a waypoint that gives none, m.
    pub const WAYPOINT_ACCEPTANCE: f64 = 0.3;
    /// Range of a mission's speed change (DO_CHANGE_SPEED), m/s: that of REF_VEL_MAX.
    pub const MISSION_SPEED: (f64, f64) = (0.1, 20.0);
    /// Lowest height above the ground (NED z = 0) a reposition may ask
    /// for, m: lower would fly the vehicle into the ground, armed.
    pub const REPOSITION_MIN_HEIGHT: f64 = 0.5;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use omni_plant::battery::{Battery, CAPACITY_MAH, CELLS, CELL_EMPTY, CELL_FULL};

    #[test]
    fn the_battery_parameters_say_what_the_simulated_battery_is() {
        let p = Params::default();
        assert_eq!(p.get(BAT1_N_CELLS), CELLS as i32);
        // Parameters hold what a REAL32 holds.
        assert!((p.get(BAT1_V_CHARGED) - CELL_FULL).abs() < 1e-6);
        assert!((p.get(BAT1_V_EMPTY) - CELL_EMPTY).abs() < 1e-6);
        assert_eq!(p.get(BAT1_CAPACITY), CAPACITY_MAH);
        let full = Battery::default();
        assert!((full.voltage() - CELL_FULL * f64::from(CELLS)).abs() < 1e-12);
        let empty = Battery {
            used_mah: CAPACITY_MAH,
            ..full
        };
        assert!((empty.voltage() - CELL_EMPTY * f64::from(CELLS)).abs() < 1e-12);
    }

    #[test]
    fn fixed_parameters_refuse_any_other_value() {
        let mut p = Params::default();
        assert!(p.set_named("SYS_AUTOSTART", 4001.0).is_err());
        assert!(p.set_named("COM_RC_IN_MODE", 3.0).is_err());
        assert!(p.set_named("SYS_AUTOSTART", 22001.0).is_ok());
        // A REAL32 sent back as it was read is its own value, in range.
        let v = f64::from(p.get(BAT1_V_CHARGED) as f32);
        assert!(p.set_named("BAT1_V_CHARGED", v).is_ok());
        assert!(p.set_named("BAT1_V_CHARGED", 4.3).is_err());
        assert_ne!(p.get(SYS_AUTOSTART), 0, "QGroundControl: airframe set up");
        assert_ne!(p.get(CAL_ACC0_ID), 0);
        assert_ne!(p.get(CAL_GYRO0_ID), 0);
    }
}
