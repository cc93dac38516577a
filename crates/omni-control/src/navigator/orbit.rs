//! Orbit (PX4's Orbit mode, MAV_CMD_DO_ORBIT): fly to the nearest point of
//! a horizontal circle, then round it at a tangential speed, turning the
//! body's yaw as the command's yaw behaviour asks. Roll and pitch stay those
//! the vehicle held when the orbit began (this vehicle may orbit tilted).
//!
//! As PX4's FlightTaskOrbit: a positive radius (or speed) goes clockwise
//! seen from above, a negative one counter-clockwise; a command's NaN keeps
//! what the orbit in progress has (or PX4's start: 1 m radius, 1 m/s, the
//! centre 1 m south). One difference: PX4 points the nose along the approach
//! and turns it on the circle; here the approach already holds the yaw the
//! circle starts with, so the body does not turn twice.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{UnitQuaternion, Vector2, Vector3};

use super::NavContext;
use crate::setpoint::{Rotation, Translation};
use crate::topics::Targets;

/// Smallest orbit radius, m (PX4's).
pub const RADIUS_MIN: f64 = 1.0;
/// The approach ends within this of the circle's entry point, m.
const ENTRY_TOL: f64 = 0.05;

/// Where the body's nose points while orbiting (MAVLink ORBIT_YAW_BEHAVIOUR).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YawBehaviour {
    /// 0: at the centre.
    FrontToCentre,
    /// 1: the heading held when the orbit was commanded.
    InitialHeading,
    /// 2: not controlled (here: kept as it is).
    Uncontrolled,
    /// 3: along the circle, forward.
    FrontTangent,
    /// 4: by the yaw stick (no sticks here: kept as it is).
    RcControlled,
}

impl YawBehaviour {
    /// The behaviour of ORBIT_YAW_BEHAVIOUR value `v` (0..4), if any.
    pub fn from_mavlink(v: u32) -> Option<YawBehaviour> {
        use YawBehaviour::*;
        [
            FrontToCentre,
            InitialHeading,
            Uncontrolled,
            FrontTangent,
            RcControlled,
        ]
        .get(v as usize)
        .copied()
    }

    /// Its ORBIT_YAW_BEHAVIOUR value.
    pub fn to_mavlink(self) -> u8 {
        self as u8
    }
}

/// What a DO_ORBIT asks; None keeps what the orbit has.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OrbitRequest {
    /// Radius, m; its sign the direction (positive clockwise from above).
    pub radius: Option<f64>,
    /// Tangential speed, m/s (negative reverses the radius's direction).
    pub speed: Option<f64>,
    /// Yaw behaviour.
    pub yaw: Option<YawBehaviour>,
    /// Centre, NED north and east, m.
    pub centre: Option<Vector2<f64>>,
    /// Altitude of the circle, NED z, m.
    pub z: Option<f64>,
}

/// Where in an orbit the vehicle is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Flying to the entry point at this angle round the centre, rad.
    Approach(f64),
    /// On the circle, the target at this angle round the centre, rad (0
    /// north, positive clockwise from above).
    Circling(f64),
}

/// An orbit: its circle, speed and yaw, and how far along it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Centre, NED north and east, m.
    pub centre: Vector2<f64>,
    /// Altitude, NED z, m.
    pub z: f64,
    /// Radius, m (positive).
    pub radius: f64,
    /// Tangential speed, m/s: positive clockwise seen from above.
    pub speed: f64,
    /// Where the nose points.
    pub yaw: YawBehaviour,
    /// Yaw when the orbit was commanded, rad.
    initial_yaw: f64,
    /// The held attitude without its yaw (body roll and pitch).
    tilt: UnitQuaternion<f64>,
    phase: Phase,
}

/// The angle of a horizontal offset round a centre, rad (0 north).
fn bearing(d: &Vector2<f64>) -> f64 {
    d.y.atan2(d.x)
}

impl Orbit {
    /// PX4's start of an orbit where the vehicle is: 1 m radius, 1 m/s
    /// clockwise, the centre 1 m south, at the reference's altitude.
    pub fn start(c: &NavContext, yaw: YawBehaviour) -> Orbit {
        let p = c.reference_position;
        let (_, _, initial_yaw) = c.reference_attitude.euler_angles();
        let tilt = UnitQuaternion::from_euler_angles(0.0, 0.0, -initial_yaw) * c.reference_attitude;
        let mut o = Orbit {
            centre: Vector2::new(p.x - RADIUS_MIN, p.y),
            z: p.z,
            radius: RADIUS_MIN,
            speed: 1.0,
            yaw,
            initial_yaw,
            tilt,
            phase: Phase::Approach(0.0),
        };
        o.approach(c);
        o
    }

