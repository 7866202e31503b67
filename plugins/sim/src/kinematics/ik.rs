//! Analytic inverse kinematics of the UR arm: up to 8 solutions (shoulder left/right, wrist
//! up/down, elbow up/down).
//!
//! The closed form follows the structure described by K. P. Hawkins, "Analytic Inverse
//! Kinematics for the Universal Robots UR-5/UR-10 Arms" (2013), and ur_kin.cpp `inverse`:
//! theta1 from the wrist centre, theta5 and theta6 from the flange axes seen along the
//! shoulder axis, then a planar 2R problem for theta2, theta3 and the sum theta2+3+4.

use super::Joints;
use super::dh::Ur10;
use nalgebra::{Isometry3, Matrix4};
use std::f64::consts::PI;

/// Why a pose has no inverse kinematics solution.
#[derive(Clone, Debug, PartialEq)]
pub enum IkError {
    /// The pose is out of reach (or inside the unreachable cylinder around the base).
    Unreachable(String),
    /// Solutions exist but every one violates a joint limit.
    OutsideJointLimits,
}

impl std::fmt::Display for IkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            IkError::Unreachable(why) => write!(f, "pose unreachable: {why}"),
            IkError::OutsideJointLimits => f.write_str("every IK solution violates a joint limit"),
        }
    }
}

/// Numerical slack for acos/asin arguments that rounding pushes just past +-1.
const SLACK: f64 = 1e-10;

fn clamp_unit(x: f64, what: &str) -> Result<f64, IkError> {
    if x.abs() > 1.0 + SLACK {
        return Err(IkError::Unreachable(format!("{what} (|{x:.6}| > 1)")));
    }
    Ok(x.clamp(-1.0, 1.0))
}

/// Wraps an angle to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let mut x = a.rem_euclid(2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    }
    x
}

impl Ur10 {
    /// All IK solutions for a flange pose, angles wrapped to (-pi, pi]. `q6_hint` is used for
    /// the free wrist-3 angle at the wrist singularity (sin theta5 = 0).
    pub fn ik_flange(&self, flange: &Isometry3<f64>, q6_hint: f64) -> Result<Vec<Joints>, IkError> {
        let t = flange.to_homogeneous();
        let [r1, r2, r3, r4, r5, r6] = self.dh;
        let (d1, a2, a3, d4, d5, d6) = (r1.d, r2.a, r3.a, r4.d, r5.d, r6.d);
        let _ = d1;
        let p = t.fixed_view::<3, 1>(0, 3).into_owned();
        let z6 = t.fixed_view::<3, 1>(0, 2).into_owned();
        // Wrist centre (origin of frame 5): back from the flange along its z axis.
        let p05 = p - d6 * z6;
        let rho = p05.x.hypot(p05.y);
        if rho < d4 {
            return Err(IkError::Unreachable(format!(
                "wrist centre {:.3} m from the base axis, closer than d4 = {d4}",
                rho
            )));
        }
        let phi = p05.y.atan2(p05.x);
        let offset = clamp_unit(d4 / rho, "shoulder offset")?.asin();
        let mut out = Vec::with_capacity(8);
        let mut last_err = None;
        for theta1 in [phi + offset, phi + PI - offset] {
            let (s1, c1) = theta1.sin_cos();
            // Flange z-offset along the shoulder axis fixes theta5.
            let c5 = match clamp_unit((p.x * s1 - p.y * c1 - d4) / d6, "wrist 2") {
                Ok(c) => c,
                Err(e) => {
                    last_err = Some(e);
                    continue;
                }
            };
            for theta5 in [c5.acos(), -c5.acos()] {
                let s5 = theta5.sin();
                // x6 and y6 seen along the shoulder axis z1 = (s1, -c1, 0) give theta6.
                let theta6 = if s5.abs() < 1e-12 {
                    q6_hint
                } else {
                    let num = -t[(0, 1)] * s1 + t[(1, 1)] * c1;
                    let den = t[(0, 0)] * s1 - t[(1, 0)] * c1;
                    (num / s5).atan2(den / s5)
                };
                // Frame 1 to frame 4: the planar part of the chain.
                let a1 = self.link_matrix(0, theta1);
                let a5 = self.link_matrix(4, theta5);
                let a6 = self.link_matrix(5, theta6);
                let t14 = invert(&a1) * t * invert(&a6) * invert(&a5);
                let (x, y) = (t14[(0, 3)], t14[(1, 3)]);
                let c3 = match clamp_unit(
                    (x * x + y * y - a2 * a2 - a3 * a3) / (2.0 * a2 * a3),
                    "elbow",
                ) {
                    Ok(c) => c,
                    Err(e) => {
                        last_err = Some(e);
                        continue;
                    }
                };
                for theta3 in [c3.acos(), -c3.acos()] {
                    let (s3, c3) = theta3.sin_cos();
                    let theta2 = y.atan2(x) - (a3 * s3).atan2(a2 + a3 * c3);
                    let theta234 = t14[(1, 0)].atan2(t14[(0, 0)]);
                    let theta4 = theta234 - theta2 - theta3;
                    let _ = d5;
                    out.push([theta1, theta2, theta3, theta4, theta5, theta6].map(wrap));
                }
            }
        }
        if out.is_empty() {
            return Err(last_err.unwrap_or_else(|| IkError::Unreachable("no solution".into())));
        }
        Ok(out)
    }

