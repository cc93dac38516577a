//! The campaign file (TOML): parsed and checked; every error names the
//! field and its line.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector2;
use omni_model::file::{parse_toml, Exactly};
use omni_model::{FileError, Finite};
use omni_plant::sensors::SensorConfig;
use serde::Deserialize;

use super::draw::Dist;
use super::judge::Criteria;
use super::knob::{Knob, NAMES};
use super::{Campaign, Varied};
use crate::scenario::{read, Scenario};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDist {
    uniform: Option<Exactly<Finite, 2>>,
    normal: Option<Exactly<Finite, 2>>,
    choice: Option<Vec<Finite>>,
    min: Option<Finite>,
    max: Option<Finite>,
}

#[derive(Deserialize, Default)]
struct RawVary {
    #[serde(default)]
    params: BTreeMap<String, RawDist>,
    #[serde(flatten)]
    knobs: BTreeMap<String, RawDist>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawCriteria {
    max_position_error: Option<Finite>,
    max_attitude_error: Option<Finite>,
    max_saturation_time: Option<Finite>,
    crash_speed: Option<Finite>,
    crash_tilt: Option<Finite>,
    no_crash: Option<bool>,
    land_within: Option<Finite>,
    land_at: Option<Exactly<Finite, 2>>,
    min_pass_rate: Option<Finite>,
}

/// The flight controller's sensors in every run (the scenario's if not given).
#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Sensors {
    Ideal,
    Noisy,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCampaign {
    name: Option<String>,
    #[serde(default)]
    description: Option<String>,
    scenario: String,
    runs: u64,
    seed: Option<u64>,
    sensors: Option<Sensors>,
    #[serde(default)]
    vary: RawVary,
    #[serde(default)]
    criteria: RawCriteria,
}

/// The most runs a campaign may ask for.
pub const MAX_RUNS: u64 = 10_000_000;

/// The file being read, for errors at a field's line.
struct Src<'a> {
    src: &'a str,
    origin: &'a str,
}

