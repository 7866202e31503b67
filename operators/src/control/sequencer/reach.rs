//! How far along a straight TCP line the arm can go without leaving the configuration it is
//! in, by the arm model the sequencer already holds for PBVS (a graph parameter, the UR10
//! by default). A `movel` keeps the arm's configuration: where the line runs into a
//! singularity (the elbow straight at the edge of the reach) the controller stops, so a
//! carry height must be chosen below it.

use super::super::kinematics::{Arm, Joints};
use flowgrasp_engine::payload::Pose;

/// Steps along the line, metres.
const STEP_M: f64 = 0.01;
/// A step turning some joint more than this is the singularity or a jump to another IK
/// branch: well above the steps of a lift over the table's usual reach (docs/tuning.md).
const MAX_JOINT_STEP: f64 = 0.1;
/// The model must put the TCP this close to where the arm reports it, else it is not this
/// arm's model and says nothing.
const MODEL_AGREES_M: f64 = 1e-3;

/// The length of `from` -> `to` (metres) the arm can follow from `joints` before the line
/// leaves its configuration; `None` when the model does not describe the arm (its TCP at
/// `joints` is not `from`).
pub fn reachable_length(arm: &Arm, joints: &Joints, from: &Pose, to: &Pose) -> Option<f64> {
    let fk = arm.fk(joints);
    if (fk.translation.vector - from.translation.vector).norm() > MODEL_AGREES_M {
        return None;
    }
    let length = (to.translation.vector - from.translation.vector).norm();
    let steps = (length / STEP_M).ceil() as usize;
    let mut q = *joints;
    for i in 1..=steps {
        let s = i as f64 / steps as f64;
        let Ok(next) = arm.ik(&along(from, to, s), &q) else {
            return Some(length * (i - 1) as f64 / steps as f64);
        };
        if (0..6).any(|j| (next[j] - q[j]).abs() > MAX_JOINT_STEP) {
            return Some(length * (i - 1) as f64 / steps as f64);
        }
        q = next;
    }
    Some(length)
}

/// The pose at fraction `s` of the line `from` -> `to` (position lerp, rotation slerp: a
/// `movel`'s path).
pub fn along(from: &Pose, to: &Pose, s: f64) -> Pose {
    Pose::from_parts(
        from.translation
            .vector
            .lerp(&to.translation.vector, s)
            .into(),
        from.rotation.slerp(&to.rotation, s),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The octahedron-6 of shapes seed 9 at (0.90, 0.18): the elbow straightens at 0.39 m.
    #[test]
    fn a_lift_at_the_edge_of_the_reach_stops_below_the_straight_elbow() {
        let arm = Arm::ur10(0.25);
        let q = [0.374, -2.424, -0.953, 1.806, -1.571, 0.835];
        let from = arm.fk(&q);
        let mut to = from;
        to.translation.vector.z = 0.40;
        let reach = reachable_length(&arm, &q, &from, &to).expect("the model is the arm");
        let top = from.translation.z + reach;
        assert!((0.37..0.395).contains(&top), "reachable up to z = {top}");
        // Nearer the base the whole lift is reachable.
        let mut near = from;
        near.translation.vector.x = 0.75;
        let q_near = arm.ik(&near, &q).expect("reachable");
        let mut up = near;
        up.translation.vector.z = 0.40;
        let whole = (0.40 - near.translation.z).abs();
        let got = reachable_length(&arm, &q_near, &near, &up).expect("the model is the arm");
        assert!((got - whole).abs() < 1e-12, "{got} of {whole}");
        // Joints the model does not put at `from`: no answer.
        assert!(reachable_length(&arm, &[0.0; 6], &from, &to).is_none());
    }
}
