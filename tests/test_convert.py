"""Bring-your-own demonstrations: the converter's validation, and demos recorded by a controller
outside the project scoring like the project's own demos of the same flaw (docs/usage.md's worked example)."""

from pathlib import Path

import numpy as np
import pytest
from clitools import ROOT, error_lines, last_json, run_in_process, run_process

import eval as eval_cli
from leafjax import convert as convert_cli
from leafjax.convert import Spec, convert
from leafjax.dataset import N_FOLDS, load_fold
from leafjax.errors import DemoError
from leafjax.evaluate import wilson_interval
from tasks.registry import make

CHECKPOINT = ROOT / "checkpoints/point_nav-biased/seed100"


def episode(task_idx: int, t: int = 50, **overrides) -> dict:
    """A valid point_nav episode file's arrays; task ``task_idx`` has its own targets."""
    rng = np.random.default_rng(task_idx)
    arrays = {"obs": rng.normal(size=(t, 12)).astype(np.float32), "actions": np.zeros((t, 2), np.float32),
              "task.targets": np.full((2, 2), 0.01 * task_idx, np.float32), "task.goal_idx": np.int32(task_idx % 2)}
    arrays.update(overrides)
    return {k: v for k, v in arrays.items() if v is not None}


def write_episodes(folder: Path, episodes: list[dict]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for i, arrays in enumerate(episodes):
        np.savez(folder / f"ep{i:03d}.npz", **arrays)
    return folder


@pytest.fixture(scope="module")
def point_nav():
    return make("point_nav")


def test_converts_groups_by_task_pads_and_splits_folds(tmp_path, point_nav):
    eps = [episode(i // 2, t=50 if i % 2 else 30) for i in range(20)]  # 10 tasks x 2 demos, some 30 steps long
    meta = convert(write_episodes(tmp_path / "src", eps), tmp_path / "ds", point_nav, flaw="biased", quiet=True)
    assert (meta["n_tasks"], meta["n_demos"], meta["flaw"]) == (10, 2, "biased")
    fold = load_fold(tmp_path / "ds", 1, point_nav)  # tasks 1 and 6
    np.testing.assert_array_equal(fold.task_id, [1, 6])
    np.testing.assert_allclose(fold.task.targets[1], np.full((2, 2), 0.06))
    mask = np.asarray(fold.demos.mask)
    assert mask.shape == (2, 2, 50) and mask[:, 0, :30].all() and not mask[:, 0, 30:].any() and mask[:, 1].all()
    np.testing.assert_allclose(fold.demos.obs[0, 1], eps[3]["obs"])


@pytest.mark.parametrize(
    "bad, field",
    [
        ({"actions": None}, "actions"),
        ({"obs": np.zeros((50, 11), np.float32)}, "obs"),
        ({"obs": np.zeros((60, 12), np.float32)}, "obs"),
        ({"actions": np.full((50, 2), np.nan, np.float32)}, "actions"),
        ({"actions": np.full((50, 2), 1.5, np.float32)}, "actions"),
        ({"obs": np.zeros((50, 12), np.int64)}, "obs"),
        ({"mask": np.r_[np.ones(10, bool), np.zeros(5, bool), np.ones(35, bool)]}, "mask"),
        ({"task.targets": np.zeros((3, 2), np.float32)}, "task.targets"),
        ({"task.goal_idx": None}, "task.goal_idx"),
        ({"task.goal": np.zeros(2, np.float32)}, "task.goal"),
    ],
)
def test_a_bad_episode_names_its_file_and_field(tmp_path, point_nav, bad, field):
    eps = [episode(i) for i in range(6)]
    eps[3] = episode(3, **bad)
    with pytest.raises(DemoError, match=rf"ep003\.npz: field '{field}'"):
        convert(write_episodes(tmp_path / "src", eps), tmp_path / "ds", point_nav, quiet=True)
    assert not (tmp_path / "ds").exists()


def test_unequal_demos_per_task_and_too_few_tasks_are_refused(tmp_path, point_nav):
    with pytest.raises(DemoError, match=r"ep012\.npz: field 'task': this task has 1 episodes"):
        convert(write_episodes(tmp_path / "a", [episode(i // 2) for i in range(12)] + [episode(9)]),
                tmp_path / "ds", point_nav, quiet=True)
    with pytest.raises(DemoError, match=f"at least {N_FOLDS}"):
        convert(write_episodes(tmp_path / "b", [episode(i) for i in range(3)]), tmp_path / "ds", point_nav, quiet=True)


def test_spec_matches_the_family(point_nav):
    spec = Spec.of(point_nav)
    assert (spec.horizon, spec.obs_size, spec.action_size) == (50, 12, 2)
    assert {k: v.shape for k, v in spec.task.items()} == {"targets": (2, 2), "goal_idx": ()}


def test_the_command_exits_2_with_one_line(tmp_path):
    src = write_episodes(tmp_path / "src", [episode(i) for i in range(5)] + [episode(5, actions=None)])
    r = run_process("-m", "leafjax.convert", src, tmp_path / "ds", "--family", "point_nav")
    assert r.returncode == 2
    errors = error_lines(r.stderr)
    assert len(errors) == 1 and "ep005.npz: field 'actions': missing" in errors[0], r.stderr


@pytest.mark.slow
def test_own_controller_demos_score_like_the_projects(tmp_path, biased_demos_100, capsys):
    """docs/usage.md's worked example, small: 100 tasks (20 in the evaluated fold), 60 episodes each side,
    against the project's demos of the same flaw (10 cm, the checkpoint's bias direction)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("own_controller", ROOT / "examples/own_controller.py")
    own_controller = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(own_controller)
    own_controller.record(tmp_path / "episodes", 100, 4, [-0.0768, -0.0640], 1.0, seed=123)
    code, _, err = run_in_process(convert_cli.main, [tmp_path / "episodes", tmp_path / "mine", "--family", "point_nav",
                                                     "--flaw", "biased", "--quiet"], capsys)
    assert code == 0, err
    results = {}
    for name, path in (("mine", tmp_path / "mine"), ("ours", biased_demos_100)):
        code, stdout, err = run_in_process(eval_cli.main, [CHECKPOINT, "--demos", path, "--episodes", "60", "--quiet"],
                                           capsys)
        assert code == 0, err
        results[name] = last_json(stdout)
    mine, ours = results["mine"], results["ours"]
    assert mine["tasks"] == ours["tasks"] == 20 and mine["episodes"] == 60
    assert ours["bias_as_trained"] is True and mine["bias_as_trained"] is None  # converted demos record no config
    assert ours["success_rate"] >= 0.9  # the shipped checkpoint's known quality (0.99 at 200 episodes)
    lo_m, hi_m = wilson_interval(mine["successes"], 60)
    lo_o, hi_o = wilson_interval(ours["successes"], 60)
    assert lo_m <= hi_o and lo_o <= hi_m, (mine["success_rate"], ours["success_rate"])


def test_train_demos_uses_the_given_dataset_and_checks_its_family(tmp_path, biased_demos_100):
    import dataclasses

    from leafjax.meta import Learner
    from leafjax.presets import get_preset
    from leafjax.trainer import training_set

    cfg = dataclasses.replace(get_preset("tiny"), data_dir=str(tmp_path / "never"), demos=str(biased_demos_100))
    train_set = training_set(Learner(cfg, make("point_nav")), cfg)
    assert train_set.n_tasks == 80 and not (tmp_path / "never").exists()  # folds 0-3, nothing generated
    reacher_cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, family="reacher"))
    with pytest.raises(DemoError, match="field 'family': is 'point_nav', expected 'reacher'"):
        training_set(Learner(reacher_cfg, make("reacher")), reacher_cfg)
