//! omni-plant: the octorotor's physics, pure and deterministic.
//!
//! Rigid body in 6 DoF (world NED, body FRD), integrated by classic RK4 at a
//! fixed step; first-order motors (integrated exactly: their target is held
//! over the step) with speed limits behind bidirectional
//! drives ([`omni_model::esc`]: a band around zero they cannot hold, a
//! delay to reverse); thrust and drag torque
//! from the actual rotor speeds (Eq. 6-8); the rotors' angular momentum
//! (reaction torque when they speed up, gyroscopic coupling); flat ground; an
//! external (disturbance) wrench in world or body frame; wind with
//! turbulence acting through the airframe's drag ([`wind`]).
//!
//! Time enters only as the fixed step: [`Plant::step`] advances by `dt`.

// `!(x > 0.0)` is deliberate throughout: it refuses NaN along with the rest.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod aero;
pub mod battery;
pub mod rng;
pub mod sensors;
pub mod wind;

use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector3};
use omni_model::esc::Esc;
use omni_model::{RotorVector, Vehicle, Wrench, GRAVITY};

use aero::Aero;

/// Rigid-body and rotor state of a vehicle of `N` rotors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State<const N: usize = 8> {
    /// Position of the centre of mass, world NED, m.
    pub position: Vector3<f64>,
    /// Attitude: rotation from body FRD to world NED.
    pub attitude: UnitQuaternion<f64>,
    /// Velocity, body FRD, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, body FRD, rad/s.
    pub rates: Vector3<f64>,
    /// Signed rotor speeds, rad/s (positive: thrust along the rotor axis).
    pub rotor_speeds: RotorVector<N>,
}

impl<const N: usize> State<N> {
    /// At rest, level, on the ground below the NED origin (centre at the
    /// vehicle's contact height), rotors stopped.
    pub fn resting(vehicle: &Vehicle<N>) -> State<N> {
        State::at_rest(Vector3::new(0.0, 0.0, -vehicle.spec().contact_height))
    }

    /// At rest and level at a position (world NED, m), rotors stopped.
    pub fn at_rest(position: Vector3<f64>) -> State<N> {
        State {
            position,
            attitude: UnitQuaternion::identity(),
            velocity: Vector3::zeros(),
            rates: Vector3::zeros(),
            rotor_speeds: RotorVector::zeros(),
        }
    }

    /// Velocity in world NED, m/s.
    pub fn velocity_ned(&self) -> Vector3<f64> {
        self.attitude * self.velocity
    }

    fn pack(&self) -> Packed {
        let mut x = Packed::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&self.position);
        x.fixed_rows_mut::<4>(3).copy_from(&self.attitude.coords);
        x.fixed_rows_mut::<3>(7).copy_from(&self.velocity);
        x.fixed_rows_mut::<3>(10).copy_from(&self.rates);
        x
    }

    fn unpack(x: &Packed, rotor_speeds: &RotorVector<N>) -> State<N> {
        let q = Quaternion::from(x.fixed_rows::<4>(3).into_owned());
        State {
            position: x.fixed_rows::<3>(0).into_owned(),
            attitude: UnitQuaternion::from_quaternion(q),
            velocity: x.fixed_rows::<3>(7).into_owned(),
            rates: x.fixed_rows::<3>(10).into_owned(),
            rotor_speeds: *rotor_speeds,
        }
    }

    /// Whether every number of the state is finite.
    pub fn is_finite(&self) -> bool {
        self.pack()
            .iter()
            .chain(self.rotor_speeds.iter())
            .all(|v| v.is_finite())
    }
}

/// The rigid body's state as a vector for RK4: p(3), q(4: i, j, k, w),
/// v(3), w(3). The rotor speeds are integrated in closed form beside it.
type Packed = SVector<f64, 13>;

/// Integration and environment settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// Fixed RK4 step, s.
    pub dt: f64,
    /// Gravity along world +z (down), m/s^2.
    pub gravity: f64,
    /// Whether the flat ground at altitude 0 exists.
    pub ground: bool,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            dt: 0.001,
            gravity: GRAVITY,
            ground: true,
        }
    }
}

/// An external wrench on the body (disturbance, or the paper's ideal
/// actuation): parts in body FRD and in world NED, added together.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExternalWrench {
    /// Force, body FRD, N.
    pub force_body: Vector3<f64>,
    /// Torque about the centre of mass, body FRD, N m.
    pub torque_body: Vector3<f64>,
    /// Force, world NED, N.
    pub force_world: Vector3<f64>,
    /// Torque about the centre of mass, world NED, N m.
    pub torque_world: Vector3<f64>,
}

