//! The controller's TCP services and their ports: the standard ones (29999, 30001-30004)
//! shifted by `--ports-base P` as `P + (standard - 29999)`, so P = 29999 is the standard set
//! and tests can run servers side by side on other bases. The Barrett hand's serial line
//! over TCP (as a serial-to-TCP bridge serves it) has no standard port: it takes P + 6.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Service {
    Dashboard,
    Primary,
    Secondary,
    RealTime,
    Rtde,
    Hand,
}

pub const STANDARD_BASE: u16 = 29999;

impl Service {
    pub const ALL: [Service; 6] = [
        Service::Dashboard,
        Service::Primary,
        Service::Secondary,
        Service::RealTime,
        Service::Rtde,
        Service::Hand,
    ];

    pub fn standard_port(self) -> u16 {
        match self {
            Service::Dashboard => 29999,
            Service::Primary => 30001,
            Service::Secondary => 30002,
            Service::RealTime => 30003,
            Service::Rtde => 30004,
            Service::Hand => 30005,
        }
    }

    /// The port on `base`, `None` past 65535.
    pub fn port(self, base: u16) -> Option<u16> {
        base.checked_add(self.standard_port() - STANDARD_BASE)
    }

    /// Whether the service takes URScript.
    pub fn is_script(self) -> bool {
        matches!(
            self,
            Service::Primary | Service::Secondary | Service::RealTime
        )
    }
}

impl fmt::Display for Service {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Service::Dashboard => "dashboard",
            Service::Primary => "primary",
            Service::Secondary => "secondary",
            Service::RealTime => "realtime",
            Service::Rtde => "rtde",
            Service::Hand => "bh8",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ports_shift_with_the_base() {
        assert_eq!(Service::Rtde.port(STANDARD_BASE), Some(30004));
        assert_eq!(Service::Dashboard.port(40000), Some(40000));
        assert_eq!(Service::RealTime.port(40000), Some(40004));
        assert_eq!(Service::Rtde.port(65533), None);
        assert_eq!(Service::Hand.port(40000), Some(40006));
    }
}
