"""The real train.py and eval.py, end to end on the tiny preset, and their bad-input contract.

The run itself and the first evaluation are real processes; the other cases call the same
``main`` in this process (:mod:`clitools`), which checks the same exit status and output without
a JAX start each.
"""

import json
import shutil

import pytest
from clitools import error_lines, last_json, run_in_process, run_process

import eval as eval_cli
import train as train_cli
from leafjax import presets


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory, tiny_data_dir):
    run_dir = tmp_path_factory.mktemp("cli") / "run"
    r = run_process("train.py", "--preset", "tiny", "--run-dir", run_dir, "--data-dir", tiny_data_dir, "--quiet")
    assert r.returncode == 0, r.stderr
    return run_dir


@pytest.mark.slow
def test_train_writes_config_checkpoints_and_metrics(tiny_run):
    assert (tiny_run / "config.json").exists()
    assert sorted(p.name for p in (tiny_run / "checkpoints").iterdir() if p.name.isdigit()) == ["2", "3"]
    lines = (tiny_run / "metrics.csv").read_text().splitlines()
    assert lines[0].startswith("iteration,wall_time") and len(lines) == 4


@pytest.mark.slow
def test_eval_prints_the_json_contract(tiny_run, capsys):
    r = run_process("eval.py", tiny_run, "--episodes", "12")
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.strip().splitlines()) == 1, r.stdout  # the JSON line alone (no library chatter)
    out = last_json(r.stdout)
    for key in ("task", "method", "flaw", "fold", "episodes", "success_rate", "ci95"):
        assert key in out
    assert out["episodes"] == 12 and out["fold"] == 4 and out["heldout"] and out["inner_steps"] == 4
    assert out["validation"] is False  # the run kept no validation fold
    assert 0.0 <= out["ci95"][0] <= out["success_rate"] <= out["ci95"][1] <= 1.0
    # two counts: a line each, from one program (the same shapes as below, so one compile serves both)
    code, stdout, err = run_in_process(eval_cli.main, [tiny_run, "--episodes", "12", "--inner-steps", "4", "0",
                                                       "--fold", "1"], capsys)
    assert code == 0, err
    lines = [json.loads(line) for line in stdout.strip().splitlines()[-2:]]
    assert [r["inner_steps"] for r in lines] == [4, 0] and not any(r["heldout"] for r in lines)
    # the adapted policy batched with theta alone scores exactly as it does alone (the first call)
    from leafjax.evaluate import evaluate_runs_at_steps

    (adapted,), (alone,) = evaluate_runs_at_steps([tiny_run], (None, 0), episodes=12, log=lambda *_: None)
    assert adapted == out and alone["inner_steps"] == 0


@pytest.mark.slow
def test_runs_that_differ_in_training_length_evaluate_together(tiny_run, tmp_path):
    from leafjax.errors import ConfigError
    from leafjax.evaluate import evaluate_runs

    def copy(name, **changes):
        run = shutil.copytree(tiny_run, tmp_path / name)
        cfg = json.loads((run / "config.json").read_text())
        (run / "config.json").write_text(json.dumps({**cfg, **changes}))
        return run

    longer = copy("longer", iterations=600)  # the same checkpoint, a run planned longer
    first, again = evaluate_runs([tiny_run, longer], episodes=8, log=lambda *_: None)
    assert first["success_rate"] == again["success_rate"]
    assert first["checkpoint_iteration"] == again["checkpoint_iteration"] is not None
    with pytest.raises(ConfigError, match="must differ only in iterations and seed"):
        evaluate_runs([tiny_run, copy("other", entropy_coef=0.5)], episodes=8, log=lambda *_: None)


