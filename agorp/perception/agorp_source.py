"""The ``agorp`` perception source: the shipped top-down AGORP model in the closed loop.

At each frame time (``rate_hz``, 15 Hz by default: the rate the temporal half was trained at) the
source renders the perceiving camera's RGB-D (``SceneView.render``; the depth through the same
RealSense-like sensor model as the training data, ``agorp.datagen.depth_sensor``, seeded by
(seed, frame index)), and then, in simulation time zero:

1. detects people on the whole frame (boxes scored from ``CONTINUATION_SCORE`` up) and crops
   each one (``agorp.model.topdown``); the crop's joint confidences revise the detection's score
   (``agorp.model.pose_box.rescore``, the second look of ``agorp eval``), and the revised score,
   not the detector's, says which boxes are confident: a person at the image border whom the
   detector scores under its threshold but the crop sees whole is found, and a box on no one is
   dropped (the boxes stay the detector's, the tracker matches on them); a joint peak
   on the robot's own pixels (``SceneView.robot_pixels``, a robot self-filter) measures the arm,
   not the person, and gets no measured depth; so does one where a static camera sees the empty
   cell's surface (``SceneView.background_depth``: the depth of the cell without people or robot,
   recorded once; within ``BACKGROUND_MARGIN_M`` of it or behind it), as safety cameras classify a
   static reference scene: a detection on the arm in front of a workbench then locates no body;
2. associates the boxes with tracks (``agorp.runtime.tracker.BoxTracker``: Hungarian on IoU),
   so several people keep stable ``track_id``s; boxes scored between ``CONTINUATION_SCORE`` and
   the detector's threshold only continue a track the confident ones left unmatched (ByteTrack's
   second association), so a person walking in at the image border, whom the detector is unsure
   of in every other frame, is confirmed in three frames instead of waiting for three confident
   ones in a row. Only tentative tracks are continued so: a delivered person the detector misses
   is followed (below). A person the tracker lost and found again as a
   new track (an occlusion longer than the IoU can bridge, a person leaving the view and coming
   back) is *re-identified*: a new track whose estimate lies within a lost person's reachable
   set (torso centres at most 2 m/s x the time since plus 0.5 m apart) takes over the lost
   person's id and is delivered at once, so the loop's estimate of that person is renewed
   instead of going stale. The gate is a physical bound, not an identity: with several people
   lost at once, or a new person entering while one is hidden, it can hand one's id to another
   (telling them apart needs the coverage reasoning of what the camera sees, not built). A
   delivered person the detector misses (behind the arm, half behind the shelf) is *followed*
   for up to ``MAX_FOLLOWED_S``: the frame is cropped where the tracker expects them and,
   where the depth camera measures ``FOLLOW_MIN_MEASURED_JOINTS`` of their joints in that crop,
   the estimate is delivered and the track moves to the box its recovered pose puts it in
   (``BoxTracker``'s box propagation). A followed estimate within ``REIDENTIFY_MARGIN_M`` of a
   person detected in the same frame is that person found again under a new track: it is not
   delivered, and the new track re-identifies them. A crop whose measured joints lie on a person
   already perceived in the frame (inside their box, at their depth:
   ``agorp.runtime.duplicates``) is that person seen twice, usually through a second, oversized
   detection: a tentative track there is held back, and a delivered one becomes an *alias* of
   the person (their estimate delivered under both ids from then on) and its track ends, so the
   loop's copy of it is renewed instead of going stale. People are tried in order of delivery,
   then of age, so the alias is always the later one. An estimate of a delivered person whose
   torso lies farther from their previous delivered one than a person moves in between
   (``REIDENTIFY_SPEED_MPS`` x the time plus ``CONTINUITY_MARGIN_M``) is the crop finding
   something else where they were (the arm passing in front, the shelf): it is not delivered;
3. pushes each track's crop observations (joint peaks, confidences, occlusion and measured depth,
   in frame pixels) into its own OATT + TCN window (``agorp.runtime.perceiver.TrackWindow``);
4. back-projects the recovered joints with that frame's calibration (K, ``T_world_camera``: a
   robot-mounted camera moves) into world ``HumanEstimate``s, their depth fused with the measured
   one and a joint of an implausible bone distrusted (``agorp.model.depth_fusion``); a track is delivered once
   the depth camera has located ``MIN_LOCATED_JOINTS`` of its joints on one body in 3 consecutive
   frames (then always, however occluded), so a flickering false detection, or the arm taken for a
   person (its peaks measure no depth), never becomes a person that then goes stale:
   confidence from the crop's heatmap
   peaks, ``occluded`` where the OATT masked a joint, ``intention_probs`` from the TCN, velocity
   as the finite difference of this and the track's previous delivered estimate (joints kept in
   both, frames at most 0.2 s apart; NaN otherwise);

and delivers them ``latency_s`` later through the shared ``DelayedDelivery``. A frame in which a
person is not detected delivers nothing for them (the loop keeps the older estimate, with its
old stamp); a frame with no valid depth still runs (the OATT regresses depth), and a camera that
sees no one delivers nothing: both are "no detection", never an error inside a tick. So is a
person of whom the OATT kept fewer than ``min_kept_joints`` joints, or whose recovered skeleton
has a joint without a positive depth (it is never delivered with NaN positions).

Determinism: torch runs with a fixed thread count (``threads``) and deterministic algorithms;
the same scenario and seed give the same estimates, and ``agorp replay`` compares them bit for bit.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from agorp.errors import AgorpInputError
from agorp.estimate import NUM_KEYPOINTS, HumanEstimate, torso_centre
from agorp.perception.source import DelayedDelivery, SceneView
from agorp.runtime.duplicates import body_of, is_same_body

__all__ = [
    "BACKGROUND_MARGIN_M",
    "CONTINUITY_MARGIN_M",
    "REIDENTIFY_MARGIN_M",
    "REIDENTIFY_SPEED_MPS",
    "MAX_FOLLOWED_S",
    "MIN_LOCATED_JOINTS",
    "STAGES",
    "AgorpSource",
]

_MAX_VELOCITY_GAP_S = 0.2
# per-frame stages timed in ``stage_seconds``: render, depth sensor model, person detection, crops
# through the image model (every detection, then the followed people) + tracking, OATT + TCN +
# back-projection per track
STAGES = ("render", "depth_sensor", "detection", "crops", "temporal")


# a track is a person once the depth camera locates at least this many of its joints on one body
# (``agorp.model.depth_fusion``: measured, not distrusted) in min_hits consecutive frames
MIN_LOCATED_JOINTS = 5
# re-identification gate: a person's torso moves at most this fast [m/s] (the occupancy's v_max,
# ISO 13855's 1.6 m/s walking with margin), and two estimates of one torso differ by this much [m]
REIDENTIFY_SPEED_MPS = 2.0
REIDENTIFY_MARGIN_M = 0.5
# two consecutive estimates of one track's torso differ by at most this much beyond what the
# person can walk in between [m] (frame-to-frame jitter of the torso centre is 0.1-0.2 m)
CONTINUITY_MARGIN_M = 0.3
# Z_d of the model's joints for the loop's reachable occupancy and SSM rows [m]: the 75th
# percentile of the 3-D error of its visible joints at 1-3 m on the validation split of a
# 55-80 deg camera set, detected people, rounded up (`python -m agorp.evaluation.position_uncertainty`);
# the quarter above are gross errors (the wrong person, a joint on the background) that no Z_d
# covers without freezing the robot (README, "The loop on AGORP")
AGORP_POSITION_UNCERTAINTY_M = 0.13
# a delivered person the detector misses is cropped where the tracker expects them, for at most
# this long [s] (30 frames at 15 Hz); a detection must then find them again
MAX_FOLLOWED_S = 2.0
# a followed person (already known) is found in the crop when this many of their joints are
# measured on one body: the depth fusion's own minimum (``DepthFusion.min_joints``)
FOLLOW_MIN_MEASURED_JOINTS = 3
# a depth within this much of a static camera's empty-cell depth at a pixel is that surface, not a
# person [m]; beyond 3.2 m the margin is BACKGROUND_SIGMAS of the sensor model's noise there
BACKGROUND_MARGIN_M = 0.15
BACKGROUND_SIGMAS = 4.0
# a detection the detector scores at least this is cropped and rescored; one whose revised score
# stays under the detector's threshold may continue a track, not start one (ByteTrack's low
# threshold is 0.1; a person at the view's border in the bundled cells scores 0.2-0.4)
CONTINUATION_SCORE = 0.2


def _crops_of(seen, rows: np.ndarray):
    """The rows ``rows`` of the detections' crop observations ``seen`` (None when none)."""
    if seen is None or len(rows) == 0:
        return None
    index = torch.from_numpy(np.asarray(rows, dtype=np.int64))
    return type(seen)(*(field[index] for field in seen))


