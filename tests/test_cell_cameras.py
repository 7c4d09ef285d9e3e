"""Camera specs, look-at orientation, intrinsics and T_world_camera (OpenCV convention)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.cell import (
    LOOK_ALONG_BODY_Z_QUAT,
    CameraSpec,
    T_world_camera,
    add_camera,
    camera_intrinsics,
)


@pytest.mark.parametrize(
    ("position", "target"),
    [
        ((2.0, 1.0, 1.0), (0.0, 0.0, 0.0)),
        ((0.0, 0.0, 3.0), (0.0, 0.0, 0.0)),
        ((-1.0, 2.0, 0.5), (0.3, -0.2, 0.9)),
    ],
)
def test_world_camera_projects_its_look_at_point_to_the_principal_point(position, target) -> None:
    cam = CameraSpec("c", position_m=position, look_at_m=target, fovy_deg=50.0, width_px=320, height_px=240)
    spec = mujoco.MjSpec()
    add_camera(spec, cam)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    T = T_world_camera(model, data, "c")
    np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    p_cam = T[:3, :3].T @ (np.asarray(target) - T[:3, 3])
    assert p_cam[2] > 0.0  # in front of the camera (OpenCV z forward)
    uv = cam.K @ p_cam
    np.testing.assert_allclose(uv[:2] / uv[2], [159.5, 119.5], atol=1e-9)
    # Image "down" (+y) points downward in the world unless looking straight down.
    if abs(T[2, 2]) < 0.99:
        assert T[2, 1] < 0.0


def test_intrinsics_follow_the_vertical_field_of_view() -> None:
    K = camera_intrinsics(90.0, 640, 480)
    assert K[0, 0] == pytest.approx(240.0) and K[1, 1] == pytest.approx(240.0)
    assert K[0, 2] == pytest.approx(319.5) and K[1, 2] == pytest.approx(239.5)


def test_body_mounted_camera_moves_with_its_body() -> None:
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="carrier", pos=[1.0, 0.0, 0.5])
    body.add_joint(name="slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0.0, 0.0])
    add_camera(
        spec,
        CameraSpec("wrist", mount="carrier", position_m=(0.0, 0.0, 0.1), quat_wxyz=LOOK_ALONG_BODY_Z_QUAT),
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[0] = 0.25
    mujoco.mj_forward(model, data)
    T = T_world_camera(model, data, "wrist")
    np.testing.assert_allclose(T[:3, 3], [1.25, 0.0, 0.6], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, 1.0], atol=1e-12)  # looks along the body's +z


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"look_at_m": None}, "CameraSpec.look_at_m"),
        ({"look_at_m": (2.0, 0.0, 1.0)}, "CameraSpec.look_at_m"),  # equals position
        ({"quat_wxyz": (1.0, 0.0, 0.0, 0.0)}, "CameraSpec.quat_wxyz"),
        ({"fovy_deg": 0.0}, "CameraSpec.fovy_deg"),
        ({"fovy_deg": 180.0}, "CameraSpec.fovy_deg"),
        ({"width_px": 0}, "CameraSpec.width_px"),
        ({"height_px": 480.5}, "CameraSpec.height_px"),
        ({"width_px": 10_000}, "CameraSpec.width_px"),
        ({"position_m": (0.0, np.nan, 1.0)}, "CameraSpec.position_m"),
        ({"name": ""}, "CameraSpec.name"),
        ({"mount": "panda_hand", "look_at_m": (0.0, 0.0, 0.0)}, "CameraSpec.look_at_m"),
        (
            {"mount": "panda_hand", "look_at_m": None, "quat_wxyz": (0.0, 0.0, 0.0, 0.0)},
            "CameraSpec.quat_wxyz",
        ),
    ],
)
def test_invalid_camera_fields_raise_value_error_naming_the_field(kwargs: dict, field: str) -> None:
    args = {"name": "cam", "position_m": (2.0, 0.0, 1.0), "look_at_m": (0.0, 0.0, 0.0), **kwargs}
    with pytest.raises(ValueError, match=field):
        CameraSpec(**args)


def test_unknown_mount_body_is_reported_with_the_bodies() -> None:
    spec = mujoco.MjSpec()
    spec.worldbody.add_body(name="arm")
    with pytest.raises(ValueError, match="CameraSpec.mount.*arm"):
        add_camera(spec, CameraSpec("c", mount="hand", position_m=(0.0, 0.0, 0.0)))
