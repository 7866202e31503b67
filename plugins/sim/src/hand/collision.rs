//! Collision volumes of the Barrett hand and their test against the objects.
//!
//! The hand is approximated by a box for the palm and one capsule per finger, in the TCP
//! frame (tool z along the approach, the TCP at the fingertips' centre, as in `grasp`):
//! each finger runs from its knuckle on the palm's lower face down to its tip in the closing
//! plane z = 0, where `finger_ray` puts it for the current spread and aperture. The sizes are
//! rough BH8 proportions (palm about 9 cm across, fingers about 2.5 cm wide and 10 cm from
//! knuckle to tip), not a CAD model: enough to tell an approach that passes beside an object
//! from one that pushes through it.

use super::grasp::finger_ray;
use crate::scene::SceneObject;
use nalgebra::{Isometry3, Point3};
use parry3d_f64::query::distance;
use parry3d_f64::shape::{Capsule, Cuboid};

/// Half extents of the palm box (x, y: across; z: height), metres.
pub const PALM_HALF: [f64; 3] = [0.045, 0.045, 0.04];
/// Height of the knuckles (the palm's lower face) above the closing plane, metres.
pub const FINGER_LENGTH: f64 = 0.10;
/// Finger capsule radius, metres.
pub const FINGER_RADIUS: f64 = 0.0125;
/// Distance of the knuckles from the palm's centre along the closing axis, metres.
pub const KNUCKLE_OFFSET: f64 = 0.025;

/// A part of the hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum HandPart {
    Palm,
    /// Finger 1, 2 or 3 (3 is the thumb), as the Barrett documentation numbers them.
    Finger(u8),
}

impl HandPart {
    pub const ALL: [HandPart; 4] = [
        HandPart::Palm,
        HandPart::Finger(1),
        HandPart::Finger(2),
        HandPart::Finger(3),
    ];

    pub fn name(self) -> &'static str {
        match self {
            HandPart::Palm => "palm",
            HandPart::Finger(1) => "finger1",
            HandPart::Finger(2) => "finger2",
            HandPart::Finger(_) => "finger3",
        }
    }
}

/// The hand's volumes for one spread and aperture, in the TCP frame.
pub struct HandVolumes {
    palm: (Isometry3<f64>, Cuboid),
    fingers: [Capsule; 3],
}

impl HandVolumes {
    pub fn new(spread: f64, aperture: f64) -> Self {
        let palm = (
            Isometry3::translation(0.0, 0.0, -FINGER_LENGTH - PALM_HALF[2]),
            Cuboid::new(PALM_HALF.into()),
        );
        let fingers = std::array::from_fn(|i| {
            let (knuckle, _) = finger_ray(i, spread, 2.0 * KNUCKLE_OFFSET);
            let (tip, _) = finger_ray(i, spread, aperture);
            Capsule::new(
                Point3::new(knuckle.x, knuckle.y, -FINGER_LENGTH),
                Point3::new(tip.x, tip.y, 0.0),
                FINGER_RADIUS,
            )
        });
        HandVolumes { palm, fingers }
    }

    /// Whether `part` of the hand at `tcp` overlaps `object`.
    pub fn touches(&self, tcp: &Isometry3<f64>, part: HandPart, object: &SceneObject) -> bool {
        let hull = &object.shape.hull;
        let result = match part {
            HandPart::Palm => distance(&(tcp * self.palm.0), &self.palm.1, &object.pose, hull),
            HandPart::Finger(k) => {
                let finger = &self.fingers[(k.clamp(1, 3) - 1) as usize];
                distance(tcp, finger, &object.pose, hull)
            }
        };
        // Capsule, box and convex polyhedron are all support-map shapes, which parry always
        // supports; an error could only mean no test, i.e. no collision seen. (The distance,
        // 0 when the shapes overlap, is steadier here than parry's boolean intersection test,
        // which flickered for a finger deep inside a turned box.)
        result.is_ok_and(|d| d <= 0.0)
    }

