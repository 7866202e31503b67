//! Small geometric helpers shared by the control operators: pixels to world rays through the
//! eye-in-hand camera, yaw angles of poses, folding of axis angles.

use flowgrasp_engine::CameraGeometry;
use flowgrasp_engine::payload::Pose;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

/// Camera-to-world pose from the TCP pose and the (nominal) hand-eye transform.
pub fn camera_pose(camera: &CameraGeometry, tcp: &Pose) -> Pose {
    tcp * camera.hand_eye.unwrap_or_else(Pose::identity)
}

/// The world point seen at pixel (u, v) at depth `z` along the camera's optical axis.
pub fn pixel_to_world(camera: &CameraGeometry, cam: &Pose, u: f64, v: f64, z: f64) -> Point3<f64> {
    let ray = camera.intrinsics.back_project(u, v) * z;
    cam * Point3::from(ray)
}

/// Intersects the ray of pixel (u, v) with the horizontal plane at height `h` (world z).
/// `None` when the ray does not point down at the plane.
pub fn pixel_on_plane(
    camera: &CameraGeometry,
    cam: &Pose,
    u: f64,
    v: f64,
    h: f64,
) -> Option<Point3<f64>> {
    let dir = cam.rotation * camera.intrinsics.back_project(u, v);
    let origin = cam.translation.vector;
    if dir.z > -1e-9 {
        return None;
    }
    let s = (h - origin.z) / dir.z;
    (s > 0.0).then(|| Point3::from(origin + dir * s))
}

/// World yaw (radians) of a direction given as an angle in the image plane (pixels, x right,
/// y down), seen by a camera at `cam`.
pub fn image_angle_to_world_yaw(cam: &Pose, image_rad: f64) -> f64 {
    let d = cam.rotation * Vector3::new(image_rad.cos(), image_rad.sin(), 0.0);
    d.y.atan2(d.x)
}

/// Yaw (radians) of the TCP's closing axis (tool x) in the world.
pub fn tool_x_yaw(tcp: &Pose) -> f64 {
    let x = tcp.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

/// Wraps an axis angle (defined modulo pi) to [-pi/2, pi/2): the shortest rotation.
pub fn wrap_half_pi(a: f64) -> f64 {
    let h = std::f64::consts::FRAC_PI_2;
    (a + h).rem_euclid(std::f64::consts::PI) - h
}

/// TCP pointing down (tool z = -world z) at (x, y, z) with its closing axis at `yaw`.
pub fn tcp_down(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
    Pose::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * down,
    )
}

/// Replaces non-finite numbers by zero (outputs never carry NaN).
pub fn finite_or_zero<const N: usize>(mut v: [f64; N]) -> [f64; N] {
    for x in &mut v {
        if !x.is_finite() {
            *x = 0.0;
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn yaw_helpers_and_wraps() {
        let tcp = tcp_down(0.7, 0.0, 0.4, 0.3);
        assert!((tool_x_yaw(&tcp) - 0.3).abs() < 1e-12);
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_half_pi(FRAC_PI_2 + 0.1) - (-FRAC_PI_2 + 0.1)).abs() < 1e-12);
        assert!((wrap_half_pi(-0.2) + 0.2).abs() < 1e-12);
    }

    #[test]
    fn centre_pixel_looks_straight_down() {
        let mut camera = CameraGeometry::davis346_ideal();
        camera.hand_eye = Some(Pose::translation(0.0, 0.08, -0.15));
        let tcp = tcp_down(0.7, 0.0, 0.45, 0.0);
        let cam = camera_pose(&camera, &tcp);
        // Tool y points to world -y at yaw 0, tool z down: camera at (0.7, -0.08, 0.6).
        assert!((cam.translation.vector - Vector3::new(0.7, -0.08, 0.6)).norm() < 1e-12);
        let c = camera.intrinsics;
        let p = pixel_on_plane(&camera, &cam, c.cx, c.cy, 0.1).expect("hits");
        assert!((p.coords - Vector3::new(0.7, -0.08, 0.1)).norm() < 1e-9);
        let q = pixel_to_world(&camera, &cam, c.cx + 32.0, c.cy, 0.5);
        // 32 px at fx 320 and depth 0.5: 5 cm along camera x = world x.
        assert!((q.coords - Vector3::new(0.75, -0.08, 0.1)).norm() < 1e-9);
        // Image x is world x, image y (down) is world -y at yaw 0.
        assert!(image_angle_to_world_yaw(&cam, 0.0).abs() < 1e-12);
        assert!((image_angle_to_world_yaw(&cam, FRAC_PI_2) + FRAC_PI_2).abs() < 1e-12);
    }
}
