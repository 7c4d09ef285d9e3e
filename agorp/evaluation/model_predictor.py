"""The trained AGORP model as an evaluated method (the wiring between a checkpoint and the runner).

:func:`model_predictor` loads a checkpoint (``agorp.model.inference.load_model``) and returns a
predictor that runs the model the way the robot does, online: the prediction for frame t is the
newest frame of the window of the ``sequence_length`` frames ending at t (fewer at the start of a
sequence). For a ``full``-stage checkpoint the image stage runs once per frame (RGB-D PNGs of the
dataset, resized to the model's input size by ``agorp.model.inference.preprocess``) and the
temporal stage (OATT + intention TCN) on each window of its peaks; for a ``temporal``-stage
checkpoint the temporal stage runs on the windows of another detection source (the emulator or a
detections file), given as ``detections``.

Per-joint scores are the single-frame peak confidences and the person score their mean, the same
as the detector rows, so AP differences between rows come from joint positions only. The model
has no box output: boxes derive from the keypoints (:func:`~agorp.evaluation.predictions.box_from_keypoints`).
Pixel outputs are mapped to the original image (``agorp.model.coordinates``); 3-D joints are the
recovered (u, v, depth) back-projected with the frame's K.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agorp.errors import AgorpInputError
from agorp.estimate import NUM_INTENTIONS
from agorp.evaluation.baselines import CachedSource, DetectionSource
from agorp.evaluation.predictions import KeypointPrediction
from agorp.evaluation.tracks import TrackDetections
from agorp.model.depth_fusion import DEFAULT_FUSION

if TYPE_CHECKING:
    from agorp.evaluation.split import EvalSplit

__all__ = ["AgorpModelPredictor", "ModelDetectionSource", "RecoveredSource", "model_predictor"]

_FRAME_CHUNK = 8  # frames per image-model forward pass


def _each_sequence(source: Any, split: EvalSplit) -> dict[int, TrackDetections]:
    """``source._sequence`` on every sequence of ``split``, with a progress bar on a terminal."""
    from tqdm import tqdm

    items = tqdm(
        split.sequences.items(), desc=f"{source.name}: sequences", unit="seq", disable=None, leave=False
    )
    return {seq: source._sequence(split, ids) for seq, ids in items}


def _read_frames(split: EvalSplit, image_ids: tuple[int, ...], with_depth: bool) -> tuple[np.ndarray, Any]:
    from PIL import Image

    if split.root is None:
        raise AgorpInputError(f"{split.annotation_file}: the image model needs the dataset directory")
    rgb, depth = [], []
    for image_id in image_ids:
        truth = split.images[image_id]
        if truth.file_name is None:
            raise AgorpInputError(
                f"{split.annotation_file}: image {image_id} has no file_name (a keypoints-only dataset); "
                "the image model needs frames: use --detector emulated or --detections FILE"
            )
        path = split.root / truth.file_name
        try:
            with Image.open(path) as im:
                rgb.append(np.asarray(im.convert("RGB")))
            if with_depth:
                if truth.depth_file is None:
                    raise AgorpInputError(f"{split.annotation_file}: image {image_id}: no 'depth_file'")
                path = split.root / truth.depth_file
                with Image.open(path) as im:
                    depth.append(np.asarray(im, dtype=np.float64) / 1000.0)  # 16-bit mm -> m
        except (OSError, ValueError) as e:
            raise AgorpInputError(f"{path}: cannot read frame of image {image_id} ({e})") from e
    return np.stack(rgb), (np.stack(depth) if with_depth else None)


class ModelDetectionSource:
    """A full-stage checkpoint's image stage as a detection source: per frame its heatmap peaks,
    their confidence, the occlusion map and the measured depth at each peak (original pixels)."""

    def __init__(self, loaded: Any, name: str = "image-stage") -> None:
        if loaded.stage != "full":
            raise AgorpInputError(f"{loaded.path}: a {loaded.stage!r}-stage checkpoint has no image model")
        self.loaded = loaded
        self.name = name

    def _sequence(self, split: EvalSplit, image_ids: tuple[int, ...]) -> TrackDetections:
        import torch

        from agorp.model.coordinates import rescale_px
        from agorp.model.inference import preprocess

        config = self.loaded.config
        size = (config.image_height, config.image_width)
        truths = [split.images[i] for i in image_ids]
        original = (truths[0].height, truths[0].width)
        rgb, depth = _read_frames(split, image_ids, with_depth=not config.rgb_only)
        parts: list[list[np.ndarray]] = [[], [], [], []]
        for start in range(0, len(image_ids), _FRAME_CHUNK):
            chunk = slice(start, start + _FRAME_CHUNK)
            x, d = preprocess(rgb[chunk], None if depth is None else depth[chunk], size)
            device = self.loaded.device
            with torch.no_grad():
                out = self.loaded.model.forward_frames(
                    x[0].to(device), None if d is None else d[0].to(device)
                )
            parts[0].append(rescale_px(out.peaks_uv_px.double().cpu(), size, original).numpy())
            parts[1].append(out.peak_confidence.double().cpu().numpy())
            parts[2].append(out.peak_occlusion.double().cpu().numpy())
            parts[3].append(out.peak_depth_m.double().cpu().numpy())
        uv, conf, occ, z = (np.concatenate(p) for p in parts)
        conf = conf.clip(0.0, 1.0)
        return TrackDetections(
            image_ids=np.array(image_ids),
            stamps_s=np.array([t.stamp_s for t in truths]),
            keypoints_2d=uv,
            keypoint_scores=conf,
            scores=conf.mean(axis=1),
            depth_m=z,
            K=np.stack([t.K for t in truths]),
            occlusion=occ,
        )

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        return _each_sequence(self, split)


class TopDownDetectionSource:
    """A top-down checkpoint's detector + crop stage as a detection source (original pixels).

    Per frame the person detector runs on the whole frame; the detection kept for the annotated
    target is the one whose box overlaps the target's box most (the second person in a frame has
    no keypoint labels, so a pose on them cannot be scored). Every detection is also cropped,
    its box refined and its score revised by the crop's pose, and duplicates suppressed
    (:func:`agorp.model.pose_box.second_look`): ``raw`` holds those boxes and scores, the
    pipeline's person detections, whose F1 over both people is
    :func:`agorp.evaluation.person_detection.person_detection_f1`; ``detected`` the detector's
    own, for comparison; ``rescored`` the detector's boxes from the loop's ``CONTINUATION_SCORE``
    up with the revised scores, not refined or suppressed: the detections the loop's agorp source
    tracks. A frame with no overlapping detection is cropped at the track's previous box (a
    tracker coasting), or the whole frame before the first one, with its box NaN. Joint scores are
    the crop's peak confidences and the person score their mean, as for the other detectors.
    ``second_look=False`` skips the second look (``raw`` stays empty): for callers that need only
    the target's track, at a fraction of the crops.
    """

    # the detector's score from which detections are kept in ``raw`` and ``detected`` (for the F1
    # threshold sweep, which starts where a revised score can still reach: ``agorp eval``)
    RAW_THRESHOLD = 0.05

    def __init__(self, loaded: Any, name: str = "image-stage", second_look: bool = True) -> None:
        if loaded.config.detector is None:
            raise AgorpInputError(f"{loaded.path}: config {loaded.config.name!r} has no person detector")
        self.loaded = loaded
        self.name = name
        self.second_look = second_look
        # image id -> the detections after their crops' second look: boxes (K, 4) [px], scores (K,)
        self.raw: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # image id -> the same detections' boxes as the detector gave them [px], and their scores
        self.detected: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # image id -> the detector's boxes [px] and their scores revised by the crops
        self.rescored: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _sequence(self, split: EvalSplit, image_ids: tuple[int, ...]) -> TrackDetections:
        import torch

        from agorp.evaluation.detection import box_iou
        from agorp.model.topdown import detect_people, observe_crops

        truths = [split.images[i] for i in image_ids]
        rgb, depth = _read_frames(split, image_ids, with_depth=True)
        rgb_t = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div_(255.0)
        depth_t = torch.from_numpy(depth).float()[:, None]
        model = self.loaded.model
        detections = detect_people(model, rgb_t, depth_t, threshold=self.RAW_THRESHOLD)
        threshold = self.loaded.config.detector.threshold
        height, width = truths[0].height, truths[0].width
        if self.second_look:
            looked, rescored = self._second_look(model, rgb_t, depth_t, detections, width, height)
            self.raw.update(zip((int(i) for i in image_ids), looked, strict=True))
            self.rescored.update(zip((int(i) for i in image_ids), rescored, strict=True))
        self.detected.update(
            (int(i), (d.boxes_xywh.double().numpy(), d.scores.double().numpy()))
            for i, d in zip(image_ids, detections, strict=True)
        )
        previous = np.array([-0.5, -0.5, width, height], dtype=np.float64)
        crop_boxes, boxes = [], np.full((len(image_ids), 4), np.nan)
        for t, truth in enumerate(truths):
            all_boxes, scores = self.detected[int(image_ids[t])]
            kept = all_boxes[scores >= threshold]
            ious = [box_iou(truth.bbox, b) for b in kept]
            if ious and max(ious) > 0.0:
                previous = kept[int(np.argmax(ious))]
                boxes[t] = previous
            crop_boxes.append(previous)
        obs = observe_crops(
            model, rgb_t, depth_t, torch.arange(len(image_ids)), torch.from_numpy(np.stack(crop_boxes))
        )
        conf = obs.confidence.double().numpy().clip(0.0, 1.0)
        return TrackDetections(
            image_ids=np.array(image_ids),
            stamps_s=np.array([t.stamp_s for t in truths]),
            keypoints_2d=obs.uv_px.double().numpy(),
            keypoint_scores=conf,
            scores=conf.mean(axis=1),
            depth_m=obs.depth_m.double().numpy(),
            K=np.stack([t.K for t in truths]),
            boxes=boxes,
            occlusion=obs.occlusion.double().numpy(),
        )

    @staticmethod
    def _second_look(
        model, rgb_t, depth_t, detections, width: int, height: int
    ) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[tuple[np.ndarray, np.ndarray]]]:
        """Per frame: the detections after their crops' second look (boxes [px], scores), and
        the detector's boxes with the crops' revised scores."""
        import torch

        from agorp.model.pose_box import rescore, second_look
        from agorp.model.topdown import observe_crops
        from agorp.perception.agorp_source import CONTINUATION_SCORE

        counts = [len(d.scores) for d in detections]
        if sum(counts) == 0:
            empty = [(np.zeros((0, 4)), np.zeros(0)) for _ in detections]
            return empty, list(empty)
        frame_of = torch.repeat_interleave(torch.arange(len(detections)), torch.tensor(counts))
        obs = observe_crops(model, rgb_t, depth_t, frame_of, torch.cat([d.boxes_xywh for d in detections]))
        uv, confidence = obs.uv_px.double().numpy(), obs.confidence.double().numpy()
        ends = np.cumsum(counts)
        looked, rescored = [], []
        for d, n, end in zip(detections, counts, ends, strict=True):
            rows = slice(end - n, end)
            detector_boxes, detector_scores = d.boxes_xywh.double().numpy(), d.scores.double().numpy()
            _, boxes, scores = second_look(
                detector_boxes, detector_scores, uv[rows], confidence[rows], (width, height)
            )
            looked.append((boxes, scores))
            cropped = detector_scores >= CONTINUATION_SCORE  # the boxes the loop crops
            rescored.append(
                (detector_boxes[cropped], rescore(detector_scores[cropped], confidence[rows][cropped]))
            )
        return looked, rescored

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        return _each_sequence(self, split)

    def person_truth(self, split: EvalSplit) -> dict[int, list[np.ndarray]]:
        """Image id -> every person's box in it (the target's, and the second person's if any)."""
        from agorp.evaluation.person_detection import other_boxes

        others = other_boxes(split.annotation_file)
        truth = {}
        for image_id, t in split.images.items():
            boxes = [b for b in (t.bbox, others.get(image_id)) if b is not None and b[2] > 0 and b[3] > 0]
            truth[image_id] = boxes
        return truth


