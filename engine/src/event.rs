//! The event: one brightness change at one pixel, with a microsecond timestamp.

use serde::{Deserialize, Serialize};

/// One event of a neuromorphic camera.
///
/// `t` is in microseconds (sensor or recording time). `polarity` is `true` for an ON event
/// (brightness increased), `false` for OFF. Events travel in batches ([`EventBatch`]), never
/// one timely record per event.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct Event {
    pub t: u64,
    pub x: u16,
    pub y: u16,
    pub polarity: bool,
}

impl Event {
    pub const fn new(t: u64, x: u16, y: u16, polarity: bool) -> Self {
        Event { t, x, y, polarity }
    }
}

/// A batch of events in time order (non-decreasing `t`).
pub type EventBatch = Vec<Event>;

/// Sensor resolution in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Resolution {
    pub width: u16,
    pub height: u16,
}

impl Resolution {
    pub const DAVIS346: Resolution = Resolution {
        width: 346,
        height: 260,
    };
    pub const DAVIS240: Resolution = Resolution {
        width: 240,
        height: 180,
    };

    pub fn contains(&self, x: u16, y: u16) -> bool {
        x < self.width && y < self.height
    }

    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}
