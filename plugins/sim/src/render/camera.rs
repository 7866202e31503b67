//! The DAVIS346 on the gripper: nominal hand-eye transform (what the software believes) and
//! the true one with mounting errors (what the renderer uses). The paper names the error
//! sources: the camera's tilt against the work plane and the offset between camera and
//! gripper centre ("adjust the gripper's position to compensate the installation deviation").

use flowgrasp_engine::CameraGeometry;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Nominal camera pose in the TCP frame: looking along the tool axis, 8 cm beside the hand's
/// axis and 15 cm behind the fingertips (on the palm). Rotation identity: camera x, y, z =
/// tool x, y, z.
pub const NOMINAL_HAND_EYE: [f64; 3] = [0.0, 0.08, -0.15];

/// A hand-eye transform from x, y, z (metres, TCP frame) and rotations about the camera's
/// x, y, z axes (degrees; nalgebra's roll-pitch-yaw, the convention of `tilt_deg`).
pub fn hand_eye_pose(v: [f64; 6]) -> Isometry3<f64> {
    let [x, y, z, rx, ry, rz] = v;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(rx.to_radians(), ry.to_radians(), rz.to_radians()),
    )
}

/// Mounting errors of the camera against its nominal pose.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MountingErrors {
    /// Tilt about the camera's x and y axes, degrees.
    pub tilt_deg: [f64; 2],
    /// Extra translation of the camera in the TCP frame, metres.
    pub offset_m: [f64; 3],
}

/// The simulated camera: geometry as reported, and the true mounting.
#[derive(Clone, Debug)]
pub struct SimCamera {
    /// Resolution, intrinsics and the nominal hand-eye transform.
    pub geometry: CameraGeometry,
    /// The true camera pose in the TCP frame.
    pub true_hand_eye: Isometry3<f64>,
}

impl SimCamera {
    /// The DAVIS346 at its nominal place (`NOMINAL_HAND_EYE`).
    pub fn davis346(errors: MountingErrors) -> Self {
        SimCamera::mounted(NOMINAL_HAND_EYE, errors)
    }

    /// The DAVIS346 with its nominal position `hand_eye` (TCP frame, metres, looking along the
    /// tool axis) and mounting errors on top.
    pub fn mounted(hand_eye: [f64; 3], errors: MountingErrors) -> Self {
        let [x, y, z] = hand_eye;
        let nominal = Isometry3::translation(x, y, z);
        let tilt = UnitQuaternion::from_euler_angles(
            errors.tilt_deg[0].to_radians(),
            errors.tilt_deg[1].to_radians(),
            0.0,
        );
        let offset = Translation3::from(Vector3::from(errors.offset_m));
        let true_hand_eye = offset * nominal * tilt;
        let mut geometry = CameraGeometry::davis346_ideal();
        geometry.hand_eye = Some(nominal);
        SimCamera {
            geometry,
            true_hand_eye,
        }
    }

    /// The same camera binned down by `factor` (1 = DAVIS346): the field of view is kept and
    /// the pixels are `factor` times larger. For fast tests and previews.
    pub fn binned(hand_eye: [f64; 3], errors: MountingErrors, factor: u16) -> Self {
        let mut camera = SimCamera::mounted(hand_eye, errors);
        let factor = factor.max(1);
        let g = &mut camera.geometry;
        let k = 1.0 / factor as f64;
        g.resolution = flowgrasp_engine::Resolution {
            width: g.resolution.width / factor,
            height: g.resolution.height / factor,
        };
        let i = &mut g.intrinsics;
        (i.fx, i.fy, i.cx, i.cy) = (i.fx * k, i.fy * k, i.cx * k, i.cy * k);
        camera
    }

    /// The software's hand-eye transform becomes `hand_eye` (a calibration, see
    /// `hand_eye_pose`) instead of the nominal one; the true mounting stays.
    pub fn calibrated(mut self, hand_eye: Option<Isometry3<f64>>) -> Self {
        if let Some(h) = hand_eye {
            self.geometry.hand_eye = Some(h);
        }
        self
    }

    /// Camera-to-world pose that the software computes from the TCP pose (nominal mounting,
    /// or the calibration).
    pub fn nominal_pose(&self, tcp: &Isometry3<f64>) -> Isometry3<f64> {
        tcp * self.geometry.hand_eye.unwrap_or_else(Isometry3::identity)
    }

    /// Camera-to-world pose used for rendering (true mounting).
    pub fn true_pose(&self, tcp: &Isometry3<f64>) -> Isometry3<f64> {
        tcp * self.true_hand_eye
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mounting_errors_move_only_the_true_pose() {
        let cam = SimCamera::davis346(MountingErrors {
            tilt_deg: [2.0, 0.0],
            offset_m: [0.01, 0.0, 0.0],
        });
        let tcp = Isometry3::translation(0.7, 0.0, 0.4);
        let nominal = cam.nominal_pose(&tcp);
        let truth = cam.true_pose(&tcp);
        assert!((nominal.translation.vector - Vector3::new(0.7, 0.08, 0.25)).norm() < 1e-12);
        assert!(
            (truth.translation.vector - nominal.translation.vector - Vector3::new(0.01, 0.0, 0.0))
                .norm()
                < 1e-12
        );
        assert!((truth.rotation.angle_to(&nominal.rotation).to_degrees() - 2.0).abs() < 1e-9);
    }

    #[test]
    fn a_calibration_equal_to_the_true_mounting_makes_the_software_pose_true() {
        let errors = MountingErrors {
            tilt_deg: [0.4, -0.3],
            offset_m: [0.002, -0.0015, 0.0],
        };
        let truth = SimCamera::davis346(errors).true_hand_eye;
        let [x, y, z] = NOMINAL_HAND_EYE;
        let calibration = hand_eye_pose([x + 0.002, y - 0.0015, z, 0.4, -0.3, 0.0]);
        let cam = SimCamera::davis346(errors).calibrated(Some(calibration));
        let tcp = Isometry3::translation(0.7, 0.0, 0.4);
        let (software, real) = (cam.nominal_pose(&tcp), cam.true_pose(&tcp));
        assert!((software.translation.vector - real.translation.vector).norm() < 1e-12);
        assert!(software.rotation.angle_to(&real.rotation) < 1e-12);
        assert!(truth.rotation.angle_to(&calibration.rotation) < 1e-12);
    }

    #[test]
    fn hand_eye_position_and_binning_are_configurable() {
        let cam = SimCamera::binned([0.05, 0.0, -0.2], MountingErrors::default(), 2);
        let tcp = Isometry3::translation(0.7, 0.0, 0.4);
        assert!(
            (cam.nominal_pose(&tcp).translation.vector - Vector3::new(0.75, 0.0, 0.2)).norm()
                < 1e-12
        );
        assert_eq!(
            cam.geometry.resolution,
            flowgrasp_engine::Resolution {
                width: 173,
                height: 130
            }
        );
        assert_eq!(cam.geometry.intrinsics.fx, 160.0);
        assert_eq!(cam.geometry.intrinsics.cx, 86.5);
    }
}
