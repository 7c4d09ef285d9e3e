format_version: 1
name: fast_approach
description: >-
  A person walks quickly (1.6 m/s, ISO 13855's approach speed) from the back of the cell to the
  table and at once reaches fast (1.8 m/s peak hand speed) toward the robot's path.
seed: 5
duration_s: 30.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 2, speed_scale: 0.6}
humans:
  - name: visitor
    height_m: 1.75
    start: {xy_m: [3.2, 0.6]}
    motion:
      - {intention: idle, duration_s: 1.0}
      - {intention: approach, to_xy_m: [1.05, 0.1], speed_mps: 1.6}
      - {intention: reach, hand: left, target_m: [0.5, 0.2, 0.2], speed_mps: 1.8, hold_s: 2.0}
      - {intention: retreat, to_xy_m: [2.5, 0.5], speed_mps: 1.2}
occluders:
  - {kind: glass_partition, xy_m: [2.0, -1.0], yaw_rad: 0.0}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only,
  # between side fences that reach 1.75 m in front of the robot
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
  - {min_xy_m: [0.95, 1.0], max_xy_m: [1.75, 6.0], note: "left fence, in front of the table"}
  - {min_xy_m: [0.95, -6.0], max_xy_m: [1.75, -1.0], note: "right fence, in front of the table"}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.35, 0.0, 0.95], look_at_m: [1.5, 0.2, 0.0], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_front, budget: orin}
