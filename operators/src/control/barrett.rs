//! `grasp.barrett`: the Barrett hand grasp plan of the paper (section "Grasping Plan"): the
//! hand goes to the grasping point (the centroid), turns perpendicular to the object's
//! principal axis, and the pre-measured distance between the moving fingers is compared with
//! the edge length of the side it closes on before the grasp is confirmed.

use super::geometry::{tcp_down, wrap_half_pi, wrap_pi};
use flowgrasp_engine::payload::{Command, GraspPlan, GripperCommand, ObjectEstimate};
use flowgrasp_engine::spec::{Exchange, OperatorSpec, ParamSpec, PortSpec};
use flowgrasp_engine::{BuildContext, OpError, Operator, Output, Payload, PortKind};
use nalgebra::Vector3;
use serde::Deserialize;

/// The hand as the planner knows it.
#[derive(Clone, Copy, Debug, Deserialize)]
pub struct HandConfig {
    /// Distance between the moving fingers and the thumb when open, metres (BH8 opening).
    pub finger_distance: f64,
    /// Clearance on each side of the object while the hand descends, metres: the preshape
    /// opens the fingers to the short side plus twice this and their thickness, not wider,
    /// so that they pass between the target and its neighbours.
    pub clearance: f64,
    /// Radius of a finger, metres: the opening is measured between the fingers' axes, so
    /// each side's gap to the object is the clearance only once the radius is added
    /// (docs/tuning.md).
    pub finger_radius: f64,
    /// Height of the grasp plane as a fraction of the object's height.
    pub height_fraction: f64,
    /// Lowest TCP height allowed (the fingertips above the table), metres.
    pub min_height: f64,
}

impl Default for HandConfig {
    fn default() -> Self {
        HandConfig {
            finger_distance: 0.30,
            clearance: 0.03,
            finger_radius: 0.0125,
            height_fraction: 0.5,
            min_height: 0.03,
        }
    }
}

/// TCP yaw that closes perpendicular to a principal axis at `axis_yaw`, the one of the two
/// symmetric choices nearest to the current yaw (shortest rotation, within +-90 degrees).
pub fn closing_yaw(axis_yaw: f64, current_yaw: f64) -> f64 {
    let want = axis_yaw + std::f64::consts::FRAC_PI_2;
    wrap_pi(current_yaw + wrap_half_pi(want - current_yaw))
}

/// A grasp plan for an object at `centre` (world, its top at `top` metres), principal axis at
/// `axis_yaw`, edges `long` x `short` (metres), or why it cannot be grasped.
pub fn plan(
    hand: &HandConfig,
    object: u32,
    centre: [f64; 2],
    top: f64,
    axis_yaw: f64,
    short: f64,
    current_yaw: f64,
) -> Result<GraspPlan, String> {
    let vals = [centre[0], centre[1], top, axis_yaw, short, current_yaw];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err("object estimate has a non-finite value".into());
    }
    // The fingers close across the short side: it must fit between them with clearance.
    let needed = short + 2.0 * hand.clearance;
    if needed > hand.finger_distance {
        return Err(format!(
            "too wide for the hand: edge {:.1} cm + clearance needs {:.1} cm, fingers open {:.1} cm",
            short * 100.0,
            needed * 100.0,
            hand.finger_distance * 100.0
        ));
    }
    let yaw = closing_yaw(axis_yaw, current_yaw);
    let z = (top * hand.height_fraction)
        .max(hand.min_height)
        .min(top.max(hand.min_height));
    Ok(GraspPlan {
        object,
        pose: tcp_down(centre[0], centre[1], z, yaw),
        spread: 0.0,
        // The clearance between the fingers' surfaces and the object, as far as the hand opens.
        aperture: (needed + 2.0 * hand.finger_radius).min(hand.finger_distance),
    })
}

/// Principal-axis yaw and (long, short) horizontal edges of an estimated object.
pub fn object_axes(o: &ObjectEstimate) -> (f64, f64, f64) {
    let long_is_x = o.size[0] >= o.size[1];
    let axis = o.pose.rotation
        * if long_is_x {
            Vector3::x()
        } else {
            Vector3::y()
        };
    let (long, short) = if long_is_x {
        (o.size[0], o.size[1])
    } else {
        (o.size[1], o.size[0])
    };
    (axis.y.atan2(axis.x), long, short)
}

/// Plans a grasp of an estimated object (pose = centre of its bounding box).
pub fn plan_object(
    hand: &HandConfig,
    o: &ObjectEstimate,
    current_yaw: f64,
) -> Result<GraspPlan, String> {
    let (axis, _, short) = object_axes(o);
    let c = o.pose.translation.vector;
    let top = c.z + o.size[2] / 2.0;
    plan(hand, o.id, [c.x, c.y], top, axis, short, current_yaw)
}

pub fn hand_params() -> Vec<ParamSpec> {
    let d = HandConfig::default();
    vec![
        ParamSpec::float(
            "finger_distance",
            d.finger_distance,
            "distance between the moving fingers and the thumb when open, metres",
        )
        .range(0.01, 1.0),
        ParamSpec::float(
            "clearance",
            d.clearance,
            "clearance on each side of the object while the hand descends: the preshape opening is the short side plus twice this, metres",
        )
        .range(0.0, 0.2),
        ParamSpec::float(
            "height_fraction",
            d.height_fraction,
            "grasp plane height as a fraction of the object's height",
        )
        .range(0.05, 1.0),
        ParamSpec::float(
            "finger_radius",
            d.finger_radius,
            "radius of a finger: the preshape opening adds it on each side, metres",
        )
        .range(0.0, 0.1),
        ParamSpec::float("min_height", d.min_height, "lowest TCP height, metres").range(0.0, 1.0),
    ]
}

