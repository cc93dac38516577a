//! The plant against independent truth: closed-form motion, conserved
//! quantities, the order of the integrator, and the paper vehicle's hover.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use omni_model::{RotorVector, Vehicle, GRAVITY};

/// The paper's vehicle has eight rotors.
const N_ROTORS: usize = 8;
use omni_plant::{ExternalWrench, Plant, PlantConfig, State};

fn vehicle_with_inertia(j: Matrix3<f64>) -> Vehicle {
    let mut spec = Vehicle::paper_default().spec().clone();
    spec.inertia = j;
    Vehicle::<8>::new(spec).unwrap()
}

fn free_space(dt: f64) -> PlantConfig {
    PlantConfig {
        dt,
        gravity: 0.0,
        ground: false,
    }
}

fn run(plant: &mut Plant, seconds: f64, cmd: &RotorVector) {
    let steps = (seconds / plant.config().dt).round() as usize;
    for _ in 0..steps {
        plant.step(cmd);
    }
}

#[test]
fn free_fall_matches_closed_form() {
    let v = Vehicle::paper_default();
    let mut s = State::at_rest(Vector3::new(1.0, -2.0, -100.0));
    s.attitude = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
    let v0_world = Vector3::new(1.5, -0.5, -4.0);
    s.velocity = s.attitude.inverse_transform_vector(&v0_world);
    let p0 = s.position;
    let mut plant = Plant::new(v, PlantConfig::default(), s).unwrap();
    run(&mut plant, 3.0, &RotorVector::zeros());
    let t = plant.time();
    let g = Vector3::new(0.0, 0.0, GRAVITY);
    let p = p0 + v0_world * t + g * (0.5 * t * t);
    let vel = v0_world + g * t;
    assert!(
        (plant.state().position - p).norm() < 1e-9,
        "{}",
        plant.state().position - p
    );
    assert!((plant.state().velocity_ned() - vel).norm() < 1e-9);
    assert!(plant.state().rates.norm() < 1e-12);
}

