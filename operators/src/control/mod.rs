//! Control operators of the closed-loop grasping pipelines: visual servoing (`control.evs`),
//! position-based servoing (`control.pbvs`), the Barrett grasp plan (`grasp.barrett`) and the
//! multi-object state machine (`task.sequencer`).

pub mod barrett;
pub mod evs;
pub mod geometry;
pub mod hand_eye;
pub mod kinematics;
pub mod pbvs;
pub mod sequencer;
pub mod waypoints;

use flowgrasp_engine::Registry;

pub fn register(registry: &mut Registry) {
    registry.register(evs::spec());
    registry.register(pbvs::spec());
    registry.register(barrett::spec());
    registry.register(sequencer::spec());
    registry.register(waypoints::spec());
}