    /// A command on this orbit: the fields it gives, then a new approach
    /// (as PX4). `radius_max` is MC_ORBIT_RAD_MAX; radii are clipped to
    /// [RADIUS_MIN, radius_max] as PX4 clips them.
    pub fn apply(&mut self, r: &OrbitRequest, radius_max: f64, c: &NavContext) {
        let mut clockwise = self.speed >= 0.0;
        if let Some(radius) = r.radius {
            clockwise = radius > 0.0;
            self.radius = radius.abs().clamp(RADIUS_MIN, radius_max.max(RADIUS_MIN));
        }
        let speed = r.speed.unwrap_or(self.speed.abs());
        self.speed = if clockwise { speed } else { -speed };
        self.yaw = r.yaw.unwrap_or(self.yaw);
        self.centre = r.centre.unwrap_or(self.centre);
        self.z = r.z.unwrap_or(self.z);
        self.initial_yaw = c.reference_attitude.euler_angles().2;
        self.approach(c);
    }

    /// Starts the approach to the circle's point nearest the reference.
    fn approach(&mut self, c: &NavContext) {
        let p = c.reference_position;
        let d = Vector2::new(p.x, p.y) - self.centre;
        // At the centre every point is nearest: enter from the north.
        let angle = if d.norm() < 1e-6 { 0.0 } else { bearing(&d) };
        self.phase = Phase::Approach(angle);
    }

    /// The circle's point at `angle`, NED, m.
    fn point(&self, angle: f64) -> Vector3<f64> {
        let (s, co) = angle.sin_cos();
        Vector3::new(
            self.centre.x + self.radius * co,
            self.centre.y + self.radius * s,
            self.z,
        )
    }

    /// The yaw (rad) and yaw rate (rad/s, world) on the circle at `angle`.
    fn heading(&self, angle: f64, c: &NavContext) -> (f64, f64) {
        let turn = self.speed / self.radius;
        match self.yaw {
            YawBehaviour::FrontToCentre => (angle + PI, turn),
            YawBehaviour::FrontTangent => (angle + FRAC_PI_2.copysign(self.speed), turn),
            YawBehaviour::InitialHeading => (self.initial_yaw, 0.0),
            YawBehaviour::Uncontrolled | YawBehaviour::RcControlled => {
                (c.reference_attitude.euler_angles().2, 0.0)
            }
        }
    }

    /// Whether the vehicle is on the circle (the approach is over).
    pub fn circling(&self) -> bool {
        matches!(self.phase, Phase::Circling(_))
    }

    /// One step: the targets of the approach or of the circle.
    pub fn step(&mut self, c: &NavContext, t: &mut Targets) {
        let angle = match self.phase {
            Phase::Approach(angle) => {
                let entry = self.point(angle);
                if (c.reference_position - entry).norm() < ENTRY_TOL {
                    self.phase = Phase::Circling(angle);
                }
                t.translation = Translation::hold_at(entry);
                let (yaw, _) = self.heading(angle, c);
                t.rotation = Rotation::Attitude(self.attitude(yaw));
                return;
            }
            Phase::Circling(angle) => angle + self.speed / self.radius * c.dt,
        };
        self.phase = Phase::Circling(angle);
        let (s, co) = angle.sin_cos();
        let (v, w) = (self.speed, self.speed / self.radius);
        t.translation = Translation::Position {
            position: self.point(angle),
            velocity: Vector3::new(-s, co, 0.0) * v,
            acceleration: Vector3::new(-co, -s, 0.0) * (v * w),
        };
        let (yaw, rate) = self.heading(angle, c);
        let attitude = self.attitude(yaw);
        t.rotation = if rate == 0.0 {
            Rotation::Attitude(attitude)
        } else {
            // The yaw rate about world down, in the target's body frame.
            let rates = attitude.inverse_transform_vector(&Vector3::new(0.0, 0.0, rate));
            Rotation::Turning { attitude, rates }
        };
    }

    /// The held tilt at a yaw (rad).
    fn attitude(&self, yaw: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw) * self.tilt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::Estimate;

