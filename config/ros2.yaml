# tines over ROS 2 (issue 16): the robot, cameras and F/T sensor of a ROS 2 cell, served
# under the names the trees use. Trees do not change; only this file does, per cell.
#
#   tines run trees/hapticvis.yaml --config config/ros2.yaml
#
# The bridge is pure Rust (ros2-client over RustDDS) and speaks to a stock ROS 2 using
# Fast DDS: nothing from ROS is installed to build or run tines. Every service names the
# DDS domain it joins (ROS_DOMAIN_ID) in `link`; services with the same domain and node
# share one participant. QoS per topic: { reliability: reliable | best_effort,
# durability: volatile | transient_local, depth: N }. Keys and defaults:
# plugins/ros2/src/config.rs. Frames, limits and camera calibration below are those of the
# simulated cell (tines-ros2-sim, plugins/ros2/src/sim_bridge.rs), so that
#
#   tines-ros2-sim --plate config/plates/plate1.yaml --seed 0 &
#   tines run trees/hapticvis.yaml --config config/ros2.yaml
#
# clears a simulated plate through ROS 2; a lab puts its own calibration here.
plugins: [ros2]

services:
  # The wrist F/T sensor (interface ForceTorque) from geometry_msgs/WrenchStamped, as
  # published by e.g. a Net F/T or Bota ROS 2 driver. Header stamps are kept (mapped onto
  # the engine clock through the wall clock: run a clock sync, e.g. chrony, between
  # machines); loss is counted from DDS sequence numbers; stale after 100 ms of silence.
  # Tare: `local: { samples: 100 }` averages here; `service: { name: /ft/tare }` calls the
  # sensor driver's std_srvs/Trigger instead.
  ft:
    type: Ros2ForceTorque
    config:
      link: { domain_id: 0, node: tines }
      topic: /ft/wrench
      # Sensor data (best effort) with 100 ms of history at 1 kHz, not ROS's 5 samples.
      qos: { reliability: best_effort, depth: 100 }
      stale_after_s: 0.1
      tare: { local: { samples: 100 } }
      stamps: header

  # The arm (interface Robot). The bridge streams Cartesian setpoints of the tine tip
  # (PoseStamped, orientation Rz(roll)·Ry(pitch)) every control period and TwistStamped for
  # servoing; the arm's controller (a Cartesian impedance controller, MoveIt Servo) tracks
  # them and publishes the tool pose. Force guards run here on the wrench stream; every
  # stop (halt, shutdown, SIGINT/SIGTERM/SIGHUP) sends a zero twist and a hold at the
  # measured pose. Workspace and speed limits are the simulated cell's.
  robot:
    type: Ros2Robot
    config:
      link: { domain_id: 0, node: tines }
      target_topic: /arm/target_pose
      twist_topic: /arm/target_twist
      pose_topic: /arm/pose
      frame_id: base_link
      command_qos: { reliability: reliable, depth: 10 }
      pose_qos: { reliability: best_effort, depth: 5 }
      wrench_topic: /ft/wrench
      wrench_qos: { reliability: best_effort, depth: 100 }
      guard_tare_samples: 20
      wrench_stale_after_s: 0.1
      pose_stale_after_s: 0.2
      position_tolerance_m: 0.002
      angle_tolerance_rad: 0.02
      workspace_min: [0.25, -0.3, 0.0]
      workspace_max: [0.8, 0.3, 0.6]
      max_speed: 0.5
      max_angular_speed: 2.0
      control_period_s: 0.002

  # The overhead RGB-D camera (interface Camera), topics as realsense2_camera publishes
  # them with align_depth; colour rgb8/bgr8, depth 16UC1 (mm) or 32FC1 (m) registered to
  # colour, paired by stamp. Extrinsics: camera optical frame to robot base, [x y z w].
  overhead_camera:
    type: Ros2Camera
    config:
      link: { domain_id: 0, node: tines }
      color_topic: /overhead/color/image_raw
      depth_topic: /overhead/aligned_depth_to_color/image_raw
      info_topic: /overhead/color/camera_info
      qos: { reliability: best_effort, depth: 5 }
      pair_tolerance_s: 0.005
      capture_timeout_s: 1.0
      stale_after_s: 0.5
      camera_to_robot: { translation: [0.5, 0.0, 0.47], rotation: [-0.707106781, 0.707106781, 0.0, 0.0] }

  # The wrist camera on the fork mount: its pose is the arm's measured tool pose at the
  # image's stamp times the mount (hand-eye calibration, optical frame in the tool frame).
  wrist_camera:
    type: Ros2Camera
    config:
      link: { domain_id: 0, node: tines }
      color_topic: /wrist/color/image_raw
      depth_topic: /wrist/aligned_depth_to_color/image_raw
      info_topic: /wrist/color/camera_info
      qos: { reliability: best_effort, depth: 5 }
      mount:
        pose_topic: /arm/pose
        tool_to_camera: { translation: [-0.06, 0.0, 0.12], rotation: [-0.691080038, 0.691080038, -0.149694291, 0.149694291] }

  # The paper's human operator, over ROS 2 services: std_srvs/Trigger to take the bite off
  # the fork, tines_msgs/srv/RemoveItemAt (a point) to remove an item by hand. An operator
  # console answers them (tines-ros2-sim does in the tests).
  operator:
    type: Ros2Operator
    config:
      link: { domain_id: 0, node: tines }
      remove_from_fork_service: /operator/remove_from_fork
      remove_item_service: /operator/remove_item_at
      timeout_s: 60
