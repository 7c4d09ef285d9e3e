format_version: 1
name: worker_beside
description: >-
  A worker at a bench beside the cell, in the camera's view, sorts parts on the worktop for the
  whole run, about 0.8 m from the robot's path; they never reach into the robot's task.
seed: 7
duration_s: 30.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 3, speed_scale: 0.5}
humans:
  - name: worker
    height_m: 1.75
    start: {xy_m: [0.55, 1.35], heading_rad: 1.5708}
    motion:
      - {intention: inspect, target_m: [0.55, 1.85, 0.12], hold_s: 2.0}
      - {intention: grasp, hand: right, target_m: [0.8, 1.75, 0.15], speed_mps: 0.8, hold_s: 0.3}
      - {intention: place, hand: right, target_m: [0.35, 1.75, 0.15], speed_mps: 0.8}
      - {intention: idle, duration_s: 3.0}
      - {intention: grasp, hand: left, target_m: [0.3, 1.8, 0.15], speed_mps: 0.8, hold_s: 0.3}
      - {intention: place, hand: left, target_m: [0.75, 1.8, 0.15], speed_mps: 0.8}
      - {intention: inspect, target_m: [0.55, 1.85, 0.12], hold_s: 3.0}
      - {intention: grasp, hand: right, target_m: [0.8, 1.75, 0.15], speed_mps: 0.8, hold_s: 0.3}
      - {intention: place, hand: right, target_m: [0.35, 1.75, 0.15], speed_mps: 0.8}
      - {intention: idle, duration_s: 10.0}
occluders:
  - {kind: workbench, xy_m: [0.55, 1.95], yaw_rad: 0.0}
guarded:  # the cell's fences and wall (outside the simulation): open at the front and on the left
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
  - {min_xy_m: [0.95, -6.0], max_xy_m: [1.75, -0.65], note: "right fence, in front of the table"}
cameras:
  - {name: cam_cell, mount: world, position_m: [-0.45, -0.7, 1.5], look_at_m: [0.55, 0.7, 0.6], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_cell, budget: orin, keypoint_noise_m: 0.01}
