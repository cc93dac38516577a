//! Headless closed-loop speed through `scenario::fly` (sensors, estimator,
//! commander, pose PID, allocator, plant at 1 kHz; no rows), all starting
//! in the air at rest: 10 s hovering 0.25 m above the start (the
//! allocator's fast path almost every tick); 2 s saturated (a body-frame
//! 40 N push while yawing at 2.5 rad/s: more than the rotors have, a solve
//! every tick; the vehicle falls to the ground within a second); the same
//! in the air (the weight carried too); 10 s of aggressive flight (2 m
//! moves with 90-degree turns every 2 s: saturated while turning, the
//! band's sides changing). The same
//! hover of the tilted hexarotor (6 rotors) and the dodecarotor (12) gives
//! the cost of the rotor count, and the bare floor loop of each vehicle
//! (`floor`) what any loop of that model costs at least.
//! `bench/floor.sh` prints each case per tick and over its floor.

mod floor;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use criterion::{criterion_group, criterion_main, Criterion};
use firmware_sim::scenario::{self, Headless, Scenario};

fn scenario<const N: usize>(vehicle: &str, stage: &str) -> Scenario<N> {
    let vehicle = match vehicle {
        "" => String::new(),
        name => format!(
            "vehicle = \"{}/../crates/omni-model/vehicles/{name}.toml\"\n",
            env!("CARGO_MANIFEST_DIR")
        ),
    };
    let src = format!(
        "log_interval = 1.0\n{vehicle}[initial]\nposition = [0.0, 0.0, -2.25]\n[[stages]]\n{stage}\n"
    );
    match Scenario::<N>::from_toml(&src, "bench", None) {
        Ok(s) => s,
        Err(e) => panic!("bench scenario: {e}"),
    }
}

fn bench(c: &mut Criterion) {
    let hold = "duration = 10.0\nsetpoint = { position = [0.0, 0.0, -2.5] }";
    let hover = scenario::<8>("", hold);
    let hover6 = scenario::<6>("tilted-hexarotor", hold);
    let hover12 = scenario::<12>("dodecarotor", hold);
    let saturated = scenario::<8>(
        "",
        "duration = 2.0\nsetpoint = { force = [40.0, 0.0, 0.0], rates = [0.0, 0.0, 2.5] }",
    );
    // The same push with the weight carried (28.5 N up, body FRD): it flies
    // a sinking circle at 13 m/s^2 and stays in the air for the 2 s (the
    // case above falls: its force setpoint is the whole body force, so the
    // vehicle lies on the ground within a second, its solves unchanging).
    let saturated_air = scenario::<8>(
        "",
        "duration = 2.0\nsetpoint = { force = [40.0, 0.0, -28.5], rates = [0.0, 0.0, 2.5] }",
    );
    let aggressive = scenario::<8>(
        "",
        &[
            ([2.0, 0.0, -2.5], [FRAC_PI_2, 0.0, 0.0]),
            ([2.0, 2.0, -3.5], [0.0, -FRAC_PI_2, 1.0]),
            ([0.0, 2.0, -2.5], [PI, 0.0, 0.0]),
            ([0.0, 0.0, -3.0], [FRAC_PI_4, FRAC_PI_4, -1.0]),
            ([0.0, 0.0, -2.5], [0.0, 0.0, 0.0]),
        ]
        .iter()
        .map(|(p, a)| {
            format!("duration = 2.0\nsetpoint = {{ position = {p:?}, attitude = {a:?} }}\n")
        })
        .collect::<Vec<_>>()
        .join("[[stages]]\n"),
    );
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(20);
    g.bench_function("hover_10s", |b| {
        b.iter(|| scenario::fly(&hover, None, &mut Headless::default()))
    });
    g.bench_function("hover_10s_6_rotors", |b| {
        b.iter(|| scenario::fly(&hover6, None, &mut Headless::default()))
    });
    g.bench_function("hover_10s_12_rotors", |b| {
        b.iter(|| scenario::fly(&hover12, None, &mut Headless::default()))
    });
    g.bench_function("saturated_2s", |b| {
        b.iter(|| scenario::fly(&saturated, None, &mut Headless::default()))
    });
    g.bench_function("saturated_2s_in_air", |b| {
        b.iter(|| scenario::fly(&saturated_air, None, &mut Headless::default()))
    });
    g.bench_function("aggressive_10s", |b| {
        b.iter(|| scenario::fly(&aggressive, None, &mut Headless::default()))
    });
    floors(&mut g);
    g.finish();
}

/// The floor loop of each vehicle: the same 10 s hold, 10,000 ticks.
fn floors(g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    let file = |name: &str| {
        format!(
            "{}/../crates/omni-model/vehicles/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        )
    };
    let load = |name: &str| match std::fs::read_to_string(file(name)) {
        Ok(text) => text,
        Err(e) => panic!("{name}: {e}"),
    };
    let v8 = omni_model::Vehicle::<8>::paper_default();
    let v6 = omni_model::Vehicle::<6>::from_toml(&load("tilted-hexarotor"), "hexarotor")
        .expect("vehicle");
    let v12 =
        omni_model::Vehicle::<12>::from_toml(&load("dodecarotor"), "dodecarotor").expect("vehicle");
    g.bench_function("floor_10s", |b| b.iter(|| hold(&v8)));
    g.bench_function("floor_10s_6_rotors", |b| b.iter(|| hold(&v6)));
    g.bench_function("floor_10s_12_rotors", |b| b.iter(|| hold(&v12)));
}

/// 10 s of the floor loop holding 0.25 m above its start; it must get there.
fn hold<const N: usize>(v: &omni_model::Vehicle<N>) -> nalgebra::Vector3<f64> {
    let target = nalgebra::Vector3::new(0.0, 0.0, -2.5);
    let mut f = floor::Floor::new(v, nalgebra::Vector3::new(0.0, 0.0, -2.25), target);
    for _ in 0..10_000 {
        f.tick();
    }
    let p = f.position();
    assert!(
        (p - target).norm() < 1e-2,
        "the floor loop did not hold: {p:?}"
    );
    p
}

criterion_group!(benches, bench);
criterion_main!(benches);
