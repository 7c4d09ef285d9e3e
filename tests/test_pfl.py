"""Power and force limiting: the ISO/TS 15066 table, permissible speeds, m_R, clamping surfaces."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from control.pfl import (
    BODY_REGIONS_CSV,
    CAPSULE_REGIONS,
    BodyRegionTableError,
    PermissibleSpeeds,
    PflParameters,
    effective_mass_kg,
    inverse_mass_matrix,
    load_body_regions,
)
from control.pfl.assessment import PflAssessor
from planner.geometry import RobotCapsuleKinematics
from planner.geometry.fixed_surfaces import FixedSurfaces
from planner.prediction import OCCUPANCY_PARTS
from robots.cell import CellSpec, build_cell
from robots.panda import HOME_Q_RAD

NO_CEILING = PflParameters(speed_ceiling_mps=1.0)


def test_table_has_a_source_for_every_region_and_covers_every_capsule():
    regions = load_body_regions()
    assert all("ISO/TS 15066" in r.source for r in regions.values())
    assert set(CAPSULE_REGIONS) == {p.name for p in OCCUPANCY_PARTS}
    assert not any(regions[n].contact_permitted for n in CAPSULE_REGIONS["head"])
    assert regions["chest"].transient_force_N == 2 * regions["chest"].quasi_static_force_N == 280.0


def test_permissible_speed_is_annex_a_energy_transfer():
    speeds = PermissibleSpeeds(NO_CEILING)
    hand = speeds.part_indices(["left_hand"])
    thigh = speeds.part_indices(["right_thigh"])
    # transient: F_t / sqrt(mu k), mu = (1/75 + 1/12)^-1 kg, k = 50 N/mm, F_t = 440 N
    mu = 1.0 / (1.0 / 75.0 + 1.0 / 12.0)
    free = speeds.speed_mps(thigh, np.array([12.0]), np.array([False]))[0]
    assert free == pytest.approx(440 / np.sqrt(mu * 50e3))
    # clamped: F_qs / sqrt(m_R k), the hand cannot recoil
    clamped = speeds.speed_mps(hand, np.array([3.0]), np.array([True]))[0]
    assert clamped == pytest.approx(140 / np.sqrt(3 * 75e3))


def test_torso_takes_its_slowest_region_head_none_and_the_ceiling_caps():
    speeds = PermissibleSpeeds(NO_CEILING)
    torso = speeds.speed_mps(speeds.part_indices(["torso"]), np.array([8.0]), np.array([False]))[0]
    regions = load_body_regions()
    each = []
    for name in CAPSULE_REGIONS["torso"]:
        r = regions[name]
        mu = 1.0 / (1.0 / r.effective_mass_kg + 1.0 / 8.0)
        each.append(r.transient_force_N / np.sqrt(mu * r.spring_constant_N_per_m))
    assert torso == pytest.approx(min(each))
    capped = PermissibleSpeeds()  # default ceiling 0.25 m/s
    parts = capped.part_indices(["head", "torso", "right_foot"])
    assert np.array_equal(capped.speed_mps(parts, np.full(3, 2.0), np.zeros(3, bool)), [0.0, 0.25, 0.25])


def test_heavier_robot_and_clamping_only_lower_the_speed():
    speeds = PermissibleSpeeds(NO_CEILING)
    parts = speeds.part_indices([p.name for p in OCCUPANCY_PARTS][1:])  # all but the head
    n = len(parts)
    light = speeds.speed_mps(parts, np.full(n, 2.0), np.zeros(n, bool))
    heavy = speeds.speed_mps(parts, np.full(n, 20.0), np.zeros(n, bool))
    clamped = speeds.speed_mps(parts, np.full(n, 20.0), np.ones(n, bool))
    assert np.all(heavy <= light) and np.all(clamped <= heavy) and np.all(clamped > 0)
    assert np.all((heavy < light) | (light == NO_CEILING.speed_ceiling_mps)) and np.any(heavy < light)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace("region,", "name,", 1), "columns must be"),
        (lambda t: t.replace("chest,140,", "chest,lots,"), "row 6, quasi_static_force_N: not a number"),
        (lambda t: t.replace("hand_finger,140,2,75,0.6,", "hand_finger,140,2,75,-1,"), "effective_mass_kg"),
        (lambda t: "\n".join(r for r in t.splitlines() if not r.startswith("pelvis")), "missing: pelvis"),
        (lambda t: t.replace("lower_leg,130,2,60,75,yes", "lower_leg,130,2,60,75,no?"), "contact_permitted"),
    ],
)
def test_bad_table_names_file_row_and_field(tmp_path, edit, message):
    bad = tmp_path / "regions.csv"
    bad.write_text(edit(BODY_REGIONS_CSV.read_text()))
    with pytest.raises(BodyRegionTableError, match=message) as e:
        load_body_regions(bad)
    assert str(bad) in str(e.value)


@pytest.fixture(scope="module")
def cell():
    return build_cell(CellSpec())


def test_controller_and_assessor_effective_masses_agree(cell):
    """Pinocchio (the controller's) and MuJoCo (the simulated arm's) m_R, armature included."""
    q = HOME_Q_RAD + np.array([0.3, -0.2, 0.1, -0.3, 0.2, 0.4, -0.1])
    data = cell.new_data(q)
    mujoco.mj_forward(cell.model, data)
    kin = RobotCapsuleKinematics()
    kin.update(q)
    M_inv = inverse_mass_matrix(kin.model, kin.model.createData(), q)
    assessor = PflAssessor(cell)
    rng = np.random.default_rng(0)
    for link in range(3, len(kin.link_names)):
        point = kin.endpoints_world_m[link, 1]
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        ours = effective_mass_kg(M_inv, kin.point_jacobians(np.array([link]), point[None]), normal[None])[0]
        body = cell.model.body(kin.link_names[link]).id
        assert ours == pytest.approx(assessor.robot_mass_kg(data, body, point, normal), rel=1e-6)
        assert 0.5 < ours < 200.0


def test_capsule_gap_is_a_lower_bound_close_to_the_true_gap(cell):
    surfaces = FixedSurfaces.from_cell(cell)
    assert surfaces.floor_z_m is not None and len(surfaces.half_size_m) >= 5  # table top and legs
    rng = np.random.default_rng(1)
    a = rng.uniform([-0.5, -1.0, -0.7], [1.5, 1.0, 0.6], (200, 3))
    b = a + rng.normal(scale=0.2, size=(200, 3))
    r = rng.uniform(0.02, 0.2, 200)
    gap = surfaces.capsule_gap_m(a, b, r)
    # brute force: 2001 points along each axis, to the boxes and the floor
    t = np.linspace(0.0, 1.0, 2001)
    dense = a[:, None] + t[None, :, None] * (b - a)[:, None]
    local = np.einsum("bji,vsbj->vsbi", surfaces.rotation_world, dense[:, :, None] - surfaces.center_world_m)
    to_box = np.linalg.norm(np.maximum(np.abs(local) - surfaces.half_size_m, 0.0), axis=3).min(axis=(1, 2))
    exact = np.minimum(to_box, dense[:, :, 2].min(axis=1) - surfaces.floor_z_m) - r
    assert np.all(gap <= exact + 1e-9)
    assert np.all(exact - gap <= 0.5 * np.linalg.norm(b - a, axis=1) / 8 + 1e-3)


def test_no_surfaces_means_no_clamping():
    gap = FixedSurfaces.none().capsule_gap_m(np.zeros((2, 3)), np.ones((2, 3)), np.full(2, 0.1))
    assert np.all(np.isinf(gap))


def test_pfl_speed_limit_sheds_the_excess_before_s_p():
    from control.ssm import human_approach_speed, pfl_speed_limit_toward

    d = np.array([0.3, 0.8, 1.2, 2.0])
    ssm = np.array([0.0, 0.15, 0.9, 2.5])
    v_c = np.full(4, 0.2)
    t_r, t_s, a = 0.3, 0.2, 3.0
    limit = pfl_speed_limit_toward(
        ssm, v_c, distance_m=d, stopping_time_s=t_s, robot_reaction_time_s=t_r, deceleration_mps2=a
    )
    assert np.array_equal(limit[:2], v_c[:2])  # at or below the contact speed: the contact speed
    assert np.all((limit[2:] > v_c[2:]) & (limit[2:] < ssm[2:]))
    # the separation left at the SSM limit covers the person's approach while shedding v - v_c
    den = t_r + 0.5 * t_s
    v_h = human_approach_speed(d[2:])
    np.testing.assert_allclose(ssm[2:] * den - limit[2:] * den, v_h * (limit[2:] - v_c[2:]) / a)
