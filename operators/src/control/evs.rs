//! `control.evs`: event-based visual servoing with velocity control (the paper's section
//! "Visual Servoing", Fig. "Velocity control principle of EVS"): first a translational
//! (forward + lateral) correction that drives the image-plane error of the target's robust
//! centroid below a threshold, then an angular correction that turns the hand until the
//! angle error is near 0. Speeds are scaled by the depth of the target, so the gain is a
//! rate (1/s) whatever the height. Output: UR `speedl` twists (TcpVelocity commands).

use super::geometry::{finite_or_zero, wrap_pi};
use flowgrasp_engine::payload::{ArmCommand, Command, Pose, RobotState};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{
    BuildContext, CameraGeometry, Intrinsics, OpError, Operator, Output, Payload, PortKind,
};
use serde::Deserialize;

/// Gains and thresholds of the servo loop.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct EvsConfig {
    /// Translational gain, 1/s: the camera moves at gain x the metric error.
    pub gain: f64,
    /// Largest translational speed commanded, m/s.
    pub max_speed: f64,
    /// Image-plane error under which the translational correction is done, pixels.
    pub threshold_px: f64,
    /// Angular gain, 1/s.
    pub rot_gain: f64,
    /// Largest angular speed commanded, rad/s.
    pub max_rot_speed: f64,
    /// Angle error under which the angular correction is done, degrees.
    pub rot_threshold_deg: f64,
    /// Consecutive measurements inside the threshold before a stage counts as done.
    pub settle: u32,
}

impl Default for EvsConfig {
    fn default() -> Self {
        EvsConfig {
            gain: 1.2,
            max_speed: 0.08,
            threshold_px: 3.0,
            rot_gain: 1.5,
            max_rot_speed: 0.5,
            rot_threshold_deg: 0.5,
            settle: 3,
        }
    }
}

/// Where the servo loop is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvsStage {
    Translate,
    Rotate,
    Aligned,
}

/// One measurement: the target's pixel, its depth, the camera and TCP poses, and the TCP yaw
/// wanted by the grasp plan (None: no angular correction).
#[derive(Clone, Copy, Debug)]
pub struct Measurement {
    pub pixel: [f64; 2],
    pub depth: f64,
    pub cam: Pose,
    pub tcp: Pose,
    pub desired_yaw: Option<f64>,
}

#[derive(Clone, Debug)]
pub struct EvsCore {
    pub config: EvsConfig,
    stage: EvsStage,
    settled: u32,
}

impl EvsCore {
    pub fn new(config: EvsConfig) -> Self {
        EvsCore {
            config,
            stage: EvsStage::Translate,
            settled: 0,
        }
    }

    pub fn stage(&self) -> EvsStage {
        self.stage
    }

    pub fn reset(&mut self) {
        self.stage = EvsStage::Translate;
        self.settled = 0;
    }

    /// Image-plane error of the target, pixels (target minus principal point).
    pub fn error_px(k: &Intrinsics, pixel: [f64; 2]) -> [f64; 2] {
        [pixel[0] - k.cx, pixel[1] - k.cy]
    }

    /// The base-frame twist for this measurement (zero once aligned).
    pub fn step(&mut self, k: &Intrinsics, m: &Measurement) -> [f64; 6] {
        let c = self.config;
        let [ex, ey] = Self::error_px(k, m.pixel);
        let depth = if m.depth.is_finite() && m.depth > 0.01 {
            m.depth
        } else {
            0.5
        };
        // Metric error in the camera frame; move the camera towards the target, in the plane.
        let d_cam = nalgebra::Vector3::new(ex * depth / k.fx, ey * depth / k.fy, 0.0);
        let mut v = m.cam.rotation * (d_cam * c.gain);
        v.z = 0.0;
        let norm = v.norm();
        if norm > c.max_speed {
            v *= c.max_speed / norm;
        }
        let centred = ex.hypot(ey) <= c.threshold_px;
        let yaw_err = m
            .desired_yaw
            .map(|want| wrap_pi(want - super::geometry::tool_x_yaw(&m.tcp)));
        let turned = yaw_err.is_none_or(|e| e.abs().to_degrees() <= c.rot_threshold_deg);
        let mut w = 0.0;
        match self.stage {
            EvsStage::Translate => {
                self.settled = if centred { self.settled + 1 } else { 0 };
                if self.settled >= c.settle {
                    self.stage = if turned {
                        EvsStage::Aligned
                    } else {
                        EvsStage::Rotate
                    };
                    self.settled = 0;
                }
            }
            EvsStage::Rotate => {
                let e = yaw_err.unwrap_or(0.0);
                w = (c.rot_gain * e).clamp(-c.max_rot_speed, c.max_rot_speed);
                self.settled = if centred && turned {
                    self.settled + 1
                } else {
                    0
                };
                if self.settled >= c.settle {
                    self.stage = EvsStage::Aligned;
                }
            }
            EvsStage::Aligned => {}
        }
        if self.stage == EvsStage::Aligned {
            return [0.0; 6];
        }
        // Turn about the camera's optical axis, so the target stays where it is in the image.
        let r = m.tcp.translation.vector - m.cam.translation.vector;
        let twist = [v.x - w * r.y, v.y + w * r.x, 0.0, 0.0, 0.0, w];
        finite_or_zero(twist)
    }
}

