//! Allocation latency: the pseudo-inverse fast path; saturated demands just
//! outside what the rotors can give, warm (a demand turning a tick's worth
//! at a time), cold (no last active set) and by Clarabel (the reference);
//! demands far outside; the clipped pseudo-inverse; and the band's
//! allocation as the flight controller flies it.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use omni_alloc::{Allocator, Method, Solver, DEFAULT_BAND_MARGIN, DEFAULT_TARGET_SCALE};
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
    // Warm: a saturated demand turning slowly, a tick's change at a time
    // (the last active set is almost always the next one's).
    let turning = |t: f64| {
        let (s, c) = t.sin_cos();
        hover + Wrench::new(40.0 * c, 40.0 * s, 0.0, s, -c, 2.0)
    };
    for solver in [Solver::ActiveSet, Solver::Clarabel] {
        qp.set_solver(solver);
        let a = qp.allocate(&turning(0.0));
        assert!(a.map(|a| a.solved && a.saturated).unwrap_or(false));
    }
    qp.set_solver(Solver::ActiveSet);
    let mut t = 0.0;
    c.bench_function("alloc_saturated_warm", |b| {
        b.iter(|| {
            t += 1e-3;
            qp.allocate(black_box(&turning(t)))
        })
    });
    // Cold: the four demands, each with no warm start (the active-set
    // method from the least thrust, then the polish).
    let mut k = 0;
    c.bench_function("alloc_saturated_cold", |b| {
        b.iter(|| {
            k = (k + 1) % saturated.len();
            qp.set_solver(Solver::ActiveSet);
            qp.allocate(black_box(&saturated[k]))
        })
    });
    let far = [
        Wrench::new(400.0, -300.0, 200.0, 50.0, -40.0, 30.0),
        Wrench::new(0.0, 0.0, -500.0, 0.0, 0.0, 100.0),
    ];
    c.bench_function("alloc_unattainable_cold", |b| {
        b.iter(|| {
            k = (k + 1) % far.len();
            qp.set_solver(Solver::ActiveSet);
            qp.allocate(black_box(&far[k]))
        })
    });
    // The reference: Clarabel's interior point on every solve, then the polish.
    qp.set_solver(Solver::Clarabel);
    c.bench_function("alloc_saturated_clarabel", |b| {
        b.iter(|| {
            k = (k + 1) % saturated.len();
            qp.allocate(black_box(&saturated[k]))
        })
    });
    // As the flight controller flies it: the drives' band kept clear (the
    // demand's least squares about the last thrusts in speed scales, and
    // the sides chosen on the low-passed demand: up to three solves).
    let mut band = Allocator::new(&v, Method::Qp);
    band.set_band_margin(DEFAULT_BAND_MARGIN, DEFAULT_TARGET_SCALE);
    for i in 0..1000 {
        let _ = band.allocate(&turning(i as f64 * 1e-3));
    }
    let mut t = 1.0;
    c.bench_function("alloc_band_saturated_warm", |b| {
        b.iter(|| {
            t += 1e-3;
            band.allocate(black_box(&turning(t)))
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