impl Src<'_> {
    fn err(&self, field: &str, msg: impl Into<String>) -> FileError {
        FileError::at(self.origin, self.src, field, msg)
    }

    /// A distribution, checked in itself.
    fn dist(&self, field: &str, d: &RawDist) -> Result<Dist, FileError> {
        let bounds = (
            d.min.map_or(f64::NEG_INFINITY, |m| m.0),
            d.max.map_or(f64::INFINITY, |m| m.0),
        );
        let dist = match (&d.uniform, &d.normal, &d.choice) {
            (Some(Exactly([lo, hi])), None, None) if lo.0 <= hi.0 => {
                Dist::Uniform { lo: lo.0, hi: hi.0 }
            }
            (Some(_), None, None) => {
                return Err(self.err(field, "uniform = [lo, hi] needs lo <= hi"))
            }
            (None, Some(Exactly([mean, sd])), None) if sd.0 >= 0.0 && bounds.0 <= bounds.1 => {
                Dist::Normal {
                    mean: mean.0,
                    sd: sd.0,
                    lo: bounds.0,
                    hi: bounds.1,
                }
            }
            (None, Some(_), None) => {
                let msg = "normal = [mean, sd] needs sd >= 0 (and min <= max)";
                return Err(self.err(field, msg));
            }
            (None, None, Some(values)) if !values.is_empty() => {
                Dist::Choice(values.iter().map(|v| v.0).collect())
            }
            (None, None, Some(_)) => return Err(self.err(field, "choice needs a value")),
            _ => {
                let msg = "give exactly one of `uniform = [lo, hi]`, `normal = [mean, sd]` (with optional `min`, `max`), `choice = [..]`";
                return Err(self.err(field, msg));
            }
        };
        let bounded = d.min.is_some() || d.max.is_some();
        if bounded && !matches!(dist, Dist::Normal { .. }) {
            return Err(self.err(field, "`min` and `max` bound a normal only"));
        }
        Ok(dist)
    }

    /// Knob `key` of `[vary]` (`thrust_scale_each`: one per rotor).
    fn knobs(
        &self,
        key: &str,
        d: &RawDist,
        rotors: usize,
        end: f64,
    ) -> Result<Vec<Varied>, FileError> {
        if key != "thrust_scale_each" {
            return Ok(vec![self.knob(key, Knob::named(key), d, rotors, end)?]);
        }
        (0..rotors)
            .map(|i| {
                let mut v = self.knob(key, Some(Knob::RotorThrustScale(i)), d, rotors, end)?;
                v.column = format!("{key}.{}", i + 1);
                Ok(v)
            })
            .collect()
    }

    /// Knob `key` of `[vary]`: known, and its distribution within its range.
    fn knob(
        &self,
        key: &str,
        knob: Option<Knob>,
        d: &RawDist,
        rotors: usize,
        end: f64,
    ) -> Result<Varied, FileError> {
        let field = format!("vary.{key}");
        let knob = knob.ok_or_else(|| {
            let msg = format!("not a knob; knobs: {NAMES}, and parameters in [vary.params]");
            self.err(&field, msg)
        })?;
        let dist = self.dist(&field, d)?;
        if let Some(((lo, hi), unit)) = knob.range(rotors, end) {
            let (a, b) = dist.support();
            if !(a >= lo && b <= hi) {
                let more = match dist {
                    Dist::Normal { .. } => " (a normal's reach: six sd, or its min and max)",
                    _ => "",
                };
                let msg = format!("must stay in [{lo}, {hi}] {unit}, reaches [{a}, {b}]{more}");
                return Err(self.err(&field, msg));
            }
        }
        if knob.integer() && !matches!(&dist, Dist::Choice(v) if v.iter().all(|x| x.fract() == 0.0))
        {
            return Err(self.err(&field, "must be a choice of whole numbers"));
        }
        let bounds = knob
            .range(rotors, end)
            .map_or((f64::MIN, f64::MAX), |r| r.0);
        Ok(Varied {
            column: key.into(),
            knob,
            dist,
            bounds,
        })
    }

    /// Parameter `name` of `[vary.params]`: every value it can draw inside
    /// the parameter's range (an integer one drawn from whole numbers).
    fn param(&self, name: &str, d: &RawDist) -> Result<Varied, FileError> {
        use omni_control::params::{ParamType, Params, SPECS};
        let field = format!("vary.params.{name}");
        let dist = self.dist(&field, d)?;
        let spec = Params::index(name)
            .map(|i| &SPECS[i])
            .ok_or_else(|| self.err(&field, format!("no parameter named `{name}`")))?;
        if spec.ty == ParamType::Int
            && !matches!(&dist, Dist::Choice(v) if v.iter().all(|x| x.fract() == 0.0))
        {
            return Err(self.err(
                &field,
                "an integer parameter: give a choice of whole numbers",
            ));
        }
        let (a, b) = dist.support();
        for v in [a, b] {
            Params::check(name, v).map_err(|e| self.err(&field, format!("reaches {v}: {e}")))?;
        }
        Ok(Varied {
            column: format!("params.{name}"),
            knob: Knob::Param(name.into()),
            dist,
            bounds: (spec.min, spec.max),
        })
    }

    fn criteria(&self, c: &RawCriteria) -> Result<(Criteria, Option<f64>), FileError> {
        let positive = |field: &str, v: Option<Finite>| -> Result<Option<f64>, FileError> {
            match v {
                Some(Finite(x)) if !(x >= 0.0) => {
                    Err(self.err(&format!("criteria.{field}"), "must be at least 0"))
                }
                v => Ok(v.map(|v| v.0)),
            }
        };
        let d = Criteria::default();
        let rate = positive("min_pass_rate", c.min_pass_rate)?;
        if rate.is_some_and(|r| r > 1.0) {
            return Err(self.err("criteria.min_pass_rate", "must be in [0, 1]"));
        }
        let criteria = Criteria {
            position_error: positive("max_position_error", c.max_position_error)?,
            attitude_error: positive("max_attitude_error", c.max_attitude_error)?,
            saturation_time: positive("max_saturation_time", c.max_saturation_time)?,
            crash_speed: positive("crash_speed", c.crash_speed)?.unwrap_or(d.crash_speed),
            crash_tilt: positive("crash_tilt", c.crash_tilt)?.unwrap_or(d.crash_tilt),
            no_crash: c.no_crash.unwrap_or(d.no_crash),
            land_within: positive("land_within", c.land_within)?,
            land_at: c.land_at.map(|Exactly([n, e])| Vector2::new(n.0, e.0)),
        };
        Ok((criteria, rate))
    }
}