/// Why a plant cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The step is not a positive finite time.
    #[error("the step dt must be positive and finite, got {0} s")]
    BadStep(f64),
    /// The initial state has a non-finite entry.
    #[error("the initial state is not finite")]
    NonFiniteState,
    /// The vehicle starts below the ground.
    #[error("the initial position is {0:.3} m below the ground contact")]
    BelowGround(f64),
}

/// The simulated vehicle of `N` rotors: state, motors, ground contact,
/// external wrench.
#[derive(Debug, Clone)]
pub struct Plant<const N: usize = 8> {
    vehicle: Vehicle<N>,
    config: PlantConfig,
    state: State<N>,
    steps: u64,
    on_ground: bool,
    /// The velocity the ground took in the last step's touchdown (world
    /// NED, m/s; zero in other steps): the accelerometer senses the impact.
    impact: Vector3<f64>,
    failed: [bool; N],
    /// The share of their rated top speed the drives reach on the supply
    /// (`omni_model::esc::speed_fraction`), 0..1.
    supply: f64,
    external: ExternalWrench,
    /// The rotors' aerodynamics, laid out for all of them at once.
    aero: Aero<N>,
    /// The motor drives.
    esc: Esc<N>,
    /// The motors' step response over half a step and a step:
    /// (e^(-dt/2tau), e^(-dt/tau)).
    lag: (f64, f64),
    /// The wind and its turbulence.
    wind: wind::Wind,
    /// The air's velocity over the step, NED, m/s.
    air: Vector3<f64>,
    /// 1/2 rho C_D A per body axis, N s^2/m^2 (None: no airframe drag).
    drag: Option<Vector3<f64>>,
    /// The rotors' force and torque (body FRD, N and N m) at the last
    /// step's end, and the speeds they are for (rad/s): the next step's
    /// start, when its speeds are those.
    end: Option<(RotorVector<N>, Vector3<f64>, Vector3<f64>)>,
}

impl<const N: usize> Plant<N> {
    /// A plant at `initial`; it rests on the ground if it starts there at rest.
    pub fn new(
        vehicle: Vehicle<N>,
        config: PlantConfig,
        initial: State<N>,
    ) -> Result<Plant<N>, PlantError> {
        if !(config.dt > 0.0 && config.dt.is_finite()) {
            return Err(PlantError::BadStep(config.dt));
        }
        if !initial.is_finite() {
            return Err(PlantError::NonFiniteState);
        }
        let floor = -vehicle.spec().contact_height;
        let depth = initial.position.z - floor;
        if config.ground && depth > 1e-9 {
            return Err(PlantError::BelowGround(depth));
        }
        let on_ground = config.ground
            && depth > -1e-9
            && initial.velocity.norm() < 1e-9
            && initial.rates.norm() < 1e-9;
        let aero = Aero::new(&vehicle);
        let esc = Esc::new(&vehicle.spec().esc, &vehicle.max_speeds());
        let tau = vehicle.spec().motor_time_constant;
        let lag = ((-config.dt / (2.0 * tau)).exp(), (-config.dt / tau).exp());
        let spec = vehicle.spec();
        let cda = spec.airframe_drag.drag_area();
        let drag = (cda != Vector3::zeros()).then(|| cda * (0.5 * spec.air_density));
        Ok(Plant {
            wind: wind::Wind::new(wind::WindConfig::default()),
            air: Vector3::zeros(),
            drag,
            esc,
            lag,
            vehicle,
            config,
            state: initial,
            steps: 0,
            on_ground,
            impact: Vector3::zeros(),
            failed: [false; N],
            supply: 1.0,
            external: ExternalWrench::default(),
            aero,
            end: None,
        })
    }

    /// The vehicle flown.
    pub fn vehicle(&self) -> &Vehicle<N> {
        &self.vehicle
    }

    /// Settings in force.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Current state.
    pub fn state(&self) -> &State<N> {
        &self.state
    }

