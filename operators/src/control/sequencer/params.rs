//! Parameters of `task.sequencer`.

use crate::control::barrett::HandConfig;
use crate::control::evs::EvsConfig;
use crate::control::pbvs::PbvsParams;
use flowgrasp_engine::spec::{ParamDefault, ParamProblem, ParamSpec, ParamType};
use serde::Deserialize;

#[derive(Clone, Debug, Deserialize)]
pub struct Params {
    pub mode: String,
    pub explore_s: f64,
    pub explore_speed: f64,
    pub slosh_s: f64,
    pub slosh_speed: f64,
    pub slosh_period_s: f64,
    pub dither_speed: f64,
    pub smoothing: f64,
    pub position_span_s: f64,
    pub min_cluster_events: usize,
    pub min_seen: u32,
    pub gate_px: f64,
    pub mask_margin_px: f64,
    pub min_corners: usize,
    pub corner_weight: f64,
    pub corner_span_us: u64,
    pub hold_s: f64,
    pub move_speed: f64,
    pub move_accel: f64,
    pub lift_z: f64,
    pub approach_height: f64,
    pub drop_xy: Vec<f64>,
    pub default_top_m: f64,
    pub depth_radius_m: f64,
    pub closing_wait_s: f64,
    pub phase_timeout_s: f64,
    pub stall_s: f64,
    pub localize_timeout_s: f64,
    pub lost_timeout_s: f64,
    pub max_attempts: u32,
    pub max_searches: u32,
    pub max_objects: u32,
    pub max_residual_m: f64,
    /// Servo (control.evs's parameters).
    #[serde(flatten)]
    pub servo: EvsConfig,
    /// Hand (grasp.barrett's parameters).
    #[serde(flatten)]
    pub hand: HandConfig,
    /// PBVS (control.pbvs's parameters).
    #[serde(flatten)]
    pub pbvs: PbvsParams,
}

/// The rules the declarations cannot state (a list's length).
pub fn problems(p: &Params) -> Vec<ParamProblem> {
    if p.drop_xy.len() == 2 {
        return Vec::new();
    }
    vec![ParamProblem::new(
        "drop_xy",
        format!("must be 2 numbers (x, y), got {}", p.drop_xy.len()),
    )]
}