/// A `speedl` command holding `twist` for a little longer than a control period, so that the
/// arm stops by itself when the commands stop.
pub fn speedl(t: u64, twist: [f64; 6], hold_s: f64) -> Command {
    Command::Arm {
        t,
        command: ArmCommand::TcpVelocity {
            twist: finite_or_zero(twist),
            acceleration: 1.0,
            duration_s: hold_s,
        },
    }
}

const IN_TARGET: usize = 0;
const IN_STATE: usize = 1;
const IN_CAMERA: usize = 2;

#[derive(Deserialize)]
struct Params {
    /// evs_params(): EvsConfig's fields.
    #[serde(flatten)]
    servo: EvsConfig,
    depth_m: f64,
    hold_s: f64,
}

/// The standalone operator: servo on the first cluster of each `target` batch (for example
/// the robust centroid of `corners.eharris`), with the desired yaw from its orientation.
struct EvsOperator {
    core: EvsCore,
    camera: Option<CameraGeometry>,
    tcp: Option<Pose>,
    depth: f64,
    hold_s: f64,
    last_stage: Option<EvsStage>,
}

impl Operator for EvsOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        match (input, data) {
            (IN_CAMERA, Payload::Camera(c)) => self.camera = Some(c),
            (IN_STATE, Payload::RobotState(s)) => {
                self.tcp = s.last().map(|s: &RobotState| s.tcp_pose).or(self.tcp)
            }
            (IN_TARGET, Payload::Clusters(clusters)) => {
                let (Some(camera), Some(tcp), Some(target)) =
                    (&self.camera, self.tcp, clusters.first())
                else {
                    return Ok(());
                };
                let cam = super::geometry::camera_pose(camera, &tcp);
                let desired_yaw = target.orientation_deg.filter(|a| a.is_finite()).map(|a| {
                    let axis = super::geometry::image_angle_to_world_yaw(&cam, a.to_radians());
                    super::barrett::closing_yaw(axis, super::geometry::tool_x_yaw(&tcp))
                });
                let m = Measurement {
                    pixel: target.centroid,
                    depth: self.depth,
                    cam,
                    tcp,
                    desired_yaw,
                };
                let twist = self.core.step(&camera.intrinsics, &m);
                out.emit(
                    0,
                    time,
                    Payload::Commands(vec![speedl(time, twist, self.hold_s)]),
                );
                let stage = self.core.stage();
                if self.last_stage != Some(stage) {
                    self.last_stage = Some(stage);
                    let rec = serde_json::json!({"type": "evs", "t": time, "stage": format!("{stage:?}")});
                    out.emit(1, time, Payload::Records(vec![rec.into()]));
                }
            }
            (_, other) => {
                return Err(OpError::unexpected_input(
                    "control.evs",
                    input,
                    other.kind(),
                ));
            }
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    Ok(Box::new(EvsOperator {
        core: EvsCore::new(p.servo),
        camera: None,
        tcp: None,
        depth: p.depth_m,
        hold_s: p.hold_s,
        last_stage: None,
    }))
}

