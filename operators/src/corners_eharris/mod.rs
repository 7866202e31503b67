//! `corners.eharris`: e-Harris corners on the surface of active events, the heat-map filter
//! that keeps stable corners, and the robust centroid of the target object's corners.
//!
//! Outputs follow the paper's layers: `corners` is SAFE (every corner event), `stable` the
//! heat-map-filtered corners, `target` SALE (stable corners inside the target cluster's
//! mask) and `centroid` SAVE (the robust centroid as a one-cluster list).

pub mod detector;
pub mod heatmap;
pub mod patch;
pub mod robust_centroid;
#[cfg(target_arch = "x86_64")]
mod select;
#[cfg(target_arch = "x86_64")]
mod x86;

use detector::{EHarris, EHarrisConfig};
use flowgrasp_engine::payload::Cluster;
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, Event, OpError, Operator, Output, Payload, PortKind};
use heatmap::HeatMap;
use robust_centroid::{RobustCentroid, TargetMask};
use serde::Deserialize;

const OUT_CORNERS: usize = 0;
const OUT_STABLE: usize = 1;
const OUT_TARGET: usize = 2;
const OUT_CENTROID: usize = 3;
const IN_EVENTS: usize = 0;

#[derive(Deserialize)]
struct Params {
    width: u16,
    height: u16,
    queue_len: usize,
    k: f64,
    threshold: f64,
    heat_cell: u16,
    heat_tau_us: f64,
    heat_threshold: f64,
    target_id: u32,
    mask_margin: u16,
    centroid_span_us: u64,
}

/// The whole corner stage: detector, heat map, target mask and robust centroid.
pub struct CornerStage {
    detector: EHarris,
    heat: HeatMap,
    target_id: u32,
    mask_margin: u16,
    mask: Option<TargetMask>,
    centroid: RobustCentroid,
}

/// What one batch of events produced.
#[derive(Default, Debug, PartialEq)]
pub struct CornerBatch {
    pub corners: Vec<Event>,
    pub stable: Vec<Event>,
    pub target: Vec<Event>,
}

impl CornerStage {
    fn from_params(p: &Params) -> Self {
        let config = EHarrisConfig {
            width: p.width,
            height: p.height,
            queue_len: p.queue_len,
            k: p.k,
            threshold: p.threshold,
        };
        CornerStage {
            detector: EHarris::new(config),
            heat: HeatMap::new(
                p.width,
                p.height,
                p.heat_cell,
                p.heat_tau_us,
                p.heat_threshold,
            ),
            target_id: p.target_id,
            mask_margin: p.mask_margin,
            mask: None,
            centroid: RobustCentroid::new(p.centroid_span_us),
        }
    }

    /// Runs the events through detector and heat map.
    pub fn process(&mut self, events: &[Event]) -> CornerBatch {
        let mut batch = CornerBatch::default();
        for e in events {
            if !self.detector.is_corner(e.x, e.y, e.polarity) {
                continue;
            }
            batch.corners.push(*e);
            if !self.heat.add(e.t, e.x, e.y) {
                continue;
            }
            batch.stable.push(*e);
            if self.mask.as_ref().is_some_and(|m| m.contains(e.x, e.y)) {
                batch.target.push(*e);
                self.centroid.add(*e);
            }
        }
        batch
    }

    /// Picks the target among `clusters` (the configured id, or the lowest id when 0) and
    /// makes its mask. A new target forgets the old target's corners.
    pub fn set_clusters(&mut self, clusters: &[Cluster]) {
        let target = if self.target_id == 0 {
            clusters
                .iter()
                .filter(|c| !c.events.is_empty())
                .min_by_key(|c| c.id)
        } else {
            clusters.iter().find(|c| c.id == self.target_id)
        };
        let config = *self.detector.config();
        let mask = target.and_then(|c| {
            TargetMask::from_cluster(c, config.width, config.height, self.mask_margin)
        });
        if mask.as_ref().map(|m| m.id) != self.mask.as_ref().map(|m| m.id) {
            self.centroid.clear();
        }
        if mask.is_some() {
            self.mask = mask;
        }
    }

