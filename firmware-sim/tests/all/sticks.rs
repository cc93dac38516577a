//! POSCTL under random full sticks, as MAVSDK's own manual_control.py flies
//! it (take off, then one of its nine stick sets every 0.1 s, for ever),
//! and as a pilot might (every axis at once, the extension axes tilting the
//! body too, drawn anew every 0.1 s): over many draws, with and without
//! sensor noise, in simulation time, the vehicle stays under control.
//! Never faster than the sticks' speeds allow (REF_VEL_MAX sideways,
//! MPC_Z_VEL_MAX_UP up: 4.24 m/s together), never far from its
//! reference, never lower than the throttle's floor.
//!
//! Before the allocator's urgent side change and the floor's clearance, 10
//! of these 200 draws of the example's sticks left these bounds, 4 of them
//! lost (9-14 m/s, up to 15 m from the reference): sides kept for their
//! dwell pushed the vehicle the wrong way, or the ground held it while its
//! errors grew. Before POSCTL's own accelerations (MPC_ACC_HOR,
//! REF_MAN_ANGACC) the pilot's sticks lost every draw with the extension
//! axes, and 8 of 30 without left the bounds.

use omni_control::navigator::{Sticks, FLOOR_CLEARANCE};
use omni_control::{params::Params, Command, Mode};
use omni_model::Vehicle;
use omni_plant::sensors::SensorConfig;
use omni_sim::Tick;

/// manual_control.py's stick sets: [roll, pitch, throttle, yaw] as it
/// passes them to set_manual_control_input (x pitch, y roll, z throttle,
/// r yaw).
const EXAMPLE: [[f64; 4]; 9] = [
    [0.0, 0.0, 0.5, 0.0],
    [-1.0, 0.0, 0.5, 0.0],
    [1.0, 0.0, 0.5, 0.0],
    [0.0, -1.0, 0.5, 0.0],
    [0.0, 1.0, 0.5, 0.0],
    [0.0, 0.0, 0.5, -1.0],
    [0.0, 0.0, 0.5, 1.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
];

/// A small deterministic generator (PCG's LCG step, high bits out).
struct Draws(u64);

impl Draws {
    fn new(seed: u64) -> Draws {
        Draws(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5851_F42D_4C95_7F2D)
    }

    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }

    /// Uniform in [-1, 1].
    fn axis(&mut self) -> f64 {
        (self.next() % 2001) as f64 / 1000.0 - 1.0
    }
}

/// What one flight did after the sticks took over.
#[derive(Debug, Default)]
struct Figures {
    /// Largest speed, m/s.
    speed: f64,
    /// Largest distance from the position reference, m.
    error: f64,
    /// Lowest height of the centre above where it rests at home, m.
    lowest: f64,
    /// Share of ticks the allocator saturated.
    saturated: f64,
    /// Yaw travelled, rad.
    turned: f64,
}

