//! Poses (`geometry_msgs/PoseStamped`) and camera geometry (`sensor_msgs/CameraInfo`) from
//! ROS 1 and ROS 2 bags, as the graph sources `replay.bag_poses` and `replay.bag_camera`
//! (the bag counterparts of `replay.poses` and `replay.camera`). Pose times are the header
//! stamps in µs; the camera geometry is emitted once, at `t_us`.

use crate::bag::{self, MessageSource, choose_topic};
use crate::ros_msgs::{self, Wire};
use crate::word_stream::OnError;
use flowgrasp_engine::camera::CameraGeometry;
use flowgrasp_engine::operator::{Source, SourceOutput, SourceStatus};
use flowgrasp_engine::payload::StampedPose;
use flowgrasp_engine::replay::Pacer;
use flowgrasp_engine::spec::{OperatorSpec, ParamSpec, PathRole, PortSpec};
use flowgrasp_engine::{OpError, Payload, PortKind};
use std::path::Path;

pub const POSE_TYPES: &[&str] = &["geometry_msgs/PoseStamped"];
pub const CAMERA_TYPES: &[&str] = &["sensor_msgs/CameraInfo"];

/// Streams the poses of one topic of a bag.
pub struct BagPoseReader {
    source: Box<dyn MessageSource>,
    wire: Wire,
    topic: String,
    on_error: OnError,
    skipped: u64,
}

impl BagPoseReader {
    /// The `topic` option's topic, or the first PoseStamped topic.
    pub fn open(path: &Path, options: &crate::format::Options) -> Result<Self, OpError> {
        Self::new(bag::open(path)?, options)
    }

    pub fn new(
        mut source: Box<dyn MessageSource>,
        options: &crate::format::Options,
    ) -> Result<Self, OpError> {
        let wanted = options.get("topic").and_then(|t| t.as_str());
        let index = choose_topic(source.as_ref(), wanted, POSE_TYPES, "poses")?;
        source.select(&[index]);
        let topic = source.topics()[index].name.clone();
        let on_error = OnError::from_options(options)?;
        Ok(BagPoseReader {
            wire: source.wire(),
            source,
            topic,
            on_error,
            skipped: 0,
        })
    }

    /// The next pose, or `None` at the end of the bag.
    pub fn next_pose(&mut self) -> Result<Option<StampedPose>, OpError> {
        loop {
            let Some(message) = self.source.next()? else {
                return Ok(None);
            };
            match ros_msgs::pose_stamped(self.source.data(), self.wire) {
                Ok(pose) => return Ok(Some(pose)),
                Err(what) => {
                    let text = format!(
                        "{}: message {} on {}: {what}",
                        self.source.name(),
                        message.number,
                        self.topic
                    );
                    if self.on_error == OnError::Fail {
                        return Err(OpError::new(text));
                    }
                    self.skipped += 1;
                    tracing::warn!(
                        skipped = self.skipped,
                        "skipping corrupt pose message: {text}"
                    );
                }
            }
        }
    }
}

/// The camera geometry of the first message of the `topic` option's (or the first) CameraInfo topic.
pub fn read_camera(
    path: &Path,
    options: &crate::format::Options,
) -> Result<CameraGeometry, OpError> {
    let mut source = bag::open(path)?;
    let wanted = options.get("topic").and_then(|t| t.as_str());
    let index = choose_topic(source.as_ref(), wanted, CAMERA_TYPES, "camera info")?;
    source.select(&[index]);
    let wire = source.wire();
    let Some(message) = source.next()? else {
        return Err(OpError::new(format!(
            "{}: camera info topic has no message",
            source.name()
        )));
    };
    ros_msgs::camera_info(source.data(), wire)
        .map(|(_, camera)| camera)
        .map_err(|e| {
            OpError::new(format!(
                "{}: message {}: {e}",
                source.name(),
                message.number
            ))
        })
}

/// Emits poses in batches at their first pose's time; equal times are never split.
struct PoseReplay {
    reader: BagPoseReader,
    pacer: Pacer,
    batch: usize,
    next: Option<StampedPose>,
    done: bool,
}