#[test]
fn constant_body_force_on_a_spinning_body_matches_closed_form() {
    // Spin w about the principal z axis, body force f along x: the world
    // acceleration turns with the body, a(t) = f/m (cos wt, sin wt, 0), so
    // p(t) = f/(m w^2) (1 - cos wt, wt - sin wt, 0). Exercises w x v and R.
    let v = vehicle_with_inertia(Matrix3::from_diagonal(&Vector3::new(0.05, 0.07, 0.11)));
    let m = v.mass();
    let (f, w) = (4.0, 1.3);
    let mut s = State::at_rest(Vector3::zeros());
    s.rates = Vector3::new(0.0, 0.0, w);
    let mut plant = Plant::new(v, free_space(0.001), s).unwrap();
    plant.set_external(ExternalWrench {
        force_body: Vector3::new(f, 0.0, 0.0),
        ..Default::default()
    });
    run(&mut plant, 5.0, &RotorVector::zeros());
    let t = plant.time();
    let k = f / (m * w * w);
    let p = Vector3::new(k * (1.0 - (w * t).cos()), k * (w * t - (w * t).sin()), 0.0);
    let vel = Vector3::new(
        f / (m * w) * (w * t).sin(),
        f / (m * w) * (1.0 - (w * t).cos()),
        0.0,
    );
    assert!(
        (plant.state().position - p).norm() < 1e-9,
        "{}",
        plant.state().position - p
    );
    assert!((plant.state().velocity_ned() - vel).norm() < 1e-9);
    let yaw = plant.state().attitude.euler_angles().2;
    assert!(
        (yaw - (w * t + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            + std::f64::consts::PI)
            .abs()
            < 1e-9
    );
}

#[test]
fn constant_torque_about_a_principal_axis_matches_closed_form() {
    let v = vehicle_with_inertia(Matrix3::from_diagonal(&Vector3::new(0.05, 0.07, 0.11)));
    let mut plant = Plant::new(v, free_space(0.001), State::at_rest(Vector3::zeros())).unwrap();
    let torque = 0.02;
    plant.set_external(ExternalWrench {
        torque_world: Vector3::new(0.0, torque, 0.0),
        ..Default::default()
    });
    run(&mut plant, 2.0, &RotorVector::zeros());
    let t = plant.time();
    let alpha = torque / 0.07;
    let s = plant.state();
    assert!((s.rates.y - alpha * t).abs() < 1e-12);
    let angle = s.attitude.angle();
    assert!((angle - 0.5 * alpha * t * t).abs() < 1e-10, "{angle}");
    assert!(s.position.norm() < 1e-12);
}

#[test]
fn torque_free_tumbling_conserves_energy_and_momentum_for_60_s() {
    // Asymmetric, non-diagonal inertia (positive definite), tumbling near the
    // unstable intermediate axis so that the motion is far from trivial.
    let j = Matrix3::new(0.06, 0.004, -0.002, 0.004, 0.08, 0.003, -0.002, 0.003, 0.11);
    let v = vehicle_with_inertia(j);
    let mut s = State::at_rest(Vector3::zeros());
    s.rates = Vector3::new(0.1, 3.0, 0.2);
    let mut plant = Plant::new(v, free_space(0.001), s).unwrap();
    let e0 = plant.kinetic_energy();
    let h0 = plant.angular_momentum_world();
    let mut worst_rate_change: f64 = 0.0;
    for _ in 0..60 {
        run(&mut plant, 1.0, &RotorVector::zeros());
        worst_rate_change = worst_rate_change.max((plant.state().rates - s.rates).norm());
        let e = plant.kinetic_energy();
        let h = plant.angular_momentum_world();
        assert!(
            ((e - e0) / e0).abs() < 1e-6,
            "energy drift {}",
            (e - e0) / e0
        );
        assert!(
            (h - h0).norm() / h0.norm() < 1e-6,
            "momentum drift {}",
            (h - h0).norm() / h0.norm()
        );
        assert!((plant.state().attitude.coords.norm() - 1.0).abs() < 1e-12);
    }
    assert!(worst_rate_change > 1.0, "the body really tumbled");
}

/// A flight with everything on: spinning rotors under commands (lag, thrust,
/// drag, reaction and gyroscopic torque), gravity, a tumbling start.
fn busy_flight(dt: f64) -> State {
    let v = Vehicle::paper_default();
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -50.0));
    s.rates = Vector3::new(0.5, -1.0, 2.0);
    s.velocity = Vector3::new(1.0, 0.5, -2.0);
    s.rotor_speeds = RotorVector::from_fn(|i, _| if i % 2 == 0 { 1500.0 } else { -1800.0 });
    let config = PlantConfig {
        dt,
        ..PlantConfig::default()
    };
    let mut plant = Plant::new(v, config, s).unwrap();
    // Commands keep each rotor's sense: the thrust curve has kinks at the ends
    // of the propeller data (1000 rpm) that a smooth-order test must avoid.
    let cmd = RotorVector::from_fn(|i, _| {
        2500.0 * (1.0 + 0.1 * i as f64) * if i % 2 == 0 { 1.0 } else { -1.0 }
    });
    run(&mut plant, 1.0, &cmd);
    *plant.state()
}

fn distance(a: &State, b: &State) -> f64 {
    (a.position - b.position).norm()
        + (a.velocity - b.velocity).norm()
        + (a.rates - b.rates).norm()
        + a.attitude.angle_to(&b.attitude)
        + (a.rotor_speeds - b.rotor_speeds).norm() * 1e-3
}

