//! A campaign's random draws: the distributions a file may give, and the
//! seeded stream each (run, knob) pair draws from. A run's draws depend on
//! the campaign's seed, the run's index and the knob's name only, so a run
//! is the same flown alone or among others, on one worker or many, and
//! adding a knob leaves the other knobs' draws as they were.

use omni_plant::rng::mix;
pub use omni_plant::rng::SplitMix as Rng;

/// A distribution of one knob's value.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [lo, hi].
    Uniform {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Normal, truncated to [lo, hi] (redrawn while outside).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (0: the mean every time).
        sd: f64,
        /// Lower bound (`-inf` if none).
        lo: f64,
        /// Upper bound (`inf` if none).
        hi: f64,
    },
    /// One of the values, each equally likely.
    Choice(Vec<f64>),
}

/// Redraws of a truncated normal before its value is clamped instead (a
/// truncation that leaves almost nothing of the normal).
const REDRAWS: usize = 64;

impl Dist {
    /// One value from `rng`.
    pub fn sample(&self, rng: &mut Rng) -> f64 {
        match self {
            Dist::Uniform { lo, hi } => lo + (hi - lo) * rng.uniform(),
            Dist::Normal { mean, sd, lo, hi } => {
                let mut v = *mean;
                for _ in 0..REDRAWS {
                    v = mean + sd * rng.normal();
                    if (*lo..=*hi).contains(&v) {
                        return v;
                    }
                }
                v.clamp(*lo, *hi)
            }
            Dist::Choice(values) => {
                let k = (rng.uniform() * values.len() as f64) as usize;
                values[k.min(values.len() - 1)]
            }
        }
    }

    /// The smallest and largest value it can give.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Dist::Uniform { lo, hi } => (*lo, *hi),
            Dist::Normal { mean, sd, lo, hi } => {
                // Six standard deviations: what an unbounded normal gives
                // in practice (one draw in 500 million lies beyond).
                (lo.max(mean - 6.0 * sd), hi.min(mean + 6.0 * sd))
            }
            Dist::Choice(values) => values
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                }),
        }
    }
}

/// FNV-1a of a name: knobs' streams told apart by name.
fn fnv1a(name: &str) -> u64 {
    name.bytes().fold(0xCBF2_9CE4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01B3)
    })
}

/// The stream of knob `name` in run `run` of a campaign seeded `seed`.
pub fn stream(seed: u64, run: u64, name: &str) -> Rng {
    Rng(mix(mix(seed) ^ fnv1a(name)) ^ mix(run.wrapping_add(0x9E37_79B9_7F4A_7C15)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments(d: &Dist, n: u64) -> (f64, f64, f64, f64) {
        let xs: Vec<f64> = (0..n).map(|k| d.sample(&mut stream(3, k, "x"))).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (mean, var.sqrt(), lo, hi)
    }

    #[test]
    fn distributions_have_their_moments_and_stay_in_their_bounds() {
        // Across runs (one draw per run's stream, as a campaign draws).
        let (m, s, lo, hi) = moments(&Dist::Uniform { lo: 2.0, hi: 4.0 }, 20_000);
        assert!((m - 3.0).abs() < 0.02 && (s - 2.0 / 12f64.sqrt()).abs() < 0.01);
        assert!(
            lo >= 2.0 && hi <= 4.0 && lo < 2.01 && hi > 3.99,
            "{lo} {hi}"
        );
        let normal = Dist::Normal {
            mean: 1.0,
            sd: 0.5,
            lo: f64::NEG_INFINITY,
            hi: f64::INFINITY,
        };
        let (m, s, _, _) = moments(&normal, 20_000);
        assert!((m - 1.0).abs() < 0.02 && (s - 0.5).abs() < 0.01, "{m} {s}");
        // Truncated at one sd each side: the truncated normal's sd is 0.538 sd.
        let cut = Dist::Normal {
            mean: 1.0,
            sd: 0.5,
            lo: 0.5,
            hi: 1.5,
        };
        let (m, s, lo, hi) = moments(&cut, 20_000);
        assert!(lo >= 0.5 && hi <= 1.5);
        assert!(
            (m - 1.0).abs() < 0.01 && (s - 0.538 * 0.5).abs() < 0.01,
            "{s}"
        );
        let choice = Dist::Choice(vec![1.0, 2.0, 3.0, 4.0]);
        let n = 8000;
        for v in [1.0, 2.0, 3.0, 4.0] {
            let hits = (0..n)
                .filter(|k| choice.sample(&mut stream(3, *k, "c")) == v)
                .count();
            assert!((hits as f64 / n as f64 - 0.25).abs() < 0.02, "{v}: {hits}");
        }
    }

    #[test]
    fn streams_differ_by_seed_run_and_name_and_repeat_exactly() {
        let first = |seed, run, name| stream(seed, run, name).next_u64();
        assert_eq!(first(1, 2, "a"), first(1, 2, "a"));
        let all = [
            first(1, 2, "a"),
            first(2, 2, "a"),
            first(1, 3, "a"),
            first(1, 2, "b"),
        ];
        for i in 0..all.len() {
            for j in 0..i {
                assert_ne!(all[i], all[j]);
            }
        }
    }
}
