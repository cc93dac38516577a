//! What a campaign may draw (a knob), its physical range, and how a drawn
//! value changes a run's scenario. Vehicle knobs change the vehicle the
//! plant flies, not the one the flight controller knows: they are model
//! errors, as a real airframe differs from its parameters.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::setpoint::{Rotation, Setpoint};
use omni_model::Vehicle;
use omni_plant::ExternalWrench;

use crate::scenario::{Event, EventKind, Scenario, StageKind};

/// One thing a campaign draws.
#[derive(Debug, Clone, PartialEq)]
pub enum Knob {
    /// The plant's mass as a multiple of the vehicle's.
    MassScale,
    /// The plant's inertia tensor as a multiple of the vehicle's.
    InertiaScale,
    /// The plant's centre of mass moved along body axis 0, 1, 2 (FRD in
    /// NED files, the file's frame otherwise), m.
    Com(usize),
    /// The plant's motor time constant as a multiple of the vehicle's.
    MotorTimeConstantScale,
    /// Every rotor's thrust (and torque) coefficient times one draw.
    ThrustScale,
    /// Rotor `i`'s (0-based) thrust (and torque) coefficient times a draw
    /// (`thrust_scale_each`: one per rotor, columns `thrust_scale_each.1..N`).
    RotorThrustScale(usize),
    /// The rotor (1-based) that fails at `failure_time`; 0: none.
    FailedRotor,
    /// When `failed_rotor` fails, s.
    FailureTime,
    /// A steady world-frame force along axis 0, 1, 2 of the file's frame,
    /// N, from t = 0, added to the scenario's own disturbances.
    Push(usize),
    /// The mean wind's horizontal speed, m/s (its direction kept, or
    /// `wind_from`'s).
    WindSpeed,
    /// Where the mean wind blows from, degrees clockwise from north.
    WindFrom,
    /// The turbulence's W20 (wind speed at 20 ft that sets its
    /// intensity, `omni_plant::wind`), m/s.
    Turbulence,
    /// Roll, pitch or yaw (0, 1, 2; ZYX, in the file's frame) of every
    /// setpoint stage that gives an attitude, rad.
    Attitude(usize),
    /// A flight-controller parameter, by name, in its own unit.
    Param(String),
}

/// Knob names, as a campaign file's `[vary]` spells them (parameters go
/// in `[vary.params]`).
pub const NAMES: &str = "mass_scale, inertia_scale, com_x, com_y, com_z, \
motor_time_constant_scale, thrust_scale, thrust_scale_each, failed_rotor, failure_time, \
push_x, push_y, push_z, wind_speed, wind_from, turbulence, attitude_roll, attitude_pitch, attitude_yaw";

impl Knob {
    /// The knob a `[vary]` key names.
    pub fn named(name: &str) -> Option<Knob> {
        let axis = |s: &str| ["x", "y", "z"].iter().position(|a| *a == s);
        Some(match name {
            "mass_scale" => Knob::MassScale,
            "inertia_scale" => Knob::InertiaScale,
            "motor_time_constant_scale" => Knob::MotorTimeConstantScale,
            "thrust_scale" => Knob::ThrustScale,
            "failed_rotor" => Knob::FailedRotor,
            "failure_time" => Knob::FailureTime,
            "wind_speed" => Knob::WindSpeed,
            "wind_from" => Knob::WindFrom,
            "turbulence" => Knob::Turbulence,
            "attitude_roll" => Knob::Attitude(0),
            "attitude_pitch" => Knob::Attitude(1),
            "attitude_yaw" => Knob::Attitude(2),
            _ => match name.split_once('_') {
                Some(("com", a)) => Knob::Com(axis(a)?),
                Some(("push", a)) => Knob::Push(axis(a)?),
                _ => return None,
            },
        })
    }

    /// The values a vehicle of `rotors` rotors in a scenario of
    /// `end` s can take, and their unit (parameters: checked by the registry).
    pub fn range(&self, rotors: usize, end: f64) -> Option<((f64, f64), &'static str)> {
        Some(match self {
            Knob::MassScale | Knob::InertiaScale | Knob::MotorTimeConstantScale => {
                ((0.2, 5.0), "(a factor)")
            }
            Knob::ThrustScale | Knob::RotorThrustScale(_) => ((0.2, 2.0), "(a factor)"),
            Knob::Com(_) => ((-0.2, 0.2), "m"),
            Knob::FailedRotor => ((0.0, rotors as f64), "(a rotor, 0: none)"),
            Knob::FailureTime => ((0.0, end), "s (within the scenario)"),
            Knob::Push(_) => ((-200.0, 200.0), "N"),
            Knob::WindSpeed | Knob::Turbulence => ((0.0, 30.0), "m/s"),
            Knob::WindFrom => ((-360.0, 360.0), "degrees"),
            Knob::Attitude(1) => ((-FRAC_PI_2, FRAC_PI_2), "rad"),
            Knob::Attitude(_) => ((-PI, PI), "rad"),
            Knob::Param(_) => return None,
        })
    }

