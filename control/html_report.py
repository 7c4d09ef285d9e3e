"""`agorp report`: one self-contained HTML page (``report.html``) for a run folder or a campaign.

A run (``metrics.json`` and ``run.mcap`` of `agorp run`, or of `agorp replay --controller`):
- the people's separation from the arm over time (per person: the distance from the arm's
  collision capsules to capsules on their true skeleton, `planner.geometry.capsule_pairs`), the
  logged minimum over geom pairs and the assessor's S_p of its closest pair (ISO/TS 15066);
- the arm's speed toward the person at that pair, and the 0.1 m/s that counts a contact with an
  SSM-only region;
- the controller's status over time (moving, yielding, holding, failsafe, protective stop) with
  the stop reasons;
- per track: the mean joint confidence and the number of occluded joints; the probability given to
  the true intention, and whether the most likely one is right;
- contacts (metrics), and the cell rendered by MuJoCo at the closest approach, from above and
  through the scenario's first camera.
A counterfactual run (``counterfactual.json`` beside its metrics) is drawn beside the run it
changes. A campaign (``summary.json``): the tables, histograms of the minimum SSM margin and of
the task-time ratio, and links to the reports (made with it) of the runs that fall short of their
controller's target and of the worst runs.

Plots are matplotlib figures embedded as PNG; the page needs no network and no script.
"""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agorp.files import write_text_atomically  # noqa: E402
from control.campaign.runs import SCENARIO_FILE, metrics_path, run_controller, run_dir  # noqa: E402
from control.campaign.summary import REFERENCE_CONTROLLER, SUMMARY_FILE, task_time_ratio  # noqa: E402
from control.replay import COUNTERFACTUAL_FILE  # noqa: E402
from control.runlog import RunLogError, read_run_log  # noqa: E402
from control.runner import METRICS_FILE, RUN_LOG_FILE  # noqa: E402

__all__ = ["REPORT_FILE", "campaign_report", "report", "run_report"]

REPORT_FILE = "report.html"
STATUS_COLOURS = {
    "moving": "#4caf50", "yielding": "#cddc39", "dwelling": "#8bc34a", "done": "#9e9e9e",
    "holding": "#ff9800", "failsafe": "#e91e63", "protective_stop": "#f44336",
    "waiting_for_perception": "#607d8b",
}  # fmt: skip
_CSS = (
    "body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}"
    "td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}img{max-width:100%}"
    "h2{border-bottom:1px solid #ddd;margin-top:2em}.side{display:flex;gap:1em}.side>div{flex:1}"
)


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return f'<img alt="plot" src="data:image/png;base64,{base64.b64encode(buffer.getvalue()).decode()}">'


def _table(rows: list[dict]) -> str:
    if not rows:
        return "<p>none</p>"
    head = "".join(f"<th>{html.escape(str(k))}</th>" for k in rows[0])
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r.values()) + "</tr>" for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _page(title: str, body: str) -> str:
    return (
        f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>{body}</body></html>"
    )


# ---------------------------------------------------------------------------------------- a run
class _Run:
    """A run folder read back: metrics, the log's messages per topic, the scenario."""

    def __init__(self, folder: Path) -> None:
        from control.scenario.loader import parse_scenario

        self.folder = folder
        if not (folder / METRICS_FILE).is_file():
            raise RunLogError(f"{folder}: no {METRICS_FILE}: not a run folder of `agorp run`")
        self.metrics = json.loads((folder / METRICS_FILE).read_text(encoding="utf-8"))
        log = read_run_log(folder / RUN_LOG_FILE)
        self.scenario = parse_scenario(log.scenario_text, f"{folder / RUN_LOG_FILE}:scenario.yaml")
        self.command = list(log.topic("/robot/command"))
        self.state = list(log.topic("/robot/state"))
        self.truth = list(log.topic("/human/ground_truth"))
        self.estimates = list(log.topic("/perception/estimates"))
        self.separation = list(log.topic("/safety/separation"))
        self.t = np.array([m["stamp_s"] for m in self.command])

    @property
    def label(self) -> str:
        m = self.metrics
        return f"{m['controller']}" + (f" ({m['shield']})" if m.get("shield") else "")

    def person_separation(self) -> dict[str, np.ndarray]:
        """Per person: the distance [m] (T,) from the arm's capsules to capsules on the true skeleton."""
        from planner.geometry import RobotCapsuleKinematics
        from planner.geometry.capsule_pairs import capsule_pairs
        from planner.prediction.occupancy import OCCUPANCY_PARTS

        kin = RobotCapsuleKinematics()
        parts = [(np.array(p.proximal), np.array(p.distal), p.radius_m) for p in OCCUPANCY_PARTS]
        out: dict[str, list[float]] = {}
        for state, truth in zip(self.state, self.truth, strict=True):
            kin.update(np.array(state["q_rad"]), jacobians=False)
            for person in truth["humans"]:
                kp = np.array(person["keypoints_world_m"])
                a = np.array([kp[i].mean(axis=0) for i, _, _ in parts])
                b = np.array([kp[j].mean(axis=0) for _, j, _ in parts])
                r = np.array([radius for _, _, radius in parts])
                d = capsule_pairs(kin.endpoints_world_m, kin.radii_m, a, b, r).distance_m
                out.setdefault(person["name"], []).append(float(d.min()))
        return {name: np.array(d) for name, d in out.items()}


