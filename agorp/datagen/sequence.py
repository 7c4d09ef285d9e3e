"""Generating one sequence end to end: scene, appearance, frames, COCO records, files.

``SequenceGenerator(config)`` is what each worker process owns: the scene template, the scene
sampler and (unless keypoints-only) the frame renderer. ``annotate(sequence_id)`` yields one
``FrameResult`` per frame; ``generate(sequence_id, writer)`` writes the sequence.

Per frame, in both modes: the 2D keypoints are the projection of the 3D keypoints with the
camera's K and ``T_world_camera``; COCO visibility comes from ``KeypointVisibility`` ray casts on
the same MuJoCo state that is rendered (2 visible, 1 in the image but hidden by furniture, the
robot, another person or a glass frame, 0 outside the image); the head box is the exact image
box of the head capsule (``projection.capsule_boxes``; not clipped to the image, so a head at
the border keeps its size for PCKh; zeros if the head is not entirely in front of the camera).
The amodal mask is the exact silhouette of the target's capsules at the pixel centres
(``projection.capsule_mask``), computed in both modes, so the person box and area (those of the
amodal mask) agree between them too; with images, the occlusion mask is the amodal mask minus
the rendered modal mask. The second person's amodal box (same construction) is the image's
``other_bbox`` (null when there is none or it is outside the image): a person detector's second
ground truth.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from agorp.datagen.annotations import annotation_record, image_record, mask_box
from agorp.datagen.appearance import apply_appearance, sample_appearance
from agorp.datagen.config import GenerationConfig
from agorp.datagen.projection import camera_points, capsule_boxes, capsule_mask, pixel_rays, project
from agorp.datagen.render import FrameRenderer, RenderedFrame
from agorp.datagen.scene import SceneSampler, SequenceScene, apply_scene, pose_frame
from agorp.datagen.streams import stream_rng
from agorp.datagen.template import OTHER, TARGET, SceneTemplate
from agorp.datagen.writer import DatasetWriter

__all__ = ["FrameResult", "SequenceGenerator"]

HEAD_PART = "head"


@dataclass(frozen=True, eq=False)
class FrameResult:
    """One frame: its COCO records, the raw geometry, and the rendered images (None if keypoints-only)."""

    image: dict
    annotation: dict
    visibility: np.ndarray  # (17,) COCO v
    keypoints_px: np.ndarray  # (17, 2)
    segments_camera_m: np.ndarray  # (P, 2, 3) the target's capsules in the camera frame
    radii_m: np.ndarray  # (P,)
    amodal_mask: np.ndarray  # (H, W) bool
    rendered: RenderedFrame | None  # None in keypoints-only mode

    @property
    def occlusion_mask(self) -> np.ndarray | None:
        """(H, W) bool amodal and not visible (None without images)."""
        return None if self.rendered is None else self.amodal_mask & ~self.rendered.visible_mask


class SequenceGenerator:
    """A worker's generator (owns an OpenGL context unless keypoints-only: ``close()`` it).

    Args:
        config: the dataset's generation config.
    """

    def __init__(self, config: GenerationConfig) -> None:
        self.config = config
        self.template = SceneTemplate(config.width, config.height)
        self.sampler = SceneSampler(self.template, config)
        self.renderer = None if config.keypoints_only else FrameRenderer(self.template)
        self._head = self.template.part_names.index(HEAD_PART)

    def close(self) -> None:
        """Free the renderer (idempotent)."""
        if self.renderer is not None:
            self.renderer.close()

    def __enter__(self) -> SequenceGenerator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def annotate(self, sequence_id: int, scene: SequenceScene | None = None) -> Iterator[FrameResult]:
        """Frames of ``sequence_id`` (its scene is sampled unless given)."""
        config, template = self.config, self.template
        scene = self.sampler.sample(sequence_id) if scene is None else scene
        apply_scene(template, scene)
        if self.renderer is not None:
            apply_appearance(
                template, sample_appearance(template, stream_rng(config.seed, sequence_id, "appearance"))
            )
        vis = template.visibility()
        data = template.new_data()
        K = template.K()
        rays = pixel_rays(K, config.width, config.height)
        segments_world = template.part_segments(TARGET, scene.target_keypoints_m)  # (L, P, 2, 3)
        radii = template.part_radii(TARGET)  # (P,)
        other_segments_world = (
            None
            if scene.other_keypoints_m is None
            else template.part_segments(OTHER, scene.other_keypoints_m)  # (L, P, 2, 3)
        )
        other_radii = None if other_segments_world is None else template.part_radii(OTHER)
        head = slice(self._head, self._head + 1)
        for k in range(config.sequence_length):
            pose_frame(template, data, scene, k)
            T = template.T_world_camera(data)
            kp_world = scene.target_keypoints_m[k]  # (17, 3)
            kp_camera = camera_points(T, kp_world)
            uv = project(K, kp_camera)
            in_view = vis.in_view(data, kp_world)
            visible = vis.visible(data, kp_world, TARGET)
            v = np.where(visible, 2, np.where(in_view, 1, 0)).astype(np.int64)
            segments = camera_points(T, segments_world[k].reshape(-1, 3)).reshape(-1, 2, 3)
            u0, v0, u1, v1 = capsule_boxes(K, segments[head], radii[head])[0]
            if not np.all(np.isfinite((u0, v0, u1, v1))):  # head not entirely in front of the camera
                u0 = v0 = u1 = v1 = 0.0
            amodal = capsule_mask(K, rays, segments, radii)
            bbox, area = mask_box(amodal)
            other_bbox = None
            if other_segments_world is not None:
                other_segments = camera_points(T, other_segments_world[k].reshape(-1, 3)).reshape(-1, 2, 3)
                box, other_area = mask_box(capsule_mask(K, rays, other_segments, other_radii))
                other_bbox = box if other_area > 0 else None
            rendered = None
            if self.renderer is not None:
                sensor_rng = stream_rng(config.seed, sequence_id, "sensor", k)
                rendered = self.renderer.render(data, float(scene.times_s[k]), sensor_rng)
            image = image_record(
                sequence_id=sequence_id,
                frame_index=k,
                sequence_length=config.sequence_length,
                width=config.width,
                height=config.height,
                stamp_s=float(scene.times_s[k]),
                K=K,
                T_world_camera=T,
                with_files=self.renderer is not None,
                other_bbox=other_bbox,
            )
            annotation = annotation_record(
                sequence_id=sequence_id,
                frame_index=k,
                sequence_length=config.sequence_length,
                keypoints_px=uv,
                visibility=v,
                keypoints_camera_m=kp_camera,
                keypoints_world_m=kp_world,
                bbox=bbox,
                area=area,
                head_box=(u0, v0, u1 - u0, v1 - v0),
                intention=int(scene.intentions[k]),
                track_id=sequence_id,
            )
            yield FrameResult(image, annotation, v, uv, segments, radii, amodal, rendered)

    def generate(self, sequence_id: int, writer: DatasetWriter) -> dict:
        """Generate and write one sequence; returns its record (images, annotations, meta)."""
        scene = self.sampler.sample(sequence_id)
        directory = writer.begin_sequence(sequence_id)
        images, annotations = [], []
        for k, frame in enumerate(self.annotate(sequence_id, scene)):
            images.append(frame.image)
            annotations.append(frame.annotation)
            if frame.rendered is not None:
                r = frame.rendered
                writer.write_frame(directory, k, r.rgb, r.depth_mm, frame.occlusion_mask, r.visible_mask)
        record = {
            "sequence_id": int(sequence_id),
            "images": images,
            "annotations": annotations,
            "meta": {
                "camera_family": scene.camera.family,
                "aimed_bucket": scene.aimed_bucket,
                "furniture": [p.name for p in scene.furniture],
                "other_person": scene.other_role,
            },
        }
        writer.commit_sequence(sequence_id, record)
        return record
