#![no_main]
// Fuzzes the ROS 1 and CDR message decoders on arbitrary bytes.
use flowgrasp_formats::ros_msgs::{self, Wire};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for wire in [Wire::Ros1, Wire::Cdr] {
        let _ = ros_msgs::event_packet(data, wire);
        let mut out = Vec::new();
        let _ = ros_msgs::dvs_event_array(data, wire, &mut out);
        let _ = ros_msgs::pose_stamped(data, wire);
        let _ = ros_msgs::camera_info(data, wire);
    }
});