def _separation_plot(run: _Run) -> str:
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    for name, d in run.person_separation().items():
        ax.plot(run.t[: len(d)], d, label=f"{name} (skeleton capsules)")
    sep = run.separation
    t = np.array([m["stamp_s"] for m in sep])
    ax.plot(t, [m["min_distance_m"] for m in sep], "k:", lw=1, label="min over geom pairs (logged)")
    sp = np.array([np.nan if m["ssm_terms_m"] is None else m["ssm_terms_m"]["S_p"] for m in sep])
    ax.plot(t, sp, "r--", lw=1, label="S_p of the closest pair")
    ax.set_ylim(0, 3)
    ax.set_ylabel("distance [m]")
    ax.legend(fontsize=8, loc="upper right")
    bx.plot(t, [m["robot_speed_toward_mps"] for m in sep], label="arm speed toward the person (closest pair)")
    bx.axhline(0.1, color="r", ls=":", lw=1, label="0.1 m/s (SSM-only contact count)")
    bx.set_ylabel("speed [m/s]")
    bx.set_xlabel("time [s]")
    bx.legend(fontsize=8, loc="upper right")
    return _png(fig)


def _status_plot(run: _Run) -> str:
    statuses = [m["status"] for m in run.command]
    fig, ax = plt.subplots(figsize=(11, 1.6))
    start = 0
    for k in range(1, len(statuses) + 1):
        if k == len(statuses) or statuses[k] != statuses[start]:
            t0, t1 = run.t[start], run.t[k - 1] + (run.t[1] - run.t[0] if len(run.t) > 1 else 0.03)
            ax.axvspan(t0, t1, color=STATUS_COLOURS.get(statuses[start], "#000"), lw=0)
            start = k
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for s, c in STATUS_COLOURS.items() if s in statuses]
    ax.legend(handles, [s for s in STATUS_COLOURS if s in statuses], ncol=8, fontsize=8, loc="upper center",
              bbox_to_anchor=(0.5, -0.4))  # fmt: skip
    ax.set_yticks([])
    ax.set_xlim(run.t[0], run.t[-1])
    ax.set_xlabel("time [s]")
    return _png(fig)


