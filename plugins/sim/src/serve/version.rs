//! The controller version the server answers with: an e-Series on PolyScope 5.4 (older
//! than the versions whose extra variables ur_rtde 1.6 asks for: `payload` 5.5.1,
//! `ft_raw_wrench` 5.9, `actual_current_as_torque` 5.23), or a CB3 (`--cb3`), whose RTDE
//! output runs at most at 125 Hz.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerVersion {
    pub major: u32,
    pub minor: u32,
    pub bugfix: u32,
    pub build: u32,
}

pub const E_SERIES: ControllerVersion = ControllerVersion {
    major: 5,
    minor: 4,
    bugfix: 3,
    build: 0,
};
pub const CB3: ControllerVersion = ControllerVersion {
    major: 3,
    minor: 15,
    bugfix: 7,
    build: 0,
};

impl ControllerVersion {
    /// The dashboard's `PolyscopeVersion` number (clients match `\d+.\d+.\d+.\d+`).
    pub fn polyscope(&self) -> String {
        format!(
            "{}.{}.{}.{}",
            self.major, self.minor, self.bugfix, self.build
        )
    }

    /// Highest RTDE output frequency, Hz.
    pub fn max_frequency(&self) -> f64 {
        if self.major >= 5 { 500.0 } else { 125.0 }
    }
}
