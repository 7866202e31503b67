//! The `sink.rerun` node: its ports, its parameters, and the idle core used when it has
//! nowhere to log to.

use flowgrasp_engine::operator::{Operator, Output};
use flowgrasp_engine::spec::{
    Exchange, OperatorSpec, ParamDefault, ParamProblem, ParamSpec, ParamType, PathRole, PortSpec,
};
use flowgrasp_engine::{OpError, Payload, PortKind};
use serde::Deserialize;

/// The inputs, in port order; every one is optional, so one node can take any subset of a
/// pipeline's streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inputs {
    Events,
    Corners,
    CornerCentre,
    Clusters,
    Camera,
    Poses,
    RobotState,
    Commands,
    Progress,
    DepthMap,
    Cloud,
    Objects,
    Truth,
    Grasps,
    Metrics,
}

impl Inputs {
    pub const ALL: [Inputs; 15] = [
        Inputs::Events,
        Inputs::Corners,
        Inputs::CornerCentre,
        Inputs::Clusters,
        Inputs::Camera,
        Inputs::Poses,
        Inputs::RobotState,
        Inputs::Commands,
        Inputs::Progress,
        Inputs::DepthMap,
        Inputs::Cloud,
        Inputs::Objects,
        Inputs::Truth,
        Inputs::Grasps,
        Inputs::Metrics,
    ];

    /// The input behind port index `port`.
    pub fn of_port(port: usize) -> Option<Inputs> {
        Self::ALL.get(port).copied()
    }

    fn port(self) -> PortSpec {
        let (name, kind, doc) = match self {
            Inputs::Events => (
                "events",
                PortKind::Events,
                "events: one accumulated frame (ON blue, OFF red) or point set per frame_us",
            ),
            Inputs::Corners => (
                "corners",
                PortKind::Events,
                "corner events (e-Harris): 2-D points per frame_us",
            ),
            Inputs::CornerCentre => (
                "corner_centre",
                PortKind::Clusters,
                "the heat-map centre of the target's corners (corners.eharris centroid, SAVE)",
            ),
            Inputs::Clusters => (
                "clusters",
                PortKind::Clusters,
                "MEMS clusters: centres and boxes, class id = the stable cluster id; the one nearest the servo's target highlighted",
            ),
            Inputs::Camera => (
                "camera",
                PortKind::Camera,
                "camera geometry: the pinhole (frustum) and the tool -> camera transform",
            ),
            Inputs::Poses => (
                "poses",
                PortKind::Poses,
                "camera-to-world poses (a replay's camera trajectory)",
            ),
            Inputs::RobotState => (
                "robot_state",
                PortKind::RobotState,
                "arm state: base -> tool transform, joints, TCP twist, gripper",
            ),
            Inputs::Commands => (
                "commands",
                PortKind::Commands,
                "commanded TCP twist and joint speeds as scalars, gripper commands as text",
            ),
            Inputs::Progress => (
                "progress",
                PortKind::Records,
                "the sequencer's records: phases and events as text, the servo's target track and principal axis",
            ),
            Inputs::DepthMap => (
                "depth_map",
                PortKind::DepthMap,
                "EMVS depth map on its reference view",
            ),
            Inputs::Cloud => (
                "cloud",
                PortKind::PointCloud,
                "a point cloud in the world frame",
            ),
            Inputs::Objects => (
                "objects",
                PortKind::Objects,
                "estimated objects (registered models) as 3-D boxes",
            ),
            Inputs::Truth => (
                "truth",
                PortKind::Objects,
                "true object poses (simulated cell) as 3-D boxes",
            ),
            Inputs::Grasps => (
                "grasps",
                PortKind::Grasp,
                "grasp plans: the TCP pose to close at and the hand's opening",
            ),
            Inputs::Metrics => (
                "metrics",
                PortKind::Records,
                "the cell's metrics: grasp errors per attempt as scalars, every record as text",
            ),
        };
        PortSpec::new(name, kind, doc).optional()
    }
}

/// How the event frames are shown.
pub const EVENTS_AS: &[&str] = &["image", "points"];

/// The node's parameters, as the constructor reads them.
#[derive(Clone, Debug, Deserialize)]
pub struct Params {
    pub path: Option<String>,
    pub connect: bool,
    pub url: String,
    pub app: String,
    pub frame_us: u64,
    pub events_as: String,
    pub width: u16,
    pub height: u16,
}

impl Params {
    /// Whether the node logs anywhere.
    pub fn active(&self) -> bool {
        self.path.is_some() || self.connect
    }
}

/// The SDK's default viewer address (what `rerun` listens on when started without options).
#[cfg(feature = "sdk")]
pub const DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

