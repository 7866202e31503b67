//! The paper's grasp evaluation metrics (section "Evaluation Metrics"; ALGORITHMS.md):
//! - e_gp: distance between the gripper's centre and the object's centre at the grasp pose
//!   (measured in the work plane, as the paper's visual servoing aligns in the 2-D plane and
//!   the grasp height is the hand's design; the 3-D distance is reported beside it);
//! - e_gr: angle between the gripper's closing axis and the object's short horizontal axis
//!   (the hand is turned perpendicular to the principal axis), folded to 0..90 degrees;
//! - success SS when e_gp <= L_P and e_gr <= L_R (L_P = 2 cm, L_R = 15 deg; the paper's
//!   equation swaps the 0/1 labels, the text is the intent);
//! - D_P = |P_before - P_after|, D_R = |R_before - R_after| (rotation angle between them);
//! - Q_G = 1 - D_P / (2 L_P) - D_R / (2 L_R) when both deviations are within the limits,
//!   else 0.

use nalgebra::Isometry3;
use serde::Serialize;

pub const L_P_M: f64 = 0.02;
pub const L_R_DEG: f64 = 15.0;

/// One grasp's metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GraspMetrics {
    pub t: u64,
    pub object: u32,
    pub held: bool,
    pub e_gp_cm: f64,
    pub e_gp_3d_cm: f64,
    pub e_gr_deg: f64,
    pub success: bool,
    pub d_p_cm: f64,
    pub d_r_deg: f64,
    pub q_g: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

fn yaw_of_axis(pose: &Isometry3<f64>, axis: nalgebra::Vector3<f64>) -> f64 {
    let a = pose.rotation * axis;
    a.y.atan2(a.x)
}

/// Folds an angle difference to [0, 90] degrees (a closing axis is symmetric by 180 deg).
fn fold_axis_angle(radians: f64) -> f64 {
    let d = radians.to_degrees().rem_euclid(180.0);
    if d > 90.0 { 180.0 - d } else { d }
}

/// e_gp (planar and 3-D, metres) and e_gr (degrees) of a gripper pose against an object.
pub fn grasp_errors(
    tcp: &Isometry3<f64>,
    object: &Isometry3<f64>,
    size: [f64; 3],
) -> (f64, f64, f64) {
    let d = tcp.translation.vector - object.translation.vector;
    let planar = d.xy().norm();
    // The short horizontal axis of the object: y if the x edge is the longer one.
    let short = if size[0] >= size[1] {
        nalgebra::Vector3::y()
    } else {
        nalgebra::Vector3::x()
    };
    let e_gr =
        fold_axis_angle(yaw_of_axis(tcp, nalgebra::Vector3::x()) - yaw_of_axis(object, short));
    (planar, d.norm(), e_gr)
}

pub fn success(e_gp_m: f64, e_gr_deg: f64) -> bool {
    e_gp_m <= L_P_M && e_gr_deg <= L_R_DEG
}

/// D_P (metres) and D_R (degrees) between two poses of an object.
pub fn deviation(before: &Isometry3<f64>, after: &Isometry3<f64>) -> (f64, f64) {
    let dp = (before.translation.vector - after.translation.vector).norm();
    let dr = before.rotation.angle_to(&after.rotation).to_degrees();
    (dp, dr)
}

pub fn quality(d_p_m: f64, d_r_deg: f64) -> f64 {
    if d_p_m <= L_P_M && d_r_deg <= L_R_DEG {
        1.0 - d_p_m / (2.0 * L_P_M) - d_r_deg / (2.0 * L_R_DEG)
    } else {
        0.0
    }
}

impl GraspMetrics {
    /// Metrics of a grasp at `tcp`, of an object that moved from `before` to `after`.
    #[allow(clippy::too_many_arguments)] // one value per quantity of the paper's tables
    pub fn new(
        t: u64,
        object: u32,
        tcp: &Isometry3<f64>,
        size: [f64; 3],
        before: &Isometry3<f64>,
        after: &Isometry3<f64>,
        held: bool,
        reason: Option<String>,
    ) -> Self {
        let (e_gp, e_gp_3d, e_gr) = grasp_errors(tcp, before, size);
        let (d_p, d_r) = deviation(before, after);
        GraspMetrics {
            t,
            object,
            held,
            e_gp_cm: e_gp * 100.0,
            e_gp_3d_cm: e_gp_3d * 100.0,
            e_gr_deg: e_gr,
            success: held && success(e_gp, e_gr),
            d_p_cm: d_p * 100.0,
            d_r_deg: d_r,
            q_g: if held { quality(d_p, d_r) } else { 0.0 },
            reason,
        }
    }