struct BarrettOperator {
    hand: HandConfig,
    opened: bool,
}

impl Operator for BarrettOperator {
    fn on_data(
        &mut self,
        input: usize,
        time: u64,
        data: Payload,
        out: &mut Output,
    ) -> Result<(), OpError> {
        let Payload::Objects(objects) = data else {
            return Err(OpError::unexpected_input(
                "grasp.barrett",
                input,
                data.kind(),
            ));
        };
        let mut plans = Vec::new();
        let mut skipped = Vec::new();
        for o in &objects {
            match plan_object(&self.hand, o, 0.0) {
                Ok(p) => plans.push(p),
                Err(reason) => skipped.push(serde_json::json!({"type": "skip", "t": time, "object": o.id, "reason": reason}).into()),
            }
        }
        if !self.opened {
            // Preshape once: spread 0 (two fingers opposite the thumb) and open.
            self.opened = true;
            let cmds = vec![
                Command::Gripper {
                    t: time,
                    command: GripperCommand::Spread(0.0),
                },
                Command::Gripper {
                    t: time,
                    command: GripperCommand::Open,
                },
            ];
            out.emit(1, time, Payload::Commands(cmds));
        }
        if !plans.is_empty() {
            out.emit(0, time, Payload::Grasp(plans));
        }
        if !skipped.is_empty() {
            out.emit(2, time, Payload::Records(skipped));
        }
        Ok(())
    }
}

fn build(ctx: &mut BuildContext) -> Result<Box<dyn Operator>, OpError> {
    // The hand parameters are HandConfig's fields (hand_params), so they deserialize to it.
    let hand: HandConfig = ctx.params()?;
    Ok(Box::new(BarrettOperator {
        hand,
        opened: false,
    }))
}

pub fn spec() -> OperatorSpec {
    OperatorSpec::operator("grasp.barrett", "Barrett hand grasp plan: centroid, closing axis perpendicular to the principal axis, finger distance checked against the edge length", build)
        .input(PortSpec::new("objects", PortKind::Objects, "object estimates (centre, orientation, size)"))
        .output(PortSpec::new("grasps", PortKind::Grasp, "one grasp plan per graspable object"))
        .output(PortSpec::new("commands", PortKind::Commands, "gripper preshape (spread 0, open), once"))
        .output(PortSpec::new("skipped", PortKind::Records, "objects that cannot be grasped, with the reason"))
        .params(hand_params())
        .exchange(Exchange::Single)
        .ordered()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::geometry::tool_x_yaw;
    use flowgrasp_engine::payload::Pose;

    fn estimate(size: [f64; 3], yaw: f64) -> ObjectEstimate {
        ObjectEstimate {
            id: 2,
            pose: Pose::new(Vector3::new(0.7, 0.1, size[2] / 2.0), Vector3::z() * yaw),
            size,
            residual: 0.0,
        }
    }

    #[test]
    fn closes_perpendicular_to_the_principal_axis() {
        let p = plan_object(
            &HandConfig::default(),
            &estimate([0.15, 0.10, 0.10], 0.3),
            0.0,
        )
        .expect("fits");
        // Principal axis at 0.3 rad: closing axis at 0.3 - 90 deg (nearest to yaw 0).
        let yaw = tool_x_yaw(&p.pose);
        assert!(
            (yaw - (0.3 - std::f64::consts::FRAC_PI_2)).abs() < 1e-9,
            "{yaw}"
        );
        assert!((p.pose.translation.z - 0.05).abs() < 1e-12);
        assert_eq!(p.object, 2);
        // Preshape: the 10 cm side plus 3 cm of clearance and a 1.25 cm finger on each side.
        assert!((p.aperture - 0.185).abs() < 1e-12, "{}", p.aperture);
        // A box whose long side is y: the axis is y, the hand closes along x.
        let p = plan_object(
            &HandConfig::default(),
            &estimate([0.07, 0.10, 0.08], 0.0),
            0.0,
        )
        .expect("fits");
        assert!(tool_x_yaw(&p.pose).abs() < 1e-9);
    }

    #[test]
    fn too_wide_objects_are_refused_with_a_reason() {
        let err = plan_object(
            &HandConfig::default(),
            &estimate([0.4, 0.28, 0.1], 0.0),
            0.0,
        )
        .unwrap_err();
        assert!(err.contains("too wide"), "{err}");
        let err = plan(
            &HandConfig::default(),
            1,
            [f64::NAN, 0.0],
            0.1,
            0.0,
            0.1,
            0.0,
        )
        .unwrap_err();
        assert!(err.contains("non-finite"));
    }

    #[test]
    fn the_preshape_opens_the_clearance_beside_the_fingers_as_far_as_the_hand_opens() {
        let hand = HandConfig::default();
        let opening = |short: f64| {
            plan(&hand, 1, [0.7, 0.0], 0.1, 0.0, short, 0.0)
                .expect("fits")
                .aperture
        };
        // 7 cm: 7 + 2 x (3 + 1.25) cm between the fingers' axes.
        assert!((opening(0.07) - 0.155).abs() < 1e-12);
        // 23 cm fits with 3 cm clearance (29 cm of 30), the fingers' radius no longer: the
        // hand opens fully.
        assert_eq!(opening(0.23), hand.finger_distance);
    }

    #[test]
    fn shortest_rotation_is_chosen() {
        // Axis at 80 deg: closing at 170 deg or -10 deg; from yaw 0, -10 deg.
        let y = closing_yaw(80f64.to_radians(), 0.0);
        assert!((y.to_degrees() + 10.0).abs() < 1e-9, "{}", y.to_degrees());
    }
}