class AgorpModelPredictor:
    """Predictor: the checkpoint's temporal stage over a detection source's tracks, online."""

    def __init__(
        self, loaded: Any, detections: DetectionSource, name: str = "agorp", fusion: Any = DEFAULT_FUSION
    ) -> None:
        self.loaded = loaded
        self.detections = detections
        self.name = name
        self.fusion = fusion  # DepthFusion, or None: the OATT's depths as regressed
        self.recovered_tracks = CachedSource(RecoveredSource(self))  # recovered once per split

    @property
    def info(self) -> dict[str, Any]:
        """Facts about the checkpoint for the report."""
        config = self.loaded.config
        return {
            "checkpoint": str(self.loaded.path),
            "stage": self.loaded.stage,
            "config": config.name,
            "ablations": list(config.ablations),
            "kept_joints": config.oatt.kept_joints,
            "epoch": self.loaded.epoch,
            "detector": self.detections.name,
            "depth_fusion": self.fusion is not None,
        }

    def recover(self, split: EvalSplit, track: TrackDetections) -> TrackDetections:
        """The temporal stage on each window ending at each frame of ``track``; newest frame kept."""
        from agorp.model.inference import recover_sequence

        truth = split.images[int(track.image_ids[0])]
        size = (truth.height, truth.width)
        window = self.loaded.config.sequence_length
        n = len(track)
        occlusion = track.occlusion if track.occlusion is not None else np.zeros_like(track.keypoint_scores)
        depth = track.depth_m if track.depth_m is not None else np.zeros_like(track.keypoint_scores)
        uv, z, probs = (
            np.zeros((n, *track.keypoints_2d.shape[1:])),
            np.zeros_like(depth),
            np.zeros((n, NUM_INTENTIONS)),
        )
        truths = [split.images[int(i)] for i in track.image_ids]
        K = track.K if track.K is not None else np.stack([t.K for t in truths])
        poses = None
        if all(t.T_world_camera is not None for t in truths):
            poses = np.stack([t.T_world_camera for t in truths])
        for t in range(n):
            s = slice(max(0, t - window + 1), t + 1)
            out = recover_sequence(
                self.loaded,
                track.keypoints_2d[s],
                track.keypoint_scores[s],
                occlusion[s],
                depth[s],
                size,
                K=K[s],
                T_world_camera=None if poses is None else poses[s],
                fusion=self.fusion,
            )
            uv[t], z[t], probs[t] = out.keypoints_uv_px[-1], out.depth_m[-1], out.intention_probs[-1]
        probs = probs / probs.sum(axis=1, keepdims=True)  # float32 softmax, renormalised in float64
        return dataclasses.replace(track.with_keypoints(uv, z), intention_probs=probs)

    def predict(self, split: EvalSplit) -> list[KeypointPrediction]:
        out: list[KeypointPrediction] = []
        for track in self.recovered_tracks.detect(split).values():
            out.extend(track.to_predictions())
        return out


