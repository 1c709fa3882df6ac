"""Issue 8, reliability: what happens on SIGKILL, damaged checkpoints, NaN, bad demonstration files,
mismatched runs, and whether folds leak tasks or runs depend on anything but their seed and config.

One uninterrupted reference run of the tiny preset (``reference``) serves the kill, fallback, NaN
and determinism tests; each of those works on a copy of it or on a new run directory.  The CLIs
are run in-process through ``run_main`` (the exit-status contract without a JAX start per case)
except where a real process matters: the SIGKILLed runs and their restarts, and one bad-input
check per CLI.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from clitools import ROOT, error_lines, run_in_process, run_process
from compile_log import CompileLog

import eval as eval_cli
import train as train_cli
from leafjax import checkpoint, dataset, demos, health, trainer
from leafjax.config import Config, DataConfig
from leafjax.dataset import dataset_path
from leafjax.errors import ConfigError
from leafjax.meta import Learner
from leafjax.methods import METHODS
from leafjax.presets import get_preset
from leafjax.trainer import train_folds
from tasks.registry import FAMILIES, make

ITERATIONS, CHECKPOINT_EVERY = 8, 2  # checkpoints 2, 4, 6, 8 are written; the newest KEEP_CHECKPOINTS (3) are kept
SAME = {"theta": 0.0, "phi": 0.0, "alpha": 0.0, "state": 0.0}


# ---- helpers ---------------------------------------------------------------------------------
def train_args(run_dir, data_dir, *extra) -> list[str]:
    """The train.py command line of the reference config (leaf-metric, so that phi is not empty)."""
    return ["--preset", "tiny", "--method", "leaf-metric", "--run-dir", str(run_dir), "--data-dir", str(data_dir),
            "--iterations", str(ITERATIONS), "--checkpoint-every", str(CHECKPOINT_EVERY), "--quiet", *extra]


def cli(main, argv, capsys) -> tuple[int, str]:
    """Runs a CLI's ``main`` as its ``__main__`` does: (exit status, stderr)."""
    code, _, err = run_in_process(main, argv, capsys)
    return code, err


def latest_state(run_dir):
    """(TrainState, step) of a run's newest usable checkpoint."""
    cfg = checkpoint.read_config(run_dir)
    learner = Learner(cfg, make(cfg.data.family))
    return checkpoint.restore_latest(checkpoint.manager(run_dir), learner.init_state(cfg.seed))


def max_abs_diff(a, b) -> float:
    diffs = [np.max(np.abs(np.asarray(x, np.float64) - np.asarray(y, np.float64)), initial=0.0)
             for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)]
    return float(max(diffs, default=0.0))


def param_diffs(run_a, run_b) -> dict[str, float]:
    """Max |a - b| of theta, phi, alpha and of the whole state (optimiser, key, step) of two runs' last checkpoints."""
    (a, step_a), (b, step_b) = latest_state(run_a), latest_state(run_b)
    assert step_a == step_b == ITERATIONS
    parts = {name: max_abs_diff(getattr(a.params, name), getattr(b.params, name)) for name in ("theta", "phi", "alpha")}
    return {**parts, "state": max_abs_diff(a, b)}


def metric_rows(run_dir) -> list[dict]:
    """metrics.csv without its timing columns."""
    with (Path(run_dir) / "metrics.csv").open() as f:
        return [{k: v for k, v in row.items() if k not in trainer.TIMING_COLUMNS} for row in csv.DictReader(f)]


def snapshot(directory) -> dict[str, tuple[int, bytes]]:
    """Every file under ``directory``: (mtime in ns, contents)."""
    return {str(p.relative_to(directory)): (p.stat().st_mtime_ns, p.read_bytes())
            for p in sorted(Path(directory).rglob("*")) if p.is_file()}


def copy_run(run_dir, tmp_path) -> Path:
    dst = tmp_path / "run"
    shutil.copytree(run_dir, dst)
    return dst


@pytest.fixture(scope="module")
def tiny_dataset(tiny_cfg) -> Path:
    """The tiny preset's dataset, generated once."""
    return dataset_path(tiny_cfg, make(tiny_cfg.data.family))