/// The campaign's scenario file, relative to the campaign's folder.
fn scenario_path(raw: &RawCampaign, path: &Path) -> std::path::PathBuf {
    path.parent().map_or_else(
        || Path::new(&raw.scenario).to_path_buf(),
        |d| d.join(&raw.scenario),
    )
}

/// The rotor count of a campaign file's vehicle (to choose the
/// `Campaign<N>` to load).
pub fn rotor_count(path: &Path) -> Result<usize, FileError> {
    let (src, origin) = (read(path)?, path.display().to_string());
    let raw: RawCampaign = parse_toml(&src, &origin)?;
    let s = Src {
        src: &src,
        origin: &origin,
    };
    crate::scenario::rotor_count(&scenario_path(&raw, path))
        .map_err(|e| s.err("scenario", e.to_string()))
}

impl<const N: usize> Campaign<N> {
    /// Reads and checks a campaign file and the scenario it names.
    pub fn from_file(path: &Path) -> Result<Campaign<N>, FileError> {
        let (src, origin) = (read(path)?, path.display().to_string());
        let raw: RawCampaign = parse_toml(&src, &origin)?;
        let _ = &raw.description;
        let s = Src {
            src: &src,
            origin: &origin,
        };
        let mut base = Scenario::<N>::from_file(&scenario_path(&raw, path))
            .map_err(|e| s.err("scenario", e.to_string()))?;
        match raw.sensors {
            Some(Sensors::Ideal) => base.sensors = SensorConfig::default(),
            Some(Sensors::Noisy) => base.sensors = SensorConfig::noisy(),
            None => {}
        }
        if !base.fleet.is_empty() {
            return Err(s.err(
                "scenario",
                "a campaign flies one vehicle: its scenario has a fleet",
            ));
        }
        if !(1..=MAX_RUNS).contains(&raw.runs) {
            return Err(s.err("runs", format!("must be 1 to {MAX_RUNS}")));
        }
        let end = base.total_steps() as f64 * base.plant.dt;
        let mut varied = Vec::new();
        for (k, d) in &raw.vary.knobs {
            varied.extend(s.knobs(k, d, N, end)?);
        }
        for (k, d) in &raw.vary.params {
            varied.push(s.param(k, d)?);
        }
        let has = |k: Knob| varied.iter().any(|v| v.knob == k);
        let windy = [Knob::WindSpeed, Knob::WindFrom, Knob::Turbulence];
        let drag = base.vehicle.spec().airframe_drag.drag_area();
        if let Some(w) = windy.iter().find(|k| has((*k).clone())) {
            let key = varied
                .iter()
                .find(|v| v.knob == *w)
                .map_or("", |v| v.column.as_str());
            if drag == nalgebra::Vector3::zeros() {
                let msg = "the vehicle has no airframe_drag: the wind would push nothing (give it in the vehicle file or the scenario's [vehicle_overrides])";
                return Err(s.err(&format!("vary.{key}"), msg));
            }
        }
        if has(Knob::WindFrom) && !has(Knob::WindSpeed) && base.wind.mean.xy().norm() == 0.0 {
            let msg =
                "a direction of no wind: draw wind_speed too, or give the scenario a mean wind";
            return Err(s.err("vary.wind_from", msg));
        }
        if has(Knob::FailedRotor) != has(Knob::FailureTime) {
            let field = if has(Knob::FailedRotor) {
                "vary.failed_rotor"
            } else {
                "vary.failure_time"
            };
            return Err(s.err(field, "failed_rotor and failure_time go together"));
        }
        let (criteria, min_pass_rate) = s.criteria(&raw.criteria)?;
        Ok(Campaign {
            name: raw.name.clone().unwrap_or_else(|| base.name.clone()),
            base,
            runs: raw.runs,
            seed: raw.seed.unwrap_or(1),
            varied,
            criteria,
            min_pass_rate,
        })
    }
}
