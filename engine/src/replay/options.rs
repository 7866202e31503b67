//! The replay options every replay source shares: pacing, reordering, batch size.

use crate::OpError;
use crate::spec::ParamSpec;
use serde::Deserialize;

/// Options of a replay source, from its graph parameters.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct ReplayOptions {
    /// 0 = as fast as possible; S > 0 = paced against the wall clock at S times real time.
    pub speed: f64,
    /// Allowed backwards step of timestamps (µs); events are re-sorted within this bound.
    pub reorder_us: u64,
    /// Target number of events per batch.
    pub batch_events: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            speed: 0.0,
            reorder_us: 0,
            batch_events: 16384,
        }
    }
}

impl ReplayOptions {
    /// The parameters a replay source declares (to add to its own).
    /// The pacing parameter alone (replays of recordings keep their recorded batches).
    pub fn speed_param() -> ParamSpec {
        ParamSpec::float(
            "speed",
            0.0,
            "0 = as fast as possible; S > 0 paces events at S x real time",
        )
        .range(0.0, 1e6)
    }

    pub fn params() -> Vec<ParamSpec> {
        vec![
            Self::speed_param(),
            ParamSpec::int(
                "reorder_us",
                0,
                "allow timestamps to go back by up to this many µs (re-sorted); 0 = refuse",
            )
            .range(0.0, 1e9),
            ParamSpec::int("batch_events", 16384, "target events per batch").range(1.0, 16777216.0),
        ]
    }

    /// Reads the options from validated parameters.
    pub fn from_params(
        params: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Self, OpError> {
        let get = |key: &str| params.get(key).cloned();
        let defaults = ReplayOptions::default();
        let speed = get("speed")
            .and_then(|v| v.as_f64())
            .unwrap_or(defaults.speed);
        let reorder_us = get("reorder_us")
            .and_then(|v| v.as_u64())
            .unwrap_or(defaults.reorder_us);
        let batch_events = get("batch_events")
            .and_then(|v| v.as_u64())
            .unwrap_or(defaults.batch_events as u64) as usize;
        if !(speed >= 0.0 && speed.is_finite()) {
            return Err(OpError::new(format!(
                "speed must be a finite number >= 0, got {speed}"
            )));
        }
        Ok(ReplayOptions {
            speed,
            reorder_us,
            batch_events: batch_events.max(1),
        })
    }
}