def _torso_gap_and_reach_m(
    estimate: HumanEstimate, earlier: HumanEstimate, margin_m: float
) -> tuple[float, float]:
    """The distance [m] between ``estimate``'s and ``earlier``'s torso centres, and how far the
    person of ``earlier`` can reach since: ``REIDENTIFY_SPEED_MPS`` x the time plus ``margin_m``."""
    gap = float(
        np.linalg.norm(torso_centre(estimate.keypoints_world_m) - torso_centre(earlier.keypoints_world_m))
    )
    return gap, REIDENTIFY_SPEED_MPS * (estimate.stamp_s - earlier.stamp_s) + margin_m


def _at_pixels(image: np.ndarray, uv_px: np.ndarray) -> np.ndarray:
    """(M, 17) the (H, W) ``image`` at each (M, 17, 2) peak [px], rounded to the nearest pixel
    (0 / False for a peak outside the image)."""
    u, v = np.rint(uv_px[..., 0]).astype(np.int64), np.rint(uv_px[..., 1]).astype(np.int64)
    inside = (u >= 0) & (u < image.shape[1]) & (v >= 0) & (v < image.shape[0])
    values = image[np.clip(v, 0, image.shape[0] - 1), np.clip(u, 0, image.shape[1] - 1)]
    return np.where(inside, values, np.zeros((), dtype=image.dtype))