    fn context(e: &Estimate, p: Vector3<f64>, q: UnitQuaternion<f64>) -> NavContext<'_> {
        NavContext {
            reference_position: p,
            reference_attitude: q,
            ..NavContext::at_rest(e)
        }
    }

    fn flown(o: &mut Orbit, e: &Estimate, p: Vector3<f64>, steps: usize) -> Targets {
        let mut t = Targets::default();
        for _ in 0..steps {
            o.step(&context(e, p, UnitQuaternion::identity()), &mut t);
        }
        t
    }

    fn request(radius: f64, speed: f64, yaw: YawBehaviour) -> OrbitRequest {
        OrbitRequest {
            radius: Some(radius),
            speed: Some(speed),
            yaw: Some(yaw),
            centre: Some(Vector2::new(10.0, 0.0)),
            z: Some(-5.0),
        }
    }

    #[test]
    fn approach_goes_to_the_nearest_point_then_circles_at_its_speed() {
        let e = Estimate::default();
        let here = Vector3::new(0.0, 0.0, -2.0);
        let c = context(&e, here, UnitQuaternion::identity());
        let mut o = Orbit::start(&c, YawBehaviour::FrontToCentre);
        o.apply(&request(4.0, 2.0, YawBehaviour::FrontToCentre), 1000.0, &c);
        let t = flown(&mut o, &e, here, 1);
        // Nearest point of the circle (centre 10 m north, 4 m radius): 6 m
        // north, at the circle's altitude; facing the centre (north).
        let Translation::Position { position, .. } = t.translation else {
            panic!("{t:?}")
        };
        assert!((position - Vector3::new(6.0, 0.0, -5.0)).norm() < 1e-12);
        let Rotation::Attitude(q) = t.rotation else {
            panic!()
        };
        assert!(q.euler_angles().2.abs() < 1e-12);
        assert!(!o.circling());
        // There: one second of circling sweeps speed / radius = 0.5 rad.
        let at = Vector3::new(6.0, 0.0, -5.0);
        let t = flown(&mut o, &e, at, 1001);
        assert!(o.circling());
        let Translation::Position {
            position,
            velocity,
            acceleration,
        } = t.translation
        else {
            panic!()
        };
        let d = position - Vector3::new(10.0, 0.0, -5.0);
        assert!((d.norm() - 4.0).abs() < 1e-9 && d.z == 0.0);
        // Clockwise from the south point (angle pi): on to the west.
        let angle = d.y.atan2(d.x);
        assert!((angle - (PI + 0.5 - 2.0 * PI)).abs() < 1e-9, "{angle}");
        assert!((velocity.norm() - 2.0).abs() < 1e-9 && velocity.dot(&d).abs() < 1e-9);
        assert!((acceleration + d * (2.0 * 2.0 / 16.0)).norm() < 1e-9);
        // Front to the centre, turning at speed / radius about world down.
        let Rotation::Turning { attitude, rates } = t.rotation else {
            panic!()
        };
        let nose = attitude * Vector3::x();
        assert!((nose + d / 4.0).norm() < 1e-9, "{nose}");
        assert!((rates - Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-9);
    }

    #[test]
    fn sign_of_radius_and_speed_sets_the_direction_and_nan_keeps() {
        let e = Estimate::default();
        let at = Vector3::new(6.0, 0.0, -5.0);
        let c = context(&e, at, UnitQuaternion::identity());
        let mut o = Orbit::start(&c, YawBehaviour::FrontToCentre);
        for (radius, speed, clockwise) in [(4.0, 2.0, true), (-4.0, 2.0, false), (4.0, -2.0, false)]
        {
            o.apply(
                &request(radius, speed, YawBehaviour::FrontTangent),
                1000.0,
                &c,
            );
            assert_eq!(o.speed > 0.0, clockwise, "{radius} {speed}");
            let t = flown(&mut o, &e, at, 2);
            let Translation::Position { velocity, .. } = t.translation else {
                panic!()
            };
            // From the south point, clockwise is west (negative east).
            assert_eq!(velocity.y < 0.0, clockwise);
            // Front along the circle: the nose points where it flies.
            let Rotation::Turning { attitude, .. } = t.rotation else {
                panic!()
            };
            assert!(((attitude * Vector3::x()) - velocity / 2.0).norm() < 1e-3);
        }
        // A request of only NaNs keeps the circle and its direction.
        let before = o;
        o.apply(&OrbitRequest::default(), 1000.0, &c);
        assert_eq!(
            (o.radius, o.speed, o.centre, o.z),
            (before.radius, before.speed, before.centre, before.z)
        );
        // Radii are clipped as PX4 clips them.
        o.apply(&request(0.2, 1.0, YawBehaviour::FrontToCentre), 1000.0, &c);
        assert_eq!(o.radius, RADIUS_MIN);
        o.apply(
            &request(-5000.0, 1.0, YawBehaviour::FrontToCentre),
            1000.0,
            &c,
        );
        assert_eq!((o.radius, o.speed), (1000.0, -1.0));
    }

    #[test]
    fn a_tilted_vehicle_orbits_at_its_tilt_and_initial_heading_holds() {
        let e = Estimate::default();
        let at = Vector3::new(6.0, 0.0, -5.0);
        let q = UnitQuaternion::from_euler_angles(0.5, -0.3, 1.0);
        let c = context(&e, at, q);
        let mut o = Orbit::start(&c, YawBehaviour::InitialHeading);
        o.apply(&request(4.0, 1.0, YawBehaviour::InitialHeading), 1000.0, &c);
        let mut t = Targets::default();
        for _ in 0..500 {
            o.step(&c, &mut t);
        }
        let Rotation::Attitude(held) = t.rotation else {
            panic!("{:?}", t.rotation)
        };
        assert!(held.angle_to(&q) < 1e-9, "{}", held.angle_to(&q));
        assert!(YawBehaviour::from_mavlink(5).is_none());
        assert_eq!(
            YawBehaviour::from_mavlink(3).map(YawBehaviour::to_mavlink),
            Some(3)
        );
    }
}
