format_version: 1
name: shared_reach
description: >-
  A worker beside the table reaches into the shared workspace, to the robot's pick station,
  just as the robot comes down for its second pick, then steps back.
seed: 2
duration_s: 35.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 2, speed_scale: 0.5}
humans:
  - name: worker
    height_m: 1.70
    start: {xy_m: [1.05, -0.45]}
    motion:
      - {intention: idle, duration_s: 7.0}
      - {intention: reach, hand: right, target_m: [0.5, -0.36, 0.12], speed_mps: 1.2, hold_s: 2.5}
      - {intention: idle, duration_s: 2.0}
      - {intention: retreat, to_xy_m: [2.2, -0.7], speed_mps: 1.0}
occluders:
  - {kind: tool_cabinet, xy_m: [1.1, -1.2], yaw_rad: 0.0}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only,
  # between side fences that reach 1.75 m in front of the robot
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
  - {min_xy_m: [0.95, 1.0], max_xy_m: [1.75, 6.0], note: "left fence, in front of the table"}
  - {min_xy_m: [0.95, -6.0], max_xy_m: [1.75, -1.0], note: "right fence, in front of the table"}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.35, 0.0, 0.95], look_at_m: [1.0, -0.2, 0.1], fovy_deg: 75.0}
  - {name: cam_hand, mount: panda_hand, position_m: [0.05, 0.0, 0.04], quat_wxyz: [0.0, 1.0, 0.0, 0.0],
     fovy_deg: 70.0, width_px: 320, height_px: 240}
perception: {source: emulated, camera: cam_front, budget: orin, keypoint_noise_m: 0.01}
