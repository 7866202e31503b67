//! Carrying the object: the lift (lowered within the arm's reach) and the recovery from a
//! lift or place that cannot finish.

use super::{Phase, Sequencer};
use crate::control::sequencer::reach::reachable_length;
use flowgrasp_engine::payload::{ArmCommand, GripperCommand, Pose};

/// A lift lowered to stay within reach stops this far below the last reachable height, m.
const LIFT_MARGIN_M: f64 = 0.03;

impl Sequencer {
    /// The arm has stood still short of its goal for `stall_s` since the phase began: the
    /// motion was refused or stopped (a protective stop) and will not go on by itself.
    pub(super) fn stalled(&self) -> bool {
        let since = self.last_motion_us.max(self.phase_start);
        self.now.saturating_sub(since) as f64 * 1e-6 > self.p.stall_s
            && self.still()
            && !self.at_goal()
    }

    /// Lifts the hand from `tcp` to `lift_z`, or lower where the vertical line leaves the
    /// arm's configuration on the way (the edge of the reach: the elbow straightens) by
    /// the arm model: `LIFT_MARGIN_M` below the last reachable height.
    pub(super) fn start_lift(&mut self, tcp: Pose) {
        let mut up = tcp;
        up.translation.vector.z = self.p.lift_z;
        let rise = up.translation.z - tcp.translation.z;
        let reach = self
            .state
            .and_then(|s| reachable_length(&self.pbvs.arm, &s.joints, &tcp, &up));
        if let Some(reach) = reach.filter(|r| *r < rise.abs() - 1e-9) {
            let lowered = reach - LIFT_MARGIN_M;
            // No useful height within reach: lift anyway, the stall or timeout recovers.
            if rise > 0.0 && lowered > LIFT_MARGIN_M {
                let z = tcp.translation.z + lowered;
                up.translation.vector.z = z;
                let object = self.target.as_ref().map(|t| t.number);
                self.record(serde_json::json!({"type": "lift_lowered", "t": self.now, "object": object, "z": z, "lift_z": self.p.lift_z, "reachable_z": tcp.translation.z + reach}));
            }
        }
        self.move_l(up, self.p.move_speed);
        self.enter(Phase::Lift);
    }

    /// A lift or place that cannot finish (`why`): a held object is released where the hand
    /// is (the cell reports it outside the drop box) and excluded with the reason, then the
    /// arm goes home and the sequence goes on with the next object.
    pub(super) fn carry_failed(&mut self, why: &str) {
        let phase = self.phase.name();
        let holding = self.state.is_some_and(|s| s.gripper.holding.is_some());
        let at = self
            .tcp()
            .map(|t| [t.translation.x, t.translation.y, t.translation.z]);
        self.arm(ArmCommand::Stop { deceleration: 2.0 });
        let object = self.target.as_ref().map(|t| t.number);
        self.record(serde_json::json!({"type": "carry_failed", "t": self.now, "object": object, "phase": phase, "reason": why, "tcp": at, "released": holding}));
        self.searches = 0;
        if let Some(t) = self.target.take().filter(|_| holding) {
            self.excluded.push(t.xy);
            if let Some([x, y, _]) = at {
                self.excluded.push([x, y]);
            }
            let reason = format!("{phase} {why}: released where the hand was");
            self.record(serde_json::json!({"type": "skip", "t": self.now, "object": t.number, "xy": t.xy, "reason": reason}));
        }
        if holding {
            self.gripper(GripperCommand::Open);
            self.enter(Phase::Drop);
        } else {
            let next = self.next_after_object();
            self.go_home(next);
        }
    }
}
