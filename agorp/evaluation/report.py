"""The evaluation report: ``metrics.json`` (every number) and ``table.md`` (the paper's tables).

``table.md`` holds the Table II analogue (methods x AP per severity bucket and overall, AP50,
AP75, PCKh@0.5, mean OKS, detection F1), its companion tables (joint errors visible / occluded,
intention; OKS and PCKh per bucket) and the Table III ablation (one checkpoint per row). It is
rendered from the JSON report alone (:func:`render_markdown`), so it can be rebuilt from a saved
``metrics.json``. AP, PCKh, F1 and intention figures are percentages; OKS is in [0, 1]; 2-D errors
are pixels of the original image; 3-D errors are centimetres in the camera frame.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agorp.evaluation.buckets import SEVERITY_BUCKETS, bucket_image_ids
from agorp.evaluation.pckh import HEAD_SIZE_FACTOR
from agorp.evaluation.runner import EvalConfig, MethodResult
from agorp.evaluation.split import EvalSplit
from agorp.files import write_text_atomically

__all__ = ["REPORT_FORMAT", "build_report", "render_markdown", "write_report"]

REPORT_FORMAT = "agorp-eval-report"
_NA = "–"


def build_report(
    split: EvalSplit,
    methods: Sequence[MethodResult],
    ablations: Sequence[MethodResult] = (),
    setup: dict[str, Any] | None = None,
    config: EvalConfig | None = None,
) -> dict[str, Any]:
    """The JSON-serialisable report of Table II rows ``methods`` and Table III rows ``ablations``.

    ``setup`` records how the rows were produced (detector, baseline parameters and their tuning);
    ``config`` is the metric configuration the rows were computed with (default :class:`EvalConfig`).
    """
    config = config or EvalConfig()
    buckets = bucket_image_ids(split)
    return {
        "format": REPORT_FORMAT,
        "version": 1,
        "dataset": {
            "root": None if split.root is None else str(split.root),
            "annotation_file": str(split.annotation_file),
            "split": split.name,
            "seed": split.seed,
            "num_images": len(split.images),
            "num_sequences": len(split.sequences),
            "images_per_bucket": {b: len(ids) for b, ids in buckets.items()},
        },
        "metric_config": {
            "pckh_alpha": config.pckh_alpha,
            "head_size": f"{HEAD_SIZE_FACTOR} x head_box diagonal",
            "detection_iou": config.detection_iou,
            "box_margin": config.box_margin,
            "oks": "pycocotools COCOeval keypoints, COCO sigmas, gt area = amodal mask area",
        },
        "setup": setup or {},
        "methods": [m.to_dict() for m in methods],
        "ablations": [m.to_dict() for m in ablations],
    }


def _pct(value: Any) -> str:
    return _NA if value is None else f"{100.0 * value:.1f}"


def _num(value: Any, digits: int = 3, scale: float = 1.0) -> str:
    return _NA if value is None else f"{scale * value:.{digits}f}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    align = ["---"] + ["---:"] * (len(header) - 1)
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(align) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _ap_cells(row: dict[str, Any]) -> list[str]:
    return [_pct(row["buckets"][b]["ap"]) for b in SEVERITY_BUCKETS] + [_pct(row["overall"]["ap"])]


def _coverage_notes(rows: list[dict[str, Any]], num_images: int) -> list[str]:
    notes = []
    for r in rows:
        n = r["overall"]["num_predicted"]
        if n != num_images:
            notes.append(f"- `{r['name']}` predicted {n} of {num_images} images (the rest count as misses).")
    return notes


def _setup_lines(setup: dict[str, Any]) -> list[str]:
    lines = []
    if "detector" in setup:
        lines.append(f"- Single-frame detector for the baselines: {setup['detector']}.")
    for name, tuned in setup.get("baselines", {}).items():
        params = ", ".join(f"{k} = {v:g}" for k, v in tuned["params"].items())
        how = tuned.get("chosen_by", "")
        lines.append(f"- `{name}`: {params}{' (' + how + ')' if how else ''}.")
    for note in setup.get("notes", []):
        lines.append(f"- {note}")
    return lines


def render_markdown(report: dict[str, Any]) -> str:
    """``table.md`` from a report built by :func:`build_report`."""
    data = report["dataset"]
    split = data["split"]
    counts = data["images_per_bucket"]
    bucket_heads = [f"AP {b} (n={counts[b]})" for b in SEVERITY_BUCKETS]
    methods, ablations = report["methods"], report["ablations"]
    out = [
        f"# AGORP evaluation: `{split}` split",
        "",
        f"Dataset `{data['root'] or data['annotation_file']}` (generator seed {data['seed']}), "
        f"split `{split}`: {data['num_images']} images in {data['num_sequences']} sequences, "
        "one target person per image. "
        "Images per occlusion bucket: " + ", ".join(f"{b} {counts[b]}" for b in SEVERITY_BUCKETS) + ".",
        "",
        "AP, PCKh, F1 and intention figures in %. Keypoint AP@[.5:.95], AP50, AP75 and OKS by pycocotools "
        "COCOeval (COCO sigmas; OKS scale = the amodal mask area, so occlusion does not loosen it); a bucket "
        "is scored on its images only. PCKh@"
        f"{report['metric_config']['pckh_alpha']:g}: head size = {report['metric_config']['head_size']}. "
        f"F1 det.: box IoU >= {report['metric_config']['detection_iou']:g} against the amodal box; a method "
        "without boxes gets the box of its 17 joints grown by "
        f"{100 * report['metric_config']['box_margin']:g} % of their extent per side.",
        "",
        f"## Table II analogue: methods on the {split} split",
        "",
    ]
    rows = []
    for m in methods:
        o = m["overall"]
        rows.append(
            [m["name"]]
            + _ap_cells(m)
            + [_pct(o["ap50"]), _pct(o["ap75"]), _pct(o["pckh"]["pckh"]), _num(o["oks_mean"])]
            + [_pct(o["detection"]["f1"])]
        )
    out += _table(["Method", *bucket_heads, "AP all", "AP50", "AP75", "PCKh@0.5", "OKS", "F1 det."], rows)
    out += ["", f"## Joint errors and intention ({split}, all images)", ""]
    rows = []
    for m in methods:
        o = m["overall"]
        px, mm = o["joint_error_px"], o["joint_error_m"]
        near = o.get("joint_error_m_1_3m", {"occluded": {"median": None}})  # older results lack it
        rows.append(
            [
                m["name"],
                _num(px["visible"]["mean"], 1),
                _num(px["occluded"]["mean"], 1),
                _num(mm["visible"]["mean"], 1, 100.0),
                _num(mm["occluded"]["mean"], 1, 100.0),
                _num(near["occluded"]["median"], 1, 100.0),
                _pct(o["pckh"]["pckh_visible"]),
                _pct(o["pckh"]["pckh_occluded"]),
                _pct(o["intention"]["accuracy"]),
                _pct(o["intention"]["macro_f1"]),
            ]
        )
    out += _table(
        [
            "Method",
            "2-D err. visible (px)",
            "2-D err. occluded (px)",
            "3-D err. visible (cm)",
            "3-D err. occluded (cm)",
            "3-D err. occluded at 1-3 m, median (cm)",
            "PCKh visible",
            "PCKh occluded",
            "Intention acc.",
            "Intention macro-F1",
        ],
        rows,
    )
    out += [
        "",
        "Errors are means over joint instances (visible: COCO v = 2, occluded: v = 1); the 1-3 m column "
        "is the median over the occluded joints whose true camera depth is 1-3 m.",
        "",
    ]
    for title, key in (("Mean OKS by severity", "oks"), ("PCKh@0.5 by severity (%)", "pckh")):
        out += [f"## {title}", ""]
        rows = []
        for m in methods:
            cells = []
            for b in SEVERITY_BUCKETS:
                r = m["buckets"][b]
                cells.append(_num(r["oks_mean"]) if key == "oks" else _pct(r["pckh"]["pckh"]))
            rows.append([m["name"], *cells])
        out += _table(["Method", *(f"{b} (n={counts[b]})" for b in SEVERITY_BUCKETS)], rows) + [""]
    if ablations:
        out += ["## Table III analogue: ablations (one checkpoint each)", ""]
        rows = []
        for a in ablations:
            switches = a["info"].get("ablations")
            label = _NA if switches is None else (", ".join(switches) if switches else "none (full model)")
            o = a["overall"]
            rows.append(
                [a["name"], label, *_ap_cells(a), _num(o["oks_mean"]), _pct(o["pckh"]["pckh"])]
                + [_num(o["joint_error_px"]["occluded"]["mean"], 1)]
            )
        out += _table(
            [
                "Configuration",
                "Switches",
                *bucket_heads,
                "AP all",
                "OKS",
                "PCKh@0.5",
                "2-D err. occluded (px)",
            ],
            rows,
        )
        out += [""]
    described = [f"- `{m['name']}`: {m['description']}." for m in methods + ablations if m.get("description")]
    notes = _setup_lines(report.get("setup", {})) + _coverage_notes(methods + ablations, data["num_images"])
    if described or notes:
        out += ["## How the rows were produced", "", *described, *notes, ""]
    return "\n".join(out).rstrip() + "\n"


def write_report(out_dir: str | Path, report: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``metrics.json`` and ``table.md`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path, md_path = out / "metrics.json", out / "table.md"
    write_text_atomically(json_path, json.dumps(report, indent=2, allow_nan=False) + "\n")
    write_text_atomically(md_path, render_markdown(report))
    return json_path, md_path