    /// The robust centroid at `now`, as the target's cluster.
    pub fn centroid(&mut self, now: u64) -> Option<Cluster> {
        self.centroid.expire(now);
        let mask = self.mask.as_ref()?;
        let centroid = self.centroid.centroid()?;
        Some(Cluster {
            id: mask.id,
            centroid,
            size: self.centroid.len(),
            orientation_deg: None,
            events: Vec::new(),
        })
    }
}

struct CornerOperator {
    stage: CornerStage,
}

impl Operator for CornerOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        match (input, data) {
            (IN_EVENTS, Payload::Events(events)) => {
                let batch = self.stage.process(&events);
                let now = events.last().map_or(time, |e| e.t.max(time));
                for (port, list) in [
                    (OUT_CORNERS, batch.corners),
                    (OUT_STABLE, batch.stable),
                    (OUT_TARGET, batch.target),
                ] {
                    if !list.is_empty() {
                        out.emit(port, time, Payload::Events(list));
                    }
                }
                if let Some(c) = self.stage.centroid(now) {
                    out.emit(OUT_CENTROID, time, Payload::Clusters(vec![c]));
                }
                Ok(())
            }
            (_, Payload::Clusters(clusters)) => {
                self.stage.set_clusters(&clusters);
                Ok(())
            }
            (_, other) => Err(OpError::unexpected_input(
                "corners.eharris",
                input,
                other.kind(),
            )),
        }
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    Ok(Box::new(CornerOperator {
        stage: CornerStage::from_params(&p),
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "corners.eharris",
        "e-Harris corner events (rpg_corner_events values), heat-map stable corners and the robust centroid of the target's corners",
        build,
    )
    .input(PortSpec::new("events", PortKind::Events, "events in time order (denoised)"))
    .input(PortSpec::new("clusters", PortKind::Clusters, "clusters with events; the target's mask selects its corners").optional())
    .output(PortSpec::new("corners", PortKind::Events, "every corner event (SAFE)"))
    .output(PortSpec::new("stable", PortKind::Events, "corners whose heat-map cell is hot"))
    .output(PortSpec::new("target", PortKind::Events, "stable corners inside the target's mask (SALE)"))
    .output(PortSpec::new("centroid", PortKind::Clusters, "robust centroid of the target's corners (SAVE)"))
    .param(ParamSpec::int("width", 346, "sensor width, pixels").range(9.0, 65535.0))
    .param(ParamSpec::int("height", 260, "sensor height, pixels").range(9.0, 65535.0))
    .param(ParamSpec::int("queue_len", 25, "latest distinct locations per 9x9 patch").range(1.0, 81.0))
    .param(ParamSpec::float("k", 0.04, "Harris k").range(0.0, 0.25))
    .param(ParamSpec::float("threshold", 8.0, "corner when det(M) - k tr(M)^2 exceeds it"))
    .param(ParamSpec::int("heat_cell", 4, "heat-map cell side, pixels").range(1.0, 64.0))
    .param(ParamSpec::float("heat_tau_us", 50_000.0, "heat-map decay time constant, µs").range(1.0, 1e9))
    .param(ParamSpec::float("heat_threshold", 3.0, "heat a cell needs for its corners to be stable").range(0.0, 1e6))
    .param(ParamSpec::int("target_id", 0, "cluster id of the target (0 = the lowest id present)").range(0.0, 4e9))
    .param(ParamSpec::int("mask_margin", 5, "dilation of the target's cluster mask, pixels").range(0.0, 100.0))
    .param(ParamSpec::int("centroid_span_us", 30_000, "time span of target corners in the robust centroid, µs").range(1.0, 1e9))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests;
