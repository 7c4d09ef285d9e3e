format_version: 1
name: two_people
description: >-
  An operator hands a part over the table while a second person walks behind a glass
  partition, comes round it and leans in to inspect the place station.
seed: 6
duration_s: 35.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 2, speed_scale: 0.5}
humans:
  - name: operator
    height_m: 1.65
    start: {xy_m: [1.05, -0.2]}
    motion:
      - {intention: idle, duration_s: 2.0}
      - {intention: handover, hand: right, target_m: [0.6, -0.1, 0.25], speed_mps: 1.0, hold_s: 2.5}
      - {intention: idle, duration_s: 3.0}
      - {intention: wave, hand: left, duration_s: 2.0}
      - {intention: retreat, to_xy_m: [2.0, -1.2], speed_mps: 1.0}
  - name: inspector
    height_m: 1.90
    start: {xy_m: [2.3, -2.0], heading_rad: 1.5708}
    motion:
      - {intention: walk_by, to_xy_m: [2.3, 1.2], speed_mps: 1.3}
      - {intention: approach, to_xy_m: [1.15, 0.55], speed_mps: 1.0}
      - {intention: inspect, target_m: [0.5, 0.35, 0.0], hold_s: 3.0}
      - {intention: point, hand: right, target_m: [0.45, 0.35, 0.05], hold_s: 1.5}
      - {intention: retreat, to_xy_m: [2.6, 1.4], speed_mps: 1.2}
occluders:
  - {kind: glass_partition, xy_m: [1.8, -0.2], yaw_rad: 1.5708}
  - {kind: tool_cabinet, xy_m: [-0.7, 1.1], yaw_rad: 0.0}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.35, 0.0, 0.95], look_at_m: [1.6, 0.0, 0.0], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_front, budget: orin}
