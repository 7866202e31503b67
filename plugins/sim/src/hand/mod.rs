//! The Barrett hand (BH8): one spread joint (0..pi) and three fingers that open and close
//! together in `closing_time`. Closing computes the grasp outcome from contact geometry
//! (`grasp`); the world applies it when the fingers reach the object. Palm and finger volumes
//! (`collision`) tell when the hand runs into an object (`contacts`).

mod collision;
mod contacts;
mod grasp;

pub use collision::{FINGER_LENGTH, FINGER_RADIUS, HandPart, HandVolumes, PALM_HALF};
pub use contacts::CollisionMonitor;
pub use grasp::{
    FINGER_OFFSET, FRICTION, GraspOutcome, MAX_ALIGN_DEG, finger_ray, first_contact, grasp_outcome,
};

use flowgrasp_engine::payload::{GripperCommand, GripperState};

/// Barrett BH8 spread range (ROBOT_PROTOCOLS.md: spread 0..pi rad).
pub const SPREAD_MAX: f64 = std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub enum FingerMotion {
    Still,
    /// Closing since `start_us`; stops at `stop_at` closure (contact) or 1.
    Closing {
        start_us: u64,
        from: f64,
        stop_at: f64,
    },
    /// Moving to the `to` closure since `start_us`, without grasping: opening (to 0) or a
    /// preshape.
    Moving {
        start_us: u64,
        from: f64,
        to: f64,
    },
}

#[derive(Clone, Debug)]
pub struct BarrettHand {
    /// Distance between the two finger sides when fully open, metres.
    pub max_aperture: f64,
    /// Time to close fully from open, seconds.
    pub closing_time_s: f64,
    /// Spread joint speed, rad/s.
    pub spread_speed: f64,
    pub spread: f64,
    pub spread_target: f64,
    pub closure: f64,
    pub motion: FingerMotion,
    /// A Close was accepted and no Open or Preshape since: the fingers are on their way
    /// to, or stopped at, their contact.
    pub closed: bool,
    pub holding: Option<u32>,
}

/// What a gripper command asks the world to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HandAction {
    None,
    /// Start closing: the world computes the grasp outcome now.
    Close,
    /// Start opening: the world releases a held object now.
    Open,
}

impl BarrettHand {
    pub fn new(max_aperture: f64, closing_time_s: f64) -> Self {
        BarrettHand {
            max_aperture,
            closing_time_s,
            spread_speed: 1.0,
            spread: 0.0,
            spread_target: 0.0,
            closure: 0.0,
            motion: FingerMotion::Still,
            closed: false,
            holding: None,
        }
    }

    /// Current distance between the finger sides, metres.
    pub fn aperture(&self) -> f64 {
        self.max_aperture * (1.0 - self.closure)
    }

    pub fn state(&self) -> GripperState {
        GripperState {
            spread: self.spread,
            closure: self.closure,
            holding: self.holding,
        }
    }

    /// Accepts a command or refuses it with the reason.
    pub fn command(&mut self, command: &GripperCommand, now_us: u64) -> Result<HandAction, String> {
        match command {
            GripperCommand::Spread(angle) => {
                if !(0.0..=SPREAD_MAX).contains(angle) {
                    return Err(format!("spread {angle} rad outside 0..pi"));
                }
                if self.closure > 0.0 {
                    return Err("spread refused: the fingers are not open".into());
                }
                self.spread_target = *angle;
                Ok(HandAction::None)
            }
            GripperCommand::Close => {
                // A preshaped (part-closed) hand may close; a closed one has nothing left.
                if self.holding.is_some() || self.closed {
                    return Err("close refused: the hand is already closed or closing".into());
                }
                self.closed = true;
                self.motion = FingerMotion::Closing {
                    start_us: now_us,
                    from: self.closure,
                    stop_at: 1.0,
                };
                Ok(HandAction::Close)
            }
            GripperCommand::Open => {
                self.closed = false;
                self.motion = FingerMotion::Moving {
                    start_us: now_us,
                    from: self.closure,
                    to: 0.0,
                };
                Ok(HandAction::Open)
            }
            GripperCommand::Preshape(aperture) => {
                if !(*aperture > 0.0 && *aperture <= self.max_aperture) {
                    return Err(format!(
                        "preshape {aperture} m outside 0..{} m",
                        self.max_aperture
                    ));
                }
                if self.holding.is_some() || self.closed {
                    return Err("preshape refused: the hand is grasping".into());
                }
                self.motion = FingerMotion::Moving {
                    start_us: now_us,
                    from: self.closure,
                    to: 1.0 - aperture / self.max_aperture,
                };
                Ok(HandAction::None)
            }
        }
    }

