"""The closed loop on the shipped AGORP model (`--perception agorp`): it sees, tracks two people,
and the run replays bit for bit from its log."""

import numpy as np
import pytest

from agorp.weights import CPU_TOPDOWN_WEIGHTS
from control.replay import replay_run_log
from control.runlog import read_run_log
from control.runner import run_scenario
from control.scenario import bundled_scenarios, load_scenario

DURATION_S = 6.0


@pytest.fixture(scope="module")
def two_people_run(tmp_path_factory):
    path = bundled_scenarios()["two_people"]
    out = tmp_path_factory.mktemp("agorp_loop")
    result = run_scenario(
        load_scenario(path),
        scenario_text=path.read_text(),
        out_dir=out,
        duration_s=DURATION_S,
        perception="agorp",
        progress=False,
    )
    return result


@pytest.mark.slow
def test_agorp_source_sees_both_people_and_places_them(two_people_run):
    assert CPU_TOPDOWN_WEIGHTS.is_file()
    log = read_run_log(two_people_run.log_path)
    assert log.metadata["perception"] == "agorp"
    truths = {t: m for topic, t, m in log.messages if topic == "/human/ground_truth"}
    tracks, errors = set(), []
    for topic, t, data in log.messages:
        if topic != "/perception/estimates":
            continue
        people = [np.asarray(h["keypoints_world_m"]) for h in truths[t]["humans"]]
        for e in data["estimates"]:
            assert e["source"] == "agorp"
            tracks.add(e["track_id"])
            nose = np.asarray(e["keypoints_world_m"])[0]
            errors.append(min(np.linalg.norm(nose - p[0]) for p in people))
    assert len(tracks) >= 2  # the operator and the inspector are told apart
    # the estimated head is near a real person's head (the estimates are 85 ms late, movement
    # included; the depth is the sensor's where it sees the person, agorp.model.depth_fusion)
    print(f"median head error {np.median(errors):.3f} m over {len(errors)} estimates")
    assert np.median(errors) < 0.3, np.median(errors)
    assert two_people_run.metrics["collisions"] == 0


@pytest.mark.slow
def test_agorp_loop_replays_bit_for_bit(two_people_run):
    report = replay_run_log(two_people_run.log_path)
    assert report.identical, report.summary()


@pytest.mark.slow
def test_frame_check_finds_the_passer_and_measures_where_he_is_placed():
    """walk_by at 2.9 s: the passer 1.5-1.8 m from the 75 deg camera, legs behind the table. The
    OATT alone placed him 1.24 m too far along the optical axis (its temporal half saw only 42-62
    deg cameras); with the measured depth fused in, -0.11 m (README, "The loop on AGORP")."""
    from agorp.perception.frame_check import check_frame

    rows = check_frame("walk_by", 2.9)
    assert rows and all(r["person"] == "passer" for r in rows)
    for r in rows:
        assert np.all(np.isfinite(r["position_error_m"])) and abs(r["depth_error_m"]) < 0.3, rows
