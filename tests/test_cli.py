"""The real train.py and eval.py, end to end on the tiny preset, and their bad-input contract."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=900)


def last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, tiny_data_dir):
    run_dir = tmp_path_factory.mktemp("cli") / "run"
    r = run("train.py", "--preset", "tiny", "--run-dir", str(run_dir), "--data-dir", str(tiny_data_dir), "--quiet")
    assert r.returncode == 0, r.stderr
    return run_dir


@pytest.mark.slow
def test_train_writes_config_checkpoints_and_metrics(tiny_run):
    assert (tiny_run / "config.json").exists()
    assert sorted(p.name for p in (tiny_run / "checkpoints").iterdir() if p.name.isdigit()) == ["2", "3"]
    lines = (tiny_run / "metrics.csv").read_text().splitlines()
    assert lines[0].startswith("iteration,wall_time") and len(lines) == 4


@pytest.mark.slow
def test_eval_prints_the_json_contract(tiny_run):
    r = run("eval.py", str(tiny_run), "--episodes", "12")
    assert r.returncode == 0, r.stderr
    out = last_json(r.stdout)
    for key in ("task", "method", "flaw", "fold", "episodes", "success_rate", "ci95"):
        assert key in out
    assert out["episodes"] == 12 and out["fold"] == 4 and out["heldout"] and out["inner_steps"] == 4
    assert 0.0 <= out["ci95"][0] <= out["success_rate"] <= out["ci95"][1] <= 1.0
    # two counts: a line each, from one program (the same shapes as below, so one compile serves both)
    r2 = run("eval.py", str(tiny_run), "--episodes", "12", "--inner-steps", "4", "0", "--fold", "1")
    assert r2.returncode == 0, r2.stderr
    lines = [json.loads(line) for line in r2.stdout.strip().splitlines()[-2:]]
    assert [r["inner_steps"] for r in lines] == [4, 0] and not any(r["heldout"] for r in lines)
    # the adapted policy batched with theta alone scores exactly as it does alone (the first call)
    from leafjax.evaluate import evaluate_runs_at_steps

    (adapted,), (alone,) = evaluate_runs_at_steps([tiny_run], (None, 0), episodes=12, log=lambda *_: None)
    assert adapted == out and alone["inner_steps"] == 0


@pytest.mark.slow
def test_resume_continues_from_the_checkpoint(tiny_run, tiny_data_dir):
    r = run("train.py", "--preset", "tiny", "--run-dir", str(tiny_run), "--data-dir",
            str(tiny_data_dir), "--iterations", "4", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stdout and "iteration 3" in r.stdout
    assert len((tiny_run / "metrics.csv").read_text().splitlines()) == 5


@pytest.mark.slow
def test_bc_few_trains_in_eval(tmp_path, tiny_data_dir):
    run_dir = tmp_path / "bc"
    r = run("train.py", "--preset", "tiny", "--method", "bc-few", "--run-dir", str(run_dir),
            "--data-dir", str(tiny_data_dir), "--quiet")
    assert r.returncode == 0, r.stderr
    r = run("eval.py", str(run_dir), "--episodes", "6")
    assert r.returncode == 0, r.stderr
    assert last_json(r.stdout)["method"] == "bc-few"


@pytest.mark.parametrize(
    "args, says",
    [
        (["train.py", "--preset", "nope", "--run-dir", "x"], "valid: "),
        (["train.py", "--preset", "tiny", "--method", "nope", "--run-dir", "x"], "valid: "),
        (["train.py", "--preset", "tiny"], "--run-dir"),
        (["eval.py", "/nonexistent/run"], "config.json"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, says, tmp_path):
    r = run(*args, cwd=ROOT)
    assert r.returncode == 2
    assert says in r.stderr
    assert len([line for line in r.stderr.strip().splitlines() if line.startswith("error")]) == 1


@pytest.mark.slow
def test_eval_rejects_bad_fold_and_steps(tiny_run):
    for args, says in ((["--fold", "7"], "--fold"), (["--inner-steps", "9"], "inner-steps"),
                       (["--episodes", "0"], "episodes")):
        r = run("eval.py", str(tiny_run), *args)
        assert r.returncode == 2 and says in r.stderr, r.stderr


@pytest.mark.slow
def test_train_writes_tensorboard_events_and_a_learning_curve(tiny_run):
    import csv

    import numpy as np
    from PIL import Image

    from leafjax.logs import read_scalars  # TensorBoard's own event reader

    scalars = read_scalars(tiny_run)
    rows = list(csv.DictReader((tiny_run / "metrics.csv").open()))  # 3 iterations, 4 once resumed
    for tag in ("success/post_adaptation", "success/pre_adaptation", "return/meta_train", "loss/outer_last_update",
                "alpha/mean", "alpha/min", "alpha/max", "time/iteration_s", "time/wall_s"):
        assert [step for step, _ in scalars[tag]] == [int(r["iteration"]) for r in rows], tag
    np.testing.assert_allclose([v for _, v in scalars["success/pre_adaptation"]],
                               [float(r["pre_success"]) for r in rows], atol=1e-6)
    assert {"alpha_min", "alpha_max", "iteration_s"} <= set(rows[0])
    with Image.open(tiny_run / "learning_curve.png") as png:
        assert np.asarray(png.convert("L")).std() > 10


@pytest.mark.parametrize("command", [["train.py", "--help"], ["eval.py", "--help"], ["-m", "leafjax.presets"]])
def test_help_lists_presets_methods_families_and_flaws(command):
    r = run(*command)
    assert r.returncode == 0, r.stderr
    for says in ("point_nav-biased", "Table 1, point_nav", "leaf-metric", "bc-few", "reacher", "door",
                 "truncated", "gesture"):
        assert says in r.stdout, says