    /// Simulation time, s (steps taken times dt).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.config.dt
    }

    /// Whether the vehicle rests on the ground.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }

    /// Sets the external wrench, held until changed.
    pub fn set_external(&mut self, wrench: ExternalWrench) {
        self.external = wrench;
    }

    /// The external wrench in force.
    pub fn external(&self) -> &ExternalWrench {
        &self.external
    }

    /// Marks rotor `index` (0-based) failed (its motor gets no power and spins
    /// down with the motor lag) or repaired. Out-of-range indices are ignored.
    pub fn set_rotor_failed(&mut self, index: usize, failed: bool) {
        if let Some(f) = self.failed.get_mut(index) {
            *f = failed;
        }
    }

    /// Sets the share (0..1) of their rated top speed the drives reach on
    /// the battery's voltage now.
    pub fn set_supply(&mut self, fraction: f64) {
        self.supply = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            1.0
        };
    }

    /// The motor drives (which are reversing, which sense each turns).
    pub fn esc(&self) -> &Esc<N> {
        &self.esc
    }

    /// Which rotors have failed.
    pub fn failed_rotors(&self) -> &[bool; N] {
        &self.failed
    }

    /// Thrust of every rotor at the current speeds, N.
    pub fn rotor_thrusts(&self) -> RotorVector<N> {
        self.vehicle.thrusts_for_speeds(&self.state.rotor_speeds)
    }

    /// Body wrench the rotors produce at the current speeds (thrust and drag
    /// torque, not the reaction torque of accelerating rotors), body FRD.
    pub fn rotor_wrench(&self) -> Wrench {
        let (f, t) = self.forces_now(&self.state.rotor_speeds);
        Wrench::new(f.x, f.y, f.z, t.x, t.y, t.z)
    }

    /// What an ideal accelerometer reads: specific force (acceleration minus
    /// gravity), body FRD, m/s^2. At rest on the ground, -g along world up;
    /// in the step that touched down, the impact too (the velocity the
    /// ground took over that step), so that an IMU that integrates it stops
    /// where the vehicle stopped.
    pub fn specific_force(&self) -> Vector3<f64> {
        let s = &self.state;
        if self.on_ground {
            let stop = -self.impact / self.config.dt;
            return s
                .attitude
                .inverse_transform_vector(&(Vector3::new(0.0, 0.0, -self.config.gravity) + stop));
        }
        let (f, _) = self.forces_now(&s.rotor_speeds);
        let ext = &self.external;
        let drag = self.airframe_drag(&s.attitude, &s.velocity);
        (f + ext.force_body + drag + s.attitude.inverse_transform_vector(&ext.force_world))
            / self.vehicle.mass()
    }

    /// Shaft power of all rotors at the current speeds, W (Eq. 7).
    #[inline]
    pub fn shaft_power(&self) -> f64 {
        self.aero.power(&self.state.rotor_speeds)
    }

    /// Kinetic energy of the rigid body (translation and rotation), J.
    pub fn kinetic_energy(&self) -> f64 {
        let s = &self.state;
        0.5 * self.vehicle.mass() * s.velocity.norm_squared()
            + 0.5 * s.rates.dot(&(self.vehicle.inertia() * s.rates))
    }

    /// Angular momentum of body and rotors about the centre, world NED, N m s.
    pub fn angular_momentum_world(&self) -> Vector3<f64> {
        let s = &self.state;
        s.attitude * (self.vehicle.inertia() * s.rates + self.rotor_momentum(&s.rotor_speeds))
    }

    /// Advances one step `dt` with the rotor speed commands (rad/s, signed;
    /// clipped to each rotor's limits, the top speed times the supply's
    /// share [`Plant::set_supply`], non-finite commands taken as 0),
    /// which the drives turn into the speeds the motors follow.
    pub fn step(&mut self, speed_commands: &RotorVector<N>) {
        let rotors = self.vehicle.rotors();
        let cmd = RotorVector::<N>::from_fn(|i, _| {
            let max = rotors[i].propeller.max_speed() * self.supply;
            let min = if rotors[i].reversible { -max } else { 0.0 };
            let c = speed_commands[i];
            if self.failed[i] || !c.is_finite() {
                0.0
            } else {
                c.clamp(min, max)
            }
        });
        let cmd = self
            .esc
            .drive(&cmd, &self.state.rotor_speeds, self.config.dt);
        let h = self.config.dt;
        if self.drag.is_some() {
            // The air moves only a vehicle with drag: without, not stepped.
            self.wind.step(h, -self.state.position.z);
            self.air = self.wind.velocity();
        }
        // The motors are linear first order under the held target: their
        // speeds at the stages' times in closed form; the rotors' terms at
        // the step's start, middle (stages 2 and 3) and end.
        let n0 = self.state.rotor_speeds;
        let (half, full) = self.lag;
        let n_half = cmd + (n0 - cmd) * half;
        let n1 = cmd + (n0 - cmd) * full;
        // The start's force and torque are the last step's end's (the
        // same speeds, the same numbers: one evaluation fewer a step).
        let start = self.forces_now(&n0);
        let end = self.rotor_forces(&n1);
        self.end = Some((n1, end.0, end.1));
        let (r0, r_half, r1) = (
            self.rotor_terms(start, &n0, &cmd),
            self.rotor_terms(self.rotor_forces(&n_half), &n_half, &cmd),
            self.rotor_terms(end, &n1, &cmd),
        );
        let x0 = self.state.pack();
        let k1 = self.derivative(&x0, &r0);
        let k2 = self.derivative(&(x0 + k1 * (h / 2.0)), &r_half);
        let k3 = self.derivative(&(x0 + k2 * (h / 2.0)), &r_half);
        let k4 = self.derivative(&(x0 + k3 * h), &r1);
        let x1 = x0 + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        let mut next = State::unpack(&x1, &n1);
        self.impact = Vector3::zeros();
        if self.config.ground {
            self.contact(&mut next);
        }
        self.state = next;
        self.steps += 1;
    }

    /// Flat ground: a resting vehicle is held (no motion) until the net force
    /// lifts it; a falling one stops at the contact height without bouncing.
    fn contact(&mut self, next: &mut State<N>) {
        let floor = -self.vehicle.spec().contact_height;
        if self.on_ground {
            let s = &self.state;
            let (f_rotor, _) = self.forces_now(&s.rotor_speeds);
            let down =
                (s.attitude * (f_rotor + self.external.force_body) + self.external.force_world).z
                    + self.vehicle.mass() * self.config.gravity;
            if down >= 0.0 {
                next.position = s.position;
                next.attitude = s.attitude;
                next.velocity = Vector3::zeros();
                next.rates = Vector3::zeros();
                return;
            }
            self.on_ground = false;
        }
        if next.position.z > floor {
            next.position.z = floor;
            self.impact = next.velocity_ned();
            next.velocity = Vector3::zeros();
            next.rates = Vector3::zeros();
            self.on_ground = true;
        }
    }

    /// [`Plant::rotor_forces`] at `n`: the last step's end's when `n` are
    /// its speeds (the same numbers, not found again).
    fn forces_now(&self, n: &RotorVector<N>) -> (Vector3<f64>, Vector3<f64>) {
        match self.end {
            Some((at, f, t)) if at == *n => (f, t),
            _ => self.rotor_forces(n),
        }
    }

    /// Rotor force and torque (thrust, its moment, drag torque), body FRD.
    fn rotor_forces(&self, speeds: &RotorVector<N>) -> (Vector3<f64>, Vector3<f64>) {
        self.aero.wrench(speeds)
    }

    /// Angular momentum of the rotors relative to the body, body FRD.
    fn rotor_momentum(&self, speeds: &RotorVector<N>) -> Vector3<f64> {
        self.aero.momentum * speeds
    }

    /// The rotors' terms at speeds `n` (rad/s) driven towards `target`:
    /// `forces` (their force and torque there, [`Plant::rotor_forces`]),
    /// their momentum and its rate.
    fn rotor_terms(
        &self,
        forces: (Vector3<f64>, Vector3<f64>),
        n: &RotorVector<N>,
        target: &RotorVector<N>,
    ) -> RotorTerms {
        let (force, torque) = forces;
        let n_dot = (target - n) / self.vehicle.spec().motor_time_constant;
        RotorTerms {
            force,
            torque,
            momentum: self.rotor_momentum(n),
            momentum_rate: self.rotor_momentum(&n_dot),
        }
    }

    /// Time derivative of the packed body state under the rotors' terms.
    fn derivative(&self, x: &Packed, r: &RotorTerms) -> Packed {
        let q_raw = Quaternion::from(x.fixed_rows::<4>(3).into_owned());
        let q = UnitQuaternion::from_quaternion(q_raw);
        let v: Vector3<f64> = x.fixed_rows::<3>(7).into_owned();
        let w: Vector3<f64> = x.fixed_rows::<3>(10).into_owned();

        let m = self.vehicle.mass();
        let j = self.vehicle.inertia();
        let ext = &self.external;
        let gravity = Vector3::new(0.0, 0.0, m * self.config.gravity);
        let force = r.force
            + ext.force_body
            + self.airframe_drag(&q, &v)
            + q.inverse_transform_vector(&(ext.force_world + gravity));
        let torque = r.torque + ext.torque_body + q.inverse_transform_vector(&ext.torque_world);

        let w_dot = self.vehicle.inertia_inv()
            * (torque - w.cross(&(j * w + r.momentum)) - r.momentum_rate);
        let v_dot = force / m - w.cross(&v);
        let p_dot = q * v;
        let q_dot = q_raw * Quaternion::from_imag(w) * 0.5;

        let mut d = Packed::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&p_dot);
        d.fixed_rows_mut::<4>(3).copy_from(&q_dot.coords);
        d.fixed_rows_mut::<3>(7).copy_from(&v_dot);
        d.fixed_rows_mut::<3>(10).copy_from(&w_dot);
        d
    }
}

/// What the rotors do to the body at one instant, body FRD.
#[derive(Debug, Clone, Copy)]
struct RotorTerms {
    /// Thrust force, N.
    force: Vector3<f64>,
    /// Thrust moment and drag torque, N m.
    torque: Vector3<f64>,
    /// Angular momentum relative to the body, N m s.
    momentum: Vector3<f64>,
    /// Its rate (the reaction torque of accelerating rotors), N m.
    momentum_rate: Vector3<f64>,
}

#[cfg(test)]
mod tests;
