"""Control variables of the skeleton: one row of ``NUM_CHANNELS`` floats per frame.

A motion is a time series of these controls; :func:`robots.human.motion.skeleton.skeleton_keypoints`
turns them into COCO keypoints. Rows are plain ``float64`` arrays ``(N, NUM_CHANNELS)`` so that a
whole run is evaluated with numpy at once; the channel indices below name the columns.

Channels (units; frame):

* ``X``, ``Y`` [m]: ground point under the pelvis where the feet stand, world frame.
* ``HEADING`` [rad]: yaw of the body about world z (0 = facing +x), unwrapped.
* ``DROP`` [m]: extra lowering of the pelvis (knees bend).
* ``LEAN`` [rad]: forward pitch of the trunk about the hip line (0 = upright).
* ``HEAD_PITCH`` [rad]: head pitch relative to the trunk (positive = looking down).
* ``HEAD_YAW`` [rad]: head yaw relative to the heading (positive = to the left).
* ``PHASE`` [cycles]: gait phase (left heel strike at integers).
* ``STRIDE`` [m]: stride length of the current walk.
* ``AMP`` [0..1]: gait amplitude (current speed / cruise speed; 0 when standing).
* ``SWING`` [rad]: arm-swing shoulder-flexion amplitude of the current walk.
* ``SWAY_X``, ``SWAY_Y`` [m]: postural sway of the pelvis and upper body (feet stay), world frame.
* ``HAND_L``, ``HAND_R`` (3 columns each) [m]: palm-centre targets, world frame.
* ``W_L``, ``W_R`` [0..1]: blend weight of each hand between its rest pose (0) and its target (1).
"""

from __future__ import annotations

__all__ = [
    "X",
    "Y",
    "HEADING",
    "DROP",
    "LEAN",
    "HEAD_PITCH",
    "HEAD_YAW",
    "PHASE",
    "STRIDE",
    "AMP",
    "SWING",
    "SWAY_X",
    "SWAY_Y",
    "HAND_L",
    "HAND_R",
    "W_L",
    "W_R",
    "NUM_CHANNELS",
    "HAND_SLICE",
    "WEIGHT",
]

X, Y, HEADING, DROP, LEAN, HEAD_PITCH, HEAD_YAW, PHASE, STRIDE, AMP, SWING, SWAY_X, SWAY_Y = range(13)
HAND_L = slice(13, 16)
HAND_R = slice(16, 19)
W_L, W_R = 19, 20
NUM_CHANNELS = 21
# Lookup by hand name.
HAND_SLICE = {"left": HAND_L, "right": HAND_R}
WEIGHT = {"left": W_L, "right": W_R}
