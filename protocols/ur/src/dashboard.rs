//! The dashboard server (port 29999): one command per line, one reply line per command,
//! a greeting on connect. Reply texts follow UR's dashboard server documentation.

/// Sent when a client connects.
pub const GREETING: &str = "Connected: Universal Robots Dashboard Server";

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Command {
    PolyscopeVersion,
    RobotMode,
    SafetyMode,
    SafetyStatus,
    Running,
    ProgramState,
    PowerOn,
    PowerOff,
    BrakeRelease,
    Play,
    Pause,
    Stop,
    UnlockProtectiveStop,
    CloseSafetyPopup,
    ClosePopup,
    Popup(String),
    IsInRemoteControl,
    Load(String),
    GetLoadedProgram,
    IsProgramSaved,
    GetRobotModel,
    GetSerialNumber,
    Quit,
    Shutdown,
    /// Anything else, as received (trimmed).
    Unknown(String),
}

impl Command {
    /// Parses one line (without its newline); the controller ignores case and the spaces
    /// around the command.
    pub fn parse(line: &str) -> Command {
        let line = line.trim();
        let lower = line.to_ascii_lowercase();
        let arg = |prefix: &str| line[prefix.len()..].trim().to_owned();
        match lower.as_str() {
            "polyscopeversion" => Command::PolyscopeVersion,
            "robotmode" => Command::RobotMode,
            "safetymode" => Command::SafetyMode,
            "safetystatus" => Command::SafetyStatus,
            "running" => Command::Running,
            "programstate" => Command::ProgramState,
            "power on" => Command::PowerOn,
            "power off" => Command::PowerOff,
            "brake release" => Command::BrakeRelease,
            "play" => Command::Play,
            "pause" => Command::Pause,
            "stop" => Command::Stop,
            "unlock protective stop" => Command::UnlockProtectiveStop,
            "close safety popup" => Command::CloseSafetyPopup,
            "close popup" => Command::ClosePopup,
            "is in remote control" => Command::IsInRemoteControl,
            "get loaded program" => Command::GetLoadedProgram,
            "isprogramsaved" => Command::IsProgramSaved,
            "get robot model" => Command::GetRobotModel,
            "get serial number" => Command::GetSerialNumber,
            "quit" => Command::Quit,
            "shutdown" => Command::Shutdown,
            _ if lower.starts_with("popup ") => Command::Popup(arg("popup ")),
            _ if lower.starts_with("load ") => Command::Load(arg("load ")),
            _ => Command::Unknown(line.to_owned()),
        }
    }
}

/// The controller's answer to a command it does not know.
pub fn not_understood(line: &str) -> String {
    format!("could not understand: '{line}'")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_commands_case_blind_with_arguments() {
        assert_eq!(
            Command::parse("PolyscopeVersion"),
            Command::PolyscopeVersion
        );
        assert_eq!(
            Command::parse("  unlock protective stop\r"),
            Command::UnlockProtectiveStop
        );
        assert_eq!(Command::parse("programState"), Command::ProgramState);
        assert_eq!(
            Command::parse("popup Hello there"),
            Command::Popup("Hello there".into())
        );
        assert_eq!(
            Command::parse("load /programs/a.urp"),
            Command::Load("/programs/a.urp".into())
        );
        assert_eq!(
            Command::parse("fly away"),
            Command::Unknown("fly away".into())
        );
        assert_eq!(
            not_understood("fly away"),
            "could not understand: 'fly away'"
        );
    }
}
