//! POSCTL with sticks (MANUAL_CONTROL: QGroundControl's virtual joystick,
//! MAVSDK's manual_control), as PX4's position mode: the right stick is a
//! horizontal velocity along the heading, the throttle a climb or descent
//! rate about its centre, the yaw stick a yaw rate; centred sticks stop and
//! hold where the vehicle comes to rest. For this vehicle the extension
//! axes (MANUAL_CONTROL `s` and `t`) are the body's pitch and roll, up to
//! MPC_MAN_TILT_MAX, independent of the path; without them the tilt held
//! when the sticks took over is kept. The throttle stick does not take the
//! vehicle lower than [`FLOOR_CLEARANCE`] above home's height (land with
//! NAV_LAND).

use nalgebra::{UnitQuaternion, Vector3};

use super::NavContext;
use crate::setpoint::{Rotation, Translation};
use crate::topics::Targets;

/// Stick deflection that counts as centred (PX4's MPC_HOLD_DZ).
const DEADZONE: f64 = 0.1;

/// How far above home's height (where it rests on the ground there) the
/// throttle stick's descent ends, m. At home's height itself the vehicle
/// touched the ground, and with the sticks asking for a side speed or a
/// turn there, ground friction held it while its errors grew: it left the
/// ground wound up, at up to 9 m/s (random full sticks, 200 draws; 6 m/s
/// with the allocator's urgent side change).
pub const FLOOR_CLEARANCE: f64 = 0.5;

/// One stick input: axes -1..1 (throttle 0..1, centred at 0.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sticks {
    /// Forward (MANUAL_CONTROL x), -1..1.
    pub forward: f64,
    /// Right (y), -1..1.
    pub right: f64,
    /// Throttle (z), 0..1: above 0.5 climbs, below descends.
    pub throttle: f64,
    /// Yaw (r), -1..1: positive turns clockwise from above.
    pub yaw: f64,
    /// Body pitch and roll (s and t when given), -1..1 of MPC_MAN_TILT_MAX.
    pub tilt: Option<(f64, f64)>,
}

impl Sticks {
    /// Whether every axis is a finite number in its range.
    pub fn valid(&self) -> bool {
        let axis = |v: f64| (-1.0..=1.0).contains(&v);
        let (p, r) = self.tilt.unwrap_or((0.0, 0.0));
        axis(self.forward)
            && axis(self.right)
            && axis(self.yaw)
            && axis(p)
            && axis(r)
            && (0.0..=1.0).contains(&self.throttle)
    }
}

/// Position mode's limits, from parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickLimits {
    /// Horizontal speed at full stick (REF_VEL_MAX), m/s.
    pub speed: f64,
    /// Climb rate at full throttle (MPC_Z_VEL_MAX_UP), m/s.
    pub climb: f64,
    /// Descent rate at zero throttle (MPC_Z_VEL_MAX_DN), m/s.
    pub descent: f64,
    /// Yaw rate at full stick (MPC_MAN_Y_MAX), rad/s.
    pub yaw_rate: f64,
    /// Body tilt at full extension axis (MPC_MAN_TILT_MAX), rad.
    pub tilt: f64,
    /// Largest reference acceleration in POSCTL (MPC_ACC_HOR), m/s^2.
    pub accel: f64,
    /// Largest reference angular acceleration in POSCTL (REF_MAN_ANGACC),
    /// rad/s^2.
    pub angular_accel: f64,
}

/// Where a stop from the reference's velocity comes to rest (world NED,
/// m): a critically damped stop's v / omega, or, where POSCTL's
/// acceleration limit is the longer way, v |v| / (2 a).
pub fn stop_point(c: &NavContext) -> Vector3<f64> {
    let v = c.reference_velocity;
    let time = (1.0 / c.settings.position_omega).max(v.norm() / (2.0 * c.settings.sticks.accel));
    c.reference_position + v * time
}

/// A stick's deflection beyond the dead zone, rescaled to -1..1.
fn shaped(v: f64) -> f64 {
    if v.abs() <= DEADZONE {
        0.0
    } else {
        v.signum() * (v.abs() - DEADZONE) / (1.0 - DEADZONE)
    }
}

/// Position mode's state: the yaw it holds, the tilt, and whether it holds
/// a point (sticks centred).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manual {
    yaw: f64,
    tilt: UnitQuaternion<f64>,
    holding: bool,
}

