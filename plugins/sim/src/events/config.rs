//! Event camera model parameters. Values from v2e's defaults and its "noisy" preset, as
//! gathered in ALGORITHMS.md: C = 0.2, sigma 0.03, refractory 0.5 ms, leak 0.01 Hz, shot
//! noise 0.001 Hz; noisy: sigma 0.05, cutoff 30 Hz, leak 0.1 Hz, shot noise 5 Hz.

use crate::scene::Lighting;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventConfig {
    /// Mean contrast threshold (log intensity), ON and OFF.
    pub threshold: f64,
    /// Per-pixel standard deviation of the thresholds.
    pub threshold_sigma: f64,
    /// Lower clamp of a pixel's threshold.
    pub threshold_min: f64,
    /// Refractory period, microseconds.
    pub refractory_us: u64,
    /// Leak event rate per pixel, Hz (the reference level drifts down).
    pub leak_hz: f64,
    /// Shot noise rate per pixel, Hz (random events of random polarity).
    pub shot_noise_hz: f64,
    /// Photoreceptor low-pass cutoff, Hz; 0 = off.
    pub cutoff_hz: f64,
}

impl EventConfig {
    pub fn for_lighting(lighting: Lighting) -> Self {
        match lighting {
            Lighting::Normal => EventConfig {
                threshold: 0.2,
                threshold_sigma: 0.03,
                threshold_min: 0.01,
                refractory_us: 500,
                leak_hz: 0.01,
                shot_noise_hz: 0.001,
                cutoff_hz: 0.0,
            },
            Lighting::Low => EventConfig {
                threshold_sigma: 0.05,
                leak_hz: 0.1,
                shot_noise_hz: 5.0,
                cutoff_hz: 30.0,
                ..Self::for_lighting(Lighting::Normal)
            },
        }
    }

    /// The same model without leak and shot noise (for tests and clean renders).
    pub fn noiseless(mut self) -> Self {
        self.leak_hz = 0.0;
        self.shot_noise_hz = 0.0;
        self
    }

    pub fn validate(&self) -> Result<(), String> {
        if !(self.threshold > 0.0 && self.threshold.is_finite()) {
            return Err(format!(
                "contrast threshold must be > 0, got {}",
                self.threshold
            ));
        }
        if !(self.threshold_min > 0.0 && self.threshold_min <= self.threshold) {
            return Err(format!(
                "threshold_min must be in (0, threshold], got {}",
                self.threshold_min
            ));
        }
        for (name, v) in [
            ("threshold_sigma", self.threshold_sigma),
            ("leak_hz", self.leak_hz),
            ("shot_noise_hz", self.shot_noise_hz),
            ("cutoff_hz", self.cutoff_hz),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} must be >= 0, got {v}"));
            }
        }
        Ok(())
    }
}
