"""The `agorp` command line: the composition root that wires the packages together.

Subcommands:
  agorp run [SCENARIO] --out DIR     run a scenario in closed loop, write metrics.json and run.mcap
  agorp replay LOG                   re-run a logged run and check every tick is identical
  agorp replay LOG --controller C    the same run with another controller (a counterfactual)
  agorp report DIR                   report.html of a run or a campaign
  agorp scenarios                    list the bundled scenarios
  agorp validate FILE...             check scenario files without running them
  agorp campaign --n N --seed S ...  randomized scenarios x controllers on a process pool or Ray
  agorp datagen|train|eval|export|budget   perception model commands (see agorp/commands)

Errors a user can fix (a bad scenario file, a missing path) print one line and exit 2;
they never print a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_USAGE = 2
CONTROLLER_NAMES = ("safe", "ssm-stop", "nominal")
EXIT_REPLAY_MISMATCH = 3
EXIT_SIGNAL = {"SIGINT": 130, "SIGTERM": 143}  # 128 + the signal number, as shells report it
# agorp.perception.registry.SOURCES, and the emulated source calibrated to the AGORP model
PERCEPTION_SOURCES = ("ground_truth", "emulated", "emulated-calibrated", "agorp")
SHIELDS = ("ssm", "pfl")  # control.pfl.SHIELDS (not imported here: the parser stays light)


def _cmd_run(args: argparse.Namespace) -> int:
    from agorp.commands._output_dir import check_output_dir
    from control.html_report import REPORT_FILE
    from control.runner import RUN_FILES, run_scenario
    from control.scenario import load_scenario, resolve_scenario_path

    out_dir = check_output_dir(args.out, writes=(*RUN_FILES, REPORT_FILE), overwrite=args.overwrite)
    path = resolve_scenario_path(args.scenario)
    scenario = load_scenario(path)
    result = run_scenario(
        scenario,
        scenario_text=path.read_text(encoding="utf-8"),
        out_dir=out_dir,
        controller=args.controller,
        seed=args.seed,
        duration_s=args.duration,
        perception=args.perception,
        shield=args.shield,
        settings=args.set,
        progress=not args.no_progress,
        write_log=not args.no_log,
        allow_blind_spots=args.allow_blind_spots,
    )
    m = result.metrics
    if m.get("blind_spot_m2"):
        blind = m["blind_spot_m2"]
        print(f"agorp: warning: {blind:.2f} m^2 of the floor in reach is not seen", file=sys.stderr)
    shield = f", shield {m['shield']}" if m.get("shield") else ""
    print(
        f"{m['scenario']} (seed {m['seed']}, controller {m['controller']}{shield}): "
        f"collisions {m['collisions']} (unsafe {m['unsafe_contacts']}), "
        f"min separation {m['min_separation_m']:.3f} m, "
        f"SSM violation {m['ssm_violation_s']:.2f} s, PFL violation {m['pfl_violation_s']:.2f} s, "
        f"unperceived {m['unperceived_s']:.2f} s, "
        f"tasks {m['tasks_completed']}/{m['tasks_required']}, "
        f"{m['sim_duration_s']:.1f} s simulated in {m['wall_time_s']:.1f} s "
        f"({m['realtime_factor']:.1f}x real time)"
    )
    print(f"wrote {result.metrics_path}" + (f" and {result.log_path}" if result.log_path else ""))
    if result.log_path:
        from control.html_report import holds_and_stops, run_report

        print(holds_and_stops(result.metrics_path))
        print(f"report: {run_report(out_dir)}")
    else:
        (out_dir / REPORT_FILE).unlink(missing_ok=True)  # no log, no report: none of an earlier run
    if m.get("interrupted_by"):
        print(f"interrupted by {m['interrupted_by']} at t = {m['interrupted_at_s']:.3f} s", file=sys.stderr)
        return EXIT_SIGNAL[m["interrupted_by"]]
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from control.replay import COUNTERFACTUAL_FILE, counterfactual_run, replay_run_log

    if args.controller or args.perception or args.shield:
        from agorp.commands._output_dir import check_output_dir
        from control.html_report import REPORT_FILE
        from control.runner import RUN_FILES

        log = Path(args.log)
        change = args.controller or args.shield or args.perception
        out = (
            Path(args.out) if args.out else log.parent.with_name(f"{log.parent.name}_counterfactual_{change}")
        )
        writes = (*RUN_FILES, REPORT_FILE, COUNTERFACTUAL_FILE)
        out_dir = check_output_dir(out, writes=writes, overwrite=args.overwrite)
        result = counterfactual_run(
            log, out_dir, controller=args.controller, perception=args.perception, shield=args.shield,
            progress=not args.no_progress,
        )  # fmt: skip
        m = result.metrics
        print(
            f"counterfactual ({m['controller']}{', shield ' + m['shield'] if m.get('shield') else ''}): "
            f"collisions {m['collisions']} (unsafe {m['unsafe_contacts']}), min separation "
            f"{m['min_separation_m']:.3f} m, SSM violation {m['ssm_violation_s']:.2f} s, PFL violation "
            f"{m['pfl_violation_s']:.2f} s, tasks {m['tasks_completed']}/{m['tasks_required']}"
        )
        print(f"wrote {out_dir}; `agorp report {out_dir}` puts it beside {log.parent}")
        return 0

    report = replay_run_log(Path(args.log), progress=not args.no_progress)
    print(report.summary())
    return 0 if report.identical else EXIT_REPLAY_MISMATCH


def _cmd_compare(args: argparse.Namespace) -> int:
    from control.report import compare, format_table
    from control.scenario import bundled_scenarios

    scenarios = args.scenarios or list(bundled_scenarios())
    rows = compare(
        scenarios,
        args.controllers,
        args.seeds,
        progress=True,
        perception=args.perception,
        shields=args.shield,
        allow_blind_spots=args.allow_blind_spots,
        settings=args.set,
    )
    print(format_table(rows))
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from control.html_report import report

    folder = Path(args.folder)
    if not folder.is_dir():
        print(f"agorp: error: {folder}: not a folder", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {report(folder)}")
    return 0


def _cmd_campaign(args: argparse.Namespace) -> int:
    import time

    from control.campaign import run_campaign
    from control.campaign.summary import SUMMARY_FILE, format_shortfalls, format_summary

    if args.n < 1 or args.workers < 1:
        print("agorp: error: --n and --workers must be at least 1", file=sys.stderr)
        return EXIT_USAGE
    t0 = time.perf_counter()
    summary = run_campaign(
        n=args.n,
        seed=args.seed,
        controllers=tuple(args.controllers),
        engine=args.engine,
        out_dir=Path(args.out),
        workers=args.workers,
        address=args.address,
        logs=args.logs,
    )
    wall_s = time.perf_counter() - t0
    ran = summary["executed_runs"]
    print(
        f"campaign {args.seed}: {summary['runs']} scenarios x {len(summary['controllers'])} controllers; "
        f"{ran} runs on {args.engine} in this sitting, {wall_s:.0f} s ({ran / wall_s * 60:.1f} runs/min)"
    )
    print(format_summary(summary))
    print(format_shortfalls(summary))
    print(f"wrote {Path(args.out) / SUMMARY_FILE}")
    return 0


def _cmd_scenarios(_: argparse.Namespace) -> int:
    from control.scenario import DEFAULT_SCENARIO, bundled_scenarios, load_scenario

    for name, path in bundled_scenarios().items():
        scenario = load_scenario(path)
        marker = " (default)" if name == DEFAULT_SCENARIO else ""
        print(
            f"{name}{marker}: {scenario.description.strip().splitlines()[0] if scenario.description else ''}"
        )
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from control.coverage import require_coverage
    from control.scenario import load_scenario
    from control.scenario.build import build_world

    for file in args.files:
        world = build_world(load_scenario(file))
        period_s = 1.0 / world.scenario.controller.rate_hz
        coverage = require_coverage(world, period_s, args.allow_blind_spots)
        if coverage is not None and not coverage.complete:
            print(f"agorp: warning: {file}: {coverage.describe()}", file=sys.stderr)
        print(f"{file}: ok")
    return 0


def _allow_blind_spots(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--allow-blind-spots",
        action="store_true",
        help="accept a perceiving camera that leaves floor within S_p of the task unseen "
        "(control/coverage.py): a warning, and for a run the blind area in metrics.json",
    )


def _settings(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="set a scenario field (a dotted path, the value as YAML), e.g. "
        "controller.params.creep_speed_mps=0.05; repeatable; validated as the file is",
    )


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="agorp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scenario in closed loop")
    run.add_argument(
        "scenario", nargs="?", default=None, help="bundled scenario name or YAML path (default: handover)"
    )
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument(
        "--overwrite", action="store_true", help="replace an earlier run's files in --out (nothing else)"
    )
    run.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        default=None,
        help="controller (default: the scenario's); nominal = no safety, the unsafe baseline",
    )
    run.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    run.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    run.add_argument(
        "--perception",
        choices=PERCEPTION_SOURCES,
        default=None,
        help="override the scenario's perception source, keeping its camera (agorp: the shipped model)",
    )
    run.add_argument(
        "--shield",
        choices=SHIELDS,
        default=None,
        help="the safe controller's safety concept: pfl (SSM, and within S_p at most the body region's "
        "permissible contact speed, ISO/TS 15066 Annex A) or ssm (SSM only); default: the scenario's (pfl)",
    )
    _allow_blind_spots(run)
    _settings(run)
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--no-log", action="store_true", help="do not write the MCAP run log")
    run.set_defaults(func=_cmd_run)
    replay = sub.add_parser("replay", help="re-run a logged run and compare every tick")
    replay.add_argument("log", help="run.mcap written by `agorp run`")
    replay.add_argument(
        "--controller", choices=CONTROLLER_NAMES, default=None, help="counterfactual: this controller"
    )
    replay.add_argument(
        "--perception", choices=PERCEPTION_SOURCES, default=None, help="counterfactual: this source"
    )
    replay.add_argument("--shield", choices=SHIELDS, default=None, help="counterfactual: this shield")
    replay.add_argument(
        "--out",
        default=None,
        help="counterfactual's folder (default: beside LOG's, named ..._counterfactual_X)",
    )
    replay.add_argument("--overwrite", action="store_true", help="replace an earlier counterfactual's files")
    replay.add_argument("--no-progress", action="store_true", help="no progress bar")
    replay.set_defaults(func=_cmd_replay)
    sub.add_parser("scenarios", help="list bundled scenarios").set_defaults(func=_cmd_scenarios)
    comp = sub.add_parser("compare", help="table of scenarios x controllers x seeds")
    comp.add_argument("--scenarios", nargs="+", default=None, help="default: every bundled scenario")
    comp.add_argument("--controllers", nargs="+", default=list(CONTROLLER_NAMES), choices=CONTROLLER_NAMES)
    comp.add_argument("--seeds", nargs="+", type=int, default=None, help="default: each scenario's seed")
    comp.add_argument(
        "--perception",
        nargs="+",
        choices=PERCEPTION_SOURCES,
        default=None,
        help="perception sources to run each scenario with, side by side (default: each scenario's own)",
    )
    comp.add_argument(
        "--shield",
        nargs="+",
        choices=SHIELDS,
        default=None,
        help="the safe controller's shields to run side by side (default: each scenario's, pfl)",
    )
    _allow_blind_spots(comp)
    _settings(comp)
    comp.set_defaults(func=_cmd_compare)
    rep = sub.add_parser("report", help="report.html of a run folder or a campaign folder")
    rep.add_argument(
        "folder", help="a folder of `agorp run`, `agorp replay --controller` or `agorp campaign`"
    )
    rep.set_defaults(func=_cmd_report)
    camp = sub.add_parser("campaign", help="randomized scenarios x controllers, aggregated (resumable)")
    camp.add_argument("--n", type=int, required=True, help="number of scenarios")
    camp.add_argument("--seed", type=int, required=True, help="campaign seed: run i is (seed, i)")
    camp.add_argument(
        "--controllers",
        nargs="+",
        default=["safe", "ssm-stop"],
        choices=("safe", "safe:ssm", "ssm-stop", "nominal"),
        help="safe:ssm is safe with the SSM shield; nominal always runs as the task-time reference",
    )
    camp.add_argument("--engine", choices=("local", "ray"), default="local")
    camp.add_argument("--address", default=None, help="ray: join this cluster instead of an embedded Ray")
    camp.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    camp.add_argument("--out", required=True, help="campaign folder (an earlier one resumes)")
    camp.add_argument("--logs", action="store_true", help="keep each run's MCAP log")
    camp.set_defaults(func=_cmd_campaign)
    validate = sub.add_parser("validate", help="validate scenario files")
    validate.add_argument("files", nargs="+")
    _allow_blind_spots(validate)
    validate.set_defaults(func=_cmd_validate)
    from agorp.commands import register_all

    register_all(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from agorp.errors import AgorpInputError
    from control.campaign.runs import CampaignError
    from control.runlog import RunLogError
    from control.scenario import ScenarioError

    args = _parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, RunLogError, AgorpInputError, CampaignError) as e:
        print(f"agorp: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("agorp: interrupted", file=sys.stderr)
        return EXIT_SIGNAL["SIGINT"]
    except OSError as e:  # the file system refused (permissions, a full disk): one line, no traceback
        print(f"agorp: error: {e}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
