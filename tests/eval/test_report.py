"""The HTML report: maps and sections written, and the page renders in headless Chromium
without console errors (Chromium run headless with `FLAGS`, which keep it off the network)."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from waypoint_vln.data.episodes import load_split
from waypoint_vln.eval.evaluator import EvalConfig, builtin_agent, evaluate
from waypoint_vln.eval.report import write_report

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-logging=stderr", "--v=0"]


@pytest.fixture(scope="module")
def report(mini_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("forward_run")
    factory, navigator = builtin_agent("forward")
    evaluate(factory, load_split(mini_data, "val_unseen"), out, EvalConfig(navigator=navigator, rrt_iterations=300),
             max_episodes=2, sct_cache=out / "sct_cache", progress=False, description="forward")
    return write_report(out, mini_data, "val_unseen")


def test_report_has_summary_and_one_section_per_episode(report):
    page = report.read_text()
    assert page.startswith("<!DOCTYPE html>") and "<script" not in page
    assert page.count("<section") == 2 and "<h2>Summary</h2>" in page
    images = re.findall(r'<img src="([^"]+)"', page)
    assert len(images) == 2
    for image in images:
        assert not Path(image).is_absolute()
        assert (report.parent / image).read_bytes()[:4] == b"\x89PNG"


def test_report_renders_in_headless_chromium(report, tmp_path):
    assert Path(CHROMIUM).exists(), "headless Chromium is missing: run `make chromium` (Debian package chromium)"
    result = subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", "--dump-dom", report.as_uri()],
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "<h2>Summary</h2>" in result.stdout and result.stdout.count("<section") == 2
    problems = [line for line in result.stderr.splitlines()
                if "CONSOLE" in line or "Failed to load resource" in line or "Uncaught" in line]
    assert problems == []
