"""MuJoCo collision bitmasks shared by every model of the cell.

MuJoCo tests a geom pair when ``(contype_a & conaffinity_b) or (contype_b & conaffinity_a)``.
Each geom's ``contype`` is its own group bit and ``conaffinity`` the groups it collides with:

- robot geoms collide with the human and the scene, never with each other (adjacent link
  capsules overlap by construction; self-collision is the planner's job, not the simulator's);
- human geoms collide with the robot only (the mannequin is kinematic: it passes through
  furniture and other people as its motion says);
- scene geoms (furniture, partitions, floor) collide with the robot only.
"""

ROBOT = 1
HUMAN = 2
SCENE = 4

ROBOT_CONTYPE, ROBOT_CONAFFINITY = ROBOT, HUMAN | SCENE
HUMAN_CONTYPE, HUMAN_CONAFFINITY = HUMAN, ROBOT
SCENE_CONTYPE, SCENE_CONAFFINITY = SCENE, ROBOT
# Geoms that only render (visual meshes, glass highlights, markers).
VISUAL_CONTYPE, VISUAL_CONAFFINITY = 0, 0

# Geom groups (MuJoCo's `group` attribute) used to show or hide geoms in renders.
GROUP_COLLISION = 3  # robot collision capsules: hidden in camera images
GROUP_VISUAL = 2  # robot visual meshes
GROUP_HUMAN = 1
GROUP_SCENE = 0
