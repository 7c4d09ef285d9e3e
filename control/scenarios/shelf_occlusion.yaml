format_version: 1
name: shelf_occlusion
description: >-
  A worker standing beside a tall shelf reaches round its edge onto the robot's table: from
  the front camera the arm is hidden by the shelf until the hand emerges over the table.
seed: 3
duration_s: 30.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 2, speed_scale: 0.5}
humans:
  - name: worker
    height_m: 1.80
    start: {xy_m: [1.3, 0.55], heading_rad: 3.3}
    motion:
      - {intention: idle, duration_s: 4.0}
      - {intention: reach, hand: right, target_m: [0.68, 0.3, 0.12], speed_mps: 1.0, hold_s: 2.0}
      - {intention: place, hand: right, target_m: [0.7, 0.2, 0.02], speed_mps: 0.8}
      - {intention: idle, duration_s: 2.0}
      - {intention: retreat, to_xy_m: [2.3, 0.5], speed_mps: 1.0}
occluders:
  - {kind: shelf, xy_m: [1.25, 1.05], yaw_rad: 0.0}
  - {kind: shelf, xy_m: [-0.9, -0.9], yaw_rad: 1.5708}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only,
  # between side fences that reach 1.75 m in front of the robot
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
  - {min_xy_m: [0.95, 1.0], max_xy_m: [1.75, 6.0], note: "left fence, in front of the table"}
  - {min_xy_m: [0.95, -6.0], max_xy_m: [1.75, -1.0], note: "right fence, in front of the table"}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.3, -0.7, 0.9], look_at_m: [1.1, 0.6, 0.0], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_front, budget: orin, dropout_rate: 0.05}
