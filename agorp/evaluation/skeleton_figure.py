"""A picture of predicted against true skeletons on a few test images of each severity bucket.

    python -m agorp.evaluation.skeleton_figure --data DIR --split test \\
        --predictions eval/topdown_test/predictions/AGORP.json --out docs/topdown_skeletons.png

One row per bucket (unoccluded, light, moderate, severe), ``--per-bucket`` images each, chosen
by a seeded draw; on each RGB frame the true skeleton (green; occluded joints hollow) and the
prediction (red), with the image's OKS in the title. matplotlib, Agg backend (no display).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from agorp.datagen.severity import SEVERITY_BUCKETS
from agorp.evaluation.coco_metrics import object_keypoint_similarity

__all__ = ["draw_skeletons"]

# COCO skeleton (pycocotools' person category), 0-based joint indices
SKELETON = (
    (15, 13), (13, 11), (16, 14), (14, 12), (11, 12), (5, 11), (6, 12), (5, 6), (5, 7), (6, 8),
    (7, 9), (8, 10), (1, 2), (0, 1), (0, 2), (1, 3), (2, 4), (3, 5), (4, 6),
)  # fmt: skip


def draw_skeletons(split, predictions, out: Path, per_bucket: int = 4, seed: int = 0) -> Path:
    """Write the figure to ``out`` (PNG); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    by_image = {p.image_id: p for p in predictions}
    rng = np.random.default_rng(seed)
    fig, axes = plt.subplots(len(SEVERITY_BUCKETS), per_bucket, figsize=(3.2 * per_bucket, 2.6 * 4))
    for row, bucket in enumerate(SEVERITY_BUCKETS):
        ids = sorted(i for i, t in split.images.items() if t.severity == bucket and i in by_image)
        chosen = rng.choice(ids, size=min(per_bucket, len(ids)), replace=False) if ids else []
        for col in range(per_bucket):
            ax = axes[row, col]
            ax.axis("off")
            if col >= len(chosen):
                continue
            truth, pred = split.images[int(chosen[col])], by_image[int(chosen[col])]
            with Image.open(split.root / truth.file_name) as im:
                ax.imshow(np.asarray(im.convert("RGB")))
            for uv, v, colour in ((truth.keypoints[:, :2], truth.keypoints[:, 2], "lime"),
                                  (pred.keypoints_2d, np.full(17, 2), "red")):  # fmt: skip
                for a, b in SKELETON:
                    if v[a] > 0 and v[b] > 0:
                        ax.plot(uv[[a, b], 0], uv[[a, b], 1], color=colour, linewidth=1.2)
                shown = v > 0
                ax.scatter(uv[shown, 0], uv[shown, 1], s=8, c=colour, edgecolors="none")
                hidden = v == 1
                ax.scatter(uv[hidden, 0], uv[hidden, 1], s=20, facecolors="none", edgecolors="white")
            oks = object_keypoint_similarity(pred.keypoints_2d, truth.keypoints, truth.area)
            ax.set_title(f"{bucket}, OKS {oks:.2f}", fontsize=9)
    fig.suptitle("AGORP top-down on test images: true (green, occluded joints ringed) and predicted (red)")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    from agorp.evaluation.predictions import read_predictions
    from agorp.evaluation.split import load_split

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--per-bucket", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    split = load_split(args.data, args.split)
    path = draw_skeletons(
        split, read_predictions(args.predictions, split.image_ids), Path(args.out), args.per_bucket, args.seed
    )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