    /// Whether its values must be whole numbers.
    pub fn integer(&self) -> bool {
        *self == Knob::FailedRotor
    }
}

/// The drawn values of one run applied to its scenario: the plant's
/// vehicle, a failure event, a push, parameters. Errors say what made an
/// invalid vehicle.
pub fn apply<const N: usize>(s: &mut Scenario<N>, knobs: &[(Knob, f64)]) -> Result<(), String> {
    let mut spec = s.vehicle.spec().clone();
    let (mut rotor, mut time, mut push) = (None, None, Vector3::zeros());
    let mean = s.wind.mean;
    // Where the scenario's wind blows from (north if there is none).
    let speed0 = mean.xy().norm();
    let from0 = if speed0 > 0.0 {
        (-mean.y).atan2(-mean.x).to_degrees()
    } else {
        0.0
    };
    let (mut speed, mut from) = (speed0, from0);
    let mut vehicle_changed = false;
    for (knob, v) in knobs {
        let v = *v;
        match knob {
            Knob::MassScale => spec.mass *= v,
            Knob::InertiaScale => spec.inertia *= v,
            Knob::Com(a) => {
                let d = s
                    .frame
                    .map(Vector3::from_fn(|i, _| if i == *a { v } else { 0.0 }));
                // The centre of mass moves by d: every hub is d further back from it.
                spec.rotors.iter_mut().for_each(|r| r.position -= d);
            }
            Knob::MotorTimeConstantScale => spec.motor_time_constant *= v,
            Knob::ThrustScale => scale_rotors(&mut spec, |_| true, v),
            Knob::RotorThrustScale(i) => scale_rotors(&mut spec, |k| k == *i, v),
            Knob::FailedRotor => rotor = Some(v as usize),
            Knob::FailureTime => time = Some(v),
            Knob::Push(a) => push[*a] = v,
            Knob::WindSpeed => speed = v,
            Knob::WindFrom => from = v,
            Knob::Turbulence => s.wind.turbulence = v,
            Knob::Attitude(a) => set_attitudes(s, *a, v),
            Knob::Param(name) => {
                s.params.set_named(name, v).map_err(|e| e.to_string())?;
            }
        }
        vehicle_changed |= matches!(
            knob,
            Knob::MassScale
                | Knob::InertiaScale
                | Knob::Com(_)
                | Knob::MotorTimeConstantScale
                | Knob::ThrustScale
                | Knob::RotorThrustScale(_)
        );
    }
    if vehicle_changed {
        s.truth = Some(Vehicle::<N>::new(spec).map_err(|e| e.to_string())?);
    }
    if let (Some(r @ 1..), Some(t)) = (rotor, time) {
        let step = (t / s.plant.dt).round() as u64;
        s.events.push(Event {
            step,
            kind: EventKind::RotorFailure(r - 1),
        });
    }
    if knobs
        .iter()
        .any(|(k, _)| matches!(k, Knob::WindSpeed | Knob::WindFrom))
    {
        let (sin, cos) = from.to_radians().sin_cos();
        s.wind.mean = Vector3::new(-speed * cos, -speed * sin, mean.z);
    }
    if push != Vector3::zeros() {
        add_push(s, s.frame.map(push));
    }
    s.events.sort_by_key(|e| e.step);
    Ok(())
}

/// Angle `axis` (ZYX roll, pitch, yaw in the file's frame) of every
/// setpoint stage's attitude set to `v` rad.
fn set_attitudes<const N: usize>(s: &mut Scenario<N>, axis: usize, v: f64) {
    let frame = s.frame;
    for stage in &mut s.stages {
        if let StageKind::Setpoint(Setpoint::Pose {
            rotation: Rotation::Attitude(q),
            ..
        }) = &mut stage.kind
        {
            let (r, p, y) = q.euler_angles();
            let mut a = frame.map_euler([r, p, y]);
            a[axis] = v;
            let [r, p, y] = frame.map_euler(a);
            *q = UnitQuaternion::from_euler_angles(r, p, y);
        }
    }
}

/// Thrust and torque coefficients of the rotors `which` picks times `f`.
fn scale_rotors(spec: &mut omni_model::VehicleSpec, which: impl Fn(usize) -> bool, f: f64) {
    for (_, r) in spec
        .rotors
        .iter_mut()
        .enumerate()
        .filter(|(i, _)| which(*i))
    {
        r.propeller.ct = r.propeller.ct.map(|c| c * f);
        r.propeller.cp = r.propeller.cp.map(|c| c * f);
    }
}

/// A steady world force (NED, N) from t = 0, on top of every disturbance
/// the scenario sets.
fn add_push<const N: usize>(s: &mut Scenario<N>, force: Vector3<f64>) {
    for e in &mut s.events {
        if let EventKind::Disturbance(w) = &mut e.kind {
            w.force_world += force;
        }
    }
    let first = ExternalWrench {
        force_world: force,
        ..Default::default()
    };
    s.events.insert(
        0,
        Event {
            step: 0,
            kind: EventKind::Disturbance(first),
        },
    );
}
