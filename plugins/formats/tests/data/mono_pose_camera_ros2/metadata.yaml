rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 190000000
  files:
  - duration:
      nanoseconds: 190000000
    message_count: 41
    path: mono_pose_camera_ros2.mcap
    starting_time:
      nanoseconds_since_epoch: 100000000000
  message_count: 41
  relative_file_paths:
  - mono_pose_camera_ros2.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 100000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 20
    topic_metadata:
      name: /events
      offered_qos_profiles: []
      serialization_format: cdr
      type: event_camera_msgs/msg/EventPacket
      type_description_hash: 
        RIHS01_d6fa176260b1f37e5a40845305315e150a0f18191241eb64f407442aa29844aa
  - message_count: 20
    topic_metadata:
      name: /pose
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 1
    topic_metadata:
      name: /camera_info
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/CameraInfo
      type_description_hash: 
        RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275
  version: 9