@pytest.fixture(scope="module")
def data_dir(tiny_cfg, tiny_dataset) -> Path:
    return Path(tiny_cfg.data_dir)


@pytest.fixture(scope="module")
def reference(data_dir, tmp_path_factory):
    """An uninterrupted run of the reference config."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    assert train_cli.main(train_args(run_dir, data_dir)) == 0
    return run_dir


# ---- 1. exact resume after SIGKILL -----------------------------------------------------------
def kill_when(cmd: list[str], checkpoints: Path, name: str, delay: float) -> list[str]:
    """Starts ``cmd`` and SIGKILLs it ``delay`` s after ``checkpoints/name`` appears.

    Returns what ``checkpoints/`` held at the kill (the process is dead, so nothing changes after).
    """
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600
    try:
        while not (checkpoints / name).exists():
            assert proc.poll() is None, f"the run ended before {checkpoints / name} appeared"
            assert time.monotonic() < deadline, f"{checkpoints / name} never appeared"
            time.sleep(0.001)
        time.sleep(delay)
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait() == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return sorted(os.listdir(checkpoints))


KILLS = [
    # (what the kill interrupts, the checkpoints/ entry to wait for, seconds to wait after it appears)
    ("the write of the first checkpoint", "2.orbax-checkpoint-tmp", 0.0),
    ("iteration 3, between checkpoints 2 and 4", "2", 0.03),
    ("the write of checkpoint 4", "4.orbax-checkpoint-tmp", 0.0),
]


@pytest.mark.slow
def test_sigkilled_run_restarted_is_bit_identical(reference, data_dir, tmp_path, capsys):
    """One run SIGKILLed at three points, each time restarted with the same command (the restarts
    are what the later kills interrupt), ends where the uninterrupted run does.  The last restart,
    which runs to the end, is in-process (the same ``main`` with the same arguments): it traces
    and compiles its step once, so the restored state does not retrace it."""
    run_dir = tmp_path / "run"
    args = train_args(run_dir, data_dir)
    log = []
    for what, name, delay in KILLS:
        at_kill = kill_when([sys.executable, "train.py", *args], run_dir / "checkpoints", name, delay)
        log.append(f"SIGKILL during {what}: checkpoints/ held {at_kill}")
    capsys.readouterr()
    with CompileLog("train_step") as compiled:
        assert train_cli.main(args) == 0
    assert "resuming" in capsys.readouterr().out
    assert (compiled.traces, compiled.compiles) == (1, 1)
    assert jax.tree.leaves(latest_state(run_dir)[0].params.phi)  # the learned loss has parameters to compare
    diffs = param_diffs(reference, run_dir)
    with capsys.disabled():
        print("\n".join([*log, f"after the last restart: max |diff| to the uninterrupted run {diffs}"]))
    assert diffs == SAME
    assert metric_rows(run_dir) == metric_rows(reference)


# ---- 2. damaged checkpoints, KEEP_CHECKPOINTS -----------------------------------------------
def truncate_largest(step_dir: Path) -> Path:
    victim = max((p for p in step_dir.rglob("*") if p.is_file()), key=lambda p: p.stat().st_size)
    os.truncate(victim, victim.stat().st_size // 2)
    return victim


def delete_manifest(step_dir: Path) -> Path:
    victim = step_dir / "default" / "manifest.ocdbt"
    victim.unlink()
    return victim


@pytest.mark.slow
def test_keep_checkpoints_is_honoured(reference):
    steps = sorted(int(p.name) for p in (reference / "checkpoints").iterdir())
    keep = checkpoint.KEEP_CHECKPOINTS
    assert steps == [ITERATIONS - CHECKPOINT_EVERY * i for i in reversed(range(keep))] == [4, 6, 8]
    assert all(checkpoint.damage(reference / "checkpoints" / str(s)) is None for s in steps)


@pytest.mark.slow
@pytest.mark.parametrize("damage", [truncate_largest, delete_manifest])
def test_damaged_latest_checkpoint_falls_back(reference, data_dir, tmp_path, capsys, damage):
    run_dir = copy_run(reference, tmp_path)
    victim = damage(run_dir / "checkpoints" / "8").relative_to(run_dir / "checkpoints" / "8")
    skipped = f"skipping damaged checkpoint {run_dir / 'checkpoints' / '8'}: {victim}"

    with pytest.warns(UserWarning) as warned:
        code, err = cli(eval_cli.main, [run_dir, "--episodes", "2"], capsys)
    assert code == 0 and f"using checkpoint {run_dir / 'checkpoints' / '6'} (iteration 6)" in err
    assert any(str(w.message).startswith(skipped) for w in warned)

    with pytest.warns(UserWarning) as warned:
        assert train_cli.main(train_args(run_dir, data_dir)) == 0
    assert any(str(w.message).startswith(skipped) for w in warned)
    assert (run_dir / "checkpoints.skipped" / "8" / victim.parent).is_dir()  # set aside, not deleted
    assert sorted(os.listdir(run_dir / "checkpoints")) == ["4", "6", "8"]
    assert param_diffs(reference, run_dir) == SAME


# ---- 3. non-finite values --------------------------------------------------------------------
def test_nonfinite_flags_name_each_quantity():
    nan, inf = float("nan"), float("inf")
    flags = jax.jit(health.nonfinite_flags)(
        jnp.array([1.0, nan]), jnp.array([inf]), {"w": jnp.array([0.0, nan])}, {"w": jnp.zeros(2)}, {}
    )
    assert int(flags) == 0b00111
    assert health.describe(flags) == ["loss", "meta-gradient", "theta"]
    assert health.describe(health.nonfinite_flags(jnp.zeros(3), jnp.zeros(3), {}, {}, {"b": jnp.array(-inf)})) == ["phi"]
    assert health.nonfinite_report({"nonfinite": 0.0, "train_return": nan}) == ["train_return"]


def poison_theta(restore_seeds):
    """``trainer.restore_seeds`` whose restored states have a NaN in theta's first array."""

    def restore(learner, cfgs, run_dirs, mgrs):
        states, start = restore_seeds(learner, cfgs, run_dirs, mgrs)
        poison = lambda s: s.replace(params=s.params.replace(theta=jax.tree.map(
            lambda x: x.at[(0,) * x.ndim].set(jnp.nan), s.params.theta)))
        return [poison(s) for s in states], start

    return restore


