//! `register.inexact_model`: pose, size and residual of each object cluster from the paper's
//! inexact-model registration (Umeyama similarity inside ICP against a unit cube). Clusters
//! of at most 8 points are corner sets (`icp`); denser ones, what EMVS reconstructs of the
//! edges of a box's top face, are fitted against the model's top-face outline (`outline`).

pub mod icp;
pub mod outline;
pub mod umeyama;

use flowgrasp_engine::payload::{ObjectEstimate, Pose};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
pub use icp::{Registration, RegistrationConfig, RegistrationError, register};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
pub use outline::{OutlineConfig, register_outline};
use serde::Deserialize;

#[derive(Deserialize)]
struct Params {
    max_iterations: usize,
    planar_tolerance: f64,
    up: String,
    refine_box: bool,
    top_band: f64,
    support_z: f64,
}

fn up_axis(name: &str) -> Result<Vector3<f64>, OpError> {
    Ok(match name {
        "z" => Vector3::z(),
        "-z" => -Vector3::z(),
        "y" => Vector3::y(),
        "-y" => -Vector3::y(),
        "x" => Vector3::x(),
        "-x" => -Vector3::x(),
        "none" => Vector3::zeros(),
        other => {
            return Err(OpError::new(format!(
                "register.inexact_model: unknown up axis '{other}'"
            )));
        }
    })
}

/// The object estimate of a registration, with id `id`.
pub fn estimate(id: u32, r: &Registration) -> ObjectEstimate {
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        orthonormal(r.rotation),
    ));
    ObjectEstimate {
        id,
        pose: Pose::from_parts(Translation3::from(r.centre), rotation),
        size: [r.size.x, r.size.y, r.size.z],
        residual: r.residual,
    }
}

/// The nearest rotation (guards against drift in the product of SVD factors).
fn orthonormal(m: Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(v_t)) => {
            let r = u * v_t;
            if r.determinant() < 0.0 {
                u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)) * v_t
            } else {
                r
            }
        }
        _ => Matrix3::identity(),
    }
}

/// The outline fit for dense clusters (more points than the model's 8 corners) when an up
/// axis is given, else (or when it fails) the corner ICP.
pub fn register_cluster(
    points: &[Vector3<f64>],
    config: &RegistrationConfig,
    outline: &OutlineConfig,
) -> Result<Registration, RegistrationError> {
    if points.len() > 8 && outline.up.norm_squared() > 0.0 {
        if let Some(r) = register_outline(points, outline) {
            return Ok(r);
        }
    }
    register(points, config)
}

struct RegistrationOperator {
    config: RegistrationConfig,
    outline: OutlineConfig,
    /// Clusters seen at the current time, for their ids (1, 2, ... in arrival order).
    time: Option<u64>,
    count: u32,
}

impl Operator for RegistrationOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::PointCloud(cloud) = data else {
            return Err(OpError::unexpected_input(
                "register.inexact_model",
                input,
                data.kind(),
            ));
        };
        if self.time != Some(time) {
            self.time = Some(time);
            self.count = 0;
        }
        self.count += 1;
        let points: Vec<Vector3<f64>> = cloud
            .points
            .iter()
            .map(|p| Vector3::new(p[0], p[1], p[2]))
            .collect();
        // Degenerate clusters (fewer than 3 points, collinear) have no pose: they are skipped.
        if let Ok(r) = register_cluster(&points, &self.config, &self.outline) {
            out.emit(0, time, Payload::Objects(vec![estimate(self.count, &r)]));
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    let p: Params = ctx.params()?;
    let config = RegistrationConfig {
        max_iterations: p.max_iterations,
        planar_tolerance: p.planar_tolerance,
        up: up_axis(&p.up)?,
        refine_box: p.refine_box,
    };
    let outline = OutlineConfig {
        up: config.up,
        band: p.top_band,
        support: p.support_z,
        max_iterations: p.max_iterations,
    };
    Ok(Box::new(RegistrationOperator {
        config,
        outline,
        time: None,
        count: 0,
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator(
        "register.inexact_model",
        "Object pose and size from a cluster of corner points: Umeyama similarity in ICP against a unit cube, seeded from principal axes",
        build,
    )
    .input(PortSpec::new("clusters", PortKind::PointCloud, "one object's corner points per cloud (from cloud.cluster)"))
    .output(PortSpec::new("objects", PortKind::Objects, "centre, orientation, size and residual; ids 1, 2, ... per time in arrival order; degenerate clusters are skipped"))
    .param(ParamSpec::int("max_iterations", 30, "ICP iterations per seed").range(1.0, 1000.0))
    .param(ParamSpec::float("planar_tolerance", 0.005, "a cluster thinner than this (RMS, metres) is the object's top face").range(0.0, 1.0))
    .param(ParamSpec::choice("up", &["z", "-z", "y", "-y", "x", "-x", "none"], "z", "world up: a single visible face is the top of the object"))
    .param(ParamSpec::bool("refine_box", true, "fit one size per axis after the cube fit (objects are boxes)"))
    .param(ParamSpec::float("top_band", 0.05, "dense clusters: the densest slab of heights this thick is the top face, metres").range(0.001, 1.0))
    .param(ParamSpec::float("support_z", 0.0, "dense clusters: height of the work plane the objects stand on (their unseen bottom), metres").range(-10.0, 10.0))
    .exchange(Exchange::Single)
    .ordered()
}

#[cfg(test)]
mod tests;
