//! UR10 Denavit-Hartenberg parameters and forward kinematics.
//!
//! Values: UR10 (CB3) from ROS-Industrial `ur_kinematics` (ur_kin.cpp), as gathered in
//! ROBOT_PROTOCOLS.md: d1 0.1273, a2 -0.612, a3 -0.5723, d4 0.163941, d5 0.1157, d6 0.0922,
//! alpha = pi/2, 0, 0, pi/2, -pi/2, 0. Standard DH: A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha).

use super::Joints;
use nalgebra::{Isometry3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;

/// One DH row: link offset d, link length a, twist alpha.
#[derive(Clone, Copy, Debug)]
pub struct DhRow {
    pub d: f64,
    pub a: f64,
    pub alpha: f64,
}

pub const UR10_DH: [DhRow; 6] = [
    DhRow {
        d: 0.1273,
        a: 0.0,
        alpha: FRAC_PI_2,
    },
    DhRow {
        d: 0.0,
        a: -0.612,
        alpha: 0.0,
    },
    DhRow {
        d: 0.0,
        a: -0.5723,
        alpha: 0.0,
    },
    DhRow {
        d: 0.163941,
        a: 0.0,
        alpha: FRAC_PI_2,
    },
    DhRow {
        d: 0.1157,
        a: 0.0,
        alpha: -FRAC_PI_2,
    },
    DhRow {
        d: 0.0922,
        a: 0.0,
        alpha: 0.0,
    },
];

/// The UR10 arm with a tool: the tool centre point is `tool` in the flange frame.
#[derive(Clone, Debug)]
pub struct Ur10 {
    pub dh: [DhRow; 6],
    /// Flange-to-TCP transform (for the Barrett hand, a translation along the flange z).
    pub tool: Isometry3<f64>,
}

impl Ur10 {
    /// A UR10 whose TCP is `tcp_z` metres along the flange axis (between the fingertips).
    pub fn with_tool_length(tcp_z: f64) -> Self {
        Ur10 {
            dh: UR10_DH,
            tool: Isometry3::translation(0.0, 0.0, tcp_z),
        }
    }

    /// The DH transform of joint `i` at angle `theta` as a 4x4 matrix.
    pub fn link_matrix(&self, i: usize, theta: f64) -> Matrix4<f64> {
        let DhRow { d, a, alpha } = self.dh[i];
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        Matrix4::new(
            ct,
            -st * ca,
            st * sa,
            a * ct, //
            st,
            ct * ca,
            -ct * sa,
            a * st, //
            0.0,
            sa,
            ca,
            d, //
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }

    /// Base-to-frame-i transforms for i = 1..6 (index 0 is frame 1).
    pub fn frames(&self, q: &Joints) -> [Matrix4<f64>; 6] {
        let mut out = [Matrix4::identity(); 6];
        let mut acc = Matrix4::identity();
        for i in 0..6 {
            acc *= self.link_matrix(i, q[i]);
            out[i] = acc;
        }
        out
    }

    /// Flange pose in the base frame.
    pub fn flange(&self, q: &Joints) -> Isometry3<f64> {
        matrix_to_isometry(&self.frames(q)[5])
    }

    /// Tool-centre-point pose in the base frame.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        self.flange(q) * self.tool
    }
}

/// Converts a rigid 4x4 matrix to an isometry (the unit quaternion re-orthonormalises the
/// rotation). Not `Rotation3::from_matrix`: its iteration starts at the identity and, for a
/// rotation near 180° from it (a tool pointing down), sometimes settled on another rotation,
/// which threw the TCP up to 0.4 m off for single ticks.
pub fn matrix_to_isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r = m.fixed_view::<3, 3>(0, 0).into_owned();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Isometry3::from_parts(
        Translation3::from(Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])),
        rotation,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_pose_matches_the_dh_chain() {
        // At q = 0 the UR arm lies stretched along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
        let arm = Ur10::with_tool_length(0.0);
        let p = arm.flange(&[0.0; 6]).translation.vector;
        assert!((p.x - (-0.612 - 0.5723)).abs() < 1e-12, "{p}");
        assert!((p.y - (-(0.163941 + 0.0922))).abs() < 1e-12, "{p}");
        assert!((p.z - (0.1273 - 0.1157)).abs() < 1e-12, "{p}");
    }
}
