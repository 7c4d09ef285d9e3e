"""Released (inference-only, float16) checkpoints load and predict like the trained one."""

import pytest
import torch
from test_export import save_random_checkpoint

from agorp.model.inference import load_model
from agorp.training.release import release_checkpoint

pytestmark = pytest.mark.slow  # trains or builds models and checkpoints: not in the fast tier


def test_released_checkpoint_predicts_like_the_trained_one(tmp_path):
    src = save_random_checkpoint(tmp_path / "full.pt")
    size = release_checkpoint(src, tmp_path / "released.pt")
    assert size < (tmp_path / "full.pt").stat().st_size
    trained, released = load_model(src), load_model(tmp_path / "released.pt")
    assert released.config == trained.config and released.stage == "full"
    assert all(p.dtype == torch.float32 for p in released.model.parameters())
    size = (trained.config.image_height, trained.config.image_width)
    torch.manual_seed(0)
    rgb, depth = torch.rand(1, 2, 3, *size), torch.rand(1, 2, 1, *size) * 3.0
    with torch.no_grad():
        a, b = trained.model(rgb, depth), released.model(rgb, depth)
    torch.testing.assert_close(b.heatmaps, a.heatmaps, rtol=0.0, atol=2e-3)  # float16 weights
    torch.testing.assert_close(b.intention_probs, a.intention_probs, rtol=0.0, atol=2e-3)


def test_release_stores_the_kept_joints_choice_and_nothing_else(tmp_path):
    src = save_random_checkpoint(tmp_path / "full.pt")
    trained = load_model(src)
    choice = "pass" if trained.config.oatt.kept_joints == "refine" else "refine"
    release_checkpoint(src, tmp_path / "released.pt", kept_joints=choice)
    released = load_model(tmp_path / "released.pt")
    assert released.config.oatt.kept_joints == choice
    assert released.config == load_model(src, kept_joints=choice).config  # the only change


def test_release_stores_the_flip_test_choice_and_an_image_donor_may_differ_in_it(tmp_path):
    import dataclasses

    src = save_random_checkpoint(tmp_path / "full.pt")
    release_checkpoint(src, tmp_path / "flip.pt", flip_test=True)
    released, trained = load_model(tmp_path / "flip.pt"), load_model(src)
    assert released.config == dataclasses.replace(trained.config, flip_test=True)  # the only change
    release_checkpoint(tmp_path / "flip.pt", tmp_path / "again.pt", image_from=src)
    assert load_model(tmp_path / "again.pt").config.flip_test  # an inference choice, not the image config


@pytest.mark.parametrize("donor_stage", ["full", "detector"])
def test_release_takes_the_person_detector_of_another_checkpoint_and_nothing_else(tmp_path, donor_stage):
    import dataclasses

    from agorp.model.config import get_config

    config = get_config("tiny_crop")
    base = save_random_checkpoint(tmp_path / "base.pt", config=config, stage="full", seed=0)
    donor_config = dataclasses.replace(config, detector=dataclasses.replace(config.detector, threshold=0.55))
    donor = save_random_checkpoint(tmp_path / "donor.pt", config=donor_config, stage=donor_stage, seed=1)
    release_checkpoint(base, tmp_path / "released.pt", detector_from=donor)
    released, b, d = (load_model(p) for p in (tmp_path / "released.pt", base, donor))
    assert released.config == donor_config  # the detector's config (its threshold) comes along
    state = released.model.state_dict()
    for name, value in state.items():
        source = d if name.startswith("person_detector.") else b
        expected = source.model.state_dict()[name]
        if value.is_floating_point():
            torch.testing.assert_close(value, expected.half().float(), rtol=0.0, atol=0.0)
    assert not torch.equal(
        state["person_detector.stem.0.weight"], b.model.state_dict()["person_detector.stem.0.weight"]
    )