    pub fn to_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or(serde_json::Value::Null);
        if let Some(map) = v.as_object_mut() {
            map.insert("type".into(), "grasp".into());
        }
        v
    }
}

/// Averages over grasps, as the paper's tables report them (SS is the success rate R).
pub fn summary(grasps: &[GraspMetrics]) -> serde_json::Value {
    let n = grasps.len() as f64;
    let mean = |f: fn(&GraspMetrics) -> f64| {
        if grasps.is_empty() {
            0.0
        } else {
            grasps.iter().map(f).sum::<f64>() / n
        }
    };
    serde_json::json!({
        "type": "summary",
        "grasps": grasps.len(),
        "e_gp_cm": mean(|g| g.e_gp_cm),
        "e_gr_deg": mean(|g| g.e_gr_deg),
        "ss": mean(|g| if g.success { 1.0 } else { 0.0 }),
        "d_p_cm": mean(|g| g.d_p_cm),
        "d_r_deg": mean(|g| g.d_r_deg),
        "q_g": mean(|g| g.q_g),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn pose(x: f64, y: f64, z: f64, yaw_deg: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians()),
        )
    }

    #[test]
    fn errors_are_planar_distance_and_folded_axis_angle() {
        let object = pose(0.7, 0.0, 0.05, 0.0);
        // Closing axis along world y = the box's short axis: e_gr 0. 1.5 cm off in x.
        let tcp = pose(0.715, 0.0, 0.08, 90.0);
        let (e_gp, e_gp_3d, e_gr) = grasp_errors(&tcp, &object, [0.15, 0.10, 0.10]);
        assert!((e_gp - 0.015).abs() < 1e-12);
        assert!((e_gp_3d - 0.015f64.hypot(0.03)).abs() < 1e-12);
        assert!(e_gr < 1e-9, "{e_gr}");
        // 100 deg is the same closing axis as -80 deg: 80 deg away from y... folded: 10.
        let (_, _, e_gr) = grasp_errors(&pose(0.7, 0.0, 0.05, 100.0), &object, [0.15, 0.10, 0.10]);
        assert!((e_gr - 10.0).abs() < 1e-9, "{e_gr}");
        let (_, _, e_gr) = grasp_errors(&pose(0.7, 0.0, 0.05, 0.0), &object, [0.15, 0.10, 0.10]);
        assert!((e_gr - 90.0).abs() < 1e-9, "{e_gr}");
    }

    #[test]
    fn success_and_quality_follow_the_limits() {
        assert!(success(0.02, 15.0));
        assert!(!success(0.0201, 1.0));
        assert!(!success(0.01, 15.1));
        assert!((quality(0.01, 7.5) - 0.5).abs() < 1e-12);
        assert_eq!(quality(0.0, 0.0), 1.0);
        assert_eq!(quality(0.021, 0.0), 0.0);
        assert_eq!(quality(0.0, 16.0), 0.0);
        // The paper's model-free figure: D_P 1.375 cm, D_R 1.679 deg gives 0.60 per grasp.
        assert!((quality(0.01375, 1.679) - (1.0 - 0.34375 - 0.05597)).abs() < 1e-4);
    }

    #[test]
    fn deviation_and_summary() {
        let (dp, dr) = deviation(&pose(0.7, 0.0, 0.05, 10.0), &pose(0.7, 0.01, 0.05, 4.0));
        assert!((dp - 0.01).abs() < 1e-12 && (dr - 6.0).abs() < 1e-9);
        let g = GraspMetrics::new(
            5,
            1,
            &pose(0.7, 0.0, 0.05, 90.0),
            [0.15, 0.1, 0.1],
            &pose(0.7, 0.0, 0.05, 0.0),
            &pose(0.7, 0.01, 0.05, 0.0),
            true,
            None,
        );
        assert!(g.success && (g.q_g - 0.75).abs() < 1e-9);
        let s = summary(&[
            g.clone(),
            GraspMetrics {
                success: false,
                q_g: 0.25,
                ..g
            },
        ]);
        assert_eq!(s["ss"], 0.5);
        assert_eq!(s["q_g"], 0.5);
        assert_eq!(s["grasps"], 2);
    }
}