@pytest.mark.slow
def test_nan_stops_the_run_and_keeps_the_last_checkpoint(reference, data_dir, tmp_path, capsys, monkeypatch):
    run_dir = copy_run(reference, tmp_path)
    monkeypatch.setattr(trainer, "restore_seeds", poison_theta(trainer.restore_seeds))
    code, err = cli(train_cli.main, train_args(run_dir, data_dir, "--iterations", "10"), capsys)
    assert code == 1 and len(error_lines(err)) == 1, err
    assert "non-finite loss, meta-gradient, theta" in err and "at iteration 9" in err, err
    assert "last checkpoint (iteration 8) is intact" in err
    assert sorted(os.listdir(run_dir / "checkpoints")) == ["4", "6", "8"]
    assert checkpoint.damage(run_dir / "checkpoints" / "8") is None
    assert max_abs_diff(latest_state(run_dir)[0], latest_state(reference)[0]) == 0.0
    last = metric_rows(run_dir)[-1]
    assert last["iteration"] == "9" and "theta" in health.describe(float(last["nonfinite"]))


# ---- 4. bad demonstration files --------------------------------------------------------------
def rewrite(fold: int, **changes):
    """A damage that rewrites ``fold_{fold}.npz`` with fields changed (a function of the old
    array) or removed (None)."""

    def damage(path: Path):
        file = path / f"fold_{fold}.npz"
        with np.load(file) as z:
            arrays = {k: z[k] for k in z.files}
        for k, change in changes.items():
            if change is None:
                del arrays[k]
            else:
                arrays[k] = change(arrays[k])
        np.savez(file, **arrays)

    return damage