    /// All IK solutions for a TCP pose.
    pub fn ik(&self, tcp: &Isometry3<f64>, q6_hint: f64) -> Result<Vec<Joints>, IkError> {
        self.ik_flange(&(tcp * self.tool.inverse()), q6_hint)
    }
}

fn invert(m: &Matrix4<f64>) -> Matrix4<f64> {
    // Rigid transforms: R^T and -R^T p (exact, no general inverse needed).
    let r = m.fixed_view::<3, 3>(0, 0).transpose();
    let p = -(r * m.fixed_view::<3, 1>(0, 3));
    let mut out = Matrix4::identity();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    out.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;
    use rand::RngExt;

    fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
        let dp = (a.translation.vector - b.translation.vector).norm();
        let dr = a.rotation.angle_to(&b.rotation);
        dp.max(dr)
    }

    #[test]
    fn fk_of_every_ik_solution_round_trips_to_1e9() {
        let arm = Ur10::with_tool_length(0.2);
        let mut rng = stream(1, "ik-test");
        let mut checked = 0;
        for _ in 0..500 {
            // Random joints give a reachable pose by construction.
            let q: Joints = std::array::from_fn(|_| rng.random_range(-PI..PI));
            let pose = arm.fk(&q);
            let Ok(solutions) = arm.ik(&pose, q[5]) else {
                panic!("no IK for FK of {q:?}")
            };
            assert!(!solutions.is_empty());
            // The generating joints must be among the solutions (up to 2 pi).
            let found = solutions.iter().any(|s| {
                s.iter()
                    .zip(q.iter())
                    .all(|(a, b)| wrap(a - b).abs() < 1e-7)
            });
            assert!(found, "solutions {solutions:?} miss {q:?}");
            for s in &solutions {
                let err = pose_error(&arm.fk(s), &pose);
                assert!(err < 1e-9, "round trip error {err:e} for {s:?}");
                checked += 1;
            }
        }
        assert!(checked >= 500 * 4, "too few solutions checked: {checked}");
    }

    #[test]
    fn generic_pose_has_eight_solutions() {
        let arm = Ur10::with_tool_length(0.2);
        let q = [0.3, -1.2, 1.4, -1.7, -1.5, 0.4];
        let solutions = arm.ik(&arm.fk(&q), 0.0).expect("reachable");
        assert_eq!(solutions.len(), 8);
    }

    #[test]
    fn far_pose_is_unreachable() {
        let arm = Ur10::with_tool_length(0.2);
        let far = Isometry3::translation(2.5, 0.0, 0.5);
        assert!(matches!(arm.ik(&far, 0.0), Err(IkError::Unreachable(_))));
    }
}
