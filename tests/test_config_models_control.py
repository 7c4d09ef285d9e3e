"""The planner's and the controller's configuration models: a bad value raises the package's error
naming the field, a good one builds (and round-trips through `from_mapping` where it is read from
files); the hot-path `SweptVolumes` checks only in its builder."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import control.controllers  # noqa: F401  (control.loop is imported through its controllers)
from control.loop_params import LoopParams
from control.monitor import MonitorParams
from control.pfl import PflParameters
from control.ssm import SsmParameters
from planner.prediction import (
    InvalidEstimate,
    InvalidOccupancyParameter,
    OccupancyParameters,
    PredictionParameters,
    SweptVolumes,
)
from planner.prediction.occupancy import DEFAULT_A_MAX_MPS2
from robots.config_model import FieldError, from_mapping


def _round_trips(params) -> None:
    assert from_mapping(type(params), dataclasses.asdict(params), "test.yaml") == params


def test_ssm_parameters():
    with pytest.raises(ValueError, match=r"SsmParameters\.human_uncertainty_m = -0\.01") as info:
        SsmParameters(human_uncertainty_m=-0.01)
    assert isinstance(info.value, FieldError)
    with pytest.raises(FieldError, match="intrusion_distance_m"):
        SsmParameters(intrusion_distance_m=float("inf"))
    _round_trips(SsmParameters(reaction_time_s=0.2, intrusion_distance_m=0.0))


def test_pfl_parameters():
    with pytest.raises(ValueError, match=r"PflParameters\.speed_ceiling_mps = 1\.5"):
        PflParameters(speed_ceiling_mps=1.5)
    with pytest.raises(ValueError, match=r"PflParameters\.command_fraction = 0\.0"):
        PflParameters(command_fraction=0.0)
    with pytest.raises(ValueError, match=r"PflParameters\.clamp_margin_m = -0\.1"):
        PflParameters(clamp_margin_m=-0.1)
    params = PflParameters(speed_ceiling_mps=1.0, clamp_margin_m=0.0)
    assert type(params.speed_ceiling_mps) is float
    _round_trips(params)


def test_monitor_params():
    with pytest.raises(ValueError, match=r"MonitorParams\.min_joints_to_exit = 0"):
        MonitorParams(min_joints_to_exit=0)
    with pytest.raises(ValueError, match=r"MonitorParams\.inferred_joint_margin_m: must be in \[0, exit"):
        MonitorParams(exit_distance_m=1.0, inferred_joint_margin_m=1.0)
    with pytest.raises(ValueError, match=r"MonitorParams\.release_hold_s = 0\.0"):
        MonitorParams(release_hold_s=0.0)
    _round_trips(MonitorParams(min_joints_to_exit=17, release_hold_s=2.0))


def test_occupancy_parameters():
    with pytest.raises(InvalidOccupancyParameter, match=r"^a_max_mps2: "):
        OccupancyParameters(a_max_mps2=(1.0,) * 16)
    with pytest.raises(InvalidOccupancyParameter, match=r"^a_max_mps2: .*\(got a_max_mps2\[3\] = 0\.0\)"):
        OccupancyParameters(a_max_mps2=(1.0,) * 3 + (0.0,) * 14)
    with pytest.raises(InvalidOccupancyParameter, match=r"^min_confidence: .*\(got 1\.5\)"):
        OccupancyParameters(min_confidence=1.5)
    # any sequence of numbers is stored as a tuple of floats, as before
    params = OccupancyParameters(a_max_mps2=np.arange(1, 18))
    assert params.a_max_mps2 == tuple(float(x) for x in range(1, 18))
    assert all(type(a) is float for a in params.a_max_mps2)
    assert OccupancyParameters().a_max_mps2 == DEFAULT_A_MAX_MPS2
    _round_trips(params)


def test_prediction_parameters():
    with pytest.raises(InvalidOccupancyParameter, match=r"^num_samples: .*\(got 1\)"):
        PredictionParameters(num_samples=1)
    with pytest.raises(InvalidOccupancyParameter, match=r"^stop_time_s: .*\(got 0\.0\)"):
        PredictionParameters(stop_time_s=0.0)
    with pytest.raises(InvalidOccupancyParameter, match=r"^min_probability: "):
        PredictionParameters(min_probability=float("nan"))
    assert PredictionParameters(min_probability=0.95).min_probability == 0.95


def test_loop_params():
    with pytest.raises(ValueError, match=r"LoopParams\.solver = 'cvxopt'"):
        LoopParams(solver="cvxopt")
    with pytest.raises(ValueError, match=r"LoopParams\.max_pairs_per_kind = 0"):
        LoopParams(max_pairs_per_kind=0)
    with pytest.raises(ValueError, match=r"LoopParams\.damper_security_m: 0\.3 must be < damper_influence_m"):
        LoopParams(damper_security_m=0.3)
    with pytest.raises(ValueError, match=r"LoopParams\.cone_half_angle_rad"):
        LoopParams(cone_half_angle_rad=2.0)
    data = {"creep_speed_mps": 0.05, "ssm": {"reaction_time_s": 0.2}, "occupancy": {"v_max_mps": 1.6}}
    params = from_mapping(LoopParams, data, "scenario.yaml")
    assert params.ssm == SsmParameters(reaction_time_s=0.2)
    assert params.occupancy == OccupancyParameters(v_max_mps=1.6)
    assert (
        dataclasses.replace(params, ssm=SsmParameters(), creep_speed_mps=0.1, occupancy=OccupancyParameters())
        == LoopParams()
    )
    with pytest.raises(FieldError, match=r"scenario\.yaml: LoopParams\.monitor\.exit_distance_m"):
        from_mapping(LoopParams, {"monitor": {"exit_distance_m": -2.0}}, "scenario.yaml")
    _round_trips(LoopParams(solver="osqp", verify=False))


def test_swept_volumes_check_in_their_builder():
    def fields(**changes):
        values = {
            "a_world_m": np.zeros((2, 3)),
            "b_world_m": np.ones((2, 3)),
            "radius_m": np.full(2, 0.1),
            "track_id": np.zeros(2, dtype=np.int64),
            "part": ["torso", "torso"],
            "velocity_world_mps": np.zeros((2, 3)),
            "velocity_known": np.zeros(2, dtype=bool),
            "stamp_s": 0.0,
            "now_s": 0.0,
            "horizon_s": 0.1,
        }
        return values | changes

    checked = SweptVolumes.checked(**fields())
    assert checked.part == ("torso", "torso") and not checked.radius_m.flags.writeable
    with pytest.raises(InvalidEstimate, match="a_world_m"):
        SweptVolumes.checked(**fields(a_world_m=np.zeros((2, 2))))
    with pytest.raises(InvalidEstimate, match="part"):
        SweptVolumes.checked(**fields(part=("torso",)))
    plain = SweptVolumes(**fields())  # the tick's own arrays: stored as given
    assert plain.part == ["torso", "torso"] and plain.radius_m.flags.writeable
    empty = SweptVolumes.empty(0.0, 0.1)
    assert len(empty) == 0 and not empty.a_world_m.flags.writeable
