"""The package without the clone: the wheel builds, installs into a fresh venv, and its CLI generates
`tiny` and evaluates the oracle from a folder outside the repository.

The fresh venv gets the already installed dependencies through a `.pth` line naming this
interpreter's site-packages (so torch is not installed again); `.pth` files inside that folder,
such as the clone's editable install, are not processed, so `waypoint_vln` can only come from
the wheel, which the test checks. The wheel is built from a copy of the sources, so nothing is
written into the clone.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

import waypoint_vln

REPO = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "README.md", "waypoint_vln")


def run(command: list[str], cwd: Path, timeout: int = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, f"{command}: exit {result.returncode}\n{result.stdout[-2000:]}\n{result.stderr[-3000:]}"
    return result


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory) -> Path:
    """bin/ of a new venv with the wheel built from the sources installed into it."""
    root = tmp_path_factory.mktemp("wheel")
    source, dist, venv = root / "source", root / "dist", root / "venv"
    source.mkdir()
    for name in SOURCES:
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(REPO / name, source / name)
    # The PEP 517 hook that `python -m build --no-isolation` calls, with the setuptools installed here.
    build = "import sys; from setuptools import build_meta; print(build_meta.build_wheel(sys.argv[1]))"
    wheel = dist / run([sys.executable, "-c", build, str(dist)], cwd=source).stdout.strip().splitlines()[-1]
    assert wheel.name == f"waypoint_vln-{waypoint_vln.__version__}-py3-none-any.whl"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=root)
    python = venv / "bin" / "python"
    purelib = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root).stdout.strip())
    (purelib / "project_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", str(wheel)], cwd=root)
    return venv / "bin"


def test_the_installed_wheel_runs_outside_the_clone(fresh_venv, tmp_path):
    where = run([str(fresh_venv / "python"), "-c", "import waypoint_vln; print(waypoint_vln.__file__)"], cwd=tmp_path).stdout
    assert Path(where.strip()).is_relative_to(fresh_venv.parent) and not Path(where.strip()).is_relative_to(REPO)
    cli = str(fresh_venv / "waypoint-vln")
    assert run([cli, "--version"], cwd=tmp_path).stdout.strip() == f"waypoint-vln {waypoint_vln.__version__}"
    run([cli, "data", "generate", "--profile", "tiny", "--out", "data"], cwd=tmp_path)
    run([cli, "eval", "--agent", "oracle-cn", "--data", "data", "--split", "val_unseen", "--max-episodes", "3",
         "--no-sct", "--workers", "1", "--out", "eval"], cwd=tmp_path)
    summary = json.loads((tmp_path / "eval" / "summary.json").read_text())
    assert summary["num_episodes"] == 3 and summary["success"] == 1.0
    make = ("import gymnasium, waypoint_vln.env; env = gymnasium.make('waypoint_vln/LowLevelNav-v0', data_dir='data', "
            "split='val_unseen', render=False); print(sorted(env.reset(seed=0)[0]))")
    assert "instruction" in run([str(fresh_venv / "python"), "-c", make], cwd=tmp_path).stdout
    shipped = ("from waypoint_vln.train.config import load_experiment, shipped_configs; "
               "print(shipped_configs(), load_experiment('wpn-dc').model.distance, load_experiment('demo').name)")
    out = run([str(fresh_venv / "python"), "-c", shipped], cwd=tmp_path).stdout
    assert "'hpn--'" in out and "'il-wpn-dc'" in out and out.strip().endswith("discrete demo")
    encoders = ("from waypoint_vln.models.encoders import resolve_weight_path; "
                "from waypoint_vln.pretrain.weights import SHIPPED_COMPACT_WEIGHTS, read_sidecar; "
                "from waypoint_vln.train.config import load_experiment; from waypoint_vln.train.builders import build_policy; "
                "from waypoint_vln.data.episodes import load_split; "
                "print(resolve_weight_path(SHIPPED_COMPACT_WEIGHTS['rgb']), read_sidecar(SHIPPED_COMPACT_WEIGHTS['depth'])['modality'], "
                "build_policy(load_experiment('il-wpn-dc').model, load_split('data', 'train', check=False)).config.freeze_encoders)")
    where, modality, frozen = run([str(fresh_venv / "python"), "-c", encoders], cwd=tmp_path).stdout.split()
    assert Path(where).is_relative_to(fresh_venv.parent) and (modality, frozen) == ("depth", "True")