pub fn params() -> Vec<ParamSpec> {
    let mut v = vec![
        ParamSpec::choice(
            "mode",
            &["model_free", "model_based"],
            "model_free",
            "which of the paper's two algorithms to run",
        ),
        ParamSpec::float(
            "explore_s",
            2.0,
            "depth exploration / scan: linear move out and back, seconds (0: none)",
        )
        .range(0.0, 60.0),
        ParamSpec::float("explore_speed", 0.1, "speed of the exploration move, m/s")
            .range(0.001, 0.5),
        ParamSpec::float("slosh_s", 0.6, "sloshing before each segmentation, seconds")
            .range(0.05, 30.0),
        ParamSpec::float("slosh_speed", 0.08, "sloshing speed (circular motion), m/s")
            .range(0.001, 0.5),
        ParamSpec::float("slosh_period_s", 0.3, "period of one slosh circle, seconds")
            .range(0.02, 10.0),
        ParamSpec::float(
            "dither_speed",
            0.06,
            "circular dither added while servoing so static edges keep firing, m/s",
        )
        .range(0.0, 0.2),
        ParamSpec::float(
            "smoothing",
            0.6,
            "exponential smoothing of the target's centroid (0: none)",
        )
        .range(0.0, 0.99),
        // Two dither circles (see `position`; the choice: docs/tuning.md).
        ParamSpec::float(
            "position_span_s",
            0.6,
            "the target's position at alignment is the centre of the robust box of its events of this span on the table, s (0: the smoothed centroid's)",
        )
        .range(0.0, 10.0),
        ParamSpec::int(
            "min_cluster_events",
            40,
            "clusters with fewer events are ignored",
        )
        .range(10.0, 1e7),
        ParamSpec::int(
            "min_seen",
            3,
            "a candidate must be seen in this many windows while sloshing",
        )
        .range(1.0, 1e4),
        ParamSpec::float(
            "gate_px",
            45.0,
            "a cluster belongs to the target when its centroid is this close, pixels",
        )
        .range(1.0, 500.0),
        ParamSpec::float(
            "mask_margin_px",
            4.0,
            "dilation of the target's mask for its corners, pixels",
        )
        .range(0.0, 100.0),
        ParamSpec::int(
            "min_corners",
            40,
            "corners needed for the robust centroid (else the cluster centroid)",
        )
        .range(1.0, 1e6),
        // 0 by default: the hot spots' centre was off by more than the box centre (the
        // measurement is in graphs/model_free.yaml, which states the value).
        ParamSpec::float(
            "corner_weight",
            0.0,
            "weight of the corners' heat-map centre (SAVE) against the events' box centre in the robust centroid (0.5: their mean)",
        )
        .range(0.0, 1.0),
        ParamSpec::int(
            "corner_span_us",
            60_000,
            "time span of the target's corners in the robust centroid, us",
        )
        .range(1000.0, 1e8),
        ParamSpec::float(
            "hold_s",
            0.06,
            "each velocity command is held this long unless renewed, s",
        )
        .range(0.002, 5.0),
        ParamSpec::float(
            "move_speed",
            0.25,
            "movel speed for approach, lift, place and return, m/s",
        )
        .range(0.01, 1.0),
        ParamSpec::float("move_accel", 1.0, "movel acceleration, m/s^2").range(0.01, 15.0),
        ParamSpec::float("lift_z", 0.40, "TCP height for lifting and carrying, m").range(0.05, 1.2),
        ParamSpec::float(
            "approach_height",
            0.12,
            "pre-grasp height above the grasp plane, m",
        )
        .range(0.0, 1.0),
        ParamSpec::new(
            "drop_xy",
            ParamType::FloatList,
            ParamDefault::FloatList(&[0.10, -0.75]),
            "drop box centre x, y (m)",
        ),
        ParamSpec::float(
            "default_top_m",
            0.08,
            "object top height when the frozen depth has no points there, m",
        )
        .range(0.01, 1.0),
        ParamSpec::float(
            "depth_radius_m",
            0.06,
            "radius around the target's centre searched in the frozen depth cloud, m (the top's edges lie up to half the object's size away)",
        )
        .range(0.001, 0.5),
        ParamSpec::float(
            "closing_wait_s",
            1.3,
            "wait after closing the hand before lifting, s",
        )
        .range(0.05, 10.0),
        ParamSpec::float(
            "phase_timeout_s",
            25.0,
            "simulated-time bound on every phase, s",
        )
        .range(0.1, 3600.0),
        ParamSpec::float(
            "stall_s",
            0.5,
            "a lift or place whose arm stands still this long short of its goal failed (refused or stopped): the hand opens, the arm goes home, the next object follows, s",
        )
        .range(0.05, 60.0),
        ParamSpec::float(
            "localize_timeout_s",
            10.0,
            "model-based: wait for the registered objects at most this long after the scan, s",
        )
        .range(0.1, 3600.0),
        ParamSpec::float(
            "lost_timeout_s",
            1.5,
            "the target is lost after this long unseen, s",
        )
        .range(0.05, 60.0),
        ParamSpec::int("max_attempts", 2, "grasp attempts per object").range(1.0, 100.0),
        ParamSpec::int(
            "max_searches",
            2,
            "searches (slosh again) for a lost target before giving up, and for more objects when a view shows none",
        )
        .range(0.0, 100.0),
        ParamSpec::float(
            "max_residual_m",
            0.02,
            "model-based: registrations with a larger RMS residual are dropped, m",
        )
        .range(0.0, 10.0),
        ParamSpec::int("max_objects", 20, "stop after this many objects").range(1.0, 1000.0),
    ];
    v.extend(super::super::evs::evs_params());
    v.extend(super::super::barrett::hand_params());
    v.extend(super::super::pbvs::pbvs_params());
    v
}