#[test]
fn halving_the_step_cuts_the_error_about_16_times() {
    // Steps well below the motor time constant (20 ms), so that the error is
    // in its asymptotic h^4 regime; the reference is 16 times finer again.
    let reference = busy_flight(0.0000625);
    let e4 = distance(&busy_flight(0.004), &reference);
    let e2 = distance(&busy_flight(0.002), &reference);
    let e1 = distance(&busy_flight(0.001), &reference);
    let (r1, r2) = (e4 / e2, e2 / e1);
    println!("errors {e4:.3e} {e2:.3e} {e1:.3e}, ratios {r1:.2} {r2:.2}");
    assert!((13.0..19.0).contains(&r1), "ratio {r1}");
    assert!((13.0..19.0).contains(&r2), "ratio {r2}");
}

#[test]
fn pseudo_inverse_hover_thrusts_hold_the_default_vehicle_still() {
    let v = Vehicle::paper_default();
    let thrusts = v.pseudo_inverse() * v.hover_wrench(GRAVITY);
    let speeds = v.speeds_for_thrusts(&thrusts);
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -2.0));
    s.rotor_speeds = speeds;
    let p0 = s.position;
    let mut plant = Plant::new(v, PlantConfig::default(), s).unwrap();
    run(&mut plant, 10.0, &speeds);
    let st = plant.state();
    println!(
        "drift {:.3e} m, {:.3e} rad",
        (st.position - p0).norm(),
        st.attitude.angle()
    );
    assert!((st.position - p0).norm() < 1e-6);
    assert!(st.attitude.angle() < 1e-6);
    assert!(st.rates.norm() < 1e-6 && st.velocity.norm() < 1e-6);
    assert!(!plant.on_ground());
}

#[test]
fn motor_speed_follows_a_first_order_lag_and_its_limit() {
    // Integrated exactly (the drive's target is held over the step): the
    // closed form to rounding, where RK4 of the lag (dt/tau = 0.05) would
    // be 5e-8 off after tau.
    let v = Vehicle::paper_default();
    let tau = v.spec().motor_time_constant;
    let max = v.rotors()[0].propeller.max_speed();
    let mut plant = Plant::new(v, free_space(0.001), State::at_rest(Vector3::zeros())).unwrap();
    let cmd = RotorVector::from_fn(|i, _| {
        if i == 0 {
            2000.0
        } else if i == 1 {
            -3.0 * max
        } else {
            0.0
        }
    });
    run(&mut plant, tau, &cmd);
    let n = plant.state().rotor_speeds;
    let lag = 1.0 - (-1.0_f64).exp();
    assert!((n[0] - 2000.0 * lag).abs() < 1e-12 * 2000.0, "{}", n[0]);
    assert!(
        (n[1] + max * lag).abs() < 1e-12 * max,
        "clipped to the limit: {}",
        n[1]
    );
    run(&mut plant, 20.0 * tau, &cmd);
    assert!((plant.state().rotor_speeds[1] + max).abs() < 1e-3);
    assert!(plant.state().rotor_speeds[1] >= -max);
}

#[test]
fn a_rotor_speeding_up_twists_the_body_the_other_way() {
    // Starting from rest, thrust and drag are second order in time; the
    // reaction torque -I_r dn/dt is first order and dominates the first step.
    let v = Vehicle::paper_default();
    let ir = v.spec().rotor_inertia;
    let axis = v.rotors()[2].axis;
    let spin = v.rotors()[2].spin.sign();
    let j_inv = *v.inertia_inv();
    let dt = 1e-5;
    let mut plant = Plant::new(v, free_space(dt), State::at_rest(Vector3::zeros())).unwrap();
    let cmd = RotorVector::from_fn(|i, _| if i == 2 { 3000.0 } else { 0.0 });
    plant.step(&cmd);
    let dn = plant.state().rotor_speeds[2];
    let expected = -(j_inv * axis) * (spin * ir * dn);
    let got = plant.state().rates;
    assert!(
        (got - expected).norm() < 1e-3 * expected.norm(),
        "{got} vs {expected}"
    );
    // Total angular momentum stays zero while thrust is negligible.
    assert!(plant.angular_momentum_world().norm() < 1e-4 * ir * dn);
}

