use omni_alloc::{Allocator, Method};
use omni_model::{Vehicle, Wrench};
fn main() {
    let v = Vehicle::paper_default();
    let mut qp = Allocator::new(&v, Method::Qp);
    for w in [
        Wrench::new(0.0, 0.0, -29.4, 12.0, 0.0, 0.0),
        Wrench::new(400.0, -300.0, 200.0, 50.0, -40.0, 30.0),
        Wrench::new(0.0, 0.0, -500.0, 0.0, 0.0, 100.0),
    ] {
        let a = qp.allocate(&w).unwrap();
        println!("{:?} solved {} sat {} max|u| {:.2} err {:.3e}", w.as_slice(), a.solved, a.saturated, a.thrust.amax(), (a.achieved - w).norm());
    }
    let hover = v.hover_wrench(9.80665);
    let n = 2_000_000;
    let t = std::time::Instant::now();
    let mut s = 0.0;
    for i in 0..n { let mut w = hover; w[0] += i as f64 * 1e-12; s += qp.allocate(std::hint::black_box(&w)).unwrap().speed[0]; }
    println!("allocate {:?}/call {s}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for i in 0..n { let mut w = hover; w[0] += i as f64 * 1e-12; s += v.speeds_for_thrusts(std::hint::black_box(&(v.pseudo_inverse() * w)))[0]; }
    println!("pinv+speeds {:?}/call {s}", t.elapsed() / n);
    let t = std::time::Instant::now();
    for i in 0..n { let mut w = hover; w[0] += i as f64 * 1e-12; s += std::hint::black_box(v.pseudo_inverse() * w)[0]; }
    println!("pinv {:?}/call {s}", t.elapsed() / n);
}
#[allow(dead_code)]
fn timing() {}
