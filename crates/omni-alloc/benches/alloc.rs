//! Allocation latency: the pseudo-inverse fast path, saturated demands just
//! outside what the rotors can give, and demands far outside it.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use omni_alloc::{Allocator, Method};
use omni_model::{Vehicle, Wrench, GRAVITY};

fn bench(c: &mut Criterion) {
    let v = Vehicle::paper_default();
    let hover = v.hover_wrench(GRAVITY);
    let thrust = v.pseudo_inverse() * hover;
    // The parts of the fast path: the pseudo-inverse product, and the exact
    // thrust-to-speed inverse of all eight rotors.
    c.bench_function("pinv_product", |b| {
        b.iter(|| v.pseudo_inverse() * black_box(hover))
    });
    c.bench_function("thrust_to_speed_8_rotors", |b| {
        b.iter(|| v.speeds_for_thrusts(black_box(&thrust)))
    });
    let mut qp = Allocator::new(&v, Method::Qp);
    c.bench_function("alloc_fast_path_hover", |b| {
        b.iter(|| qp.allocate(black_box(&hover)))
    });
    // Saturated: hover plus a sideways push and a yaw torque the rotors can
    // only just not give (a few rotors at their bounds).
    let saturated = [
        Wrench::new(40.0, 0.0, -29.4, 0.0, 0.0, 0.0),
        Wrench::new(0.0, 30.0, -35.0, 2.0, 0.0, 3.0),
        Wrench::new(-20.0, 20.0, -40.0, 0.0, 4.0, -4.0),
        Wrench::new(0.0, 0.0, -29.4, 12.0, 0.0, 0.0),
    ];
    for w in &saturated {
        assert!(qp.allocate(w).map(|a| a.solved).unwrap_or(false));
    }
    let mut k = 0;
    c.bench_function("alloc_qp_saturated", |b| {
        b.iter(|| {
            k = (k + 1) % saturated.len();
            qp.allocate(black_box(&saturated[k]))
        })
    });
    let far = [
        Wrench::new(400.0, -300.0, 200.0, 50.0, -40.0, 30.0),
        Wrench::new(0.0, 0.0, -500.0, 0.0, 0.0, 100.0),
    ];
    c.bench_function("alloc_qp_unattainable", |b| {
        b.iter(|| {
            k = (k + 1) % far.len();
            qp.allocate(black_box(&far[k]))
        })
    });
    let mut pinv = Allocator::new(&v, Method::Pinv);
    c.bench_function("alloc_pinv_clipped_saturated", |b| {
        b.iter(|| {
            k = (k + 1) % saturated.len();
            pinv.allocate(black_box(&saturated[k]))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
