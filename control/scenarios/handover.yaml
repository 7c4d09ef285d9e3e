# The default scenario: an operator hands a part over the robot's table while it works.
format_version: 1
name: handover
description: >-
  An operator stands at the front of the robot's table, waits, then holds a part out over the
  table between the pick and place stations for 3 s, and steps back; the robot runs two
  pick-and-place cycles.
seed: 1
duration_s: 30.0
robot:
  initial_q_rad: home
  task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], approach_height_m: 0.15,
         dwell_s: 0.4, cycles: 2, speed_scale: 0.5}
humans:
  - name: operator
    height_m: 1.75
    start: {xy_m: [1.1, 0.0]}
    motion:
      - {intention: idle, duration_s: 3.0}
      - {intention: handover, hand: right, target_m: [0.62, 0.0, 0.25], speed_mps: 1.0, hold_s: 3.0}
      - {intention: idle, duration_s: 1.5}
      - {intention: retreat, to_xy_m: [2.0, 0.4], speed_mps: 1.0}
occluders:
  - {kind: workbench, xy_m: [0.3, -1.3], yaw_rad: 0.0}
guarded:  # the cell's fences and wall (outside the simulation): people enter from the front only
  - {min_xy_m: [-6.0, -6.0], max_xy_m: [-0.25, 6.0], note: wall behind the robot's table}
  - {min_xy_m: [-0.25, 0.45], max_xy_m: [0.95, 6.0], note: fence on the table's left}
  - {min_xy_m: [-0.25, -6.0], max_xy_m: [0.95, -0.45], note: fence on the table's right}
cameras:
  - {name: cam_front, mount: world, position_m: [-0.35, 0.0, 0.95], look_at_m: [1.0, 0.0, 0.1], fovy_deg: 75.0}
perception: {source: emulated, camera: cam_front, rate_hz: 30.0, budget: orin}
controller: {kind: safe, rate_hz: 30.0}
simulation: {physics_rate_hz: 1200.0}