@pytest.mark.slow
def test_resume_continues_from_the_checkpoint(tiny_run, tiny_data_dir, capsys):
    code, stdout, err = run_in_process(train_cli.main, ["--preset", "tiny", "--run-dir", tiny_run, "--data-dir",
                                                        tiny_data_dir, "--iterations", "4", "--quiet"], capsys)
    assert code == 0, err
    assert "resuming" in stdout and "iteration 3" in stdout
    assert len((tiny_run / "metrics.csv").read_text().splitlines()) == 5


@pytest.mark.slow
def test_seeds_resumed_in_another_grouping_keep_their_own_wall_time(tiny_cfg, tmp_path):
    import dataclasses

    from leafjax.plots import read_metrics
    from leafjax.trainer import MetricsLog, train_seeds

    dirs = [tmp_path / "seed0", tmp_path / "seed1"]
    train_seeds(dataclasses.replace(tiny_cfg, iterations=2), [0, 1], dirs, quiet=True)
    log = MetricsLog(dirs[1] / "metrics.csv", resume_step=2)
    for row in log.rows:  # as if seed 1 had trained 1000 s longer, in another call
        row["wall_time"] = float(row["wall_time"]) + 1000
    log.flush()
    train_seeds(dataclasses.replace(tiny_cfg, iterations=3), [1, 0], dirs[::-1], quiet=True)
    for d, offset in zip(dirs, (0, 1000)):
        m = read_metrics(d / "metrics.csv")
        assert m["wall_time"][2] - m["wall_time"][1] == pytest.approx(m["iteration_s"][2], abs=0.05)  # 6 digits
        assert offset < m["wall_time"][1] < offset + 1000


@pytest.mark.slow
def test_bc_few_trains_in_eval(tmp_path, tiny_data_dir, capsys):
    run_dir = tmp_path / "bc"
    code, _, err = run_in_process(train_cli.main, ["--preset", "tiny", "--method", "bc-few", "--run-dir", run_dir,
                                                   "--data-dir", tiny_data_dir, "--quiet"], capsys)
    assert code == 0, err
    code, stdout, err = run_in_process(eval_cli.main, [run_dir, "--episodes", "6"], capsys)
    assert code == 0, err
    assert last_json(stdout)["method"] == "bc-few"


MAINS = {"train.py": train_cli.main, "eval.py": eval_cli.main, "-m leafjax.presets": presets.main}


@pytest.mark.parametrize(
    "args, says",
    [
        (["train.py", "--preset", "nope", "--run-dir", "x"], "valid: "),
        (["train.py", "--preset", "tiny", "--method", "nope", "--run-dir", "x"], "valid: "),
        (["train.py", "--preset", "tiny"], "--run-dir"),
        (["train.py", "--preset", "tiny", "--validation-fold", "4", "--run-dir", "x"], "--validation-fold"),
        (["eval.py", "/nonexistent/run"], "config.json"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, says, capsys):
    """(Each script's bad input through a real process: test_reliability's bad-demos cases.)"""
    code, _, err = run_in_process(MAINS[args[0]], args[1:], capsys)
    assert code == 2
    assert says in err
    assert len(error_lines(err)) == 1


@pytest.mark.slow
def test_eval_rejects_bad_fold_and_steps(tiny_run, capsys):
    for args, says in ((["--fold", "7"], "--fold"), (["--inner-steps", "9"], "inner-steps"),
                       (["--episodes", "0"], "episodes")):
        code, _, err = run_in_process(eval_cli.main, [tiny_run, *args], capsys)
        assert code == 2 and says in err, err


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


@pytest.mark.parametrize("command, argv", [("train.py", ["--help"]), ("eval.py", ["--help"]),
                                           ("-m leafjax.presets", [])])
def test_help_lists_presets_methods_families_and_flaws(command, argv, capsys):
    code, stdout, err = run_in_process(MAINS[command], argv, capsys)
    assert code == 0, err
    for says in ("point_nav-biased", "Table 1, point_nav", "leaf-metric", "bc-few", "reacher", "door",
                 "truncated", "gesture"):
        assert says in stdout, says
