//! Event generation from rendered log intensity, after ESIM (Rebecq et al., CoRL 2018) and
//! v2e (Hu, Liu, Delbruck, CVPR-W 2021): per-pixel thresholds, interpolation between renders,
//! refractory period, leak and shot noise.

mod config;
mod pixels;

pub use config::EventConfig;
pub use pixels::EventSim;