/// The servo parameters, shared with `task.sequencer`.
pub fn evs_params() -> Vec<ParamSpec> {
    let d = EvsConfig::default();
    vec![
        ParamSpec::float("gain", d.gain, "translational gain, 1/s").range(0.01, 20.0),
        ParamSpec::float(
            "max_speed",
            d.max_speed,
            "largest servo speed, m/s (UR10 limit 1 m/s)",
        )
        .range(0.001, 1.0),
        ParamSpec::float(
            "threshold_px",
            d.threshold_px,
            "image-plane error ending the translational correction, pixels",
        )
        .range(0.1, 100.0),
        ParamSpec::float("rot_gain", d.rot_gain, "angular gain, 1/s").range(0.01, 20.0),
        ParamSpec::float(
            "max_rot_speed",
            d.max_rot_speed,
            "largest servo angular speed, rad/s",
        )
        .range(0.01, 3.0),
        ParamSpec::float(
            "rot_threshold_deg",
            d.rot_threshold_deg,
            "angle error ending the angular correction, degrees",
        )
        .range(0.01, 45.0),
        ParamSpec::int(
            "settle",
            d.settle as i64,
            "consecutive measurements inside a threshold before a stage is done",
        )
        .range(1.0, 1000.0),
    ]
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator("control.evs", "Event-based visual servoing: translational then angular velocity correction on the target's image-plane error (speedl twists)", build)
        .input(PortSpec::new("target", PortKind::Clusters, "the target's robust centroid (first cluster), orientation_deg optional"))
        .input(PortSpec::new("robot_state", PortKind::RobotState, "TCP pose"))
        .input(PortSpec::new("camera", PortKind::Camera, "camera geometry with the hand-eye transform"))
        .output(PortSpec::new("commands", PortKind::Commands, "TcpVelocity commands"))
        .output(PortSpec::new("status", PortKind::Records, "servo stage changes"))
        .params(evs_params())
        .param(ParamSpec::float("depth_m", 0.5, "depth of the target from the camera, metres").range(0.01, 10.0))
        .param(ParamSpec::float("hold_s", 0.05, "each twist is held this long unless renewed, s").range(0.002, 10.0))
        .exchange(Exchange::Single)
        .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::geometry::{camera_pose, tcp_down};

    fn camera() -> CameraGeometry {
        let mut c = CameraGeometry::davis346_ideal();
        c.hand_eye = Some(Pose::translation(0.0, 0.08, -0.15));
        c
    }

    /// Simulates the loop with a point target on the table: the camera converges over it.
    #[test]
    fn translation_then_rotation_converges_over_the_target() {
        let cam_geo = camera();
        let k = cam_geo.intrinsics;
        let target = nalgebra::Point3::new(0.75, -0.02, 0.1);
        let mut tcp = tcp_down(0.7, 0.0, 0.45, 0.0);
        let mut core = EvsCore::new(EvsConfig::default());
        let dt = 0.01;
        for _ in 0..3000 {
            let cam = camera_pose(&cam_geo, &tcp);
            let p = cam.inverse() * target;
            let px = k.project(&p).expect("in front");
            let m = Measurement {
                pixel: [px.x, px.y],
                depth: p.z,
                cam,
                tcp,
                desired_yaw: Some(0.4),
            };
            let tw = core.step(&k, &m);
            if core.stage() == EvsStage::Aligned {
                break;
            }
            assert!(tw.iter().all(|v| v.is_finite()));
            assert!(tw[0].hypot(tw[1]) <= 0.08 + 0.5 * 0.2);
            // Integrate the twist at the TCP (base frame).
            let rot =
                nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), tw[5] * dt);
            tcp = Pose::from_parts(
                nalgebra::Translation3::from(
                    tcp.translation.vector + nalgebra::Vector3::new(tw[0], tw[1], tw[2]) * dt,
                ),
                rot * tcp.rotation,
            );
        }
        assert_eq!(core.stage(), EvsStage::Aligned);
        let cam = camera_pose(&cam_geo, &tcp);
        let p = cam.inverse() * target;
        assert!(p.x.hypot(p.y) < 0.004, "camera axis {p} off the target");
        assert!(
            (crate::control::geometry::tool_x_yaw(&tcp) - 0.4).abs() < 0.5f64.to_radians() + 1e-3
        );
    }

    #[test]
    fn bad_depth_gives_finite_bounded_twists() {
        let k = camera().intrinsics;
        let tcp = tcp_down(0.7, 0.0, 0.45, 0.0);
        let m = Measurement {
            pixel: [0.0, 0.0],
            depth: f64::NAN,
            cam: camera_pose(&camera(), &tcp),
            tcp,
            desired_yaw: None,
        };
        let tw = EvsCore::new(EvsConfig::default()).step(&k, &m);
        assert!(tw.iter().all(|v| v.is_finite()) && tw[0].hypot(tw[1]) <= 0.08 + 1e-12);
    }
}