impl Manual {
    /// Sticks take over where the reference is: its heading and tilt.
    pub fn start(c: &NavContext) -> Manual {
        let yaw = c.reference_attitude.euler_angles().2;
        Manual {
            yaw,
            tilt: UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw) * c.reference_attitude,
            holding: false,
        }
    }

    /// One step: the targets the sticks ask for.
    pub fn step(&mut self, s: &Sticks, l: &StickLimits, c: &NavContext, t: &mut Targets) {
        let throttle = shaped(2.0 * s.throttle - 1.0);
        let climb = if throttle > 0.0 { l.climb } else { l.descent };
        let (fwd, right) = (shaped(s.forward) * l.speed, shaped(s.right) * l.speed);
        let (sin, cos) = self.yaw.sin_cos();
        // Never below the floor: a descent tapers to it, at half the
        // reference's bandwidth (with the reference's own velocity lag of
        // 1/(2 omega) that is critically damped: at the full bandwidth it
        // overshot by 0.13 m and stayed there), and from below it the
        // stick held down climbs back to it. A centred stick below it (on
        // the ground) holds.
        let above_floor = c.home.z - FLOOR_CLEARANCE - c.reference_position.z;
        let down = if throttle < 0.0 {
            (-throttle * climb).min(above_floor * 0.5 * c.settings.position_omega)
        } else {
            -throttle * climb
        };
        let v = Vector3::new(fwd * cos - right * sin, fwd * sin + right * cos, down);
        if v == Vector3::zeros() {
            if !self.holding {
                t.translation = Translation::hold_at(stop_point(c));
                self.holding = true;
            }
        } else {
            t.translation = Translation::Velocity(v);
            self.holding = false;
        }
        if let Some((pitch, roll)) = s.tilt {
            let (p, r) = (shaped(pitch) * l.tilt, shaped(roll) * l.tilt);
            self.tilt = UnitQuaternion::from_euler_angles(r, p, 0.0);
        }
        let rate = shaped(s.yaw) * l.yaw_rate;
        self.yaw += rate * c.dt;
        let attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw) * self.tilt;
        t.rotation = if rate == 0.0 {
            Rotation::Attitude(attitude)
        } else {
            let rates = attitude.inverse_transform_vector(&Vector3::new(0.0, 0.0, rate));
            Rotation::Turning { attitude, rates }
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::Estimate;

    const LIMITS: StickLimits = StickLimits {
        speed: 3.0,
        climb: 3.0,
        descent: 1.5,
        yaw_rate: 2.6,
        tilt: 0.6,
        accel: 3.0,
        angular_accel: 3.0,
    };

    fn context(e: &Estimate, yaw: f64, velocity: Vector3<f64>) -> NavContext<'_> {
        let mut c = NavContext {
            reference_position: Vector3::new(1.0, 2.0, -3.0),
            reference_velocity: velocity,
            reference_attitude: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
            ..NavContext::at_rest(e)
        };
        c.settings.sticks = LIMITS;
        c
    }

    fn sticks(forward: f64, right: f64, throttle: f64, yaw: f64) -> Sticks {
        Sticks {
            forward,
            right,
            throttle,
            yaw,
            tilt: None,
        }
    }

    #[test]
    fn sticks_are_velocities_along_the_heading_and_centred_ones_hold() {
        let e = Estimate::default();
        let heading = std::f64::consts::FRAC_PI_2; // facing east
        let c = context(&e, heading, Vector3::new(0.0, 2.0, 0.0));
        let mut m = Manual::start(&c);
        let mut t = Targets::default();
        m.step(&sticks(1.0, 0.0, 1.0, 0.0), &LIMITS, &c, &mut t);
        // Full forward facing east: 3 m/s east; full throttle: 3 m/s up.
        let Translation::Velocity(v) = t.translation else {
            panic!("{t:?}")
        };
        assert!((v - Vector3::new(0.0, 3.0, -3.0)).norm() < 1e-12, "{v}");
        m.step(&sticks(0.0, -0.55, 0.0, 0.0), &LIMITS, &c, &mut t);
        let Translation::Velocity(v) = t.translation else {
            panic!()
        };
        // Half left (past the dead zone) facing east is north; zero throttle
        // is the full descent.
        assert!((v - Vector3::new(1.5, 0.0, 1.5)).norm() < 1e-12, "{v}");
        // Centred (within the dead zone): hold where a stop from 2 m/s east
        // comes to rest (2 / 3 m on), and keep holding that point.
        m.step(&sticks(0.05, -0.08, 0.54, 0.02), &LIMITS, &c, &mut t);
        let stop = Vector3::new(1.0, 2.0 + 2.0 / 3.0, -3.0);
        assert_eq!(t.translation, Translation::hold_at(stop));
        let moved = context(&e, heading, Vector3::zeros());
        m.step(&sticks(0.0, 0.0, 0.5, 0.0), &LIMITS, &moved, &mut t);
        assert_eq!(t.translation, Translation::hold_at(stop));
        assert_eq!(t.rotation, Rotation::Attitude(moved.reference_attitude));
    }

    #[test]
    fn the_throttle_stick_does_not_sink_the_vehicle_below_home() {
        let e = Estimate::default();
        let mut c = context(&e, 0.0, Vector3::zeros());
        let mut m = Manual::start(&c);
        let mut t = Targets::default();
        // 0.2 m above the floor: the full descent tapers to 0.2 x omega / 2
        // (0.3 m/s).
        c.home = c.reference_position + Vector3::new(0.0, 0.0, 0.2 + FLOOR_CLEARANCE);
        m.step(&sticks(0.0, 0.0, 0.0, 0.0), &LIMITS, &c, &mut t);
        let Translation::Velocity(v) = t.translation else {
            panic!()
        };
        assert!((v.z - 0.3).abs() < 1e-9, "{v}");
        // At the floor: none, though the stick asks for it.
        c.home = c.reference_position + Vector3::new(0.0, 0.0, FLOOR_CLEARANCE);
        m.step(&sticks(0.5, 0.0, 0.0, 0.0), &LIMITS, &c, &mut t);
        let Translation::Velocity(v) = t.translation else {
            panic!()
        };
        assert_eq!(v.z, 0.0);
        // 0.1 m below it, the stick held down climbs back (0.15 m/s); centred
        // there (on the ground, say), it holds.
        c.home = c.reference_position + Vector3::new(0.0, 0.0, FLOOR_CLEARANCE - 0.1);
        m.step(&sticks(0.0, 0.0, 0.0, 0.0), &LIMITS, &c, &mut t);
        let Translation::Velocity(v) = t.translation else {
            panic!()
        };
        assert!((v.z + 0.15).abs() < 1e-9, "{v}");
        m.step(&sticks(0.0, 0.0, 0.5, 0.0), &LIMITS, &c, &mut t);
        assert!(
            matches!(t.translation, Translation::Position { .. }),
            "{t:?}"
        );
    }

    #[test]
    fn yaw_stick_turns_and_extension_axes_tilt_the_body() {
        let e = Estimate::default();
        let c = context(&e, 0.0, Vector3::zeros());
        let mut m = Manual::start(&c);
        let mut t = Targets::default();
        let mut s = sticks(0.0, 0.0, 0.5, 1.0);
        s.tilt = Some((1.0, -0.55));
        for _ in 0..1000 {
            m.step(&s, &LIMITS, &c, &mut t);
        }
        let Rotation::Turning { attitude, rates } = t.rotation else {
            panic!("{:?}", t.rotation)
        };
        let (roll, pitch, yaw) = attitude.euler_angles();
        // One second at full yaw stick: 2.6 rad; pitch full, roll half left.
        assert!((yaw - 2.6).abs() < 1e-9, "{yaw}");
        assert!(
            (pitch - 0.6).abs() < 1e-9 && (roll + 0.3).abs() < 1e-9,
            "{roll} {pitch}"
        );
        // The rate fed forward is the yaw rate about world down.
        assert!((attitude * rates - Vector3::new(0.0, 0.0, 2.6)).norm() < 1e-9);
        assert!(!sticks(0.0, 1.2, 0.5, 0.0).valid() && !sticks(0.0, 0.0, -0.1, 0.0).valid());
        assert!(!sticks(f64::NAN, 0.0, 0.5, 0.0).valid() && sticks(1.0, -1.0, 1.0, -1.0).valid());
    }
}
