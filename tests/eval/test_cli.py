"""`waypoint-vln eval` and `waypoint-vln robot` end to end (typer's CliRunner)."""

from typer.testing import CliRunner

from waypoint_vln.cli import app
from waypoint_vln.eval.motion_model import MotionModel
from waypoint_vln.fileio import read_json

runner = CliRunner()


def test_robot_fit_writes_a_profile(tmp_path):
    timings = tmp_path / "timings.csv"
    rows = ["command,amount,seconds"]
    rows += [f"rotate,{a},{0.000358 * a * a + 0.108 * a + 2.23 + (0.01 if a % 2 else -0.01)}" for a in (15, 30, 45, 90, 135, 180)]
    rows += [f"translate,{x},{4.2 * x + 0.362}" for x in (0.25, 0.5, 1.0, 2.0)]
    timings.write_text("\n".join(rows) + "\n")
    result = runner.invoke(app, ["robot", "fit", str(timings), "--out", str(tmp_path / "bot.yaml")])
    assert result.exit_code == 0, result.output
    assert "RMS residual" in result.output
    model = MotionModel.load(tmp_path / "bot.yaml")
    assert abs(model.translate_linear - 4.2) < 1e-9 and abs(model.rotate_constant - 2.23) < 0.05
    bad = runner.invoke(app, ["robot", "fit", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "x.yaml")])
    assert bad.exit_code != 0 and "not found" in bad.output


def test_eval_runs_and_compares(mini_data, tmp_path):
    out = tmp_path / "fwd"
    args = ["eval", "--agent", "forward", "--data", str(mini_data), "--out", str(out), "--max-episodes", "2",
            "--no-sct", "--sct-cache", str(tmp_path / "cache")]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert read_json(out / "summary.json")["num_episodes"] == 2
    assert "| SR |" in result.output
    compared = runner.invoke(app, ["eval", "--compare", str(out), str(out)])
    assert compared.exit_code == 0 and compared.output.count("fwd") >= 2
    wrong = runner.invoke(app, ["eval", "--agent", "oracle-cn", "--navigator", "dn", "--data", str(mini_data), "--out", str(out)])
    assert wrong.exit_code != 0
