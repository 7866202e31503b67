//! UR poses: position in metres and orientation as a rotation vector (axis times angle,
//! angle in [0, pi]), the form of `actual_TCP_pose`, `movel`'s `p[...]` and the registers.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

pub fn to_isometry(pose: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(pose[0], pose[1], pose[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(pose[3], pose[4], pose[5])),
    )
}

pub fn from_isometry(iso: &Isometry3<f64>) -> [f64; 6] {
    let p = iso.translation.vector;
    let r = iso.rotation.scaled_axis();
    [p.x, p.y, p.z, r.x, r.y, r.z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_keeps_the_angle_in_zero_to_pi() {
        // TCP pointing down: half a turn about x.
        let down = [0.7, 0.08, 0.5, std::f64::consts::PI, 0.0, 0.0];
        let back = from_isometry(&to_isometry(&down));
        for i in 0..6 {
            assert!((back[i] - down[i]).abs() < 1e-12, "{back:?}");
        }
        let iso = to_isometry(&[0.1, 0.2, 0.3, 0.0, 0.0, 0.5]);
        assert!((iso.rotation.angle() - 0.5).abs() < 1e-12);
        assert_eq!(iso.translation.vector, Vector3::new(0.1, 0.2, 0.3));
    }
}