#[test]
fn ground_holds_lifts_off_and_lands_without_bouncing() {
    let v = Vehicle::paper_default();
    let floor = -v.spec().contact_height;
    let hover = v.pseudo_inverse() * v.hover_wrench(GRAVITY);
    let weak = v.speeds_for_thrusts(&(hover * 0.98));
    let strong = v.speeds_for_thrusts(&(hover * 1.1));
    let mut plant = Plant::new(v.clone(), PlantConfig::default(), State::resting(&v)).unwrap();
    assert!(plant.on_ground());
    run(&mut plant, 1.0, &weak);
    assert!(plant.on_ground());
    assert_eq!(plant.state().position, Vector3::new(0.0, 0.0, floor));
    run(&mut plant, 1.0, &strong);
    assert!(!plant.on_ground());
    let top = plant.state().position.z;
    assert!(top < floor - 0.2, "climbed to {top}");
    // Motors off: it falls, stops at the contact height, and stays; an
    // accelerometer integrated through it (a dead-reckoning estimate)
    // stops too: the impact is sensed, not only the free fall.
    let mut lowest = f64::MIN;
    let (dt, mut v_imu) = (plant.config().dt, plant.state().velocity_ned());
    for _ in 0..3000 {
        let sensed = plant.state().attitude * plant.specific_force();
        v_imu += (sensed + Vector3::new(0.0, 0.0, GRAVITY)) * dt;
        plant.step(&RotorVector::zeros());
        lowest = lowest.max(plant.state().position.z);
        assert!(plant.state().position.z <= floor);
    }
    assert!(plant.on_ground());
    assert_eq!(lowest, floor);
    assert_eq!(plant.state().velocity, Vector3::zeros());
    assert!(
        v_imu.norm() < 0.05,
        "the integrated IMU still moves at {v_imu}"
    );
}

#[test]
fn disturbance_in_world_frame_ignores_attitude_and_body_frame_follows_it() {
    let v = Vehicle::paper_default();
    let m = v.mass();
    let mut s = State::at_rest(Vector3::zeros());
    s.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let f = Vector3::new(6.0, 0.0, 0.0);
    let mut world = Plant::new(v.clone(), free_space(0.001), s).unwrap();
    world.set_external(ExternalWrench {
        force_world: f,
        ..Default::default()
    });
    let mut body = Plant::new(v, free_space(0.001), s).unwrap();
    body.set_external(ExternalWrench {
        force_body: f,
        ..Default::default()
    });
    run(&mut world, 1.0, &RotorVector::zeros());
    run(&mut body, 1.0, &RotorVector::zeros());
    // 1 s at f/m = 2 m/s^2: 1 m along north for the world force, along east
    // (the yawed body's x) for the body force.
    assert!((world.state().position - Vector3::new(0.5 * 6.0 / m, 0.0, 0.0)).norm() < 1e-9);
    assert!((body.state().position - Vector3::new(0.0, 0.5 * 6.0 / m, 0.0)).norm() < 1e-9);
}

#[test]
fn a_failed_rotor_spins_down_and_bad_setups_are_refused() {
    let v = Vehicle::paper_default();
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -10.0));
    s.rotor_speeds = RotorVector::repeat(2000.0);
    let mut plant = Plant::new(v.clone(), PlantConfig::default(), s).unwrap();
    plant.set_rotor_failed(4, true);
    plant.set_rotor_failed(99, true);
    let cmd = RotorVector::repeat(2000.0);
    run(&mut plant, 0.5, &cmd);
    let n = plant.state().rotor_speeds;
    assert!(n[4].abs() < 2000.0 * 1e-9_f64.max((-25.0_f64).exp() * 1.01));
    assert!((0..N_ROTORS)
        .filter(|&i| i != 4)
        .all(|i| (n[i] - 2000.0).abs() < 1e-9));
    // NaN commands never reach the rotors.
    plant.step(&RotorVector::repeat(f64::NAN));
    assert!(plant.state().rotor_speeds.iter().all(|x| x.is_finite()));

    let bad = PlantConfig {
        dt: 0.0,
        ..PlantConfig::default()
    };
    assert!(Plant::new(v.clone(), bad, State::resting(&v)).is_err());
    let below = State::at_rest(Vector3::new(0.0, 0.0, 1.0));
    assert!(Plant::new(v.clone(), PlantConfig::default(), below).is_err());
    let mut nan = State::resting(&v);
    nan.velocity.x = f64::NAN;
    assert!(Plant::new(v, PlantConfig::default(), nan).is_err());
}

