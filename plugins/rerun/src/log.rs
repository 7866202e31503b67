//! flowgrasp values as Rerun archetypes (f32, as Rerun stores them).

use flowgrasp_engine::camera::CameraGeometry;
use flowgrasp_engine::payload::{ObjectEstimate, Pose};
use re_sdk_types::archetypes::{Boxes3D, Pinhole, Transform3D};
use re_sdk_types::datatypes::Quaternion;

/// A rigid transform (child to parent) as Rerun's translation + quaternion.
pub fn transform(pose: &Pose) -> Transform3D {
    let t = pose.translation.vector;
    let q = pose.rotation.coords; // x, y, z, w
    Transform3D::from_translation_rotation(
        [t.x as f32, t.y as f32, t.z as f32],
        Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

/// The camera's pinhole (image from camera: fx, fy, cx, cy) and resolution; the camera frame
/// is x right, y down, z forward, Rerun's default for a pinhole.
pub fn pinhole(camera: &CameraGeometry) -> Pinhole {
    let k = &camera.intrinsics;
    Pinhole::new([
        [k.fx as f32, 0.0, 0.0],
        [0.0, k.fy as f32, 0.0],
        [k.cx as f32, k.cy as f32, 1.0],
    ])
    .with_resolution([
        camera.resolution.width as f32,
        camera.resolution.height as f32,
    ])
}

/// Objects as 3-D boxes at their poses, class id = object id, labelled `#id`.
pub fn boxes(objects: &[ObjectEstimate]) -> Boxes3D {
    let centres = objects.iter().map(|o| {
        let t = o.pose.translation.vector;
        [t.x as f32, t.y as f32, t.z as f32]
    });
    let half = objects.iter().map(|o| o.size.map(|s| (s / 2.0) as f32));
    let rotations = objects.iter().map(|o| {
        let q = o.pose.rotation.coords;
        Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32])
    });
    Boxes3D::from_centers_and_half_sizes(centres, half)
        .with_quaternions(rotations)
        .with_class_ids(objects.iter().map(|o| o.id as u16))
        .with_labels(objects.iter().map(|o| format!("#{}", o.id)))
}
