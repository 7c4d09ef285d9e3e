"""The tick's compiled kernels against the numpy expressions they replace, bit for bit (the
closed-loop results of the README were made with those expressions)."""

import numpy as np
import pinocchio as pin
import pytest

from control.limits import _CONE_KEYS, PairRows, _cone_rows, _merge_by_key, _tilted
from control.pfl.effective_mass import effective_mass_kg, inverse_mass_matrix
from planner.geometry import RobotCapsuleKinematics
from planner.prediction import SweptVolumes
from robots.panda.mujoco_model import ARMATURE_KGM2

RNG_SEEDS = range(20)


@pytest.fixture(scope="module")
def kin():
    return RobotCapsuleKinematics()


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_capsule_endpoints_and_mass_matrix_match_numpy(kin, seed):
    q = pin.neutral(kin.model) + np.random.default_rng(seed).normal(0.0, 1.0, 7)
    kin.update(q)
    R = np.array([kin.data.oMf[f].rotation for f in kin.frame_ids])
    o = np.array([kin.data.oMf[f].translation for f in kin.frame_ids])
    expected = np.einsum("lij,lkj->lki", R, kin._ab_link_m) + o[:, None, :]
    assert np.array_equal(kin.endpoints_world_m, expected)
    M = pin.crba(kin.model, kin.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.array_equal(
        inverse_mass_matrix(kin.model, kin.data, q), np.linalg.inv(M + ARMATURE_KGM2 * np.eye(7))
    )


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_effective_mass_matches_numpy(seed):
    rng = np.random.default_rng(seed)
    K = int(rng.integers(0, 40))
    J, n, A = rng.normal(size=(K, 3, 7)), rng.normal(size=(K, 3)), rng.normal(size=(7, 7))
    M_inv = A @ A.T
    u = np.einsum("ki,kij->kj", n, J)
    expected = 1.0 / np.maximum(np.einsum("kj,jl,kl->k", u, M_inv, u), 1e-9)
    assert np.array_equal(effective_mass_kg(M_inv, J, n), expected)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_merge_by_key_matches_numpy(seed):
    rng = np.random.default_rng(seed)
    K = int(rng.integers(1, 60))
    key, speed, distance = rng.integers(0, 20, K), rng.normal(size=K), rng.normal(size=K)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    exp_speed, exp_distance = np.full(len(first), np.inf), np.full(len(first), np.inf)
    np.minimum.at(exp_speed, inverse, speed)
    np.minimum.at(exp_distance, inverse, distance)
    order = np.argsort(first)
    rows, got_speed, got_distance = _merge_by_key(key, speed, distance)
    assert np.array_equal(rows, first[order])
    assert np.array_equal(got_speed, exp_speed[order])
    assert np.array_equal(got_distance, exp_distance[order])


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_cone_rows_match_numpy(seed):
    rng = np.random.default_rng(seed)
    C = int(rng.integers(1, 12))
    n = rng.normal(size=(C, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    J, qd = rng.normal(size=(C, 3, 7)), rng.normal(size=7)
    floor, key = rng.normal(size=C), rng.integers(0, 99, C)
    tilted, J_rows = _tilted(n, 0.3).reshape(-1, 3), np.repeat(J, 4, axis=0)
    speed = np.maximum(np.einsum("ki,kij,j->k", tilted, J_rows, qd) - 0.05, np.repeat(floor, 4))
    keys = _CONE_KEYS + 4 * np.repeat(key, 4) + np.tile(np.arange(4), C)
    got = _cone_rows(_tilted(n, 0.3), J, floor, key, qd, 0.05)
    for g, e in zip(got, (tilted, J_rows, speed, keys), strict=True):
        assert np.array_equal(g, e)


@pytest.mark.parametrize("seed", RNG_SEEDS)
def test_pair_selection_matches_numpy(kin, seed):
    rng = np.random.default_rng(seed)
    kin.update(pin.neutral(kin.model) + rng.normal(0.0, 0.5, 7))
    V = int(rng.integers(1, 30))
    a = rng.uniform(-1.0, 1.0, (V, 3)) + [0.5, 0.0, 0.5]
    volumes = SweptVolumes(
        a, a + rng.normal(0.0, 0.2, (V, 3)), rng.uniform(0.05, 0.2, V), np.zeros(V, dtype=int),
        tuple("torso" for _ in range(V)), np.zeros((V, 3)), np.zeros(V, dtype=bool), 0.0, 0.0, 0.0,
    )  # fmt: skip
    rows = PairRows(kin, volumes, key_base=7)
    d = rows.distance_m
    keep = d < np.quantile(d, 0.5)
    cap = int(rng.integers(1, 40))
    links, vols = np.nonzero(keep)
    order = np.argsort(d[links, vols], kind="stable")[:cap]
    links, vols = links[order], vols[order]
    pairs = rows._pairs
    got = rows.select(d, keep, cap)
    assert np.array_equal(got.normal, pairs.normal_world[links, vols])
    assert np.array_equal(got.J, kin.point_jacobians(links, pairs.p_robot_world_m[links, vols]))
    assert np.array_equal(got.distance_m, d[links, vols])
    assert np.array_equal(got.volume, vols)
    assert np.array_equal(got.key, 7 + links * V + vols)
    again = rows.select(d, keep, cap)  # the Jacobians cached on the first selection
    assert np.array_equal(again.J, got.J)


def test_shield_reads_the_joint_origins_from_the_link_frames_at_the_joints(kin):
    from control.shield import VerifiedShield

    shield = VerifiedShield(np.ones(7), np.ones(7), kinematics=kin)
    q = pin.neutral(kin.model) + np.random.default_rng(0).normal(0.0, 1.0, 7)
    kin.update(q, jacobians=False)
    expected = np.array([kin.data.oMi[j].translation for j in range(1, 8)])
    assert np.array_equal(kin.frame_origins_view_m[shield._joint_links], expected)