    /// Whether the fingers and the spread are at rest (a supervisory command is complete).
    pub fn is_idle(&self) -> bool {
        self.motion == FingerMotion::Still && self.spread == self.spread_target
    }

    /// The closure at which the current closing stops (the grasp's contact closure).
    pub fn stop_closing_at(&mut self, closure: f64) {
        if let FingerMotion::Closing { stop_at, .. } = &mut self.motion {
            *stop_at = closure.clamp(0.0, 1.0);
        }
    }

    /// Time at which the current closing reaches its stop, microseconds.
    pub fn contact_time(&self) -> Option<u64> {
        match self.motion {
            FingerMotion::Closing {
                start_us,
                from,
                stop_at,
            } => Some(start_us + ((stop_at - from).max(0.0) * self.closing_time_s * 1e6) as u64),
            _ => None,
        }
    }

    /// Advances the fingers and the spread to `now_us` (dt seconds since the last call).
    pub fn tick(&mut self, now_us: u64, dt: f64) {
        let step = self.spread_speed * dt;
        self.spread += (self.spread_target - self.spread).clamp(-step, step);
        let rate = 1.0 / self.closing_time_s;
        match self.motion.clone() {
            FingerMotion::Still => {}
            FingerMotion::Closing {
                start_us,
                from,
                stop_at,
            } => {
                let t = now_us.saturating_sub(start_us) as f64 * 1e-6;
                self.closure = (from + rate * t).min(stop_at);
                if self.closure >= stop_at {
                    self.motion = FingerMotion::Still;
                }
            }
            FingerMotion::Moving { start_us, from, to } => {
                let step = rate * now_us.saturating_sub(start_us) as f64 * 1e-6;
                if step >= (to - from).abs() {
                    self.closure = to;
                    self.motion = FingerMotion::Still;
                } else {
                    self.closure = from + step * (to - from).signum();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closing_takes_the_closing_time_and_stops_at_contact() {
        let mut hand = BarrettHand::new(0.3, 1.0);
        assert_eq!(
            hand.command(&GripperCommand::Close, 0),
            Ok(HandAction::Close)
        );
        hand.stop_closing_at(0.6);
        assert_eq!(hand.contact_time(), Some(600_000));
        let mut t = 0;
        while t < 2_000_000 {
            t += 2000;
            hand.tick(t, 0.002);
        }
        assert!((hand.closure - 0.6).abs() < 1e-12);
        assert!((hand.aperture() - 0.12).abs() < 1e-12);
        assert!(hand.command(&GripperCommand::Close, t).is_err());
        hand.command(&GripperCommand::Open, t).expect("open");
        for _ in 0..400 {
            t += 2000;
            hand.tick(t, 0.002);
        }
        assert_eq!(hand.closure, 0.0);
    }

    #[test]
    fn a_preshape_moves_the_fingers_to_an_opening_and_the_grasp_closes_from_there() {
        let mut hand = BarrettHand::new(0.3, 1.0);
        assert!(hand.command(&GripperCommand::Preshape(0.31), 0).is_err());
        assert!(hand.command(&GripperCommand::Preshape(0.0), 0).is_err());
        assert_eq!(
            hand.command(&GripperCommand::Preshape(0.18), 0),
            Ok(HandAction::None)
        );
        // 0.3 -> 0.18 m is closure 0.4, reached after 0.4 s of the 1 s closing time.
        hand.tick(200_000, 0.2);
        assert!((hand.closure - 0.2).abs() < 1e-12);
        hand.tick(600_000, 0.4);
        assert!((hand.aperture() - 0.18).abs() < 1e-12);
        assert_eq!(hand.motion, FingerMotion::Still);
        assert_eq!(
            hand.command(&GripperCommand::Close, 600_000),
            Ok(HandAction::Close)
        );
        assert!(
            hand.command(&GripperCommand::Preshape(0.2), 600_000)
                .is_err()
        );
        hand.stop_closing_at(0.7);
        // From closure 0.4 to 0.7 at 1/s: 0.3 s (to the microsecond, rounding down).
        let contact = hand.contact_time().expect("closing");
        assert!((899_999..=900_000).contains(&contact), "{contact}");
    }

    #[test]
    fn spread_is_limited_and_rate_limited() {
        let mut hand = BarrettHand::new(0.3, 1.0);
        assert!(hand.command(&GripperCommand::Spread(4.0), 0).is_err());
        hand.command(&GripperCommand::Spread(1.0), 0)
            .expect("in range");
        hand.tick(2000, 0.5);
        assert!((hand.spread - 0.5).abs() < 1e-12);
        hand.tick(4000, 0.6);
        assert!((hand.spread - 1.0).abs() < 1e-12);
    }
}
