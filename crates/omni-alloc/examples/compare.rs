//! Wrench-tracking error on saturating demands: the QP allocator against the
//! pseudo-inverse clipped to the rotor bounds (PX4's method 0).
//!
//! `cargo run --release -p omni-alloc --example compare [N]`
//! Demands: hover plus a random wrench scaled so that the pseudo-inverse
//! answer leaves the bounds, in two bands of size (near the edge, far out);
//! deterministic (fixed-seed generator).

use omni_alloc::{default_weights, Allocator, Method};
use omni_model::{Vehicle, Wrench, GRAVITY};

/// splitmix64, for reproducible demands without a dependency.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

fn stats(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let p95 = v[(v.len() as f64 * 0.95) as usize];
    format!("mean {mean:8.3}  p95 {p95:8.3}  max {:8.3}", v[v.len() - 1])
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    for (band, lo, hi) in [("near the edge", 0.2, 0.6), ("far outside", 1.0, 3.0)] {
        run(n, band, lo, hi);
    }
}

fn run(n: usize, band: &str, lo: f64, hi: f64) {
    let v = Vehicle::paper_default();
    let mut qp = Allocator::new(&v, Method::Qp);
    let mut pinv = Allocator::new(&v, Method::Pinv);
    let sw = default_weights().map(f64::sqrt);
    let mut rng = Rng(7);
    let (mut wq, mut wp, mut tq, mut tp, mut fq, mut fp) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut attained_q = 0;
    let mut kept = 0;
    while kept < n {
        let scale = lo + rng.uniform().abs() * (hi - lo);
        let d = Wrench::from_fn(|i, _| rng.uniform() * if i < 3 { 50.0 } else { 16.0 });
        let w = v.hover_wrench(GRAVITY) + d * (scale * 0.5);
        let p = pinv.allocate(&w).expect("finite");
        if !p.saturated {
            continue;
        }
        kept += 1;
        let q = qp.allocate(&w).expect("finite");
        let (eq, ep) = (q.achieved - w, p.achieved - w);
        if eq.norm() < 1e-9 * w.norm() {
            attained_q += 1;
        }
        wq.push(eq.component_mul(&sw).norm());
        wp.push(ep.component_mul(&sw).norm());
        tq.push(eq.fixed_rows::<3>(3).norm());
        tp.push(ep.fixed_rows::<3>(3).norm());
        fq.push(eq.fixed_rows::<3>(0).norm());
        fp.push(ep.fixed_rows::<3>(0).norm());
    }
    println!(
        "\n{band}: {n} demands whose pseudo-inverse allocation saturates (paper vehicle, APC 2)"
    );
    println!("QP attains {attained_q} of them exactly (pinv+clip: by construction none)");
    println!("weighted error |W^1/2 (Yu - w)|:");
    println!("  qp        {}", stats(wq));
    println!("  pinv+clip {}", stats(wp));
    println!("torque error |t - t_d| (N m):");
    println!("  qp        {}", stats(tq));
    println!("  pinv+clip {}", stats(tp));
    println!("force error |f - f_d| (N):");
    println!("  qp        {}", stats(fq));
    println!("  pinv+clip {}", stats(fp));
}