def edit_metadata(**changes):
    def damage(path: Path):
        meta = json.loads((path / "metadata.json").read_text())
        (path / "metadata.json").write_text(json.dumps({**meta, **changes}))

    return damage


def at_one_element(value):
    return lambda x: np.where(np.arange(x.size).reshape(x.shape) == 3, value, x).astype(x.dtype)


def mask_gap(m):
    m = m.copy()
    m[..., 5] = False
    return m


EVERY_FOLD_FIELD = ("obs", "actions", "mask", "success", "task_id", "task.targets", "task.goal_idx",
                    "perfect.obs", "perfect.actions", "perfect.mask")
BAD_DEMOS = {
    # kind: (damage of a dataset folder, the field the error must name); fold 0 is a training fold
    "missing fold file": (lambda p: (p / "fold_0.npz").unlink(), "fold_0"),
    "missing dataset folder": (shutil.rmtree, "metadata.json"),
    "metadata not JSON": (lambda p: (p / "metadata.json").write_text("{"), "metadata.json"),
    "wrong schema version": (edit_metadata(schema_version=1), "schema_version"),
    "family mismatch": (edit_metadata(family="reacher"), "family"),
    "observation size mismatch": (edit_metadata(obs_size=14), "obs_size"),
    "missing field": (rewrite(0, **{"task.goal_idx": None}), "task.goal_idx"),
    "wrong shape": (rewrite(0, obs=lambda x: x[:, :, :-1]), "obs"),
    "wrong dtype": (rewrite(0, obs=lambda x: x.astype(np.int32)), "obs"),
    "NaN inside": (rewrite(0, actions=at_one_element(np.nan)), "actions"),
    "inf inside": (rewrite(0, obs=at_one_element(np.inf)), "obs"),
    "empty fold": (rewrite(0, **{k: (lambda x: x[:0]) for k in EVERY_FOLD_FIELD}), "obs"),
    "action dimension mismatch": (rewrite(0, actions=lambda x: x[..., :1]), "actions"),
    "truncated file": (lambda p: os.truncate(p / "fold_0.npz", 200), "fold_0"),
    "mask with a gap": (rewrite(0, mask=mask_gap), "mask"),
    "mask with no valid step": (rewrite(0, mask=lambda m: np.zeros_like(m)), "mask"),
    "success of the wrong shape": (rewrite(0, success=lambda s: s[:, :0]), "success"),
}


@pytest.fixture(scope="module")
def demo_run(tiny_dataset, tmp_path_factory):
    """A run trained on ``--demos PATH`` (a copy of the tiny dataset): (run dir, PATH, the pristine
    dataset, the train.py arguments)."""
    base = tmp_path_factory.mktemp("demo_run")
    demos_path, run_dir = base / "demos", base / "run"
    shutil.copytree(tiny_dataset, demos_path)
    argv = ["--preset", "tiny", "--run-dir", str(run_dir), "--demos", str(demos_path), "--iterations", "2", "--quiet"]
    assert train_cli.main(argv) == 0
    return run_dir, demos_path, tiny_dataset, argv


