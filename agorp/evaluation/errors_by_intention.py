"""Hidden joints' 2-D error by the person's true intention: where a temporal filler helps.

A hold keeps a hidden joint where it was last seen, which suits a person working in place and
not one walking by. This table shows that per intention class: for each predictions file
(``agorp eval``'s ``predictions/NAME.json``), the median pixel distance between predicted and
true joint over the occluded joints (COCO v = 1) of the images whose true intention is that
class.

    python -m agorp.evaluation.errors_by_intention --data data/onset --split test \\
        --predictions eval/onset_test2/predictions --rows single-frame hold-last kalman-cv AGORP
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from agorp.errors import AgorpInputError
from agorp.evaluation.predictions import KeypointPrediction, read_predictions
from agorp.evaluation.split import EvalSplit, load_split
from robots.human.motion import Intention

__all__ = ["occluded_errors_by_intention"]


def occluded_errors_by_intention(
    split: EvalSplit, predictions: list[KeypointPrediction]
) -> dict[Intention, np.ndarray]:
    """Per true intention, the 2-D errors [px] of the occluded joints (COCO v = 1) of the images
    with a prediction; intentions without an occluded joint are left out."""
    by_image = {p.image_id: p for p in predictions}
    errors: dict[Intention, list[np.ndarray]] = {}
    for image_id, truth in split.images.items():
        p = by_image.get(image_id)
        hidden = truth.visibility == 1
        if p is None or not hidden.any():
            continue
        e = np.linalg.norm(p.keypoints_2d[hidden] - truth.keypoints[hidden, :2], axis=1)
        errors.setdefault(Intention(truth.intention), []).append(e)
    return {k: np.concatenate(v) for k, v in sorted(errors.items())}


def _median_cell(errors: np.ndarray | None) -> str:
    return "–" if errors is None else f"{np.median(errors):.1f}"  # –: no prediction of that class


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory (agorp datagen)")
    parser.add_argument("--split", default="test", help="split the predictions are of (default test)")
    parser.add_argument(
        "--predictions", required=True, help="directory of NAME.json (agorp eval's predictions/)"
    )
    parser.add_argument("--rows", nargs="+", required=True, help="file names without .json, one column each")
    args = parser.parse_args(argv)
    try:
        split = load_split(args.data, args.split)
        columns = {
            name: occluded_errors_by_intention(
                split, read_predictions(Path(args.predictions) / f"{name}.json", split.image_ids)
            )
            for name in args.rows
        }
    except AgorpInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    first = columns[args.rows[0]]
    print(f"median 2-D error of occluded joints [px], {args.split} split of {args.data}")
    print("| intention | occluded joints | " + " | ".join(args.rows) + " |")
    print("|---|---:|" + "---:|" * len(args.rows))
    for intention, errors in first.items():
        cells = " | ".join(_median_cell(columns[n].get(intention)) for n in args.rows)
        print(f"| {intention.name.lower()} | {errors.size} | {cells} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
