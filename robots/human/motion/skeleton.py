"""Forward kinematics of the human skeleton: control rows -> 17 COCO keypoints in the world.

The skeleton is rigid: its segment lengths come from :class:`BodyDimensions` and never change.

* Pelvis: above the ground point ``(X + SWAY_X, Y + SWAY_Y)`` at hip height minus a slight
  standing knee bend, ``DROP`` and the gait's pelvis drop; hips at +-``hip_spacing/2`` along the
  body's left axis.
* Legs: the ankle targets stand on the floor under the hips (at ``(X, Y)``, so sway does not move
  the feet), offset by the gait's foot trajectories; the knee follows by two-link IK bending
  forward.
* Trunk: mid-shoulder = pelvis + trunk length along the trunk axis, pitched forward by ``LEAN``;
  shoulders at +-shoulder width/2.
* Head: the neck runs from mid-shoulder to the head centre, pitched by ``LEAN + HEAD_PITCH/2``;
  the face points (nose, eyes, ears) are fixed offsets in the head frame, which is pitched by
  ``LEAN + HEAD_PITCH`` and yawed by ``HEAD_YAW``.
* Arms: each palm centre is blended between its rest pose (hanging under gravity with a slight
  elbow bend, swinging while walking) and its world target by the hand weight; a two-link IK
  (upper arm, forearm + half the hand) with a natural elbow swivel (down, back and out) places
  the elbow; the wrist lies on the elbow->palm line. Unreachable targets are clamped to the
  nearest reachable point on the shoulder->target line (compressed smoothly near full
  extension, ``ARM_SOFT_REACH``, so the elbow never snaps through the straight-arm singularity).

Face offsets (fractions of body height, head frame x forward / y left / z up; this module's
assumptions, a 1.75 m person's nose 0.10 m in front of the head centre): see ``FACE_OFFSETS``.
"""

from __future__ import annotations

import numpy as np

from robots.human.anthropometry import BodyDimensions
from robots.human.errors import HumanParameterError
from robots.human.keypoints import NUM_KEYPOINTS, Keypoint
from robots.human.motion import controls as c
from robots.human.motion.gait import foot_offsets, pelvis_drop_m
from robots.human.motion.limb_ik import two_link_ik

__all__ = [
    "FACE_OFFSETS",
    "STANDING_KNEE_BEND_M",
    "LEG_SOFT_REACH",
    "ARM_SOFT_REACH",
    "REST_ELBOW_FLEXION_RAD",
    "REST_ABDUCTION_RAD",
    "skeleton_keypoints",
    "palm_points",
]

# (forward, left, up) offsets from the head centre / H. Ears' "left" is replaced by head breadth / 2.
FACE_OFFSETS: dict[str, tuple[float, float, float]] = {
    "nose": (0.057, 0.0, -0.017),
    "left_eye": (0.045, 0.018, 0.001),
    "right_eye": (0.045, -0.018, 0.001),
    "left_ear": (-0.006, 1.0, -0.004),
    "right_ear": (-0.006, -1.0, -0.004),
}
STANDING_KNEE_BEND_M = 0.01  # pelvis lowered this much when standing: knees never lock straight
# Leg reach compressed smoothly from 97 % to at most 99.8 % of the straight leg (see two_link_ik).
LEG_SOFT_REACH = (0.97, 0.998)
# Arm reach compressed from 94 % (targets planned within 92 % are reached exactly) to 99.8 %.
ARM_SOFT_REACH = (0.94, 0.998)
REST_ELBOW_FLEXION_RAD = 0.30
REST_ABDUCTION_RAD = 0.06
# Elbow swivel pole in the heading frame: back, down and out (per arm side).
_ELBOW_POLE = (-0.55, 0.35, -0.65)  # (forward, outward, up)
_Z = np.array([0.0, 0.0, 1.0])


def _col(a: np.ndarray) -> np.ndarray:
    return a[:, None]


def palm_points(keypoints_m: np.ndarray, dims: BodyDimensions) -> np.ndarray:
    """Palm centres ``(..., 2, 3)`` [m] (left, right): the wrist extended along the forearm by half a hand."""
    kp = np.asarray(keypoints_m, dtype=float)
    out = []
    for elbow, wrist in (
        (Keypoint.LEFT_ELBOW, Keypoint.LEFT_WRIST),
        (Keypoint.RIGHT_ELBOW, Keypoint.RIGHT_WRIST),
    ):
        d = kp[..., wrist, :] - kp[..., elbow, :]
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
        out.append(kp[..., wrist, :] + 0.5 * dims.hand_m * d)
    return np.stack(out, axis=-2)