def _off_person(scene: SceneView, frame, uv_px: np.ndarray, depth_m: np.ndarray, sensor) -> np.ndarray:
    """(M, 17) bool: peaks (M, 17, 2) [px] whose measured depth ``depth_m`` (M, 17) [m] is not a
    person's: on the robot's own pixels (its self-filter), or, for a static camera, on the empty
    cell's surface: within ``BACKGROUND_MARGIN_M`` (or ``BACKGROUND_SIGMAS`` of the ``sensor``'s
    noise there) of its commissioned depth at the peak, or behind it."""
    off = _at_pixels(np.asarray(scene.robot_pixels(frame), dtype=bool), uv_px)
    background = scene.background_depth(frame)
    if background is not None:
        behind = _at_pixels(np.asarray(background), uv_px).astype(np.float64)  # only the peaks, not the image
        margin = np.maximum(BACKGROUND_MARGIN_M, BACKGROUND_SIGMAS * sensor.sigma_m(behind))
        off |= (behind > 0.0) & (depth_m > 0.0) & (depth_m >= behind - margin)
    return off


class _Laps:
    """Adds the wall time since the previous lap to ``totals[stage]``."""

    def __init__(self, totals: dict[str, float]) -> None:
        self.totals, self.last = totals, time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.totals[stage] += now - self.last
        self.last = now