def _perception_plot(run: _Run) -> str:
    from robots.human.motion import Intention

    names = [p["name"] for p in run.truth[0]["humans"]] if run.truth else []
    true_intention = {  # (tick, person) -> the true intention
        (k, p["name"]): Intention[p["intention"].upper()]
        for k, m in enumerate(run.truth)
        for p in m["humans"]
    }
    tracks: dict[int, dict[str, list]] = {}
    for k, m in enumerate(run.estimates):
        for e in m["estimates"]:
            row = tracks.setdefault(
                e["track_id"], {"t": [], "conf": [], "occ": [], "p_true": [], "right": []}
            )
            row["t"].append(m["stamp_s"])
            row["conf"].append(
                np.mean(e["confidence"]) if all(c is not None for c in e["confidence"]) else np.nan
            )
            row["occ"].append(sum(bool(o) for o in e["occluded"]))
            name = names[e["track_id"]] if e["track_id"] < len(names) else None
            truth = true_intention.get((k, name))
            probs = np.array([np.nan if p is None else p for p in e["intention_probs"]])
            row["p_true"].append(probs[truth] if truth is not None else np.nan)
            row["right"].append(
                float(np.nanargmax(probs) == truth)
                if truth is not None and np.isfinite(probs).any()
                else np.nan
            )
    fig, axes = plt.subplots(3, 1, figsize=(11, 7), sharex=True)
    for track, row in sorted(tracks.items()):
        label = f"track {track}" + (f" ({names[track]})" if track < len(names) else " (no such person)")
        axes[0].plot(row["t"], row["conf"], label=label)
        axes[1].plot(row["t"], row["occ"], label=label)
        axes[2].plot(row["t"], row["p_true"], label=label)
    axes[0].set_ylabel("mean confidence")
    axes[1].set_ylabel("occluded joints")
    axes[2].set_ylabel("P(true intention)")
    axes[2].set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        if tracks:
            ax.legend(fontsize=8, loc="upper right")
    accuracy = {
        t: float(np.nanmean(r["right"]))
        for t, r in tracks.items()
        if np.isfinite(np.array(r["right"], float)).any()
    }
    text = "; ".join(
        f"track {t}: intention right in {100 * a:.0f} % of the ticks" for t, a in sorted(accuracy.items())
    )
    return _png(fig) + f"<p>{html.escape(text)}</p>"


def _closest_approach(run: _Run) -> tuple[int, float]:
    margins = [m.get("ssm_margin_m", np.inf) for m in run.separation]
    k = int(np.argmin(margins))
    return k, run.separation[k]["stamp_s"]


def _snapshots(run: _Run, k: int) -> str:
    """MuJoCo renders of the cell at tick k: from above and through the perceiving camera."""
    import mujoco

    from control.scenario.build import build_world
    from control.scenario.loader import with_overrides
    from robots.cell.render import RgbdRenderer

    top = {"name": "report_top", "mount": "world", "position_m": [1.0, 0.01, 3.2],
           "look_at_m": [1.0, 0.0, 0.0], "fovy_deg": 65.0}  # fmt: skip
    cameras = [c.model_dump(exclude_none=True) for c in run.scenario.cameras] + [top]
    scenario = with_overrides(run.scenario, {"cameras": cameras}, origin="report")
    world = build_world(scenario)
    cell = world.cell
    data = cell.new_data(np.array(run.state[k]["q_rad"]))
    for person in run.truth[k]["humans"]:
        binding = cell.mannequins[person["name"]]
        pos, quat = binding.part_poses(np.array(person["keypoints_world_m"])[None])
        data.mocap_pos[binding.mocap_ids], data.mocap_quat[binding.mocap_ids] = pos[0], quat[0]
    mujoco.mj_forward(cell.model, data)
    images = []
    renderer = RgbdRenderer(cell.model, 480, 360)
    try:
        cameras = [c.name for c in run.scenario.cameras]
        seen_by = run.scenario.perception.camera or (cameras[0] if cameras else None)
        for name in ("report_top", *([seen_by] if seen_by else [])):  # a cell may have no camera
            frame = renderer.render(data, name)
            fig, ax = plt.subplots(figsize=(5.3, 4))
            ax.imshow(frame.rgb)
            ax.set_axis_off()
            ax.set_title("from above" if name == "report_top" else f"camera {name}", fontsize=9)
            images.append(f"<div>{_png(fig)}</div>")
    finally:
        renderer.close()
    return '<div class="side">' + "".join(images) + "</div>"


