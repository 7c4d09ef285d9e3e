"""What simulated people wear: the outfit, the mannequin's per-part colours, the scenario's field."""

from __future__ import annotations

import numpy as np
import pytest

from control.cli import main
from control.scenario import bundled_scenarios, load_scenario
from control.scenario.build import build_world
from control.scenario.loader import with_overrides
from robots.human import BODY_PARTS, HumanParameterError
from robots.human.outfit import SKIN_TONES, Outfit, sample_outfit

OUTFIT = Outfit(
    skin=(0.9, 0.7, 0.6),
    shirt=(0.1, 0.2, 0.8),
    trousers=(0.2, 0.2, 0.2),
    shoes=(0.05, 0.05, 0.05),
    long_sleeves=False,
)
WORN = "    outfit: {skin: [0.9, 0.7, 0.6], shirt: [1, 0, 0], trousers: [0, 0, 0], shoes: [0, 0, 0]}"


def test_an_outfit_colours_every_body_part_by_what_covers_it():
    colours = OUTFIT.part_colours()
    assert set(colours) == {p.name for p in BODY_PARTS}
    assert colours["head"] == colours["left_hand"] == colours["left_forearm"] == OUTFIT.skin  # short sleeves
    assert colours["torso"] == colours["right_upper_arm"] == OUTFIT.shirt
    assert colours["left_shank"] == OUTFIT.trousers and colours["right_foot"] == OUTFIT.shoes
    long = Outfit(OUTFIT.skin, OUTFIT.shirt, OUTFIT.trousers, OUTFIT.shoes, long_sleeves=True)
    assert long.part_colours()["right_forearm"] == OUTFIT.shirt
    rgba = OUTFIT.part_rgba()
    assert len(rgba) == len(BODY_PARTS) and all(c[3] == 1.0 for c in rgba)


@pytest.mark.parametrize("bad", [(1.2, 0.0, 0.0), (0.5, 0.5), (np.nan, 0.0, 0.0)])
def test_an_outfit_colour_outside_rgb_is_refused_by_name(bad):
    with pytest.raises(HumanParameterError, match=r"^shirt: must be 3 values in \[0, 1\]"):
        Outfit(OUTFIT.skin, bad, OUTFIT.trousers, OUTFIT.shoes, True)


def test_a_drawn_outfit_is_seeded_and_has_a_skin_tone_of_the_table():
    a, b = sample_outfit(np.random.default_rng(4)), sample_outfit(np.random.default_rng(4))
    assert a == b and a != sample_outfit(np.random.default_rng(5))
    tones = np.array(SKIN_TONES)
    draws = [sample_outfit(np.random.default_rng(s)) for s in range(200)]
    for o in draws:  # a tone of the table, 0.93-1.05 x as bright
        ratio = np.array(o.skin) / tones
        assert np.any(
            np.all((ratio > 0.93 - 1e-9) & (ratio < 1.05 + 1e-9), axis=1) & (np.ptp(ratio, axis=1) < 1e-9)
        )
    assert 60 < sum(o.long_sleeves for o in draws) < 140


def _human_rgba(world, name):
    model = world.cell.model
    return np.array([model.geom_rgba[g] for g in world.cell.mannequins[name].geom_ids])


def test_scenario_people_are_dressed_from_the_seed_unless_the_file_says_otherwise():
    scenario = load_scenario("two_people")
    w1, w1_again = build_world(scenario), build_world(scenario)
    w2 = build_world(with_overrides(scenario, {"seed": scenario.seed + 1}))
    for name in w1.cell.mannequins:
        rgba = _human_rgba(w1, name)
        assert np.array_equal(rgba, _human_rgba(w1_again, name))  # the same seed, the same clothes
        assert not np.array_equal(rgba, _human_rgba(w2, name))  # another seed, other clothes
        assert len({tuple(c) for c in rgba.round(6)}) >= 3  # skin, shirt, trousers, shoes: not one colour
    a, b = (_human_rgba(w1, n) for n in w1.cell.mannequins)
    assert not np.array_equal(a, b)  # two people, two outfits
    given = {**scenario.humans[0].model_dump(), "outfit": {
        "skin": list(OUTFIT.skin), "shirt": list(OUTFIT.shirt), "trousers": list(OUTFIT.trousers),
        "shoes": list(OUTFIT.shoes), "long_sleeves": False}}  # fmt: skip
    plain = {**scenario.humans[1].model_dump(), "rgba": [0.8, 0.6, 0.5, 1.0]}
    world = build_world(with_overrides(scenario, {"humans": [given, plain]}))
    names = list(world.cell.mannequins)
    np.testing.assert_allclose(_human_rgba(world, names[0]), np.array(OUTFIT.part_rgba()), atol=1e-6)
    np.testing.assert_allclose(
        _human_rgba(world, names[1]), np.tile([0.8, 0.6, 0.5, 1.0], (len(BODY_PARTS), 1)), atol=1e-6
    )


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ("    outfit: {skin: [0.9, 0.7, 0.6], shirt: [1.2, 0, 0], trousers: [0, 0, 0], shoes: [0, 0, 0]}",
         "humans[0].outfit.shirt[0]: Input should be less than or equal to 1 (got 1.2)"),
        ("    outfit: {skin: [0.9, 0.7], shirt: [1, 0, 0], trousers: [0, 0, 0], shoes: [0, 0, 0]}",
         "humans[0].outfit.skin: List should have at least 3 items"),
        ("    rgba: [1, 0, 0, 1]\n" + WORN, "humans[0]: rgba and outfit: give one of them"),
    ],
    ids=["shirt above 1", "two-value skin", "rgba and outfit"],
)  # fmt: skip
def test_a_bad_outfit_in_a_scenario_file_is_named(lines, message, tmp_path, capsys):
    text = bundled_scenarios()["walk_by"].read_text(encoding="utf-8").splitlines()
    at = next(i for i, line in enumerate(text) if line.strip().startswith("height_m"))
    path = tmp_path / "dressed.yaml"
    path.write_text("\n".join([*text[: at + 1], lines, *text[at + 1 :]]) + "\n", encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "dressed.yaml: " in err and message in err and "Traceback" not in err


def test_a_mannequin_takes_one_colour_per_part_and_refuses_a_wrong_count():
    import mujoco

    from robots.human import BodyDimensions, add_mannequin

    spec = mujoco.MjSpec()
    add_mannequin(spec, "p", BodyDimensions.from_height(1.7), OUTFIT.part_rgba())
    model = spec.compile()
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "p/torso")
    np.testing.assert_allclose(model.geom_rgba[torso], (*OUTFIT.shirt, 1.0), atol=1e-6)
    with pytest.raises(HumanParameterError, match=r"^rgba: must be 4 values in \[0, 1\], or 4 per body part"):
        add_mannequin(mujoco.MjSpec(), "q", BodyDimensions.from_height(1.7), OUTFIT.part_rgba()[:-1])