class RecoveredSource:
    """A :class:`DetectionSource` whose tracks are a model predictor's recovered ones (its
    temporal stage over its detections), so that a filler can run after the model (the
    ``agorp eval --model-hold-last`` row reads ``AgorpModelPredictor.recovered_tracks``). Scores
    and boxes stay the detector's, so a filler's confidence threshold reads the single-frame
    confidences, as it does on the detector's rows."""

    def __init__(self, model: AgorpModelPredictor) -> None:
        self.model = model
        self.name = f"{model.name} (recovered tracks)"

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        tracks = self.model.detections.detect(split)
        return {seq: self.model.recover(split, track) for seq, track in tracks.items()}


def model_predictor(
    checkpoint_path: str | Path,
    device: str = "cpu",
    detections: DetectionSource | None = None,
    name: str = "agorp",
    kept_joints: str | None = None,
    fusion: Any = DEFAULT_FUSION,
) -> AgorpModelPredictor:
    """The AGORP checkpoint at ``checkpoint_path`` as a predictor.

    ``detections``: the single-frame source the temporal stage reads; None uses the checkpoint's
    own image stage (:class:`ModelDetectionSource`, full-stage checkpoints only). ``kept_joints``
    overrides the checkpoint's ``OattConfig.kept_joints`` (None: as trained). ``fusion``: the depth
    fusion of the 3-D joints (``agorp.model.depth_fusion``; None: the OATT's depths). Raises
    AgorpInputError for a missing or invalid checkpoint, or a temporal-stage one without ``detections``.
    """
    from agorp.model.inference import load_model

    loaded = load_model(checkpoint_path, device, kept_joints=kept_joints)
    if detections is None and loaded.config.detector is not None:
        detections = CachedSource(TopDownDetectionSource(loaded))  # shared with the single-frame rows
    if detections is None:
        if loaded.stage != "full":
            raise AgorpInputError(
                f"{loaded.path}: a {loaded.stage!r}-stage checkpoint has no image model; give a detection "
                "source (`agorp eval --detector emulated` or `--detections FILE`)"
            )
        detections = CachedSource(ModelDetectionSource(loaded))  # shared with the single-frame rows
    return AgorpModelPredictor(loaded, detections, name, fusion)