def _run_section(run: _Run) -> str:
    m = run.metrics
    k, t_close = _closest_approach(run)
    summary = {
        "scenario": m["scenario"], "seed": m["seed"], "controller": run.label,
        "perception": run.scenario.perception.source,
        "tasks": f"{m['tasks_completed']}/{m['tasks_required']}",
        "task completion [s]": None if m["task_completion_s"] is None else round(m["task_completion_s"], 2),
        "min separation [m]": round(m["min_separation_m"], 3), "SSM violation [s]": m["ssm_violation_s"],
        "PFL violation [s]": m["pfl_violation_s"], "unsafe contacts": m["unsafe_contacts"],
        "protective stops": m["protective_stops"], "shield rejections": m.get("shield_rejections"),
    }  # fmt: skip
    statuses = [c["status"] for c in run.command]
    holds = {s: round(statuses.count(s) / len(statuses) * 100, 1) for s in dict.fromkeys(statuses)}
    episodes = [
        {"from [s]": e["start_s"], "to [s]": e["end_s"], "reasons": "; ".join(e["reasons"])}
        for e in m.get("protective_stop_episodes", [])
    ]
    contacts = [
        {k2: v for k2, v in c.items() if not isinstance(v, list | dict)} for c in m.get("contacts", [])
    ]
    return (
        _table([summary])
        + "<h2>Separation and speed toward the person</h2>" + _separation_plot(run)
        + "<h2>Controller status</h2>" + _status_plot(run)
        + f"<p>share of the ticks [%]: {html.escape(json.dumps(holds))}</p>"
        + "<h3>Protective stops</h3>" + _table(episodes)
        + "<h2>Perception</h2>" + _perception_plot(run)
        + "<h2>Contacts</h2>" + _table(contacts)
        + f"<h2>Closest approach: t = {t_close:.2f} s (SSM margin "
        f"{run.separation[k].get('ssm_margin_m', float('nan')):.3f} m)</h2>" + _snapshots(run, k)
    )  # fmt: skip


def holds_and_stops(metrics_file: Path) -> str:
    """One line on a run's holds and stops (for `agorp run`), from its log."""
    run = read_run_log(metrics_file.parent / RUN_LOG_FILE)
    statuses = [m["status"] for m in run.topic("/robot/command")]
    n = max(len(statuses), 1)
    share = {s: 100.0 * statuses.count(s) / n for s in ("holding", "yielding", "failsafe", "protective_stop")}
    m = json.loads(metrics_file.read_text(encoding="utf-8"))
    reasons = sorted({r.split(":")[0] for e in m.get("protective_stop_episodes", []) for r in e["reasons"]})
    return (
        f"holding {share['holding']:.1f} % of the ticks, yielding {share['yielding']:.1f} %, failsafe "
        f"{share['failsafe']:.1f} %, protective stop {share['protective_stop']:.1f} % "
        f"({m['protective_stops']} stops" + (f": {', '.join(reasons)}" if reasons else "") + ")"
    )


def run_report(folder: Path) -> Path:
    """`folder/report.html` for a run (module docstring); beside its original for a counterfactual."""
    folder = Path(folder)
    run = _Run(folder)
    title = f"Run report: {run.metrics['scenario']}, {run.label}, seed {run.metrics['seed']}"
    body = _run_section(run)
    origin = folder / COUNTERFACTUAL_FILE
    if origin.is_file():
        info = json.loads(origin.read_text(encoding="utf-8"))
        original = _Run(Path(info["original_run"]))
        title = f"Counterfactual: {run.label} instead of {original.label}, {run.metrics['scenario']}"
        body = (
            f"<p>The logged run {html.escape(info['original_run'])} re-run with "
            f"{html.escape(info['change'])}.</p>"
            f'<div class="side"><div><h2>original: {html.escape(original.label)}</h2>'
            f"{_run_section(original)}</div>"
            f"<div><h2>counterfactual: {html.escape(run.label)}</h2>{body}</div></div>"
        )
    path = folder / REPORT_FILE
    write_text_atomically(path, _page(title, body))
    return path


# ---------------------------------------------------------------------------------- a campaign
def _run_link(folder: Path, index: int, controller: str, what: str) -> str:
    """A list item linking the report of campaign run `index` with `controller`, re-run with logs
    into ``folder/worst/`` unless it is there already."""
    from control.scenario.loader import parse_scenario

    source = run_dir(folder, index) / SCENARIO_FILE
    target = folder / "worst" / f"{index:05d}_{controller.replace(':', '_')}"
    if not (target / REPORT_FILE).is_file():
        text = source.read_text(encoding="utf-8")
        run_controller(parse_scenario(text, source), text, controller, target, logs=True)
        run_report(target)
    return (
        f'<li><a href="worst/{target.name}/{REPORT_FILE}">run {index:05d}, {html.escape(controller)}</a>: '
        f"{html.escape(what)}</li>"
    )


