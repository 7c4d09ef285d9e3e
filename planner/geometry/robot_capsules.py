"""Robot link capsules in the world frame and point Jacobians, on Pinocchio.

The Panda's collision capsules (``robots.panda.panda_capsules()``) are rigid in their link
frames. :class:`RobotCapsuleKinematics` runs forward kinematics and the joint Jacobians once per
:meth:`~RobotCapsuleKinematics.update` and then answers, without further kinematics:

* ``endpoints_world_m`` (L, 2, 3): capsule segment endpoints in the world frame [m];
* ``radii_m`` (L,): capsule radii [m];
* ``point_jacobian(i, p_world_m)`` (3, 7): the linear Jacobian of the *material point of link i*
  that is at ``p_world_m`` now, ``v_p = J(q) qdot``. With the frame's LOCAL_WORLD_ALIGNED
  Jacobian ``[J_v; J_w]`` (linear velocity of the frame origin ``o`` and angular velocity, both
  in world axes), ``v_p = v_o + w x (p - o)``, i.e. ``J = J_v - [p - o]_x J_w``.

This is what a QP velocity damper needs at a witness point of ``RobotHumanDistance``.
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

from planner.geometry.errors import InvalidGeometryInput
from robots.panda import LinkCapsule, panda_capsules, pinocchio_model

__all__ = ["RobotCapsuleKinematics", "point_jacobian_into", "skew"]


@numba.njit(cache=True)
def point_jacobian_into(frame_jacobian, origin_m, point_m, out):
    """J_v - skew(p - o) @ J_w of one point into `out` (3, nv): the link frame's (6, nv)
    LOCAL_WORLD_ALIGNED Jacobian, its origin o (3,) and the point p (3,) [m]."""
    r0, r1, r2 = point_m[0] - origin_m[0], point_m[1] - origin_m[1], point_m[2] - origin_m[2]
    for j in range(frame_jacobian.shape[1]):
        w0, w1, w2 = frame_jacobian[3, j], frame_jacobian[4, j], frame_jacobian[5, j]
        out[0, j] = frame_jacobian[0, j] - (r1 * w2 - r2 * w1)
        out[1, j] = frame_jacobian[1, j] - (r2 * w0 - r0 * w2)
        out[2, j] = frame_jacobian[2, j] - (r0 * w1 - r1 * w0)


@numba.njit(cache=True)
def _point_jacobians(frame_jacobians, origins_m, links, points_m):
    """`point_jacobian_into` for each point: (L, 6, nv) frame Jacobians, (L, 3) origins,
    (K,) links, (K, 3) points -> (K, 3, nv)."""
    out = np.empty((len(links), 3, frame_jacobians.shape[2]))
    for k in range(len(links)):
        point_jacobian_into(frame_jacobians[links[k]], origins_m[links[k]], points_m[k], out[k])
    return out


@numba.njit(cache=True)
def _endpoints(placements, ab_link_m):
    """p_world = R_world_link @ p_link + o_world for both endpoints of every link: (L, 4, 4)
    homogeneous link placements, (L, 2, 3) endpoints in the link frames -> (L, 2, 3) [m]."""
    out = np.empty(ab_link_m.shape)
    for link in range(ab_link_m.shape[0]):
        for end in range(2):
            for i in range(3):
                x = placements[link, i, 0] * ab_link_m[link, end, 0]
                y = placements[link, i, 1] * ab_link_m[link, end, 1]
                z = placements[link, i, 2] * ab_link_m[link, end, 2]
                # summed as numpy's einsum sums three products (x + z) + y: the same bits as before
                out[link, end, i] = ((x + z) + y) + placements[link, i, 3]
    return out


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix (3, 3) of ``v`` (3,): ``skew(v) @ u == cross(v, u)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class RobotCapsuleKinematics:
    """World-frame capsules and point Jacobians of the robot links for one configuration.

    Args:
        model: Pinocchio model (default: ``robots.panda.pinocchio_model()``, 7 DoF).
        capsules: link capsules in their link frames (default: ``robots.panda.panda_capsules()``);
            each ``link_name`` must be a frame of ``model``.

    Call :meth:`update` with the joint positions before reading any other attribute.
    """

    def __init__(self, model: pin.Model | None = None, capsules: tuple[LinkCapsule, ...] | None = None):
        self.model = pinocchio_model() if model is None else model
        self.data = self.model.createData()
        capsules = panda_capsules() if capsules is None else tuple(capsules)
        missing = [c.link_name for c in capsules if not self.model.existFrame(c.link_name)]
        if missing:
            valid = ", ".join(f.name for f in self.model.frames)
            raise InvalidGeometryInput("capsules", f"links {missing} are not frames of the model ({valid})")
        self.link_names: tuple[str, ...] = tuple(c.link_name for c in capsules)
        self.frame_ids: tuple[int, ...] = tuple(self.model.getFrameId(n) for n in self.link_names)
        self._ab_link_m = np.stack([np.stack([c.a_link_m, c.b_link_m]) for c in capsules])  # (L, 2, 3)
        self.radii_m = np.array([c.radius_m for c in capsules])  # (L,)
        self.radii_m.setflags(write=False)
        self.nv = self.model.nv
        self.q_rad: np.ndarray | None = None
        self._o_world_m = np.zeros((len(capsules), 3))  # (L, 3)
        self._endpoints_world_m = np.zeros((len(capsules), 2, 3))  # (L, 2, 3)

    @property
    def num_links(self) -> int:
        return len(self.link_names)

    def update(self, q_rad: np.ndarray, *, jacobians: bool = True) -> None:
        """Run FK and (unless ``jacobians`` is False: the capsules only, no point Jacobians) the
        joint Jacobians for ``q_rad`` (nq,) [rad] (one Pinocchio pass)."""
        q = np.asarray(q_rad, dtype=np.float64)
        if q.shape != (self.model.nq,) or not np.isfinite(q).all():
            raise InvalidGeometryInput("q_rad", f"must be a finite ({self.model.nq},) array, got {q!r}")
        if jacobians:
            pin.computeJointJacobians(self.model, self.data, q)  # also runs forward kinematics
        else:
            pin.forwardKinematics(self.model, self.data, q)
        self._has_jacobians = jacobians
        pin.updateFramePlacements(self.model, self.data)
        oMf = self.data.oMf
        placements = np.array([oMf[fid].homogeneous for fid in self.frame_ids])  # (L, 4, 4)
        self._o_world_m = np.ascontiguousarray(placements[:, :3, 3])
        self._o_world_m.setflags(write=False)
        self._endpoints_world_m = _endpoints(placements, self._ab_link_m)
        self.q_rad = q.copy()
        self._frame_jacobians = None  # (L, 6, nv), computed on first use for this q

    def _require_update(self) -> None:
        if self.q_rad is None:
            raise InvalidGeometryInput("q_rad", "call update(q_rad) before querying the capsules")

    def _require_jacobians(self) -> None:
        self._require_update()
        if not self._has_jacobians:
            raise InvalidGeometryInput("q_rad", "update(q_rad, jacobians=False) computed no Jacobians")

    @property
    def endpoints_world_m(self) -> np.ndarray:
        """Capsule segment endpoints (L, 2, 3) [m] in the world frame (a copy)."""
        self._require_update()
        return self._endpoints_world_m.copy()

    @property
    def frame_origins_world_m(self) -> np.ndarray:
        """Link frame origins (L, 3) [m] in the world frame (a copy)."""
        self._require_update()
        return self._o_world_m.copy()

    def frame_jacobian(self, link_index: int) -> np.ndarray:
        """LOCAL_WORLD_ALIGNED 6xN Jacobian ``[J_v; J_w]`` of link ``link_index``'s frame origin."""
        self._require_jacobians()
        if not 0 <= link_index < self.num_links:
            raise InvalidGeometryInput("link_index", f"must be in [0, {self.num_links}), got {link_index}")
        return pin.getFrameJacobian(
            self.model, self.data, self.frame_ids[link_index], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )

    def frame_jacobians(self) -> np.ndarray:
        """The LOCAL_WORLD_ALIGNED Jacobians (L, 6, nv) of every link frame (computed once per
        `update`; not a copy: read only)."""
        self._require_jacobians()
        if self._frame_jacobians is None:
            self._frame_jacobians = np.stack(
                [
                    pin.getFrameJacobian(self.model, self.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                    for fid in self.frame_ids
                ]
            )  # (L, 6, nv)
            self._frame_jacobians.setflags(write=False)
        return self._frame_jacobians

    @property
    def frame_origins_view_m(self) -> np.ndarray:
        """Link frame origins (L, 3) [m] in the world frame (not a copy: read only)."""
        self._require_update()
        return self._o_world_m

    def point_jacobians(self, link_indices: np.ndarray, p_world_m: np.ndarray) -> np.ndarray:
        """`point_jacobian` for many points at once: links (K,), points (K, 3) -> (K, 3, nv)."""
        frame_jacobians = self.frame_jacobians()
        links = np.asarray(link_indices, dtype=np.int64)
        points = np.ascontiguousarray(p_world_m, dtype=np.float64).reshape(len(links), 3)
        return _point_jacobians(frame_jacobians, self._o_world_m, links, points)

    def point_jacobian(self, link_index: int, p_world_m: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, nv) [m/rad] of the point of link ``link_index`` at ``p_world_m`` (3,).

        ``J = J_v - skew(p - o) @ J_w`` with ``o`` the link frame origin: the velocity of a point
        rigidly attached to the link, so ``d/dt p = J @ qdot``.
        """
        J = self.frame_jacobian(link_index)  # (6, nv)
        p = np.asarray(p_world_m, dtype=np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InvalidGeometryInput("p_world_m", f"must be a finite (3,) array, got {p!r}")
        return J[:3] - skew(p - self._o_world_m[link_index]) @ J[3:]