fn problems(p: &Params) -> Vec<ParamProblem> {
    let mut problems = Vec::new();
    if p.path.is_some() && p.connect {
        problems.push(ParamProblem::new(
            "connect",
            "give path (a file) or connect (a viewer), not both",
        ));
    }
    if !p.url.is_empty() && !p.connect {
        problems.push(ParamProblem::new("url", "is used only with connect: true"));
    }
    problems
}

/// A node with no `path` and no `connect`: takes its inputs and logs nothing, so graphs can
/// carry the viewer's wiring at the cost of handing it the streams.
struct Idle;

impl Operator for Idle {
    fn on_data(&mut self, _: usize, _: u64, _: Payload, _: &mut Output) -> Result<(), OpError> {
        Ok(())
    }
}

fn build(ctx: &mut flowgrasp_engine::plugin::BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let params: Params = ctx.params()?;
    if !params.active() {
        return Ok(Box::new(Idle));
    }
    active(ctx, params)
}

#[cfg(feature = "sdk")]
fn active(
    ctx: &mut flowgrasp_engine::plugin::BuildContext,
    params: Params,
) -> Result<Box<dyn Operator>, OpError> {
    crate::stream::RerunSink::open(ctx, params).map(|s| Box::new(s) as Box<dyn Operator>)
}

#[cfg(not(feature = "sdk"))]
fn active(
    _: &mut flowgrasp_engine::plugin::BuildContext,
    _: Params,
) -> Result<Box<dyn Operator>, OpError> {
    Err(OpError::new(
        "this flowgrasp was built without the Rerun SDK: build it with `--features rerun` \
         (docs/viewing.md)",
    ))
}

pub fn spec() -> OperatorSpec {
    let mut spec = OperatorSpec::operator(
        "sink.rerun",
        "log the streams to a Rerun recording (.rrd file or live viewer), event time as the timeline",
        build,
    );
    for input in Inputs::ALL {
        spec = spec.input(input.port());
    }
    spec.param(
        ParamSpec::new(
            "path",
            ParamType::Path,
            ParamDefault::Unset,
            "the .rrd file to write (unset and connect false: the node logs nothing)",
        )
        .role(PathRole::OutputFile),
    )
    .param(ParamSpec::bool(
        "connect",
        false,
        "stream to a running Rerun viewer instead of a file",
    ))
    .param(ParamSpec::string(
        "url",
        "",
        "the viewer's address for connect (empty: the SDK's default, rerun+http://127.0.0.1:9876/proxy)",
    ))
    .param(ParamSpec::string(
        "app",
        "flowgrasp",
        "the recording's application id (the viewer groups recordings by it)",
    ))
    .param(
        ParamSpec::int(
            "frame_us",
            33_333,
            "event time per event frame and corner set, µs",
        )
        .range(100.0, 1e9),
    )
    .param(ParamSpec::choice(
        "events_as",
        EVENTS_AS,
        "image",
        "events per frame as an image, or as 2-D points (sparse streams)",
    ))
    .param(
        ParamSpec::int("width", 346, "sensor width for event frames until a camera arrives, pixels")
            .range(1.0, 65535.0),
    )
    .param(
        ParamSpec::int("height", 260, "sensor height for event frames until a camera arrives, pixels")
            .range(1.0, 65535.0),
    )
    .validate(|p: &Params, _| problems(p))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_are_in_the_order_of_inputs() {
        let spec = spec();
        let names: Vec<&str> = spec.inputs.iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "events",
                "corners",
                "corner_centre",
                "clusters",
                "camera",
                "poses",
                "robot_state",
                "commands",
                "progress",
                "depth_map",
                "cloud",
                "objects",
                "truth",
                "grasps",
                "metrics"
            ]
        );
        assert!(spec.inputs.iter().all(|p| p.optional));
        assert_eq!(Inputs::of_port(14), Some(Inputs::Metrics));
        assert_eq!(Inputs::of_port(15), None);
    }

    fn params(path: Option<&str>, connect: bool, url: &str) -> Params {
        Params {
            path: path.map(String::from),
            connect,
            url: url.into(),
            app: "flowgrasp".into(),
            frame_us: 33_333,
            events_as: "image".into(),
            width: 346,
            height: 260,
        }
    }

    #[test]
    fn a_file_and_a_viewer_at_once_is_refused_and_url_needs_connect() {
        let both = problems(&params(Some("a.rrd"), true, ""));
        assert_eq!(both.len(), 1);
        assert_eq!(both[0].param, "connect");
        assert_eq!(
            both[0].message,
            "give path (a file) or connect (a viewer), not both"
        );
        let url = problems(&params(None, false, "rerun+http://127.0.0.1:1/proxy"));
        assert_eq!(url[0].message, "is used only with connect: true");
        assert!(problems(&params(Some("a.rrd"), false, "")).is_empty());
        assert!(!params(None, false, "").active());
    }
}