def skeleton_keypoints(controls: np.ndarray, dims: BodyDimensions, floor_z_m: float) -> np.ndarray:
    """COCO keypoints ``(N, 17, 3)`` [m, world frame] for control rows ``(N, NUM_CHANNELS)``.

    Args:
        controls: control rows, columns as in :mod:`robots.human.motion.controls`.
        dims: body dimensions (segment lengths).
        floor_z_m: world z of the floor the person stands on [m].
    """
    u = np.asarray(controls, dtype=float)
    if u.ndim != 2 or u.shape[1] != c.NUM_CHANNELS:
        raise HumanParameterError("controls", f"must have shape (N, {c.NUM_CHANNELS}), got {u.shape}")
    n = u.shape[0]
    h = dims.height_m
    psi = u[:, c.HEADING]
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    zeros = np.zeros(n)
    fwd = np.stack([cos_p, sin_p, zeros], axis=-1)  # (N, 3)
    left = np.stack([-sin_p, cos_p, zeros], axis=-1)  # (N, 3)
    up = np.broadcast_to(_Z, (n, 3))
    kp = np.empty((n, NUM_KEYPOINTS, 3))
    k = Keypoint

    # Pelvis, hips and legs.
    phase, amp = u[:, c.PHASE], u[:, c.AMP]
    ground = np.stack([u[:, c.X], u[:, c.Y], np.full(n, floor_z_m)], axis=-1)
    sway = np.stack([u[:, c.SWAY_X], u[:, c.SWAY_Y], zeros], axis=-1)
    pelvis_h = dims.hip_height_m - STANDING_KNEE_BEND_M - u[:, c.DROP] - pelvis_drop_m(phase, amp, h)
    pelvis = ground + sway + _col(pelvis_h) * up
    half_hip = 0.5 * dims.hip_spacing_m
    xl, zl, xr, zr = foot_offsets(phase, amp, u[:, c.STRIDE], h)
    for side, hip_i, knee_i, ankle_i, fx, fz in (
        (1.0, k.LEFT_HIP, k.LEFT_KNEE, k.LEFT_ANKLE, xl, zl),
        (-1.0, k.RIGHT_HIP, k.RIGHT_KNEE, k.RIGHT_ANKLE, xr, zr),
    ):
        hip = pelvis + side * half_hip * left
        ankle_target = ground + side * half_hip * left + _col(fx) * fwd + _col(dims.ankle_height_m + fz) * up
        knee, ankle = two_link_ik(hip, ankle_target, dims.thigh_m, dims.shank_m, fwd, LEG_SOFT_REACH)
        kp[:, hip_i], kp[:, knee_i], kp[:, ankle_i] = hip, knee, ankle

    # Trunk and shoulders.
    lean = u[:, c.LEAN]
    trunk_axis = _col(np.cos(lean)) * up + _col(np.sin(lean)) * fwd
    mid_shoulder = pelvis + dims.trunk_m * trunk_axis
    half_sh = 0.5 * dims.shoulder_width_m
    kp[:, k.LEFT_SHOULDER] = mid_shoulder + half_sh * left
    kp[:, k.RIGHT_SHOULDER] = mid_shoulder - half_sh * left

    # Head.
    neck_pitch = lean + 0.5 * u[:, c.HEAD_PITCH]
    neck_axis = _col(np.cos(neck_pitch)) * up + _col(np.sin(neck_pitch)) * fwd
    center = mid_shoulder + dims.neck_m * neck_axis
    yaw, pitch = u[:, c.HEAD_YAW], lean + u[:, c.HEAD_PITCH]
    f_y = _col(np.cos(yaw)) * fwd + _col(np.sin(yaw)) * left
    l_y = _col(np.cos(yaw)) * left - _col(np.sin(yaw)) * fwd
    h_fwd = _col(np.cos(pitch)) * f_y - _col(np.sin(pitch)) * up
    h_up = _col(np.cos(pitch)) * up + _col(np.sin(pitch)) * f_y
    for name, (a_f, a_l, a_u) in FACE_OFFSETS.items():
        lateral = a_l * 0.5 * dims.head_breadth_m if name.endswith("ear") else a_l * h
        kp[:, k[name.upper()]] = center + a_f * h * h_fwd + lateral * l_y + a_u * h * h_up

    # Arms.
    l2 = dims.forearm_m + 0.5 * dims.hand_m
    for side, name, sh_i, el_i, wr_i in (
        (1.0, "left", k.LEFT_SHOULDER, k.LEFT_ELBOW, k.LEFT_WRIST),
        (-1.0, "right", k.RIGHT_SHOULDER, k.RIGHT_ELBOW, k.RIGHT_WRIST),
    ):
        shoulder = kp[:, sh_i]
        # Left arm swings back when the left foot is forward (phase 0), i.e. opposite to the leg.
        alpha = -side * amp * u[:, c.SWING] * np.cos(2.0 * np.pi * phase)
        out = side * left
        ca, sa = np.cos(REST_ABDUCTION_RAD), np.sin(REST_ABDUCTION_RAD)
        u1 = ca * (_col(np.cos(alpha)) * -up + _col(np.sin(alpha)) * fwd) + sa * out
        beta = alpha + REST_ELBOW_FLEXION_RAD
        u2 = ca * (_col(np.cos(beta)) * -up + _col(np.sin(beta)) * fwd) + sa * out
        rest_palm = shoulder + dims.upper_arm_m * u1 + l2 * u2
        w = _col(u[:, c.WEIGHT[name]])
        palm_cmd = (1.0 - w) * rest_palm + w * u[:, c.HAND_SLICE[name]]
        pole = _ELBOW_POLE[0] * fwd + _ELBOW_POLE[1] * out + _ELBOW_POLE[2] * up
        elbow, palm = two_link_ik(shoulder, palm_cmd, dims.upper_arm_m, l2, pole, ARM_SOFT_REACH)
        forearm_dir = (palm - elbow) / l2
        kp[:, el_i] = elbow
        kp[:, wr_i] = elbow + dims.forearm_m * forearm_dir
    return kp