/// The paper's vehicle with airframe drag C_D A per body axis (m^2).
fn with_drag(cda: [f64; 3]) -> Vehicle {
    let mut spec = Vehicle::paper_default().spec().clone();
    spec.airframe_drag = omni_model::AirframeDrag {
        coefficient: Vector3::new(1.0, 1.0, 1.0),
        area: Vector3::from(cda),
    };
    Vehicle::<8>::new(spec).unwrap()
}

#[test]
fn a_falling_body_with_drag_follows_the_tanh_law_to_its_terminal_speed() {
    // Rotors off: m dv/dt = m g - k v^2, k = 1/2 rho C_D A, so
    // v(t) = v_t tanh(g t / v_t), v_t = sqrt(m g / k).
    let v = with_drag([0.05, 0.05, 0.2]);
    let (m, rho) = (v.mass(), v.spec().air_density);
    let k = 0.5 * rho * 0.2;
    let vt = (m * GRAVITY / k).sqrt();
    let mut plant = Plant::new(
        v,
        PlantConfig {
            ground: false,
            ..PlantConfig::default()
        },
        State::at_rest(Vector3::new(0.0, 0.0, -1000.0)),
    )
    .unwrap();
    let off = RotorVector::<N_ROTORS>::zeros();
    for t in [0.5, 1.0, 3.0, 10.0] {
        let now = plant.time();
        run(&mut plant, t - now, &off);
        let got = plant.state().velocity_ned().z;
        let want = vt * (GRAVITY * t / vt).tanh();
        assert!((got - want).abs() < 1e-7 * vt, "t {t}: {got} vs {want}");
        assert!(plant.state().velocity_ned().xy().norm() < 1e-12);
    }
}

#[test]
fn a_steady_wind_carries_a_body_along_by_the_drag_law() {
    // No gravity, rotors off, at rest in a 10 m/s wind along body x (level):
    // the relative speed a = w - v obeys m da/dt = -k a^2, so
    // a(t) = a0 / (1 + k a0 t / m). The accelerometer reads the drag.
    let v = with_drag([0.3, 0.1, 0.1]);
    let (m, k) = (v.mass(), 0.5 * v.spec().air_density * 0.3);
    let mut plant = Plant::new(v, free_space(0.001), State::at_rest(Vector3::zeros())).unwrap();
    let a0 = 10.0;
    plant.set_wind(omni_plant::wind::WindConfig {
        mean: Vector3::new(a0, 0.0, 0.0),
        ..Default::default()
    });
    let f0 = plant.specific_force();
    assert!(
        (f0.x - k * a0 * a0 / m).abs() < 1e-9 && f0.yz().norm() < 1e-12,
        "{f0}"
    );
    let off = RotorVector::<N_ROTORS>::zeros();
    for t in [1.0, 5.0, 20.0] {
        let now = plant.time();
        run(&mut plant, t - now, &off);
        let rel = a0 - plant.state().velocity_ned().x;
        let want = a0 / (1.0 + k * a0 * t / m);
        assert!((rel - want).abs() < 1e-7 * a0, "t {t}: {rel} vs {want}");
    }
}
