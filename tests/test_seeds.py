"""The fresh-seed command (experiments/seeds.py): a preset's seeds trained alone, scored once."""

import dataclasses
import json

import pytest

from experiments import common, seeds
from leafjax import checkpoint
from leafjax.evaluate import evaluate_runs_at_steps
from leafjax.presets import get_preset


@pytest.fixture
def workdir(tmp_path, monkeypatch, tiny_data_dir):
    monkeypatch.chdir(tmp_path)  # the preset's data/ and results/ are relative
    (tmp_path / "data").symlink_to(tiny_data_dir)
    monkeypatch.setattr(common, "RESULTS", tmp_path / "results")
    return tmp_path


def test_verdict_holds_every_seed_to_the_bar():
    ok = {"seed": 1, "success_rate": 0.95, "control": {"success_rate": 0.40}}
    low = {"seed": 2, "success_rate": 0.945, "control": {"success_rate": 0.0}}
    lucky = {"seed": 3, "success_rate": 1.0, "control": {"success_rate": 0.405}}
    assert seeds.verdict("door-gesture", [ok])["passes"]  # the bars are inclusive
    v = seeds.verdict("door-gesture", [ok, low, lucky])
    assert v["seeds_below_bar"] == [2] and v["controls_above_bar"] == [3] and not v["passes"]
    assert seeds.verdict("reacher-biased", [low])["passes"]  # reacher's bar is 0.90


@pytest.mark.slow
def test_train_then_eval_writes_each_seed(workdir):
    argv = ["--preset", "tiny", "--seeds", "5", "6", "--episodes", "8", "--quiet"]
    assert seeds.main([*argv, "--stage", "train"]) == 0
    root = workdir / "results" / "runs" / "recipes" / "tiny"
    for s in (5, 6):  # the preset alone, only the seed changed
        assert checkpoint.read_config(root / f"seed{s}") == dataclasses.replace(get_preset("tiny"), seed=s)
    assert not (workdir / "results" / "seeds").exists()  # training alone scores nothing

    assert seeds.main([*argv, "--stage", "eval"]) == 0
    result = json.loads((workdir / "results" / "seeds" / "tiny.json").read_text())
    assert result["preset"] == "tiny" and result["fold"] == 4 and not result["validation"]
    assert result["train_folds"] == [0, 1, 2, 3] and result["train_wall_s"] > 0
    assert [s["seed"] for s in result["seeds"]] == [5, 6]
    adapted, control = evaluate_runs_at_steps([root / "seed5", root / "seed6"], [None, 0], episodes=8,
                                              log=lambda *_: None)
    for s, a, c in zip(result["seeds"], adapted, control):
        assert s["checkpoint_iteration"] == 3 and s["episodes"] == 8
        assert s["successes"] == a["successes"] and s["control"]["successes"] == c["successes"]
    assert result["passes"] == (not result["seeds_below_bar"] and not result["controls_above_bar"])
    assert "| tiny | 4 | 0.95 | 5: " in (workdir / "results" / "seeds" / "summary.md").read_text()


@pytest.mark.slow
def test_development_seeds_score_on_the_validation_fold(workdir):
    assert seeds.main(["--preset", "tiny", "--seeds", "0", "--validation-fold", "3", "--episodes", "4",
                       "--quiet"]) == 0
    result = json.loads((workdir / "results" / "seeds" / "validation" / "tiny.json").read_text())
    assert result["fold"] == 3 and result["validation"] and result["train_folds"] == [0, 1, 2]
    run = workdir / "results" / "runs" / "recipes" / "tiny-validation3" / "seed0"
    assert checkpoint.read_config(run).validation_fold == 3
    assert not (workdir / "results" / "seeds" / "tiny.json").exists()  # never mistaken for a held-out score


def test_a_run_dir_of_another_config_is_refused(workdir):
    run = workdir / "results" / "runs" / "recipes" / "tiny" / "seed0"
    checkpoint.write_config(run, dataclasses.replace(get_preset("tiny"), seed=0, iterations=7))
    with pytest.raises(SystemExit, match="iterations"):
        seeds.main(["--preset", "tiny", "--seeds", "0", "--stage", "train", "--quiet"])


@pytest.mark.slow
def test_a_baseline_row_of_the_preset_is_its_own_cell_without_a_bar(workdir):
    assert seeds.main(["--preset", "tiny", "--method", "bc-few", "--seeds", "1", "--episodes", "4", "--quiet"]) == 0
    result = json.loads((workdir / "results" / "seeds" / "tiny+bc-few.json").read_text())
    assert (result["preset"], result["method"], result["cell"]) == ("tiny", "bc-few", "tiny+bc-few")
    assert result["bar"] is None and result["passes"] is None  # the bar is the preset's method's
    run = workdir / "results" / "runs" / "recipes" / "tiny+bc-few" / "seed1"
    assert checkpoint.read_config(run) == dataclasses.replace(get_preset("tiny"), seed=1, method="bc-few")
    assert "| tiny+bc-few | 4 | - |" in (workdir / "results" / "seeds" / "summary.md").read_text()


def test_set_takes_each_fields_type_and_names_the_candidate():
    """--set VALUE parses as JSON into the field's type ('false' is False, a list a tuple), and the
    candidate's name keeps the whole value (0.003, not 003)."""
    from experiments.seeds import cell_name, seed_config, with_settings

    cfg = with_settings(seed_config("reacher-biased", 0, 3), ["data.n_tasks=4000", "first_order=false",
                                                                "meta_lr=0.003", "meta_lr_scales=[[1500, 0.5]]"])
    assert (cfg.data.n_tasks, cfg.first_order, cfg.meta_lr, cfg.meta_lr_scales) == (4000, False, 0.003, ((1500, 0.5),))
    assert cell_name("reacher-biased", None, ["data.n_tasks=4000", "meta_lr=0.003"]) == \
        "reacher-biased~n_tasks-4000~meta_lr-0.003"
