"""The procedural textures of the datagen scenes (checkers, tiles, speckle) as MuJoCo materials
with world-uniform mapping, added to the template's spec once (``add_texture_bank``); per
sequence ``agorp.datagen.appearance`` picks which material a surface gets."""

from __future__ import annotations

import mujoco

__all__ = ["TEXTURE_BANK", "add_texture_bank"]

# (name, builtin, mark, rgb1, rgb2 / mark colour, random fraction, repeats per metre)
TEXTURE_BANK: tuple[tuple[str, str, str, float, float, float, float], ...] = (
    ("datagen_checker_fine", "checker", "none", 1.0, 0.78, 0.0, 8.0),
    ("datagen_checker_coarse", "checker", "none", 1.0, 0.62, 0.0, 2.0),
    ("datagen_tiles", "flat", "edge", 1.0, 0.55, 0.0, 3.0),
    ("datagen_grid", "flat", "cross", 1.0, 0.6, 0.0, 5.0),
    ("datagen_speckle", "flat", "random", 1.0, 0.7, 0.25, 1.0),
    ("datagen_speckle_dense", "flat", "random", 0.95, 0.55, 0.5, 2.0),
)
_BUILTIN = {"checker": mujoco.mjtBuiltin.mjBUILTIN_CHECKER, "flat": mujoco.mjtBuiltin.mjBUILTIN_FLAT}
_MARK = {
    "none": mujoco.mjtMark.mjMARK_NONE,
    "edge": mujoco.mjtMark.mjMARK_EDGE,
    "cross": mujoco.mjtMark.mjMARK_CROSS,
    "random": mujoco.mjtMark.mjMARK_RANDOM,
}


def add_texture_bank(spec: mujoco.MjSpec) -> None:
    """Add the ``TEXTURE_BANK`` textures and one material per texture (same name) to ``spec``."""
    for name, builtin, mark, level1, level2, random, repeat in TEXTURE_BANK:
        grey2 = [level2] * 3
        spec.add_texture(
            name=name,
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=_BUILTIN[builtin],
            mark=_MARK[mark],
            rgb1=[level1] * 3,
            rgb2=grey2,
            markrgb=grey2,
            random=random,
            width=128,
            height=128,
        )
        material = spec.add_material(name=name, texrepeat=[repeat, repeat], texuniform=True, specular=0.1)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