class AgorpSource:
    """The top-down AGORP model as a :class:`~agorp.perception.source.PerceptionSource`.

    Args:
        weights: a top-down checkpoint (``agorp.weights.CPU_TOPDOWN_WEIGHTS``).
        rate_hz: frame rate [Hz]; latency_s: sense-to-delivery delay [s] (the Orin budget).
        seed: seeds the depth sensor's noise.
        width_px, height_px: render size (the model was trained on 320x240 renders).
        threads: torch CPU threads (fixed, for determinism).
        min_kept_joints: fewer joints kept by the OATT -> no estimate of that person in the frame.
        min_located_joints: joints the depth camera must locate on one body, in 3 consecutive
            frames, before a track is delivered as a person.
        max_followed_frames: consecutive frames a delivered person the detector misses is
            followed by cropping where they are expected (0: never; None: ``MAX_FOLLOWED_S``
            at ``rate_hz``).

    Raises:
        AgorpInputError: a missing, corrupt or non-top-down weights file, naming the file.
    """

    name = "agorp"
    position_uncertainty_m = AGORP_POSITION_UNCERTAINTY_M

    def __init__(
        self,
        weights: Path | str,
        *,
        rate_hz: float = 15.0,
        latency_s: float = 0.1,
        seed: int = 0,
        width_px: int = 320,
        height_px: int = 240,
        threads: int = 1,
        min_kept_joints: int = 3,
        min_located_joints: int = MIN_LOCATED_JOINTS,
        max_followed_frames: int | None = None,
    ) -> None:
        from agorp.datagen.depth_sensor import DepthSensorModel
        from agorp.model.inference import load_model
        from agorp.runtime.tracker import BoxTracker

        torch.set_num_threads(int(threads))
        torch.use_deterministic_algorithms(True)
        self.loaded = load_model(weights)
        if self.loaded.config.detector is None:
            raise AgorpInputError(
                f"{weights}: config {self.loaded.config.name!r} has no person detector; the agorp "
                "source needs a top-down checkpoint (config 'crop')"
            )
        self.rate_hz = float(rate_hz)
        self.latency_s = float(latency_s)
        self.seed = int(seed)
        self.size = (int(height_px), int(width_px))
        self.min_kept_joints = int(min_kept_joints)
        self.min_located_joints = int(min_located_joints)
        self.max_followed_frames = (
            round(MAX_FOLLOWED_S * self.rate_hz) if max_followed_frames is None else int(max_followed_frames)
        )
        self.frames_followed = 0  # track-frames delivered from a crop where the detector saw no one
        self._delivery = DelayedDelivery(self.rate_hz, self.latency_s)
        self._sensor = DepthSensorModel()
        self._tracker = BoxTracker()
        # a person is delivered once the depth camera located their body in min_hits frames in a row
        self.confirmation_frames = self._tracker.min_hits
        self.frames_sensed = 0
        self.crops_run = 0  # person crops through the image model: every detection, every follow
        self.reidentified = 0  # new tracks that continued a lost person
        self._lost: dict[int, HumanEstimate] = {}  # delivered id -> last estimate, of people not seen now
        self._aliases: dict[int, int] = {}  # delivered id found to duplicate a person -> that person's id
        self.implausible_steps = 0  # estimates not delivered: farther from the previous than a person moves
        self.duplicates = 0  # delivered tracks found to duplicate a person delivered in the same frame
        self.stage_seconds = dict.fromkeys(STAGES, 0.0)  # wall time per pipeline stage [s], summed

    def is_frame_time(self, t_s: float) -> bool:
        """Whether a frame is sensed at ``t_s`` [s]."""
        return self._delivery.frame_index(t_s) is not None

    def sense(self, t_s: float, scene: SceneView) -> None:
        """Render, detect, crop, track, recover and queue the estimates of the frame at ``t_s``."""
        from agorp.model.pose_box import rescore
        from agorp.model.topdown import detect_people, observe_crops
        from agorp.runtime.calibration import CameraCalibration

        index = self._delivery.frame_index(t_s)
        if index is None:
            raise ValueError(f"AgorpSource.sense: t_s {t_s!r} is not on the {self.rate_hz} Hz frame grid")
        clock = _Laps(self.stage_seconds)
        frame = scene.render(self.size[1], self.size[0])
        clock.lap("render")
        rng = np.random.default_rng([self.seed, index])
        depth_m = self._sensor.apply(np.asarray(frame.depth_m), float(frame.K[0, 0]), rng).astype(np.float32)
        depth_m /= 1000.0
        rgb = torch.from_numpy(np.array(frame.rgb)).permute(2, 0, 1)[None].float().div_(255.0)
        depth = torch.from_numpy(depth_m)[None, None]
        clock.lap("depth_sensor")
        model = self.loaded.model
        threshold = model.config.detector.threshold
        detections = detect_people(model, rgb, depth, threshold=min(CONTINUATION_SCORE, threshold))[0]
        self.frames_sensed += 1
        self.crops_run += len(detections.scores)
        clock.lap("detection")
        # every detection is cropped, and its crop's joint confidences revise its score
        candidates = detections.boxes_xywh.double().numpy()
        seen = None
        if len(candidates):
            seen = observe_crops(
                model, rgb, depth, torch.zeros(len(candidates), dtype=torch.long), detections.boxes_xywh
            )
        scores = detections.scores.double().numpy()
        if seen is not None:
            scores = rescore(scores, seen.confidence.double().numpy())
        confident = scores >= threshold
        # an unsure box only helps a tentative track that located a body in its last frame to
        # its confirmation: a delivered person the detector misses is followed instead (below),
        # where a new track can still take them over, and a track on furniture or the arm
        # (which locates no body) is not kept alive by unsure boxes there
        assigned = self._tracker.update(
            candidates[confident],
            candidates[~confident],
            lambda t: not t.history.get("delivered") and t.history.get("located", 0) > 0,
        )
        # the confident boxes and the continuations that continued a track, rows renumbered
        stacked = np.concatenate([candidates[confident], candidates[~confident]])
        detection_of = np.concatenate([np.flatnonzero(confident), np.flatnonzero(~confident)])
        used = sorted({row for _, row in assigned})
        renumber = {row: k for k, row in enumerate(used)}
        boxes = stacked[used]
        assigned = [(track, renumber[row]) for track, row in assigned]
        followed = [  # delivered people the detector missed in this frame: cropped where expected
            t
            for t in self._tracker.tracks
            if t.misses > 0 and t.history.get("delivered") and t.followed_frames < self.max_followed_frames
        ]
        if len(boxes) + len(followed) == 0:
            clock.lap("crops")
            return
        obs = _crops_of(seen, detection_of[used])
        if followed:
            expected = torch.from_numpy(np.stack([t.expected_box() for t in followed]))
            self.crops_run += len(followed)
            more = observe_crops(model, rgb, depth, torch.zeros(len(followed), dtype=torch.long), expected)
            obs = (
                more if obs is None else type(obs)(*(torch.cat(pair) for pair in zip(obs, more, strict=True)))
            )
        off_person = _off_person(
            scene, frame, obs.uv_px.double().numpy(), obs.depth_m.double().numpy(), self._sensor
        )
        clock.lap("crops")
        calibration = CameraCalibration.checked(frame.K, frame.T_world_camera, owner="AgorpSource")
        live = {t.history.get("delivered_id", t.track_id) for t, _ in assigned if t.history.get("delivered")}
        recovered = []
        for track, row in assigned:
            estimate = self._recover(track, row, obs, off_person, index, calibration)
            if estimate is not None:
                recovered.append((track, row, estimate))
        # people already delivered first, the longest tracked first: a duplicate is the later one
        recovered.sort(key=lambda item: (not item[0].history.get("delivered"), -item[0].hits))
        estimates, detected_centres, bodies = [], [], []
        for track, row, estimate in recovered:
            if self._is_duplicate(track, bodies):
                continue
            if track.history.get("delivered") and not self._moves_plausibly(track, estimate):
                continue  # the crop found something else where the person was: a miss
            body = body_of(boxes[row], *self._measured_depths(track))
            if body is not None:
                bodies.append((body, track))
            self._anchor(track, boxes[row])
            detected_centres.append(torso_centre(estimate.keypoints_world_m))
            if not self._is_person(track, estimate, live, followed):
                continue  # tentative: its window fills, nothing delivered yet
            estimates.append(self._deliver(track, estimate))
            if track.history["located"]:  # the reference a takeover is measured against
                track.history["detected"] = estimates[-1]
        for j, track in enumerate(followed):
            delivered_id = track.history.get("delivered_id", track.track_id)
            if track not in self._tracker.tracks or delivered_id in live:
                continue  # a new track took this person over in this frame
            estimate = self._recover(track, len(boxes) + j, obs, off_person, index, calibration)
            if estimate is None:
                continue  # not found
            if self._is_duplicate(track, bodies):
                continue  # the crop found a person delivered in this frame
            if not self._moves_plausibly(track, estimate):
                continue  # the crop found something else where they were expected
            centre = torso_centre(estimate.keypoints_world_m)
            if any(np.linalg.norm(centre - c) <= REIDENTIFY_MARGIN_M for c in detected_centres):
                continue  # found where the detector sees someone: that is them, under a new track
            track.followed(self._pose_box(track))
            self.frames_followed += 1
            live.add(delivered_id)
            estimates.append(self._deliver(track, estimate))
        self._remember_lost(live)
        self._delivery.push(index, self._with_aliases(estimates))
        clock.lap("temporal")

    def _recover(
        self, track, row: int, obs, off_person: np.ndarray, index: int, calibration
    ) -> HumanEstimate | None:
        """Push crop ``row`` into the track's OATT window; its estimate of this frame, or None
        when the OATT kept too few joints or a joint has no depth. ``history["located"]`` counts
        the consecutive frames in which the depth camera located the body (0: not in this one);
        a followed track with fewer than ``FOLLOW_MIN_MEASURED_JOINTS`` measured joints gets None."""
        from agorp.runtime.perceiver import TrackWindow

        # the arm's or the empty cell's depth is not the person's
        measured = np.where(off_person[row], 0.0, obs.depth_m[row].double().numpy())
        window = track.history.get("window")
        if window is None:
            window = track.history["window"] = TrackWindow(
                self.loaded, self.size, track_id=track.track_id, min_kept_joints=self.min_kept_joints
            )
        estimate = window.push(
            index / self.rate_hz,
            obs.uv_px[row].double().numpy(),
            obs.confidence[row].double().numpy(),
            obs.occlusion[row].double().numpy(),
            measured,
            calibration,
            frame_index=index,
        )
        if estimate is None or not estimate.is_finite():
            track.history["located"] = 0
            return None
        measured_joints = int(window.last_window.measured[-1].sum())
        located = measured_joints >= self.min_located_joints
        track.history["located"] = track.history.get("located", 0) + 1 if located else 0
        if track.misses > 0 and measured_joints < min(FOLLOW_MIN_MEASURED_JOINTS, self.min_located_joints):
            return None  # a followed crop in which the depth camera found too little of them: a miss
        return estimate

    @staticmethod
    def _pose_centre(track) -> np.ndarray:
        """(2,) median of the newest recovered joints [px] of the track's window."""
        return np.median(track.history["window"].last_window.keypoints_uv_px[-1], axis=0)

    def _anchor(self, track, box: np.ndarray) -> None:
        """Remember where a detected box stands relative to the track's recovered pose."""
        track.history["anchor"] = box[:2] + 0.5 * box[2:] - self._pose_centre(track)

    def _pose_box(self, track) -> np.ndarray:
        """(4,) the box the newest recovered pose puts a followed track in [px]: the last
        detection's size, centred where its anchor to the pose says."""
        anchor = track.history.get("anchor")
        if anchor is None:
            return track.expected_box()
        centre = self._pose_centre(track) + anchor
        return np.concatenate([centre - 0.5 * track.box[2:], track.box[2:]])

    def _deliver(self, track, estimate: HumanEstimate) -> HumanEstimate:
        """``estimate`` as delivered: velocity, the id of the person it continues; remembered."""
        estimate = self._with_velocity(track, estimate)
        track.history["previous"] = estimate
        self._lost.pop(estimate.track_id, None)
        return estimate

    @staticmethod
    def _measured_depths(track) -> tuple[np.ndarray, np.ndarray]:
        """(17,) camera z [m] of the track's newest recovered joints and (17,) bool: measured."""
        window = track.history["window"].last_window
        return window.depth_m[-1], window.measured[-1]

    def _is_duplicate(self, track, bodies: list) -> bool:
        """Whether the crop just recovered for ``track`` measured a body already perceived in
        this frame (``bodies``: (Body, track) pairs, :mod:`agorp.runtime.duplicates`). A tentative
        duplicate is held back (its located streak restarts); a delivered one becomes an alias of
        the delivered person it duplicates (the same estimate under both ids from now on, so the
        loop's estimate of the alias is renewed instead of going stale) and its track ends."""
        depth_m, measured = self._measured_depths(track)
        uv_px = track.history["window"].last_window.keypoints_uv_px[-1]
        for body, owner in bodies:
            if not is_same_body(uv_px, depth_m, measured, body):
                continue
            if not track.history.get("delivered"):
                track.history["located"] = 0
                return True
            if not owner.history.get("delivered"):
                return False  # a followed person on a new track's body: re-identification decides
            alias = track.history.get("delivered_id", track.track_id)
            person = owner.history.get("delivered_id", owner.track_id)
            self._aliases = {a: (person if p == alias else p) for a, p in self._aliases.items()}
            self._aliases[alias] = person
            self._lost.pop(alias, None)
            self._tracker.tracks = [t for t in self._tracker.tracks if t is not track]
            self.duplicates += 1
            return True
        return False

    def _with_aliases(self, estimates: list[HumanEstimate]) -> list[HumanEstimate]:
        """``estimates`` and, for each alias of a person among them, that person's estimate
        under the alias's id (alias ids in increasing order)."""
        delivered = {e.track_id: e for e in estimates}
        return estimates + [
            dataclasses.replace(delivered[person], track_id=alias)
            for alias, person in sorted(self._aliases.items())
            if person in delivered
        ]

    def _moves_plausibly(self, track, estimate: HumanEstimate) -> bool:
        """Whether ``estimate``'s torso centre lies within what the person of the track's previous
        delivered estimate can reach since: ``REIDENTIFY_SPEED_MPS`` x the time plus
        ``CONTINUITY_MARGIN_M`` (True without a previous estimate). A jump beyond it (the crop
        found the arm or the shelf where the person was) is not delivered; it is counted."""
        previous = track.history.get("previous")
        if previous is None:
            return True
        gap, reach = _torso_gap_and_reach_m(estimate, previous, CONTINUITY_MARGIN_M)
        if gap <= reach:
            return True
        self.implausible_steps += 1
        return False

    def _is_person(self, track, estimate: HumanEstimate, live: set[int], followed) -> bool:
        """Whether a detected ``track``'s ``estimate`` is delivered: a delivered track always; a
        tentative one whose located body lies within a lost or followed person's reach continues
        that person (also in the frame it would become a person of its own); otherwise once the
        body was located in ``min_hits`` consecutive frames."""
        if track.history.get("delivered"):
            return True
        located = track.history["located"]
        if located and self._reidentify(track, estimate, live, followed):
            return True
        if located < self._tracker.min_hits:
            return False
        track.history["delivered"] = True  # a person: a located body, frame after frame
        return True

    def _reidentify(self, track, estimate: HumanEstimate, live: set[int], followed=()) -> bool:
        """Whether the tentative ``track`` continues a lost person: its estimate lies within the
        reachable set of a lost person's last delivered one, or of the last detected one in which
        the depth camera located the body, of a person only ``followed`` now (torso centres at
        most ``REIDENTIFY_SPEED_MPS`` x the time since plus ``REIDENTIFY_MARGIN_M`` apart; the
        nearest such person). It then takes over that person's id and is delivered at once; the
        track it continues ends."""
        best, best_gap = None, np.inf
        candidates = dict(self._lost)
        for other in followed:
            if "detected" in other.history:
                candidates[other.history.get("delivered_id", other.track_id)] = other.history["detected"]
        for delivered_id, last in candidates.items():
            if delivered_id in live:
                continue
            gap, reach = _torso_gap_and_reach_m(estimate, last, REIDENTIFY_MARGIN_M)
            if gap <= reach and gap < best_gap:
                best, best_gap = delivered_id, gap
        if best is None:
            return False
        track.history["delivered_id"] = best
        track.history["previous"] = candidates[best]
        self._lost.pop(best, None)
        track.history["delivered"] = True
        live.add(best)
        self._tracker.tracks = [  # the lost track it continues ends here
            t for t in self._tracker.tracks if t is track or t.history.get("delivered_id", t.track_id) != best
        ]
        self.reidentified += 1
        return True

    def _remember_lost(self, live: set[int]) -> None:
        """Keep the last delivered estimate of every delivered person not seen in this frame."""
        for track in self._tracker.tracks:
            delivered_id = track.history.get("delivered_id", track.track_id)
            previous = track.history.get("previous")
            if previous is not None and delivered_id not in live:
                self._lost[delivered_id] = previous

    @staticmethod
    def _with_velocity(track, estimate: HumanEstimate) -> HumanEstimate:
        """``estimate`` with the finite-difference velocity from the track's previous estimate."""
        velocity = np.full((NUM_KEYPOINTS, 3), np.nan)
        previous: HumanEstimate | None = track.history.get("previous")
        if previous is not None:
            dt = estimate.stamp_s - previous.stamp_s
            if 0.0 < dt <= _MAX_VELOCITY_GAP_S + 1e-9:
                both = ~estimate.occluded & ~previous.occluded
                velocity[both] = (estimate.keypoints_world_m[both] - previous.keypoints_world_m[both]) / dt
        return dataclasses.replace(
            estimate,
            velocity_world_mps=velocity,
            source="agorp",
            track_id=track.history.get("delivered_id", track.track_id),
        )

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]:
        """The newest delivered estimate of each track as of ``now_s`` [s], in track-id order."""
        return self._delivery.observe(now_s)
