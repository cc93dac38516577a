//! Wind: a steady mean plus Dryden-type turbulence, and the airframe drag it
//! acts through.
//!
//! Turbulence follows MIL-F-8785C's low-altitude model (as in MIL-HDBK-1797
//! and MATLAB's Dryden Wind Turbulence Model block): at a height h (ft,
//! floored at 10 ft) the length scales are L_w = h and
//! L_u = L_v = h / (0.177 + 0.000823 h)^1.2, and the intensities
//! sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
//! W20 being the wind speed at 20 ft (`turbulence`). Each component is the
//! Dryden longitudinal form, a first-order filter of white noise with time
//! constant L / V, integrated exactly at the step (an Ornstein-Uhlenbeck
//! process: variance sigma^2 and autocorrelation exp(-t V / L) exactly;
//! the Dryden lateral and vertical forms are second order, with the same
//! variance and scale but a steeper roll-off above V / L, which this
//! leaves out). V is the mean wind speed, floored at [`V_MIN`] so that a
//! hover in still air has finite time constants (the frozen-turbulence
//! picture needs the air to move past the vehicle). Components: u along
//! the mean wind's horizontal direction (north if none), v to its right,
//! w down.
//!
//! Drag: each body axis i has a drag area C_D,i A_i (m^2); the force is
//! -1/2 rho C_D,i A_i |a_i| a_i along it, a the air-relative velocity in
//! body FRD.

use nalgebra::Vector3;

use crate::rng::SplitMix;

/// The floor of the convection speed, m/s.
pub const V_MIN: f64 = 1.0;

/// Feet per metre.
const FT: f64 = 1.0 / 0.3048;

/// The wind, world NED.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindConfig {
    /// Mean wind (the air's velocity), NED, m/s.
    pub mean: Vector3<f64>,
    /// W20: the wind speed at 6.1 m (20 ft) that sets the turbulence's
    /// intensity, m/s (0: none).
    pub turbulence: f64,
    /// Seed of the turbulence.
    pub seed: u64,
}

/// The wind in flight: its configuration and the turbulence's state.
#[derive(Debug, Clone)]
pub struct Wind {
    config: WindConfig,
    /// Gust along (u, v, w), m/s.
    gust: Vector3<f64>,
    rng: SplitMix,
    /// The axes of (u, v, w) in NED.
    axes: nalgebra::Matrix3<f64>,
}

/// Length scales (u, v, w) and intensities (u, v, w) at height `h` m for
/// W20 `w20` m/s, MIL-F-8785C low altitude.
pub fn dryden_scales(h: f64, w20: f64) -> (Vector3<f64>, Vector3<f64>) {
    let h_ft = (h * FT).max(10.0);
    let k = 0.177 + 0.000823 * h_ft;
    let l_uv = h_ft / k.powf(1.2) / FT;
    let lengths = Vector3::new(l_uv, l_uv, h_ft / FT);
    let sigma_w = 0.1 * w20;
    let sigma_uv = sigma_w / k.powf(0.4);
    (lengths, Vector3::new(sigma_uv, sigma_uv, sigma_w))
}

impl Wind {
    /// The wind with its turbulence at rest (it starts from zero gust and
    /// reaches its intensity within a few L / V).
    pub fn new(config: WindConfig) -> Wind {
        let h = Vector3::new(config.mean.x, config.mean.y, 0.0);
        let u = if h.norm() > 1e-9 {
            h.normalize()
        } else {
            Vector3::x()
        };
        let v = Vector3::z().cross(&u);
        Wind {
            config,
            gust: Vector3::zeros(),
            rng: SplitMix(config.seed),
            axes: nalgebra::Matrix3::from_columns(&[u, v, Vector3::z()]),
        }
    }

    /// Its configuration.
    pub fn config(&self) -> &WindConfig {
        &self.config
    }

    /// The air's velocity now, NED, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.config.mean + self.axes * self.gust
    }

    /// Advances the turbulence by `dt` s at height `h` m above the ground.
    pub fn step(&mut self, dt: f64, h: f64) {
        if self.config.turbulence == 0.0 {
            return;
        }
        let speed = self.config.mean.norm().max(V_MIN);
        let (lengths, sigmas) = dryden_scales(h, self.config.turbulence);
        for i in 0..3 {
            let a = (-dt * speed / lengths[i]).exp();
            let n = self.rng.normal();
            self.gust[i] = a * self.gust[i] + sigmas[i] * (1.0 - a * a).sqrt() * n;
        }
    }
}