def test_release_refuses_a_detector_donor_without_a_detector(tmp_path):
    from agorp.errors import AgorpInputError
    from agorp.model.config import get_config

    base = save_random_checkpoint(tmp_path / "base.pt", config=get_config("tiny_crop"))
    donor = save_random_checkpoint(tmp_path / "donor.pt")  # tiny: no person detector
    with pytest.raises(AgorpInputError, match="donor.pt: its config has no person detector"):
        release_checkpoint(base, tmp_path / "released.pt", detector_from=donor)


def test_release_refuses_a_detector_donor_that_holds_no_detector_weights(tmp_path):
    from agorp.errors import AgorpInputError
    from agorp.model.config import get_config

    config = get_config("tiny_crop")
    base = save_random_checkpoint(tmp_path / "base.pt", config=config)
    donor = save_random_checkpoint(tmp_path / "donor.pt", config=config, stage="temporal")
    with pytest.raises(
        AgorpInputError, match="donor.pt: a 'temporal'-stage checkpoint without person-detector"
    ):
        release_checkpoint(base, tmp_path / "released.pt", detector_from=donor)
    from agorp.training.release import main

    argv = [str(base), str(tmp_path / "released.pt"), "--detector-from", str(donor)]
    assert main(argv) == 2 and not (tmp_path / "released.pt").exists()  # one line, no traceback


def test_release_takes_the_image_half_of_another_checkpoint_and_nothing_else(tmp_path):
    from agorp.model.config import get_config

    config = get_config("tiny_crop")
    base = save_random_checkpoint(tmp_path / "base.pt", config=config, stage="full", seed=0)
    donor = save_random_checkpoint(tmp_path / "donor.pt", config=config, stage="crop", seed=1)
    release_checkpoint(base, tmp_path / "released.pt", image_from=donor)
    released, b, d = (load_model(p) for p in (tmp_path / "released.pt", base, donor))
    assert released.config == b.config
    state = released.model.state_dict()
    for name, value in state.items():
        keep_base = name.startswith(("person_detector.", "temporal."))
        expected = (b if keep_base else d).model.state_dict()[name]
        if value.is_floating_point():
            torch.testing.assert_close(value, expected.half().float(), rtol=0.0, atol=0.0)


def test_release_refuses_an_image_donor_of_another_image_config(tmp_path):
    import dataclasses

    from agorp.errors import AgorpInputError
    from agorp.model.config import get_config

    config = get_config("tiny_crop")
    base = save_random_checkpoint(tmp_path / "base.pt", config=config)
    other = dataclasses.replace(config, image_height=config.image_height * 2)
    donor = save_random_checkpoint(tmp_path / "donor.pt", config=other, stage="crop")
    with pytest.raises(AgorpInputError, match="donor.pt: its config field 'image_height' differs"):
        release_checkpoint(base, tmp_path / "released.pt", image_from=donor)


def test_release_takes_the_oatt_of_a_temporal_checkpoint_and_keeps_the_tcn(tmp_path):
    import dataclasses

    from agorp.model.config import get_config, with_oatt

    config = get_config("tiny_crop")
    base = save_random_checkpoint(tmp_path / "base.pt", config=config, stage="full", seed=0)
    donor_config = with_oatt(config, masked_joints="from_last_kept")
    donor = save_random_checkpoint(tmp_path / "donor.pt", config=donor_config, stage="temporal", seed=1)
    release_checkpoint(base, tmp_path / "released.pt", oatt_from=donor)
    released, b, d = (load_model(p) for p in (tmp_path / "released.pt", base, donor))
    assert released.config == dataclasses.replace(b.config, oatt=donor_config.oatt)  # OATT settings only
    state, base_state, donor_state = (m.model.state_dict() for m in (released, b, d))
    for name, value in state.items():
        from_donor = name.startswith("temporal.oatt.")
        expected = donor_state[name[len("temporal.") :]] if from_donor else base_state[name]
        if value.is_floating_point():
            torch.testing.assert_close(value, expected.half().float(), rtol=0.0, atol=0.0)
    assert any(n.startswith("temporal.tcn.") for n in state)  # the base's TCN is there, unchanged
