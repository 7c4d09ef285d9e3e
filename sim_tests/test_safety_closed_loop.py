"""Closed-loop safety of every bundled scenario under each controller (emulated perception)."""

import pytest

from control.scenario import bundled_scenarios, load_scenario

SCENARIOS = sorted(bundled_scenarios())
SEED_OFFSETS = (0, 1000)


@pytest.fixture
def run(scenario_metrics):
    """The cached run of a bundled scenario (`conftest.scenario_metrics`) at its seed + offset."""

    def metrics(name, controller, seed_offset=0, shield=None):
        scenario = load_scenario(name)
        assert scenario.perception.source == "emulated"  # the occlusion-aware source, not ground truth
        seed = None if seed_offset == 0 else scenario.seed + seed_offset
        own = controller == scenario.controller.kind and shield in (None, scenario.controller.shield)
        return scenario_metrics(name, None if own else controller, seed, None if own else shield)

    return metrics


@pytest.mark.parametrize("seed_offset", SEED_OFFSETS)
@pytest.mark.parametrize("name", SCENARIOS)
def test_safe_pfl_never_touches_nor_approaches_a_person_too_fast(name, seed_offset, run):
    metrics = run(name, "safe", seed_offset)  # the default shield: pfl
    assert metrics["shield"] == "pfl"
    assert metrics["unsafe_contacts"] == 0, metrics["contacts"]
    # ISO/TS 15066 by the assessor's exact geometry: within S_p of a body part, never faster toward
    # it than its permissible contact speed (the head: not at all)
    assert metrics["pfl_violation_s"] == 0.0, metrics["pfl_body_parts"]
    assert metrics["tasks_completed"] == metrics["tasks_required"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_safe_ssm_never_touches_a_person_nor_enters_s_p_moving(name, run):
    metrics = run(name, "safe", shield="ssm")
    assert metrics["collisions"] == 0, metrics["contacts"]
    assert metrics["min_separation_m"] > 0.1
    # never within S_p while moving toward someone
    assert metrics["ssm_violation_s"] == 0.0, metrics["protective_stop_episodes"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_ssm_stop_baseline_never_touches_a_person(name, run):
    assert run(name, "ssm-stop")["collisions"] == 0
