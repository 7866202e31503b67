//! Controller modes and status bits as RTDE streams them and the dashboard names them
//! (RTDE guide: `robot_mode`, `safety_mode`, `robot_status_bits`, `safety_status_bits`,
//! `runtime_state`).

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotMode {
    PowerOff = 3,
    PowerOn = 4,
    Idle = 5,
    Running = 7,
}

impl RobotMode {
    pub fn name(self) -> &'static str {
        match self {
            RobotMode::PowerOff => "POWER_OFF",
            RobotMode::PowerOn => "POWER_ON",
            RobotMode::Idle => "IDLE",
            RobotMode::Running => "RUNNING",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SafetyMode {
    Normal = 1,
    ProtectiveStop = 3,
}

impl SafetyMode {
    pub fn name(self) -> &'static str {
        match self {
            SafetyMode::Normal => "NORMAL",
            SafetyMode::ProtectiveStop => "PROTECTIVE_STOP",
        }
    }

    /// `safety_status_bits`: bit 0 normal mode, bit 2 protective stopped, bit 10 stopped
    /// due to safety.
    pub fn status_bits(self) -> u32 {
        match self {
            SafetyMode::Normal => 1,
            SafetyMode::ProtectiveStop => (1 << 2) | (1 << 10),
        }
    }
}

/// `robot_status_bits`: bit 0 power on, bit 1 program running.
pub fn robot_status_bits(mode: RobotMode, program_running: bool) -> u32 {
    let power = u32::from(mode != RobotMode::PowerOff);
    power | (u32::from(program_running) << 1)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RuntimeState {
    Stopped = 1,
    Playing = 2,
    Paused = 4,
}

impl RuntimeState {
    /// The word of the dashboard's `programState` reply.
    pub fn name(self) -> &'static str {
        match self {
            RuntimeState::Stopped => "STOPPED",
            RuntimeState::Playing => "PLAYING",
            RuntimeState::Paused => "PAUSED",
        }
    }
}

/// The name of any `robot_mode` code (RTDE guide), for messages about a real arm's modes.
pub fn robot_mode_name(code: i32) -> &'static str {
    match code {
        -1 => "NO_CONTROLLER",
        0 => "DISCONNECTED",
        1 => "CONFIRM_SAFETY",
        2 => "BOOTING",
        3 => "POWER_OFF",
        4 => "POWER_ON",
        5 => "IDLE",
        6 => "BACKDRIVE",
        7 => "RUNNING",
        8 => "UPDATING_FIRMWARE",
        _ => "UNKNOWN",
    }
}

/// The name of any `safety_mode` code (RTDE guide).
pub fn safety_mode_name(code: i32) -> &'static str {
    match code {
        1 => "NORMAL",
        2 => "REDUCED",
        3 => "PROTECTIVE_STOP",
        4 => "RECOVERY",
        5 => "SAFEGUARD_STOP",
        6 => "SYSTEM_EMERGENCY_STOP",
        7 => "ROBOT_EMERGENCY_STOP",
        8 => "VIOLATION",
        9 => "FAULT",
        10 => "VALIDATE_JOINT_ID",
        11 => "UNDEFINED_SAFETY_MODE",
        12 => "AUTOMATIC_MODE_SAFEGUARD_STOP",
        13 => "SYSTEM_THREE_POSITION_ENABLING_STOP",
        _ => "UNKNOWN",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_bits_are_the_controllers() {
        assert_eq!(RobotMode::Running as i32, 7);
        assert_eq!(SafetyMode::ProtectiveStop as i32, 3);
        assert_eq!(SafetyMode::ProtectiveStop.status_bits(), 0x404);
        assert_eq!(SafetyMode::Normal.status_bits(), 1);
        assert_eq!(robot_status_bits(RobotMode::Running, true), 3);
        assert_eq!(robot_status_bits(RobotMode::PowerOff, false), 0);
        assert_eq!(RuntimeState::Playing as u32, 2);
        assert_eq!(
            safety_mode_name(SafetyMode::ProtectiveStop as i32),
            "PROTECTIVE_STOP"
        );
        assert_eq!(safety_mode_name(7), "ROBOT_EMERGENCY_STOP");
        assert_eq!(robot_mode_name(RobotMode::PowerOff as i32), "POWER_OFF");
        assert_eq!(robot_mode_name(42), "UNKNOWN");
    }
}
