format_version: 1
name: walk_by
description: >-
  A person walks past the front of the robot's table at 1.4 m/s without interacting, then walks
  back more slowly.
seed: 4
duration_s: 25.0
robot:
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 2, speed_scale: 0.5}
humans:
  - name: passer
    height_m: 1.85
    start: {xy_m: [1.35, -3.0], heading_rad: 1.5708}
    motion:
      - {intention: walk_by, to_xy_m: [1.35, 3.0], speed_mps: 1.4}
      - {intention: idle, duration_s: 1.0}
      - {intention: walk_by, to_xy_m: [1.5, -3.0], speed_mps: 1.1}
occluders:
  - {kind: workbench, xy_m: [2.4, 0.0], yaw_rad: 1.5708}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.35, 0.0, 0.95], look_at_m: [1.3, 0.0, 0.0], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_front, budget: orin}