/// Take off to MIS_TAKEOFF_ALT, then POSCTL with `stick(draws)` given every
/// 0.1 s for 30 s.
fn fly(seed: u64, sensors: SensorConfig, stick: fn(&mut Draws) -> Sticks) -> Figures {
    let v = Vehicle::paper_default();
    let rest = omni_plant::State::resting(&v);
    let home_z = rest.position.z;
    let mut tick = Tick::new(&v, Default::default(), rest, sensors, Params::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let fc = tick.controller_mut();
    fc.command(Command::Arm { force: false });
    fc.command(Command::Takeoff { altitude: None });
    for _ in 0..5000 {
        tick.step(None);
    }
    let centred = Sticks {
        forward: 0.0,
        right: 0.0,
        throttle: 0.5,
        yaw: 0.0,
        tilt: None,
    };
    tick.controller_mut().command(Command::Sticks(centred));
    tick.controller_mut().command(Command::SetMode(Mode::Hold));
    let mut draws = Draws::new(seed);
    let mut f = Figures {
        lowest: f64::INFINITY,
        ..Figures::default()
    };
    let (mut saturated, mut ticks) = (0u32, 0u32);
    let mut yaw = tick.plant().state().attitude.euler_angles().2;
    for _ in 0..300 {
        tick.controller_mut()
            .command(Command::Sticks(stick(&mut draws)));
        for _ in 0..100 {
            saturated += u32::from(tick.step(None).saturated);
            ticks += 1;
            let s = tick.plant().state();
            let reference = tick.controller().references().0.position;
            f.speed = f.speed.max(s.velocity.norm());
            f.error = f.error.max((s.position - reference).norm());
            f.lowest = f.lowest.min(home_z - s.position.z);
            let now = s.attitude.euler_angles().2;
            f.turned += ((now - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI)
                .abs();
            yaw = now;
        }
    }
    assert_eq!(tick.controller().mode(), Mode::Hold, "seed {seed}");
    assert!(tick.controller().armed(), "seed {seed}");
    f.saturated = f64::from(saturated) / f64::from(ticks);
    f
}

fn example(d: &mut Draws) -> Sticks {
    let [roll, pitch, throttle, yaw] = EXAMPLE[(d.next() % 9) as usize];
    Sticks {
        forward: pitch,
        right: roll,
        throttle,
        yaw,
        tilt: None,
    }
}

fn pilot(d: &mut Draws) -> Sticks {
    Sticks {
        forward: d.axis(),
        right: d.axis(),
        throttle: 0.5 + 0.5 * d.axis(),
        yaw: d.axis(),
        tilt: Some((d.axis(), d.axis())),
    }
}

/// The sweep: `draws` flights, each judged; prints the worst figures.
fn sweep(label: &str, draws: u64, sensors: SensorConfig, stick: fn(&mut Draws) -> Sticks) {
    let mut worst = Figures {
        lowest: f64::INFINITY,
        turned: f64::INFINITY,
        ..Figures::default()
    };
    let mut slowest = f64::INFINITY;
    for seed in 0..draws {
        let f = fly(seed, sensors, stick);
        slowest = slowest.min(f.speed);
        // 3 m/s sideways and 3 m/s up at once is 4.24 m/s.
        assert!(f.speed < 4.5, "{label} seed {seed}: {f:?}");
        assert!(f.error < 1.0, "{label} seed {seed}: {f:?}");
        // The floor (a full descent tapers to it without overshoot: 1 mm
        // ideal, 12 mm with sensor noise measured).
        assert!(
            f.lowest > FLOOR_CLEARANCE - 0.03,
            "{label} seed {seed}: {f:?}"
        );
        // The sticks did move and turn it (the least measured: 0.86 m/s at
        // its fastest, 6.2 rad turned: a draw's sticks may change too often
        // for MPC_ACC_HOR to reach 1 m/s).
        assert!(
            f.speed > 0.3 && f.turned > 1.0,
            "{label} seed {seed}: {f:?}"
        );
        worst.speed = worst.speed.max(f.speed);
        worst.error = worst.error.max(f.error);
        worst.lowest = worst.lowest.min(f.lowest);
        worst.saturated = worst.saturated.max(f.saturated);
        worst.turned = worst.turned.min(f.turned);
    }
    println!(
        "{label}: {draws} draws: largest speed {:.2} m/s, largest error {:.3} m, \
         lowest {:.3} m above the resting height, saturated at most {:.0} % of the time, \
         turned at least {:.2} rad, fastest at least {slowest:.2} m/s",
        worst.speed,
        worst.error,
        worst.lowest,
        100.0 * worst.saturated,
        worst.turned
    );
}

#[test]
fn the_client_examples_random_sticks_never_lose_the_vehicle() {
    sweep("example's sticks", 200, SensorConfig::default(), example);
}

#[test]
fn a_pilots_random_sticks_and_tilts_never_lose_the_vehicle() {
    sweep("pilot's sticks", 60, SensorConfig::default(), pilot);
}

#[test]
fn random_sticks_with_sensor_noise_never_lose_the_vehicle() {
    sweep(
        "example's sticks, noisy",
        40,
        SensorConfig::noisy(),
        example,
    );
}