impl Source for PoseReplay {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        if self.next.is_none() && !self.done {
            self.next = self.reader.next_pose()?;
            self.done = self.next.is_none();
        }
        let Some(first) = self.next else {
            return Ok(SourceStatus::Done);
        };
        if let Some(due) = self.pacer.wait_until(first.t) {
            return Ok(SourceStatus::WaitUntil(due));
        }
        if first.t < out.frontier() {
            return Err(OpError::new(format!(
                "{}: pose at {} µs goes back from {} µs",
                self.reader.topic,
                first.t,
                out.frontier()
            )));
        }
        let mut batch = vec![first];
        self.next = None;
        while !self.done {
            match self.reader.next_pose()? {
                None => self.done = true,
                Some(pose) if batch.len() < self.batch || pose.t == batch[batch.len() - 1].t => {
                    if pose.t < batch[batch.len() - 1].t {
                        return Err(OpError::new(format!(
                            "{}: pose at {} µs goes back from {} µs",
                            self.reader.topic,
                            pose.t,
                            batch[batch.len() - 1].t
                        )));
                    }
                    batch.push(pose);
                }
                Some(pose) => {
                    self.next = Some(pose);
                    break;
                }
            }
        }
        let last = batch[batch.len() - 1].t;
        out.emit(0, first.t, Payload::Poses(batch));
        out.advance_to(last + 1);
        Ok(if self.done && self.next.is_none() {
            SourceStatus::Done
        } else {
            SourceStatus::Continue
        })
    }
}

/// Emits the camera geometry once.
struct CameraOnce {
    camera: Option<CameraGeometry>,
    t: u64,
}

impl Source for CameraOnce {
    fn poll(&mut self, out: &mut SourceOutput) -> Result<SourceStatus, OpError> {
        if let Some(camera) = self.camera.take() {
            out.emit(0, self.t, Payload::Camera(camera));
            out.advance_to(self.t + 1);
        }
        Ok(SourceStatus::Done)
    }
}

fn path_of(ctx: &flowgrasp_engine::BuildContext) -> std::path::PathBuf {
    std::path::PathBuf::from(
        ctx.params
            .get("path")
            .and_then(|p| p.as_str())
            .unwrap_or_default(),
    )
}

/// `replay.bag_poses`: PoseStamped messages of a bag topic as a pose stream.
pub fn replay_poses_spec() -> OperatorSpec {
    OperatorSpec::source(
        "replay.bag_poses",
        "replay geometry_msgs/PoseStamped poses from a ROS 1 or ROS 2 bag",
        |ctx| {
            let reader = BagPoseReader::open(&path_of(ctx), &ctx.params)?;
            let speed = ctx
                .params
                .get("speed")
                .and_then(|v| v.as_f64())
                .unwrap_or(0.0);
            let batch = ctx
                .params
                .get("batch_poses")
                .and_then(|v| v.as_u64())
                .unwrap_or(1)
                .max(1) as usize;
            Ok(Box::new(PoseReplay {
                reader,
                pacer: Pacer::new(speed),
                batch,
                next: None,
                done: false,
            }) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new(
        "poses",
        PortKind::Poses,
        "the poses, each batch at its first pose's time",
    ))
    .param(ParamSpec::path(
        "path",
        PathRole::InputFileOrFolder,
        "bag: ROS 1 .bag, ROS 2 directory, .db3 or .mcap",
    ))
    .validate(|p: &crate::PathParam, _| {
        crate::bag_folder_problem(std::path::Path::new(&p.path))
            .into_iter()
            .collect()
    })
    .param(ParamSpec::string(
        "topic",
        "",
        "PoseStamped topic; empty = the first one",
    ))
    .param(
        ParamSpec::float(
            "speed",
            0.0,
            "0 = as fast as possible; S > 0 paces poses at S x real time",
        )
        .range(0.0, 1e6),
    )
    .param(
        ParamSpec::int(
            "batch_poses",
            1,
            "poses per batch (equal times are never split)",
        )
        .range(1.0, 1e6),
    )
    .param(OnError::param())
}

/// `replay.bag_camera`: the first CameraInfo message of a bag topic, emitted once.
pub fn replay_camera_spec() -> OperatorSpec {
    OperatorSpec::source(
        "replay.bag_camera",
        "camera geometry from the sensor_msgs/CameraInfo of a ROS 1 or ROS 2 bag, emitted once",
        |ctx| {
            let camera = read_camera(&path_of(ctx), &ctx.params)?;
            let t = ctx.params.get("t_us").and_then(|v| v.as_u64()).unwrap_or(0);
            Ok(Box::new(CameraOnce {
                camera: Some(camera),
                t,
            }) as Box<dyn Source>)
        },
    )
    .output(PortSpec::new(
        "camera",
        PortKind::Camera,
        "the camera geometry",
    ))
    .param(ParamSpec::path(
        "path",
        PathRole::InputFileOrFolder,
        "bag: ROS 1 .bag, ROS 2 directory, .db3 or .mcap",
    ))
    .validate(|p: &crate::PathParam, _| {
        crate::bag_folder_problem(std::path::Path::new(&p.path))
            .into_iter()
            .collect()
    })
    .param(ParamSpec::string(
        "topic",
        "",
        "CameraInfo topic; empty = the first one",
    ))
    .param(ParamSpec::int("t_us", 0, "time at which the geometry is emitted (µs)").min(0.0))
}
