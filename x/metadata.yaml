rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 60000000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 36046
  topics_with_message_count:
  - topic_metadata:
      name: /rig/motor_torque
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 6041
  - topic_metadata:
      name: /rig/controller_state
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 6001
  - topic_metadata:
      name: /rig/encoders
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 6001
  - topic_metadata:
      name: /rig/torque_command
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 6001
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 6001
  - topic_metadata:
      name: /rig/bit_load
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036854775807
          nsec: 4294967295
        lifespan:
          sec: 9223372036854775807
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036854775807
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
    message_count: 6001
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - x_0.mcap
  files:
  - path: x_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 60000000000
    message_count: 36046
  custom_data:
    scenario: fig3
    time_mode: lockstep
    revision: f78e4ba-dirty
    parameters: "# fig3 with every override applied (rigctl params)\n/**:\n  ros__parameters:\n\
      \    plant.J_t: 13.93\n    plant.J_b: 0.9\n    plant.c_t: 11.38\n    plant.c_d:\
      \ 0.005\n    plant.k_d: 10.0\n    bit.W_b: 1790.0\n    bit.R: 0.05\n    bit.mu_s:\
      \ 0.35\n    bit.mu_k: 0.175\n    bit.d_c: 20.0\n    bit.mu_str: 0.5\n    actuator.delay_s:\
      \ 0.4\n    actuator.min_torque_nm: 22.62\n    actuator.max_torque_nm: .inf\n\
      \    controller.omega_d: 3.1\n    controller.lambda: 0.8\n    controller.delta1:\
      \ 0.01\n    controller.delta2: 1.0e-05\n    controller.kappa: 1.0\n    controller.c_d_hat:\
      \ 0.0051\n    controller.c_t_hat: 10.47\n    controller.k_d_hat: 10.0\n    controller.J_t_hat:\
      \ 13.92\n    controller.eps_cd: 0.00255\n    controller.eps_ct: 3.0\n    controller.eps_kd:\
      \ 5.0\n    controller.eps_Jt: 2.0\n    controller.open_loop_torque_nm: 39.57\n\
      \    controller.on_intervals_s: []\n    run.sample_period_s: 0.01\n    run.duration_s:\
      \ 60.0\n    run.max_step_s: 0.002\n"
  ros_distro: jazzy
