//! Forward and inverse kinematics of a 6-joint arm from its standard DH table, for PBVS
//! ("the desired joint angles are found using an inverse kinematic approach", as the paper
//! does with KDL). The defaults are the UR10 (ROS-Industrial ur_kinematics values) with the
//! Barrett hand's 0.25 m flange-to-fingertip-centre tool length; a graph can change them.

use flowgrasp_engine::payload::Pose;
use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

pub type Joints = [f64; 6];

/// One DH row: offset d, length a, twist alpha (A = Rz(theta) Tz(d) Tx(a) Rx(alpha)).
#[derive(Clone, Copy, Debug)]
pub struct Dh {
    pub d: f64,
    pub a: f64,
    pub alpha: f64,
}

#[derive(Clone, Debug)]
pub struct Arm {
    pub dh: [Dh; 6],
    pub tool_length: f64,
}

impl Arm {
    /// UR10 (CB3) DH values, ur_kinematics (ur_kin.cpp).
    pub fn ur10(tool_length: f64) -> Arm {
        use std::f64::consts::FRAC_PI_2 as H;
        let row = |d, a, alpha| Dh { d, a, alpha };
        Arm {
            dh: [
                row(0.1273, 0.0, H),
                row(0.0, -0.612, 0.0),
                row(0.0, -0.5723, 0.0),
                row(0.163941, 0.0, H),
                row(0.1157, 0.0, -H),
                row(0.0922, 0.0, 0.0),
            ],
            tool_length,
        }
    }

    pub fn fk(&self, q: &Joints) -> Pose {
        let mut t = Pose::identity();
        for (row, &theta) in self.dh.iter().zip(q) {
            let a = Pose::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
            ) * Pose::translation(row.a, 0.0, row.d)
                * Pose::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), row.alpha),
                );
            t *= a;
        }
        t * Pose::translation(0.0, 0.0, self.tool_length)
    }

    /// Pose error (translation, rotation vector) from `from` to `to`, base frame.
    pub fn pose_error(from: &Pose, to: &Pose) -> Vector6<f64> {
        let dp = to.translation.vector - from.translation.vector;
        let dr = (to.rotation * from.rotation.inverse()).scaled_axis();
        Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
    }

    /// Numerical Jacobian of the pose error at `q` (columns: joints).
    fn jacobian(&self, q: &Joints) -> Matrix6<f64> {
        let p0 = self.fk(q);
        let h = 1e-6;
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let mut qh = *q;
            qh[i] += h;
            let col = Self::pose_error(&p0, &self.fk(&qh)) / h;
            j.set_column(i, &col);
        }
        j
    }

    /// Joints reaching `target`, by damped least squares from `seed` (the current joints,
    /// so the solution is the nearby configuration). Error when it does not converge.
    pub fn ik(&self, target: &Pose, seed: &Joints) -> Result<Joints, String> {
        let mut q = *seed;
        for _ in 0..200 {
            let e = Self::pose_error(&self.fk(&q), target);
            if e.fixed_rows::<3>(0).norm() < 1e-6 && e.fixed_rows::<3>(3).norm() < 1e-6 {
                return Ok(q);
            }
            let j = self.jacobian(&q);
            let lambda = 1e-4;
            let jjt = j * j.transpose() + Matrix6::identity() * lambda;
            let Some(ch) = jjt.cholesky() else {
                return Err("IK: singular Jacobian".into());
            };
            let mut dq = j.transpose() * ch.solve(&e);
            let n = dq.norm();
            if n > 0.3 {
                dq *= 0.3 / n;
            }
            for i in 0..6 {
                q[i] += dq[i];
            }
            if q.iter().any(|v| !v.is_finite()) {
                return Err("IK diverged".into());
            }
        }
        Err(format!(
            "IK did not converge to ({:.3}, {:.3}, {:.3})",
            target.translation.x, target.translation.y, target.translation.z
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::geometry::tcp_down;

    #[test]
    fn ik_inverts_fk_near_the_seed() {
        let arm = Arm::ur10(0.25);
        let seed = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0];
        let start = arm.fk(&seed);
        assert!(start.translation.z.is_finite());
        let target = tcp_down(0.7, 0.1, 0.3, 0.4);
        let q = arm.ik(&target, &seed).expect("reachable");
        let e = Arm::pose_error(&arm.fk(&q), &target);
        assert!(e.norm() < 1e-5, "{e}");
        assert!(arm.ik(&tcp_down(3.0, 0.0, 0.3, 0.0), &seed).is_err());
    }
}
