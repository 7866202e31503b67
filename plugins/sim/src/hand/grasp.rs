//! Grasp outcome from contact geometry: what happens to an object when the Barrett hand's
//! fingers close on it.
//!
//! Quasi-static model in the hand's closing plane (the plane of the fingertips, at the TCP):
//! each finger sweeps a ray from its open position towards the hand's axis; parry3d's ray
//! casts give where it touches the object and the face normal there. Fingers 1 and 2 (one
//! side) face the thumb, finger 3 (the other side); all three close at the same rate (the
//! paper: "the three fingers are commanded with the same joint value").
//! 1. The side that touches a face first turns the object about its vertical axis until that
//!    face lies square to the closing axis (two fingers pressing on a face cannot rest on it
//!    at an angle); beyond `MAX_ALIGN_DEG` the object is pushed away instead of aligned.
//! 2. The side that touches first then pushes the object along the closing axis until the
//!    other side touches: the object ends centred between the fingers.
//! 3. The grasp holds if both sides touch and every contact normal lies within the friction
//!    cone of the closing direction.
//!
//! An off-centre grasp therefore moves the object towards the hand's centre, a rotated one
//! turns it square to the fingers: the object deviation D_P, D_R of the paper.

use crate::scene::SceneObject;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use parry3d_f64::query::{Ray, RayCast};

/// Largest misalignment the fingers turn square, degrees.
pub const MAX_ALIGN_DEG: f64 = 35.0;
/// Friction coefficient finger/object (rubber on cardboard); cone half-angle atan(mu).
pub const FRICTION: f64 = 0.6;
/// Lateral distance of fingers 1 and 2 from the closing axis at spread 0, metres.
pub const FINGER_OFFSET: f64 = 0.025;

