"""`agorp report` of a run, of a counterfactual and of a campaign, loaded in headless Chromium:
no console errors, every plot drawn."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from control.campaign import run_campaign
from control.cli import main
from control.html_report import campaign_report, run_report

CHROMIUM = shutil.which("chromium")
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync",
]  # fmt: skip


def load_in_chromium(page_path: Path, screenshot: Path | None = None) -> tuple[list[str], list[list]]:
    """(console errors, [complete, naturalWidth] of every image) of the page in headless Chromium."""
    from playwright.sync_api import sync_playwright

    assert CHROMIUM, "Debian's chromium is needed (scripts/ensure-system-deps.sh installs it)"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            errors: list[str] = []
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(page_path.resolve().as_uri())
            images = page.eval_on_selector_all("img", "els => els.map(e => [e.complete, e.naturalWidth])")
            if screenshot is not None:
                page.screenshot(path=str(screenshot), full_page=True)
        finally:
            browser.close()
    return errors, images


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run")
    assert main(["run", "handover", "--out", str(out), "--duration", "6", "--no-progress"]) == 0
    return out


@pytest.mark.slow
def test_agorp_run_writes_a_report_that_chromium_draws(run_folder: Path, tmp_path: Path):
    page = run_folder / "report.html"
    text = page.read_text()
    for heading in ("Separation and speed toward the person", "Controller status", "Perception",
                    "Contacts", "Closest approach"):  # fmt: skip
        assert heading in text
    errors, images = load_in_chromium(page, tmp_path / "shot.png")
    assert errors == []
    assert len(images) == 5 and all(done and width > 100 for done, width in images)  # 3 plots, 2 renders
    assert (tmp_path / "shot.png").stat().st_size > 50_000


@pytest.mark.slow
def test_a_counterfactual_is_drawn_beside_its_original(run_folder: Path, tmp_path: Path, capsys):
    out = tmp_path / "cf"
    assert (
        main(
            [
                "replay",
                str(run_folder / "run.mcap"),
                "--controller",
                "nominal",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    info = json.loads((out / "counterfactual.json").read_text())
    assert info == {"original_run": str(run_folder.resolve()), "change": "controller safe -> nominal"}
    assert "counterfactual (nominal)" in capsys.readouterr().out
    page = run_report(out)
    text = page.read_text()
    assert "original: safe (pfl)" in text and "counterfactual: nominal" in text
    errors, images = load_in_chromium(page)
    assert errors == [] and len(images) == 10 and all(done and width > 100 for done, width in images)


@pytest.mark.slow
def test_a_campaign_report_links_the_worst_runs_reports(tmp_path: Path):
    run_campaign(n=2, seed=5, controllers=("safe",), engine="local", out_dir=tmp_path, progress=False)
    # run 1 as if it had 0.03 s of PFL violation: it is listed and linked as short of the target
    short = tmp_path / "runs/00001/safe/metrics.json"
    short.write_text(json.dumps({**json.loads(short.read_text()), "pfl_violation_s": 1 / 30}))
    page = campaign_report(tmp_path, worst=1)
    text = page.read_text()
    assert "safe: 1 of 2 runs" in text and "run 00001, safe</a>: PFL violation 0.03 s" in text
    links = {part.split('"')[0] for part in text.split('href="')[1:]}
    assert "worst/00001_safe/report.html" in links and len(links) <= 2
    link = sorted(links)[0]
    assert (tmp_path / link).is_file() and link.startswith("worst/")
    errors, images = load_in_chromium(page)
    assert errors == [] and len(images) == 1 and images[0][0] and images[0][1] > 100
    errors, images = load_in_chromium(tmp_path / link)
    assert errors == [] and len(images) == 5


def test_report_of_a_folder_that_is_not_a_run(tmp_path: Path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no metrics.json: not a run folder" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "missing")]) == 2