def damaged_demos(demo_run, damage) -> Path:
    """The run's ``--demos`` folder, fresh from the pristine copy, then damaged."""
    _, demos_path, pristine, _ = demo_run
    shutil.rmtree(demos_path, ignore_errors=True)
    shutil.copytree(pristine, demos_path)
    damage(demos_path)
    return demos_path


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(BAD_DEMOS))
def test_bad_demos_exit_2_naming_file_and_field(demo_run, kind, capsys):
    run_dir, *_, argv = demo_run
    damage, field = BAD_DEMOS[kind]
    before = snapshot(run_dir)
    path = damaged_demos(demo_run, damage)
    code, err = cli(train_cli.main, argv, capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert str(path) in err and f"field '{field}'" in err, err
    assert snapshot(run_dir) == before


@pytest.mark.slow
@pytest.mark.parametrize("script, fold", [("train.py", 0), ("eval.py", 4)])
def test_bad_demos_through_the_real_cli(demo_run, script, fold):
    run_dir, _, _, argv = demo_run
    before = snapshot(run_dir)
    path = damaged_demos(demo_run, rewrite(fold, actions=at_one_element(np.nan)))
    args = argv if script == "train.py" else [str(run_dir), "--demos", str(path), "--episodes", "2"]
    r = run_process(script, *args, timeout=600)
    assert r.returncode == 2, r.stderr
    assert error_lines(r.stderr) == [f"error: {path / f'fold_{fold}.npz'}: field 'actions': contains NaN or inf"]
    assert snapshot(run_dir) == before


# ---- 5. runs that do not match their task, demos or checkpoints; unknown names ---------------
MISMATCHED_DEMOS = {
    # demos that do not fit the run (eval reads the held-out fold 4)
    "another family's": (edit_metadata(family="reacher"), "family"),
    "another observation size (metadata)": (edit_metadata(obs_size=14), "obs_size"),
    "another observation size (arrays)": (rewrite(4, obs=lambda x: np.concatenate([x, x[..., :2]], -1)), "obs"),
}


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(MISMATCHED_DEMOS))
def test_eval_on_mismatched_demos_exits_2(demo_run, kind, capsys):
    run_dir = demo_run[0]
    damage, field = MISMATCHED_DEMOS[kind]
    path = damaged_demos(demo_run, damage)
    code, err = cli(eval_cli.main, [run_dir, "--demos", path, "--episodes", "2"], capsys)
    assert code == 2 and len(error_lines(err)) == 1 and f"field '{field}'" in err, err


def test_a_run_on_given_demos_does_not_claim_to_know_its_bias(demo_run):
    """Its config's data fields need not describe the demos it trained on, so bias_as_trained is null."""
    from leafjax.evaluate import evaluate_runs

    run_dir, demos_path, *_ = demo_run
    (result,) = evaluate_runs([run_dir], demos_path=damaged_demos(demo_run, lambda _: None), episodes=2,
                              log=lambda *_: None)
    assert result["bias_as_trained"] is None and result["demos"] == str(demos_path)


def edit_run_config(run_dir: Path, **changes) -> None:
    cfg = json.loads(checkpoint.config_path(run_dir).read_text())
    data = {**cfg["data"], **changes.pop("data", {})}
    checkpoint.config_path(run_dir).write_text(json.dumps({**cfg, **changes, "data": data}))


@pytest.mark.slow
def test_eval_on_a_run_whose_config_does_not_fit_its_checkpoints(reference, tmp_path, capsys):
    run_dir = copy_run(reference, tmp_path)
    edit_run_config(run_dir, data={"family": "reacher"})  # 14 observations; the checkpoints have 12
    code, err = cli(eval_cli.main, [run_dir, "--episodes", "2"], capsys)
    assert code == 2 and len(error_lines(err)) == 1, err
    assert "params.theta.mlp.params.Dense_0.kernel" in err and "(12, 16)" in err and "(14, 16)" in err
    assert "does not match its checkpoints" in err
    checkpoint.config_path(run_dir).write_text("{not json")
    code, err = cli(eval_cli.main, [run_dir], capsys)
    assert code == 2 and "config.json" in error_lines(err)[0]


@pytest.mark.parametrize(
    "flag, value, valid",
    [
        # unknown presets and methods: tests/test_cli.py::test_bad_input_exits_2_with_one_line
        ("--data.family", "nope", list(FAMILIES)),
        ("--data.flaw", "nope", ["perfect", "biased", "noisy", "truncated", "mixed"]),
        ("--data.flaw", "gesture", ["perfect", "biased", "noisy", "truncated", "mixed"]),  # point_nav has none
    ],
)
def test_unknown_names_list_the_valid_ones(tmp_path, capsys, flag, value, valid):
    run_dir = tmp_path / "run"
    code, err = cli(train_cli.main, ["--preset", "tiny", "--run-dir", run_dir, "--data-dir", tmp_path, flag, value],
                    capsys)
    assert code == 2 and len(error_lines(err)) == 1, err
    assert "valid: " in err and all(name in err for name in valid), err
    assert not run_dir.exists()


