//! Hand-object collisions over a run: which hand parts overlap which objects, each new
//! overlap counted once and reported as a record.
//!
//! Exempt is the grasp target from the closing command until the hand opens again: fingers
//! are meant to touch it then (and a held object sits between them). Before the closing
//! command every object counts, the target too: an approach must not push through it.
//! A contact that breaks for less than `GAP_US` and comes back is the same collision: the
//! arm's TCP can jump for a single 2 ms tick (seen in MoveL, reported upstream), and that
//! must not count one push-through twice.

use super::BarrettHand;
use super::collision::{HandPart, HandVolumes};
use crate::scene::{ObjectState, SceneObject};
use nalgebra::Isometry3;
use std::collections::BTreeMap;

/// Longest break in a contact that still continues the same collision, microseconds.
pub const GAP_US: u64 = 20_000;

#[derive(Clone, Debug, Default)]
pub struct CollisionMonitor {
    /// (object, part) pairs in contact, with the last time they overlapped.
    touching: BTreeMap<(u32, HandPart), u64>,
    /// The object the hand is closing on or holding, if any.
    exempt: Option<u32>,
    total: u64,
    since_attempt: u64,
}

impl CollisionMonitor {
    /// Collisions so far.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// The hand starts closing on `target`: returns the collisions since the previous attempt
    /// (this attempt's approach) and exempts the target from now on.
    pub fn start_attempt(&mut self, target: Option<u32>) -> u64 {
        self.exempt = target;
        self.touching
            .retain(|(object, _), _| Some(*object) != target);
        std::mem::take(&mut self.since_attempt)
    }

    /// The hand opens: every object counts again.
    pub fn release(&mut self) {
        self.exempt = None;
    }

    /// Checks the hand at `tcp` (time `t_us`) against the objects on the table and returns a
    /// record for each part that started to overlap an object.
    pub fn check(
        &mut self,
        t_us: u64,
        tcp: &Isometry3<f64>,
        hand: &BarrettHand,
        objects: &[SceneObject],
    ) -> Vec<serde_json::Value> {
        let aperture = hand.aperture();
        let volumes = HandVolumes::new(hand.spread, aperture);
        let mut started = Vec::new();
        for object in objects {
            // Held objects move with the hand; placed ones lie in the drop box below it.
            if Some(object.id) == self.exempt || object.state != ObjectState::OnTable {
                continue;
            }
            for part in volumes.parts_touching(tcp, aperture, object) {
                if self.touching.insert((object.id, part), t_us).is_none() {
                    started.push((object.id, part));
                }
            }
        }
        self.touching
            .retain(|_, last| last.saturating_add(GAP_US) > t_us);
        self.total += started.len() as u64;
        self.since_attempt += started.len() as u64;
        started
            .into_iter()
            .map(|(object, part)| {
                serde_json::json!({
                    "type": "collision",
                    "t": t_us,
                    "object": object,
                    "part": part.name(),
                })
            })
            .collect()
    }
}
