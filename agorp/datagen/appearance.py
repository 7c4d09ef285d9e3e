"""Domain randomisation of appearance: lighting, colours and textures of the scene and the people.

The template carries procedural textures as materials (``agorp.datagen.textures``). Per
sequence ``sample_appearance`` draws an ``Appearance`` (which material and colour every
randomised geom gets, the lights) and ``apply_appearance`` writes it into the model: the renderer
reads ``geom_rgba``, ``geom_matid``, ``light_*`` and ``vis.headlight`` at every frame, and a
textured geom's colour is its texture times its ``rgba``. Only appearance changes here, never
geometry, so the keypoints-only mode (which draws no appearance) sees the same scene.

Randomised: the floor, the walls and ceiling, the robot's work table and every piece of furniture
(colour per body with a small per-part jitter, textured with probability ``TEXTURE_PROB``), the
glass partition's frame (the pane stays clear), the people's clothes and skin (skin on head and
hands, a shirt on torso and upper arms, sleeves down to the wrists half of the time, trousers,
shoes), the two directional lights (intensity, colour temperature tint, direction) and the
headlight (ambient and diffuse). The robot keeps its white finish.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agorp.datagen.template import SceneTemplate
from agorp.datagen.textures import TEXTURE_BANK
from robots.human.outfit import random_hsv_colour, sample_outfit

__all__ = [
    "TEXTURE_PROB",
    "Appearance",
    "apply_appearance",
    "sample_appearance",
]

TEXTURE_PROB = 0.5


@dataclass(frozen=True, eq=False)
class Appearance:
    """The randomised appearance of one sequence (arrays cover every geom / light of the model).

    Attributes:
        geom_rgba: (ngeom, 4) colours.
        geom_matid: (ngeom,) material ids (-1 = none).
        light_diffuse, light_specular: (nlight, 3) light colours.
        light_dir: (nlight, 3) unit directions of the directional lights (world frame).
        headlight_ambient, headlight_diffuse: (3,) headlight colours.
    """

    geom_rgba: np.ndarray
    geom_matid: np.ndarray
    light_diffuse: np.ndarray
    light_specular: np.ndarray
    light_dir: np.ndarray
    headlight_ambient: np.ndarray
    headlight_diffuse: np.ndarray


def sample_appearance(template: SceneTemplate, rng: np.random.Generator) -> Appearance:
    """Draw one sequence's appearance for ``template``'s model (seeded by ``rng``)."""
    model = template.model
    rgba = template.base_geom_rgba.copy()
    matid = template.base_geom_matid.copy()
    bank = np.array([model.material(name).id for name, *_ in TEXTURE_BANK], dtype=np.int64)

    def surface(
        geoms: np.ndarray, colour: np.ndarray, jitter: float, texture_prob: float = TEXTURE_PROB
    ) -> None:
        mat = int(rng.choice(bank)) if rng.random() < texture_prob else -1
        for g in geoms:
            rgba[g, :3] = np.clip(colour * rng.uniform(1.0 - jitter, 1.0 + jitter), 0.0, 1.0)
            rgba[g, 3] = 1.0
            matid[g] = mat

    floor_mat = int(
        template.base_geom_matid[template.floor_geom]
    )  # the cell's own checker floor, or a bank texture
    rgba[template.floor_geom] = (*random_hsv_colour(rng, (0.0, 0.35), (0.45, 1.0)), 1.0)
    matid[template.floor_geom] = floor_mat if rng.random() < 0.4 else int(rng.choice(bank))
    surface(template.room_geoms, random_hsv_colour(rng, (0.0, 0.3), (0.55, 1.0)), 0.03)
    surface(template.work_table_geoms, random_hsv_colour(rng, (0.0, 0.4), (0.4, 0.95)), 0.05)
    glass = set(template.glass_geoms.tolist())
    for geoms in template.furniture_geoms.values():
        surface(
            np.array([g for g in geoms if g not in glass]),
            random_hsv_colour(rng, (0.0, 0.8), (0.25, 0.95)),
            0.12,
        )

    part_index = {name: i for i, name in enumerate(template.part_names)}
    for geoms in template.human_geoms.values():
        for part, colour in sample_outfit(rng).part_colours().items():
            g = geoms[part_index[part]]
            rgba[g] = (*colour, 1.0)
            matid[g] = -1

    nlight = model.nlight
    intensity = rng.uniform(0.15, 0.65, nlight)
    warmth = rng.uniform(-0.12, 0.12, nlight)  # + warm (reddish), - cool (bluish)
    tint = np.stack([1.0 + warmth, np.ones(nlight), 1.0 - warmth], axis=1)
    azimuth = rng.uniform(0.0, 2.0 * np.pi, nlight)
    elevation = rng.uniform(np.deg2rad(35.0), np.deg2rad(85.0), nlight)  # below the horizon
    light_dir = np.stack(
        [np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation), -np.sin(elevation)], axis=1
    )
    return Appearance(
        geom_rgba=rgba,
        geom_matid=matid,
        light_diffuse=intensity[:, None] * tint,
        light_specular=np.full((nlight, 3), 0.1) * rng.uniform(0.0, 1.5, (nlight, 1)),
        light_dir=light_dir,
        headlight_ambient=np.full(3, rng.uniform(0.1, 0.4)),
        headlight_diffuse=np.full(3, rng.uniform(0.1, 0.45)),
    )


def apply_appearance(template: SceneTemplate, appearance: Appearance) -> None:
    """Write ``appearance`` into ``template``'s model (every randomised field, so none carries over)."""
    model = template.model
    model.geom_rgba[:] = appearance.geom_rgba
    model.geom_matid[:] = appearance.geom_matid
    model.light_diffuse[:] = appearance.light_diffuse
    model.light_specular[:] = appearance.light_specular
    model.light_dir[:] = appearance.light_dir
    model.vis.headlight.ambient[:] = appearance.headlight_ambient
    model.vis.headlight.diffuse[:] = appearance.headlight_diffuse