def test_eval_names_an_unknown_method_in_a_run(tmp_path, capsys):
    run_dir = tmp_path / "run"
    checkpoint.write_config(run_dir, get_preset("tiny"))
    edit_run_config(run_dir, method="nope")
    code, err = cli(eval_cli.main, [run_dir], capsys)
    assert code == 2 and "valid: " in err and all(name in err for name in METHODS), err


@pytest.mark.parametrize("flag", ["--checkpoint-every", "--iterations"])
def test_bookkeeping_counts_must_be_positive(tmp_path, capsys, flag):
    code, err = cli(train_cli.main, ["--preset", "tiny", "--run-dir", tmp_path / "run", flag, "0"], capsys)
    assert code == 2 and flag in err and not (tmp_path / "run").exists(), err


# ---- 6. fold leakage -------------------------------------------------------------------------
def record_without_physics(family, task, flaw, key, speed=1.0, gain=1.0):
    """``demos.record_demo`` minus the simulation: zero trajectories of the right shapes, masked as
    the flaw says.  Leakage is a property of task sampling and of the fold split, not of the
    trajectories, and simulating the gripper families costs minutes on a CPU."""
    horizon, obs, act = dataset.sizes(family)
    zeros = demos.Demos(obs=jnp.zeros((horizon, obs)), actions=jnp.zeros((horizon, act)), mask=jnp.ones(horizon, bool))
    return demos.truncate(zeros, flaw.steps_left), jnp.array(False)


def task_rows(demo_set: demos.DemoSet) -> set[tuple]:
    """Each task's whole parameter pytree as one row of numbers rounded to 1e-6."""
    n = demo_set.n_tasks
    flat = np.concatenate([np.asarray(x, np.float64).reshape(n, -1) for x in jax.tree.leaves(demo_set.task)], 1)
    return {tuple(row) for row in np.round(flat, 6)}


LEAKAGE_CASES = [(family, flaw) for family in FAMILIES for flaw in demos.family_flaws(make(family))]


@pytest.mark.parametrize("family_name, flaw", LEAKAGE_CASES)
def test_no_task_in_both_training_and_heldout_folds(family_name, flaw, tmp_path, monkeypatch):
    monkeypatch.setattr(demos, "record_demo", record_without_physics)
    family = make(family_name)
    cfg = Config(data=DataConfig(family=family_name, flaw=flaw, n_tasks=50, n_demos=1), data_dir=str(tmp_path))
    path = dataset_path(cfg, family)
    folds = [dataset.load_fold(path, k, family) for k in range(dataset.N_FOLDS)]
    assert sum(f.n_tasks for f in folds) == 50
    for heldout in range(dataset.N_FOLDS):
        training = dataset.concat([folds[k] for k in train_folds(cfg, heldout)])
        shared = task_rows(training) & task_rows(folds[heldout])
        assert not shared, f"{len(shared)} task(s) of held-out fold {heldout} are also in training folds"
    # a validation fold is kept out of training too, and may not be the held-out one
    held_out_both = dataclasses.replace(cfg, validation_fold=0)
    assert train_folds(held_out_both) == [1, 2, 3]
    assert not task_rows(dataset.concat([folds[k] for k in train_folds(held_out_both)])) & task_rows(folds[0])
    for bad in (4, 5, -1):
        with pytest.raises(ConfigError, match="--validation-fold"):
            train_folds(dataclasses.replace(cfg, validation_fold=bad))


# ---- 7. determinism --------------------------------------------------------------------------
@pytest.mark.slow
def test_same_seed_and_config_give_the_same_run(reference, data_dir, tmp_path):
    assert train_cli.main(train_args(tmp_path / "again", data_dir)) == 0
    assert metric_rows(tmp_path / "again") == metric_rows(reference)
    assert param_diffs(reference, tmp_path / "again") == SAME
    assert train_cli.main(train_args(tmp_path / "seed1", data_dir, "--seed", "1")) == 0
    assert metric_rows(tmp_path / "seed1") != metric_rows(reference)  # the comparison is not vacuous