def _also(runs: list[tuple[int, list[str]]]) -> str:
    """One paragraph naming runs without linking them ("" for none)."""
    if not runs:
        return ""
    return (
        "<p>Also: " + html.escape(", ".join(f"{i:05d} ({'; '.join(missed)})" for i, missed in runs)) + "</p>"
    )


def campaign_report(folder: Path, worst: int = 5, short: int = 10) -> Path:
    """`folder/report.html` for a campaign, with the reports of its `worst` runs per controller and
    of the first `short` runs short of each controller's target (`control.campaign.summary`; both
    re-run with logs into ``folder/worst/``)."""
    from control.campaign.summary import format_summary, shortfall

    folder = Path(folder)
    summary = json.loads((folder / SUMMARY_FILE).read_text(encoding="utf-8"))
    margins: dict[str, list[float]] = {c: [] for c in summary["controllers"]}
    ratios: dict[str, list[float]] = {c: [] for c in summary["controllers"]}
    short_of: dict[str, list[tuple[int, list[str]]]] = {c: [] for c in summary["controllers"]}
    for index in range(summary["runs"]):
        runs = {c: json.loads(metrics_path(folder, index, c).read_text()) for c in summary["controllers"]}
        for c, m in runs.items():
            if missed := shortfall(m):
                short_of[c].append((index, missed))
            if m["min_ssm_margin_m"] is not None:
                margins[c].append(m["min_ssm_margin_m"])
            ratio = task_time_ratio(m, runs[REFERENCE_CONTROLLER])
            if ratio is not None:
                ratios[c].append(ratio)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4))
    for c in summary["controllers"]:
        if margins[c]:
            ax.hist(margins[c], bins=40, histtype="step", label=c)
        if c != REFERENCE_CONTROLLER and ratios[c]:
            bx.hist(ratios[c], bins=40, histtype="step", label=c)
    ax.axvline(0, color="r", lw=1)
    ax.set_xlabel("minimum SSM margin of a run [m] (< 0: within S_p)")
    bx.set_xlabel("task time / nominal's")
    for a in (ax, bx):
        a.set_ylabel("runs")
        a.legend(fontsize=8)
    links, shortfalls = [], []
    for c in summary["controllers"]:
        if c == REFERENCE_CONTROLLER:
            continue
        for row in summary["per_controller"][c]["worst_by_ssm_margin"][:worst]:
            what = (
                f"margin {row['min_ssm_margin_m']:.3f} m, SSM violation {row['ssm_violation_s']:.2f} s, "
                f"PFL violation {row['pfl_violation_s']:.2f} s, {row['protective_stops']} stops"
            )
            links.append(_run_link(folder, row["index"], c, what))
        runs = short_of[c]
        shortfalls.append(
            f"<p>{html.escape(c)}: {len(runs)} of {summary['runs']} runs"
            + (f" (the first {short} linked)" if len(runs) > short else "")
            + "</p><ul>"
            + "".join(_run_link(folder, i, c, "; ".join(missed)) for i, missed in runs[:short])
            + "</ul>"
            + _also(runs[short:])
        )
    rows = [
        line.strip("|").split("|") for i, line in enumerate(format_summary(summary).splitlines()) if i != 1
    ]
    table = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in row) + "</tr>" for row in rows
    )
    body = (
        f"<p>seed {summary['seed']}, {summary['runs']} scenarios (control/campaign/distribution.py), engine "
        f"{html.escape(str(summary.get('engine')))}</p><table>{table}</table>"
        + _png(fig)
        + "<h2>The runs short of their controller's target</h2><p>No unsafe contact, and 0.00 s of PFL "
        "violation (PFL shield) or of SSM violation (SSM shield).</p>" + "".join(shortfalls)
        + "<h2>The runs with the smallest SSM margin</h2><ul>" + "".join(links) + "</ul>"
    )  # fmt: skip
    path = folder / REPORT_FILE
    write_text_atomically(path, _page(f"Campaign {summary['seed']}", body))
    return path


def report(folder: Path) -> Path:
    """The report of `folder`: a campaign (summary.json) or a run (metrics.json and run.mcap)."""
    folder = Path(folder)
    if (folder / SUMMARY_FILE).is_file():
        return campaign_report(folder)
    return run_report(folder)
