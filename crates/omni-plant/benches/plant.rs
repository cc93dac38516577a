//! Cost of one plant step and of one simulated second (1000 steps at 1 ms)
//! for the paper vehicle hovering on its pseudo-inverse rotor speeds, and
//! of a step with the accelerometer's specific force read after it (as
//! each closed-loop tick does).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use omni_model::{Vehicle, GRAVITY};
use omni_plant::{Plant, PlantConfig, State};

fn hovering() -> (Plant, omni_model::RotorVector) {
    let v = Vehicle::paper_default();
    let speeds = v.speeds_for_thrusts(&(v.pseudo_inverse() * v.hover_wrench(GRAVITY)));
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -2.0));
    s.rotor_speeds = speeds;
    (
        Plant::new(v, PlantConfig::default(), s).expect("valid plant"),
        speeds,
    )
}

fn bench(c: &mut Criterion) {
    let (mut plant, speeds) = hovering();
    c.bench_function("plant_step", |b| b.iter(|| plant.step(black_box(&speeds))));
    let (mut plant, speeds) = hovering();
    c.bench_function("plant_step_and_specific_force", |b| {
        b.iter(|| {
            plant.step(black_box(&speeds));
            black_box(plant.specific_force())
        })
    });
    let (mut plant, speeds) = hovering();
    c.bench_function("plant_1s_flight", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                plant.step(black_box(&speeds));
            }
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
