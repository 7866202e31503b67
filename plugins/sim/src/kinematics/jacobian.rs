//! The geometric Jacobian at the tool centre point, and resolved-rate inversion (base-frame
//! twist to joint velocities) used by `speedl` and `movel`.

use super::Joints;
use super::dh::Ur10;
use nalgebra::{Matrix6, Vector3, Vector6};

impl Ur10 {
    /// 6x6 Jacobian: rows vx vy vz wx wy wz of the TCP in the base frame, columns joints.
    pub fn jacobian(&self, q: &Joints) -> Matrix6<f64> {
        let frames = self.frames(q);
        let tcp = (frames[5] * self.tool.to_homogeneous())
            .fixed_view::<3, 1>(0, 3)
            .into_owned();
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            // Joint i rotates about z of frame i-1 (frame 0 is the base).
            let (z, o) = if i == 0 {
                (Vector3::z(), Vector3::zeros())
            } else {
                let m = &frames[i - 1];
                (
                    m.fixed_view::<3, 1>(0, 2).into_owned(),
                    m.fixed_view::<3, 1>(0, 3).into_owned(),
                )
            };
            let linear = z.cross(&(tcp - o));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&linear);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&z);
        }
        j
    }

    /// Joint velocities that realise a TCP twist, by damped least squares so that the arm
    /// slows down near singularities instead of producing unbounded speeds.
    pub fn joint_velocities(&self, q: &Joints, twist: &[f64; 6]) -> Joints {
        let j = self.jacobian(q);
        let v = Vector6::from_column_slice(twist);
        let damping = 1e-4;
        let jjt = j * j.transpose() + Matrix6::identity() * damping;
        let qd = match jjt.cholesky() {
            Some(ch) => j.transpose() * ch.solve(&v),
            None => Vector6::zeros(),
        };
        std::array::from_fn(|i| qd[i])
    }

    /// TCP twist produced by joint velocities.
    pub fn twist(&self, q: &Joints, qd: &Joints) -> [f64; 6] {
        let v = self.jacobian(q) * Vector6::from_column_slice(qd);
        std::array::from_fn(|i| v[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = Ur10::with_tool_length(0.2);
        let q = [0.2, -1.3, 1.5, -1.8, -1.57, 0.3];
        let j = arm.jacobian(&q);
        let h = 1e-6;
        for i in 0..6 {
            let mut q2 = q;
            q2[i] += h;
            let dp = (arm.fk(&q2).translation.vector - arm.fk(&q).translation.vector) / h;
            for r in 0..3 {
                assert!(
                    (dp[r] - j[(r, i)]).abs() < 1e-5,
                    "joint {i} row {r}: {} vs {}",
                    dp[r],
                    j[(r, i)]
                );
            }
        }
    }

    #[test]
    fn resolved_rate_reproduces_the_twist() {
        let arm = Ur10::with_tool_length(0.2);
        let q = [0.2, -1.3, 1.5, -1.8, -1.57, 0.3];
        let twist = [0.1, -0.05, 0.02, 0.0, 0.0, 0.3];
        let qd = arm.joint_velocities(&q, &twist);
        let back = arm.twist(&q, &qd);
        for i in 0..6 {
            assert!((back[i] - twist[i]).abs() < 1e-3, "{back:?}");
        }
    }
}
