//! The standard RTDE variables and their wire types (UR's RTDE guide; names as in
//! Universal_Robots_Client_Library's exhaustive output recipe). Outputs are what the
//! controller streams; inputs are what a client may write. The input registers can also be
//! read back as outputs.

use super::WireType;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Output,
    Input,
}

const OUTPUTS: &[(&str, WireType)] = &[
    ("timestamp", WireType::Double),
    ("target_q", WireType::Vector6d),
    ("target_qd", WireType::Vector6d),
    ("target_qdd", WireType::Vector6d),
    ("target_current", WireType::Vector6d),
    ("target_moment", WireType::Vector6d),
    ("actual_q", WireType::Vector6d),
    ("actual_qd", WireType::Vector6d),
    ("actual_current", WireType::Vector6d),
    ("joint_control_output", WireType::Vector6d),
    ("actual_TCP_pose", WireType::Vector6d),
    ("actual_TCP_speed", WireType::Vector6d),
    ("actual_TCP_force", WireType::Vector6d),
    ("target_TCP_pose", WireType::Vector6d),
    ("target_TCP_speed", WireType::Vector6d),
    ("actual_digital_input_bits", WireType::Uint64),
    ("joint_temperatures", WireType::Vector6d),
    ("actual_execution_time", WireType::Double),
    ("robot_mode", WireType::Int32),
    ("joint_mode", WireType::Vector6Int32),
    ("safety_mode", WireType::Int32),
    ("safety_status", WireType::Int32),
    ("actual_tool_accelerometer", WireType::Vector3d),
    ("speed_scaling", WireType::Double),
    ("target_speed_fraction", WireType::Double),
    ("actual_momentum", WireType::Double),
    ("actual_main_voltage", WireType::Double),
    ("actual_robot_voltage", WireType::Double),
    ("actual_robot_current", WireType::Double),
    ("actual_joint_voltage", WireType::Vector6d),
    ("actual_digital_output_bits", WireType::Uint64),
    ("runtime_state", WireType::Uint32),
    ("elbow_position", WireType::Vector3d),
    ("elbow_velocity", WireType::Vector3d),
    ("robot_status_bits", WireType::Uint32),
    ("safety_status_bits", WireType::Uint32),
    ("analog_io_types", WireType::Uint32),
    ("standard_analog_input0", WireType::Double),
    ("standard_analog_input1", WireType::Double),
    ("standard_analog_output0", WireType::Double),
    ("standard_analog_output1", WireType::Double),
    ("io_current", WireType::Double),
    ("euromap67_input_bits", WireType::Uint32),
    ("euromap67_output_bits", WireType::Uint32),
    ("euromap67_24V_voltage", WireType::Double),
    ("euromap67_24V_current", WireType::Double),
    ("tool_mode", WireType::Uint32),
    ("tool_analog_input_types", WireType::Uint32),
    ("tool_analog_input0", WireType::Double),
    ("tool_analog_input1", WireType::Double),
    ("tool_output_voltage", WireType::Int32),
    ("tool_output_current", WireType::Double),
    ("tool_temperature", WireType::Double),
    ("tcp_force_scalar", WireType::Double),
    ("output_bit_registers0_to_31", WireType::Uint32),
    ("output_bit_registers32_to_63", WireType::Uint32),
    ("input_bit_registers0_to_31", WireType::Uint32),
    ("input_bit_registers32_to_63", WireType::Uint32),
    ("tool_output_mode", WireType::Uint8),
    ("tool_digital_output0_mode", WireType::Uint8),
    ("tool_digital_output1_mode", WireType::Uint8),
    ("payload", WireType::Double),
    ("payload_cog", WireType::Vector3d),
    ("payload_inertia", WireType::Vector6d),
    ("ft_raw_wrench", WireType::Vector6d),
    ("actual_current_as_torque", WireType::Vector6d),
    ("script_control_line", WireType::Uint32),
];

const INPUTS: &[(&str, WireType)] = &[
    ("speed_slider_mask", WireType::Uint32),
    ("speed_slider_fraction", WireType::Double),
    ("standard_digital_output_mask", WireType::Uint8),
    ("standard_digital_output", WireType::Uint8),
    ("configurable_digital_output_mask", WireType::Uint8),
    ("configurable_digital_output", WireType::Uint8),
    ("tool_digital_output_mask", WireType::Uint8),
    ("tool_digital_output", WireType::Uint8),
    ("standard_analog_output_mask", WireType::Uint8),
    ("standard_analog_output_type", WireType::Uint8),
    ("standard_analog_output_0", WireType::Double),
    ("standard_analog_output_1", WireType::Double),
    ("input_bit_registers0_to_31", WireType::Uint32),
    ("input_bit_registers32_to_63", WireType::Uint32),
    ("external_force_torque", WireType::Vector6d),
];

/// `prefix` + N with N in `range`: the numbered registers.
fn numbered(name: &str, prefix: &str, range: std::ops::Range<u32>) -> bool {
    name.strip_prefix(prefix)
        .filter(|n| !n.is_empty() && (n.len() == 1 || !n.starts_with('0')))
        .and_then(|n| n.parse::<u32>().ok())
        .is_some_and(|n| range.contains(&n))
}

/// The numbered register families shared by both directions' names.
fn register(name: &str, side: &str) -> Option<WireType> {
    if numbered(name, &format!("{side}_int_register_"), 0..48) {
        Some(WireType::Int32)
    } else if numbered(name, &format!("{side}_double_register_"), 0..48) {
        Some(WireType::Double)
    } else if numbered(name, &format!("{side}_bit_register_"), 64..128) {
        Some(WireType::Bool)
    } else {
        None
    }
}

/// The type of an output variable, `None` if the controller does not serve it.
pub fn output_type(name: &str) -> Option<WireType> {
    OUTPUTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .or_else(|| register(name, "output"))
        .or_else(|| register(name, "input"))
}

/// The type of an input variable, `None` if a client cannot write it.
pub fn input_type(name: &str) -> Option<WireType> {
    INPUTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .or_else(|| register(name, "input"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_variables_and_registers_have_their_wire_types() {
        assert_eq!(output_type("actual_q"), Some(WireType::Vector6d));
        assert_eq!(output_type("runtime_state"), Some(WireType::Uint32));
        assert_eq!(output_type("robot_mode"), Some(WireType::Int32));
        assert_eq!(output_type("joint_mode"), Some(WireType::Vector6Int32));
        assert_eq!(output_type("output_int_register_47"), Some(WireType::Int32));
        assert_eq!(output_type("output_int_register_48"), None);
        assert_eq!(output_type("output_int_register_07"), None);
        assert_eq!(
            output_type("output_double_register_0"),
            Some(WireType::Double)
        );
        assert_eq!(output_type("output_bit_register_64"), Some(WireType::Bool));
        assert_eq!(output_type("output_bit_register_63"), None);
        // Inputs read back as outputs.
        assert_eq!(
            output_type("input_double_register_3"),
            Some(WireType::Double)
        );
        assert_eq!(output_type("no_such_variable"), None);
        assert_eq!(input_type("input_int_register_0"), Some(WireType::Int32));
        assert_eq!(input_type("speed_slider_fraction"), Some(WireType::Double));
        assert_eq!(input_type("actual_q"), None);
        assert_eq!(input_type("output_int_register_0"), None);
    }
}