/// Where one finger meets the object (world frame).
#[derive(Clone, Copy, Debug)]
struct Contact {
    /// Distance swept from the open position, metres.
    travel: f64,
    normal: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GraspOutcome {
    pub held: bool,
    /// The object's pose once the fingers have closed (unchanged when nothing touches).
    pub object_after: Isometry3<f64>,
    /// Finger closure at which the grasp is complete, as a share of the opening the fingers
    /// close from (0: where they are .. 1: closed).
    pub closure: f64,
    /// Why the grasp failed, when it did.
    pub reason: Option<String>,
}

/// Start point and closing direction of finger `i` (0, 1 = fingers 1, 2; 2 = thumb) in the
/// hand (TCP) frame, for a spread angle and an aperture (distance between the two sides).
pub fn finger_ray(i: usize, spread: f64, aperture: f64) -> (Vector2<f64>, Vector2<f64>) {
    let half = spread / 2.0;
    let (centre, dir) = match i {
        0 => (
            Vector2::new(0.0, FINGER_OFFSET),
            Vector2::new(half.cos(), -half.sin()),
        ),
        1 => (
            Vector2::new(0.0, -FINGER_OFFSET),
            Vector2::new(half.cos(), half.sin()),
        ),
        _ => (Vector2::new(0.0, 0.0), Vector2::new(-1.0, 0.0)),
    };
    (centre - dir * (aperture / 2.0), dir)
}

fn cast(
    tcp: &Isometry3<f64>,
    object: &Isometry3<f64>,
    shape: &SceneObject,
    i: usize,
    spread: f64,
    aperture: f64,
) -> Option<Contact> {
    let (start, dir) = finger_ray(i, spread, aperture);
    let origin = tcp * Point3::new(start.x, start.y, 0.0);
    let direction = tcp * Vector3::new(dir.x, dir.y, 0.0);
    let ray = Ray::new(origin, direction);
    // A finger travels at most to the hand's axis (half the aperture) plus its pad.
    let hit =
        shape
            .shape
            .hull
            .cast_ray_and_get_normal(object, &ray, aperture / 2.0 + 0.01, true)?;
    Some(Contact {
        travel: hit.time_of_impact,
        normal: hit.normal,
    })
}

/// The finger (0-2) that touches `object` first when the fingers close from `aperture`, and
/// the distance it travels to it, metres; `None` when no finger meets it.
pub fn first_contact(
    tcp: &Isometry3<f64>,
    spread: f64,
    aperture: f64,
    object: &SceneObject,
) -> Option<(usize, f64)> {
    (0..3)
        .filter_map(|i| cast(tcp, &object.pose, object, i, spread, aperture).map(|c| (i, c.travel)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The outcome of closing the hand at `tcp` on `object` (not yet held).
pub fn grasp_outcome(
    tcp: &Isometry3<f64>,
    spread: f64,
    aperture: f64,
    object: &SceneObject,
) -> GraspOutcome {
    let before = object.pose;
    let fail = |reason: String| GraspOutcome {
        held: false,
        object_after: before,
        closure: 1.0,
        reason: Some(reason),
    };
    let contacts = |pose: &Isometry3<f64>| -> [Option<Contact>; 3] {
        std::array::from_fn(|i| cast(tcp, pose, object, i, spread, aperture))
    };
    let first = contacts(&before);
    if first.iter().flatten().any(|c| c.travel <= 1e-9) {
        return fail(
            "a finger is inside the object while open (object wider than the opening here)".into(),
        );
    }
    let side_a = |c: &[Option<Contact>; 3]| -> Option<Contact> {
        match (c[0], c[1]) {
            (Some(a), Some(b)) => Some(if a.travel <= b.travel { a } else { b }),
            (a, b) => a.or(b),
        }
    };
    let (Some(a), Some(_)) = (side_a(&first), first[2]) else {
        let missing = if first[2].is_none() {
            "the thumb (finger 3)"
        } else {
            "fingers 1 and 2"
        };
        return fail(format!("{missing} miss the object"));
    };
    // 1. Turn the first-touched face of side A square to the closing axis.
    let closing = tcp * Vector3::x();
    let axis = Vector2::new(closing.x, closing.y).normalize();
    let n = Vector2::new(a.normal.x, a.normal.y);
    let mut after = before;
    if n.norm() > 1e-9 {
        // The face's outward normal should point against the closing direction (-axis).
        let n = n.normalize();
        let target = -axis;
        let angle = (n.x * target.y - n.y * target.x).atan2(n.dot(&target));
        if angle.abs() > MAX_ALIGN_DEG.to_radians() {
            return fail(format!(
                "object face at {:.1} deg to the fingers, more than the {MAX_ALIGN_DEG} deg they can square",
                angle.to_degrees()
            ));
        }
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), angle);
        after = Isometry3::from_parts(before.translation, turn * before.rotation);
    }
    // 2. Centre the object between the two sides.
    let second = contacts(&after);
    let (Some(a), Some(b)) = (side_a(&second), second[2]) else {
        return fail("the object slipped out of the fingers while being squared".into());
    };
    let shift = (b.travel - a.travel) / 2.0;
    let horizontal = Vector3::new(axis.x, axis.y, 0.0);
    after = Translation3::from(horizontal * shift) * after;
    // 3. Friction cone: contact normals must oppose the closing directions closely enough.
    let cone = FRICTION.atan();
    for (contact, push) in [(a, closing), (b, -closing)] {
        let angle = (-contact.normal).angle(&push);
        if angle > cone {
            return fail(format!(
                "contact normal {:.1} deg off the closing direction, beyond the friction cone {:.1} deg",
                angle.to_degrees(),
                cone.to_degrees()
            ));
        }
    }
    let closure = (((a.travel + b.travel) / 2.0) / (aperture / 2.0)).clamp(0.0, 1.0);
    GraspOutcome {
        held: true,
        object_after: after,
        closure,
        reason: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{ConvexShape, ObjectState, ShapeKind};
    use std::f64::consts::PI;

    fn boxed(x: f64, y: f64, yaw_deg: f64) -> SceneObject {
        let size = [0.15, 0.10, 0.10];
        SceneObject {
            id: 1,
            kind: ShapeKind::Box,
            size,
            pose: Isometry3::new(
                Vector3::new(x, y, 0.05),
                Vector3::z() * yaw_deg.to_radians(),
            ),
            albedo: 0.8,
            shape: ConvexShape::new(ShapeKind::Box, size).expect("valid"),
            state: ObjectState::OnTable,
        }
    }

    /// TCP pointing down at (x, y, 0.05) with its closing axis (tool x) at `yaw` in the world.
    fn hand(x: f64, y: f64, yaw_deg: f64) -> Isometry3<f64> {
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
        Isometry3::from_parts(Translation3::new(x, y, 0.05), yaw * down)
    }

    fn deviation(o: &GraspOutcome, object: &SceneObject) -> (Vector3<f64>, f64) {
        let dp = o.object_after.translation.vector - object.pose.translation.vector;
        let dr = (object.pose.rotation.inverse() * o.object_after.rotation)
            .angle()
            .to_degrees();
        (dp, dr)
    }

    #[test]
    fn centred_aligned_grasp_does_not_move_the_object() {
        // Closing axis along the box's short side (its y axis).
        let object = boxed(0.7, 0.0, 0.0);
        let outcome = grasp_outcome(&hand(0.7, 0.0, 90.0), 0.0, 0.3, &object);
        assert!(outcome.held, "{:?}", outcome.reason);
        let (dp, dr) = deviation(&outcome, &object);
        assert!(dp.norm() < 1e-9 && dr < 1e-9, "{dp} {dr}");
        // Each side travels (0.3 - 0.1) / 2 = 0.1 m of its 0.15 m.
        assert!((outcome.closure - 0.1 / 0.15).abs() < 1e-9);
    }

    #[test]
    fn off_centre_grasp_pulls_the_object_to_the_hand_centre() {
        let object = boxed(0.7, 0.0, 0.0);
        // Hand 1.5 cm towards +y of the object: the object moves +1.5 cm in y.
        let outcome = grasp_outcome(&hand(0.7, 0.015, 90.0), 0.0, 0.3, &object);
        assert!(outcome.held, "{:?}", outcome.reason);
        let (dp, dr) = deviation(&outcome, &object);
        assert!(
            (dp.y - 0.015).abs() < 1e-9 && dp.x.abs() < 1e-9 && dr < 1e-9,
            "{dp} {dr}"
        );
        // And the other way.
        let outcome = grasp_outcome(&hand(0.7, -0.01, 90.0), 0.0, 0.3, &object);
        let (dp, _) = deviation(&outcome, &object);
        assert!((dp.y + 0.01).abs() < 1e-9, "{dp}");
    }

    #[test]
    fn rotated_object_is_turned_square_to_the_fingers() {
        // Box yawed by 10 deg; the hand closes along world y: the box turns back by 10 deg.
        let object = boxed(0.7, 0.0, 10.0);
        let outcome = grasp_outcome(&hand(0.7, 0.0, 90.0), 0.0, 0.3, &object);
        assert!(outcome.held, "{:?}", outcome.reason);
        let (dp, dr) = deviation(&outcome, &object);
        assert!((dr - 10.0).abs() < 1e-6, "{dr}");
        let yaw_after = outcome.object_after.rotation.euler_angles().2.to_degrees();
        assert!(yaw_after.abs() < 1e-6, "{yaw_after}");
        assert!(dp.norm() < 1e-6, "{dp}");
    }

    #[test]
    fn misses_and_oversized_grasps_fail_with_a_reason() {
        let object = boxed(0.7, 0.0, 0.0);
        // Closing across the long side (0.15 m) still fits a 0.3 m opening...
        assert!(grasp_outcome(&hand(0.7, 0.0, 0.0), 0.0, 0.3, &object).held);
        // ...but not a 0.12 m one: fingers start inside the box.
        let narrow = grasp_outcome(&hand(0.7, 0.0, 0.0), 0.0, 0.12, &object);
        assert!(
            !narrow.held
                && narrow
                    .reason
                    .as_deref()
                    .is_some_and(|r| r.contains("inside"))
        );
        // Hand far to the side: the thumb misses.
        let miss = grasp_outcome(&hand(0.7, 0.25, 90.0), 0.0, 0.3, &object);
        assert!(!miss.held, "{miss:?}");
        assert_eq!(miss.object_after, object.pose);
        // Hand above the object: everything misses.
        let mut high = hand(0.7, 0.0, 90.0);
        high.translation.vector.z = 0.2;
        assert!(!grasp_outcome(&high, 0.0, 0.3, &object).held);
        // Rotated by 60 deg against the fingers: not squared.
        let turned = boxed(0.7, 0.0, 50.0);
        let r = grasp_outcome(&hand(0.7, 0.0, 90.0), 0.0, 0.3, &turned);
        assert!(
            !r.held && r.reason.as_deref().is_some_and(|r| r.contains("square")),
            "{r:?}"
        );
    }
}
