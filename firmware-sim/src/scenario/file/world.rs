//! A scenario's vehicle (the default or a file, and its overrides) and
//! its wind: the physical world it flies in, read from the scenario file.

use std::path::Path;

use nalgebra::Vector3;
use omni_model::file::{vec3, Exactly, Three};
use omni_model::{FileError, Finite, Vehicle, VehicleFile};
use omni_plant::wind::WindConfig;
use serde::Deserialize;

use super::{triple, RawScenario, Src};

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOverrides {
    mass: Option<Finite>,
    inertia: Option<Exactly<Three, 3>>,
    motor_time_constant: Option<Finite>,
    rotor_inertia: Option<Finite>,
    contact_height: Option<Finite>,
    drag_torque: Option<bool>,
    esc_band: Option<Finite>,
    esc_reversal_delay: Option<Finite>,
    airframe_drag: Option<RawDrag>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDrag {
    coefficient: Three,
    area: Three,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWind {
    mean: Option<Three>,
    turbulence: Option<Finite>,
}

impl Src<'_> {
    /// The vehicle file: the default or a file (relative to `dir`).
    pub(super) fn vehicle_file(
        &self,
        raw: &RawScenario,
        dir: Option<&Path>,
    ) -> Result<VehicleFile, FileError> {
        let Some(file) = &raw.vehicle else {
            return Ok(VehicleFile::paper_default());
        };
        let path = dir.map_or_else(|| Path::new(file).to_path_buf(), |d| d.join(file));
        let vsrc = std::fs::read_to_string(&path)
            .map_err(|e| self.err("vehicle", format!("cannot read {}: {e}", path.display())))?;
        VehicleFile::parse(vsrc, &path.display().to_string())
    }

    /// The vehicle of `N` rotors, overridden by the scenario.
    pub(super) fn vehicle<const N: usize>(
        &self,
        raw: &RawScenario,
        dir: Option<&Path>,
    ) -> Result<Vehicle<N>, FileError> {
        let file = self.vehicle_file(raw, dir)?;
        if file.rotor_count() != N {
            let msg = format!("the vehicle has {} rotors, not {N}", file.rotor_count());
            return Err(self.err("vehicle", msg));
        }
        file.vehicle::<N>()?;
        let mut spec = file.spec;
        let o = &raw.vehicle_overrides;
        if let Some(j) = o.inertia {
            let j = nalgebra::Matrix3::from_fn(|r, c| j[r][c].0);
            let c = nalgebra::Matrix3::from_diagonal(&self.frame.map(Vector3::new(1.0, 1.0, 1.0)));
            spec.inertia = c * j * c;
        }
        let set = |to: &mut f64, v: Option<Finite>| *to = v.map_or(*to, |v| v.0);
        set(&mut spec.mass, o.mass);
        set(&mut spec.motor_time_constant, o.motor_time_constant);
        set(&mut spec.rotor_inertia, o.rotor_inertia);
        set(&mut spec.contact_height, o.contact_height);
        set(&mut spec.esc.band, o.esc_band);
        set(&mut spec.esc.reversal_delay, o.esc_reversal_delay);
        spec.drag_torque = o.drag_torque.unwrap_or(spec.drag_torque);
        if let Some(d) = o.airframe_drag {
            spec.airframe_drag = omni_model::AirframeDrag {
                coefficient: self.frame.map(vec3(d.coefficient)).abs(),
                area: self.frame.map(vec3(d.area)).abs(),
            };
        }
        Vehicle::<N>::new(spec).map_err(|e| {
            let field = format!("vehicle_overrides.{}", e.field());
            self.err(&field, format!("the overridden vehicle is invalid: {e}"))
        })
    }

    /// The wind (NED), seeded by the scenario.
    pub(super) fn wind(&self, w: Option<&RawWind>, seed: u64) -> Result<WindConfig, FileError> {
        let Some(w) = w else {
            return Ok(WindConfig::default());
        };
        self.at_most("wind.mean", w.mean, 50.0, "m/s")?;
        let turbulence = w.turbulence.map_or(0.0, |t| t.0);
        self.within("wind.turbulence", turbulence, (0.0, 50.0), "m/s (W20)")?;
        Ok(WindConfig {
            mean: self.frame.map(triple(w.mean)),
            turbulence,
            seed: omni_plant::rng::mix(seed ^ 0x5749_4E44),
        })
    }
}
