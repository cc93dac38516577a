//! Campaigns: one scenario flown many times with what is uncertain drawn at
//! random, each run judged against pass criteria in simulation time.
//!
//! A run is a pure function of the campaign file and its index: its draws
//! come from streams seeded by (campaign seed, run index, knob name)
//! ([`draw`]), and its flight is the deterministic headless tick. So any
//! run can be flown again alone, and the summary of a campaign is the same
//! whichever workers flew which runs: rows are merged in index order
//! ([`summary`]), and the summary holds no wall-clock figure.

pub mod draw;
mod file;
pub mod judge;
pub mod knob;
pub mod runner;
pub mod summary;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::scenario::{Row, Scenario};
use draw::Dist;
use judge::{Criteria, Figures, Judge};
use knob::Knob;

pub use file::{rotor_count, MAX_RUNS};

/// One knob a campaign draws, with its distribution.
#[derive(Debug, Clone, PartialEq)]
pub struct Varied {
    /// Its column in the runs' table (its key in the file).
    pub column: String,
    /// What it changes.
    pub knob: Knob,
    /// How it is drawn.
    pub dist: Dist,
    /// The range every draw is kept in (an unbounded normal's rare draw
    /// beyond six standard deviations is clamped to it).
    pub bounds: (f64, f64),
}

/// A checked campaign of a vehicle of `N` rotors.
#[derive(Debug, Clone)]
pub struct Campaign<const N: usize = 8> {
    /// Name.
    pub name: String,
    /// The scenario every run flies, before its draws.
    pub base: Scenario<N>,
    /// Number of runs.
    pub runs: u64,
    /// The campaign's seed.
    pub seed: u64,
    /// What is drawn, in column order (`[vary]` keys sorted, then
    /// `[vary.params]` sorted).
    pub varied: Vec<Varied>,
    /// What each run must stay within.
    pub criteria: Criteria,
    /// The share of runs that must pass for the campaign to pass.
    pub min_pass_rate: Option<f64>,
}

/// One run's result: its index, what was drawn, what it measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Its index, 0-based.
    pub run: u64,
    /// The drawn values, in [`Campaign::varied`]'s order.
    pub drawn: Vec<f64>,
    /// The figures measured.
    pub figures: Figures,
    /// The criteria it broke (empty: passed).
    pub broken: Vec<String>,
}

impl RunRow {
    /// Whether the run met every criterion.
    pub fn passed(&self) -> bool {
        self.broken.is_empty()
    }
}

impl<const N: usize> Campaign<N> {
    /// Run `k`'s draws, in [`Campaign::varied`]'s order, each inside its
    /// knob's bounds.
    pub fn draws(&self, k: u64) -> Vec<f64> {
        let draw = |v: &Varied| {
            let x = v.dist.sample(&mut draw::stream(self.seed, k, &v.column));
            x.clamp(v.bounds.0, v.bounds.1)
        };
        self.varied.iter().map(draw).collect()
    }

    /// Run `k`'s scenario: the base with its draws applied, its sensors
    /// seeded by the run. Errors name the run and the draw.
    pub fn scenario(&self, k: u64) -> Result<(Scenario<N>, Vec<f64>), String> {
        let drawn = self.draws(k);
        let mut s = self.base.clone();
        s.sensors.seed = draw::stream(self.seed, k, "sensors").next_u64();
        s.wind.seed = draw::stream(self.seed, k, "wind").next_u64();
        let knobs: Vec<(Knob, f64)> = self
            .varied
            .iter()
            .zip(&drawn)
            .map(|(v, x)| (v.knob.clone(), *x))
            .collect();
        knob::apply(&mut s, &knobs).map_err(|e| format!("run {k}: {e}"))?;
        if let Some(truth) = &s.truth {
            omni_plant::Plant::new(truth.clone(), s.plant, s.initial)
                .map_err(|e| format!("run {k}: the drawn vehicle cannot start: {e}"))?;
        }
        Ok((s, drawn))
    }

    /// Where a run should land, NED north and east, m.
    fn land_at(&self) -> Vector2<f64> {
        match self.criteria.land_at {
            Some(p) => self
                .base
                .frame
                .map(nalgebra::Vector3::new(p.x, p.y, 0.0))
                .xy(),
            None => self.base.initial.position.xy(),
        }
    }

    /// Flies run `k`, each logged row to `sink`: its row and what the
    /// controller said (time s, text); None if a signal cut it off.
    #[allow(clippy::type_complexity)]
    pub fn fly(
        &self,
        k: u64,
        sink: Option<&mut dyn FnMut(&Row<N>)>,
    ) -> Result<Option<(RunRow, Vec<(f64, String)>)>, String> {
        let (s, drawn) = self.scenario(k)?;
        let c = &self.criteria;
        let mut judge = Judge::new(self.land_at(), (c.crash_speed, c.crash_tilt));
        // Without a sink no rows are made (the runs of a campaign).
        let tick = match sink {
            Some(f) => crate::scenario::fly(&s, Some(&mut |r: &Row<N>| f(r)), &mut judge),
            None => crate::scenario::fly(&s, None, &mut judge),
        };
        if crate::signals::stop_requested() {
            return Ok(None);
        }
        let events = std::mem::take(&mut judge.inner.events);
        let figures = judge.finish(&tick);
        let broken = c.broken(&figures).into_iter().map(String::from).collect();
        let row = RunRow {
            run: k,
            drawn,
            figures,
            broken,
        };
        Ok(Some((row, events)))
    }
}