impl<const N: usize> crate::Plant<N> {
    /// Sets the wind (its turbulence starts from rest); it pushes a
    /// vehicle with airframe drag only.
    pub fn set_wind(&mut self, config: WindConfig) {
        self.wind = Wind::new(config);
        self.air = self.wind.velocity();
    }

    /// The wind.
    pub fn wind(&self) -> &Wind {
        &self.wind
    }

    /// The airframe drag at body velocity `v` (FRD, m/s) and attitude `q`,
    /// body FRD, N (the air's velocity held over the step).
    #[inline]
    pub(crate) fn airframe_drag(
        &self,
        q: &nalgebra::UnitQuaternion<f64>,
        v: &Vector3<f64>,
    ) -> Vector3<f64> {
        match &self.drag {
            Some(k) => drag(k, &(v - q.inverse_transform_vector(&self.air))),
            None => Vector3::zeros(),
        }
    }
}

/// The airframe drag, body FRD, N: `half_rho_cda` is 1/2 rho C_D A per
/// body axis (N s^2/m^2), `air` the air-relative velocity, body FRD, m/s.
#[inline]
pub fn drag(half_rho_cda: &Vector3<f64>, air: &Vector3<f64>) -> Vector3<f64> {
    -half_rho_cda.component_mul(&air.component_mul(&air.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turbulence_has_its_intensity_and_correlation_time_at_every_height() {
        for h in [2.0, 10.0, 50.0] {
            let mean = Vector3::new(3.0, 4.0, 0.0);
            let mut w = Wind::new(WindConfig {
                mean,
                turbulence: 10.0,
                seed: 7,
            });
            let (lengths, sigmas) = dryden_scales(h, 10.0);
            let taus = lengths / 5.0;
            // 20 steps per shortest time constant, 3000 of the longest.
            let dt = taus.min() / 20.0;
            let n = (3000.0 * taus.max() / dt) as usize;
            let lag: Vec<usize> = (0..3).map(|i| (taus[i] / dt).round() as usize).collect();
            let mut xs = Vec::with_capacity(n);
            for _ in 0..(n / 20) {
                w.step(dt, h);
            }
            for _ in 0..n {
                w.step(dt, h);
                xs.push(w.gust);
            }
            for i in 0..3 {
                let var = xs.iter().map(|g| g[i] * g[i]).sum::<f64>() / n as f64;
                let cov = (0..n - lag[i])
                    .map(|k| xs[k][i] * xs[k + lag[i]][i])
                    .sum::<f64>()
                    / (n - lag[i]) as f64;
                let sd = var.sqrt();
                assert!(
                    (sd / sigmas[i] - 1.0).abs() < 0.05,
                    "h {h} axis {i}: {sd} vs {}",
                    sigmas[i]
                );
                let rho = cov / var;
                assert!((rho - (-1f64).exp()).abs() < 0.05, "h {h} axis {i}: {rho}");
            }
            // The gust's u axis lies along the mean wind, w down.
            let g = w.velocity() - mean;
            let along = g.dot(&mean.normalize());
            assert!((along - xs[n - 1][0]).abs() < 1e-12);
        }
    }

    #[test]
    fn scales_are_mil_f_8785c_at_its_reference_points() {
        // At 1000 ft the low-altitude model meets the medium-altitude
        // one: L = 1000 ft on every axis and sigma_u = sigma_w.
        let (l, s) = dryden_scales(1000.0 / FT, 10.0);
        for i in 0..3 {
            assert!((l[i] * FT - 1000.0).abs() < 0.5, "{l:?}");
        }
        assert!((s[0] / s[2] - 1.0).abs() < 1e-3, "{s:?}");
        // At 20 ft: L_w = 20 ft, sigma_w = 0.1 W20.
        let (l, s) = dryden_scales(20.0 / FT, 10.0);
        assert!((l[2] * FT - 20.0).abs() < 1e-9 && (s[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn drag_opposes_the_air_velocity_quadratically() {
        let k = Vector3::new(0.1, 0.2, 0.3);
        let f = drag(&k, &Vector3::new(2.0, -1.0, 0.0));
        assert_eq!(f, Vector3::new(-0.4, 0.2, 0.0));
    }
}