    /// Whether the hand can reach `object` at all: the TCP within the hand's size plus the
    /// object's half diagonal (skips the exact tests for far objects).
    pub fn near(&self, tcp: &Isometry3<f64>, aperture: f64, object: &SceneObject) -> bool {
        let [x, y, z] = object.size;
        let object_radius = 0.5 * (x * x + y * y + z * z).sqrt();
        let hand_radius = (aperture / 2.0 + FINGER_RADIUS)
            .max(PALM_HALF[0].hypot(PALM_HALF[1]))
            .hypot(FINGER_LENGTH + 2.0 * PALM_HALF[2]);
        (tcp.translation.vector - object.pose.translation.vector).norm()
            <= hand_radius + object_radius
    }

    /// The parts of the hand at `tcp` that overlap `object`, in `HandPart::ALL` order.
    pub fn parts_touching(
        &self,
        tcp: &Isometry3<f64>,
        aperture: f64,
        object: &SceneObject,
    ) -> Vec<HandPart> {
        if !self.near(tcp, aperture, object) {
            return Vec::new();
        }
        HandPart::ALL
            .into_iter()
            .filter(|&part| self.touches(tcp, part, object))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{ConvexShape, ObjectState, ShapeKind};
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use std::f64::consts::PI;

    /// The single scene's box: 15 x 10 x 10 cm, long side along world x.
    fn boxed() -> SceneObject {
        let size = [0.15, 0.10, 0.10];
        SceneObject {
            id: 1,
            kind: ShapeKind::Box,
            size,
            pose: Isometry3::translation(0.7, 0.0, 0.05),
            albedo: 0.8,
            shape: ConvexShape::new(ShapeKind::Box, size).expect("valid"),
            state: ObjectState::OnTable,
        }
    }

    /// TCP pointing down at (x, y, z), closing axis (tool x) at `yaw_deg` in the world.
    fn hand(x: f64, y: f64, z: f64, yaw_deg: f64) -> Isometry3<f64> {
        let down = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_deg.to_radians());
        Isometry3::from_parts(Translation3::new(x, y, z), yaw * down)
    }

    #[test]
    fn open_hand_around_the_box_touches_nothing() {
        // The grasp pose: TCP at half the box height, closing across the short side.
        let volumes = HandVolumes::new(0.0, 0.30);
        let parts = volumes.parts_touching(&hand(0.7, 0.0, 0.05, 90.0), 0.30, &boxed());
        assert!(parts.is_empty(), "{parts:?}");
    }

    #[test]
    fn lowering_the_palm_into_the_box_is_a_palm_collision() {
        let volumes = HandVolumes::new(0.0, 0.30);
        // Palm's lower face 1 cm under the box top (0.10 m): the knuckles are in the box too.
        let tcp = hand(0.7, 0.0, 0.10 - FINGER_LENGTH - 0.01, 90.0);
        assert_eq!(
            volumes.parts_touching(&tcp, 0.30, &boxed()),
            HandPart::ALL.to_vec()
        );
        // Fingertips 2 cm above the box's top face: clear.
        let tcp = hand(0.7, 0.0, 0.12, 90.0);
        assert!(volumes.parts_touching(&tcp, 0.30, &boxed()).is_empty());
    }

    #[test]
    fn a_finger_through_the_box_is_a_collision_of_that_finger() {
        let volumes = HandVolumes::new(0.0, 0.30);
        // The thumb's tip sits 15 cm along the closing axis (+x of the tool, here world +y):
        // a hand 15 cm beside the box's centre puts the thumb into the box.
        let tcp = hand(0.7, -0.15, 0.05, 90.0);
        assert_eq!(
            volumes.parts_touching(&tcp, 0.30, &boxed()),
            vec![HandPart::Finger(3)]
        );
        // On the other side fingers 1 and 2 go in.
        let tcp = hand(0.7, 0.15, 0.05, 90.0);
        assert_eq!(
            volumes.parts_touching(&tcp, 0.30, &boxed()),
            vec![HandPart::Finger(1), HandPart::Finger(2)]
        );
        // Far away: not even near.
        assert!(!volumes.near(&hand(0.2, 0.5, 0.4, 0.0), 0.30, &boxed()));
    }
}
