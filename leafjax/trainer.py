"""The training driver: Python loops over iterations, logs and checkpoints; the step is jitted.

Several seeds of one config train together as a vmapped leading axis of the state (one compile,
one call per iteration); each seed still has its own run directory, checkpoints and metrics.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

from leafjax import checkpoint, health, plots, progress, runlock, sharding
from leafjax.algorithms import algorithm
from leafjax.config import Config
from leafjax.dataset import HELDOUT_FOLD, N_FOLDS, dataset_path, has_perfect_demos, load_folds
from leafjax.errors import ConfigError, DemoError
from leafjax.logs import TensorBoardLog
from leafjax.meta import Learner, family_of, select_region
from leafjax.runs import run_config_changes
from leafjax.start import check_stage_dir, check_warm_start, initial_state, warm_start_config, warm_start_dir
from leafjax.types import DemoSet, stack, unstack


def train_folds(cfg: Config, heldout: int = HELDOUT_FOLD) -> list[int]:
    """The folds a run meta-trains on: all but the held-out one (``heldout``, ``HELDOUT_FOLD`` unless a
    test holds out another) and the validation one, if any."""
    if cfg.validation_fold is not None and (cfg.validation_fold == heldout
                                            or not 0 <= cfg.validation_fold < N_FOLDS):
        raise ConfigError(f"--validation-fold {cfg.validation_fold}: must be a fold 0..{N_FOLDS - 1} "
                          f"other than the held-out {heldout}")
    return [k for k in range(N_FOLDS) if k not in (heldout, cfg.validation_fold)]


def training_set(learner: Learner, cfg: Config) -> DemoSet:
    """The training folds' tasks the method meta-trains on, checked for what it needs."""
    family = learner.family
    path = dataset_path(cfg, family)
    train_set = select_region(load_folds(path, train_folds(cfg), family), learner.method.region)
    if algorithm(cfg.method).needs_perfect and not has_perfect_demos(train_set):
        raise DemoError(f"{path}: field 'perfect.obs': {cfg.method} needs perfect demos")
    return train_set


TIMING_COLUMNS = ("wall_time", "iteration_s")  # the metrics.csv columns that differ between identical runs


class MetricsLog:
    """``metrics.csv``, one row per iteration; rows past a resumed step are dropped."""

    def __init__(self, path: Path, resume_step: int):
        self.path = path
        self.rows = []
        if path.exists() and resume_step > 0:
            with path.open() as f:
                self.rows = [r for r in csv.DictReader(f) if int(r["iteration"]) <= resume_step]

    def append(self, row: dict) -> None:
        self.rows.append({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})

    @property
    def wall_time(self) -> float:
        return float(self.rows[-1]["wall_time"]) if self.rows else 0.0

    def flush(self) -> None:
        if not self.rows:
            return
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(self.rows[-1]))
            writer.writeheader()
            writer.writerows(self.rows)
        tmp.replace(self.path)


@jax.jit
def fold_in_seeds(keys: jax.Array, i) -> jax.Array:
    """Iteration ``i``'s key of every seed, ``[S] -> [S]``; jitted, as eager vmap(fold_in) costs ~1 ms
    of Python per iteration (0.01 ms jitted, 2-core CPU)."""
    return jax.vmap(jax.random.fold_in, (0, None))(keys, i)


def jit_train_step(learner: Learner, train_set: DemoSet, mesh=None):
    """``step(state, keys) -> (state, metrics)``: the method's train step (:mod:`leafjax.algorithms`),
    vmapped over seeds and jitted with its state donated; with a mesh, the task batch is sharded over
    it and everything else is replicated (:mod:`leafjax.sharding`).

    The training demos are an argument of the jitted function, not a closed-over constant, which
    jit would embed in the program (18.7 MB of HLO for point_nav's 800 training tasks; ~7 s of
    a ~34 s compile on 2 CPU cores).
    """
    one_seed = algorithm(learner.cfg.method).make_train_step(learner.cfg, learner.family,
                                                            sharding.task_constraint(mesh))

    def train_step(state, keys, data):
        return jax.vmap(one_seed, (0, 0, None))(state, keys, data)

    jitted = jax.jit(train_step, donate_argnums=0, **sharding.jit_kwargs(mesh))
    train_set = sharding.replicate(train_set, mesh)  # placed once, not copied at every call
    return lambda state, keys: jitted(state, keys, train_set)


def restore_seeds(learner: Learner, cfgs: list[Config], run_dirs: list[Path], mgrs):
    """Each seed's state at the newest step that every seed has (fresh states if none)."""
    fresh = [initial_state(learner, c, d) for c, d in zip(cfgs, run_dirs)]
    latest = [checkpoint.restore_latest(m, f) for m, f in zip(mgrs, fresh)]
    if any(step is None for _, step in latest):
        return fresh, 0
    start = min(step for _, step in latest)
    return [state if step == start else checkpoint.restore_latest(m, f, max_step=start)[0]
            for (state, step), m, f in zip(latest, mgrs, fresh)], start


def train(cfg: Config, run_dir, quiet: bool = False) -> dict:
    """Meta-trains ``cfg`` into ``run_dir``, resuming from its latest checkpoint; returns the last metrics.

    ``cfg.demos``: a dataset folder to train on instead of the config's generated one."""
    return train_seeds(cfg, [cfg.seed], [run_dir], quiet)[0]


def check_bookkeeping(cfg: Config) -> None:
    """Counts that must be positive (a zero ``checkpoint_every`` would divide by zero mid-run)."""
    for name in ("iterations", "checkpoint_every"):
        if getattr(cfg, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} {getattr(cfg, name)}: must be at least 1")


def train_checked(cfg: Config, run_dir, quiet: bool = False) -> dict:
    """What train.py does: :func:`train` once the config's counts and folds are checked and ``run_dir``
    is known to hold no run of another config."""
    check_bookkeeping(cfg)
    train_folds(cfg)  # a bad --validation-fold fails here, before any dataset is recorded
    diff = run_config_changes(run_dir, cfg)
    if diff:
        raise ConfigError(f"{run_dir} holds a run with a different config ({', '.join(diff)}); use a new --run-dir")
    return train(cfg, run_dir, quiet=quiet)


def train_seeds(cfg: Config, seeds: list[int], run_dirs: list, quiet: bool = False) -> list[dict]:
    """Trains one config under several seeds at once (a vmapped seed axis), one run dir each."""
    cfgs = [dataclasses.replace(cfg, seed=s) for s in seeds]
    run_dirs = [Path(d) for d in run_dirs]
    for d in run_dirs:  # every trainer (train.py, the experiments) comes through here
        if checkpoint.params_path(d).exists():
            raise ConfigError(f"{d} is a shipped run (parameters only, no optimiser state): it cannot be resumed; "
                              "train into a new --run-dir")
    check_warm_start(cfg)
    family = family_of(cfg)
    learner = Learner(cfg, family)
    train_set = training_set(learner, cfg)  # loaded and validated before anything is written
    if cfg.warm_start:
        train_warm_start(cfg, seeds, run_dirs, quiet)
    with runlock.locked(run_dirs):  # a second training of a dir in use stops here, before writing into it
        return train_locked(learner, train_set, cfgs, run_dirs, quiet)


def train_warm_start(cfg: Config, seeds: list[int], run_dirs: list[Path], quiet: bool) -> None:
    """The first stage of a warm-started run: meta-imitation into each run dir's ``warm_start/``
    (resumed; nothing to do once it has its iterations)."""
    stage = warm_start_config(cfg)
    stage_dirs = [warm_start_dir(d) for d in run_dirs]
    for c, d in zip(seeds, stage_dirs):
        check_stage_dir(d, dataclasses.replace(stage, seed=c))
    if not quiet:
        print(f"stage 1 of 2: {stage.method}, {stage.iterations} iterations, into {', '.join(map(str, stage_dirs))}")
    train_seeds(stage, seeds, stage_dirs, quiet)
    if not quiet:
        print(f"stage 2 of 2: {cfg.method} from it")


def train_locked(learner: Learner, train_set: DemoSet, cfgs: list[Config], run_dirs: list[Path],
                 quiet: bool) -> list[dict]:
    """:func:`train_seeds`' work once its run dirs are locked: ``cfgs`` are the seeds' configs, one per dir."""
    cfg = learner.cfg
    seeds = [c.seed for c in cfgs]
    for c, d in zip(cfgs, run_dirs):
        checkpoint.write_config(d, c)
    alg = algorithm(cfg.method)
    if not alg.trains:
        if not quiet:
            print(f"{cfg.method} has no meta-training: eval.py trains it on each task's demos")
        return [{} for _ in seeds]
    mgrs = [checkpoint.manager(d) for d in run_dirs]
    states, start = restore_seeds(learner, cfgs, run_dirs, mgrs)
    for mgr in mgrs:
        checkpoint.set_aside_newer(mgr, start)
    if start:  # said even with --quiet: a resumed run must never pass for a fresh one
        print(f"resuming {', '.join(map(str, run_dirs))} from iteration {start}")
    if not alg.meta_learned:  # fitted once, no iterations
        if not start:
            fitted = jax.jit(jax.vmap(alg.make_fit(learner, train_set)))(stack(states))
            for mgr, s in zip(mgrs, unstack(fitted, len(seeds))):
                checkpoint.save(mgr, s)
        return [{} for _ in seeds]
    logs = [MetricsLog(d / "metrics.csv", start) for d in run_dirs]
    walls_before = [log.wall_time for log in logs]
    mesh = sharding.mesh_for(cfg)
    train_step = jit_train_step(learner, train_set, mesh)
    state = sharding.replicate(stack(states), mesh)
    boards = [TensorBoardLog(d, start) for d in run_dirs]
    t_start = t_prev = time.perf_counter()  # each seed's wall time goes on from its own (seeds resumed in new groupings)
    metrics = [{} for _ in seeds]
    bar = progress.bar(range(start, cfg.iterations), initial=start, total=cfg.iterations, disable=quiet,
               desc=f"{cfg.method} {cfg.data.family}-{cfg.data.flaw}", unit="it")
    for it in bar:
        state, batch_metrics = train_step(state, fold_in_seeds(state.key, it))
        host = jax.device_get(batch_metrics)
        metrics = [{k: float(v[i]) for k, v in host.items()} for i in range(len(seeds))]
        now = time.perf_counter()
        iteration_s, t_prev = now - t_prev, now
        for log, board, m, wall in zip(logs, boards, metrics, walls_before):
            row = {"iteration": it + 1, "wall_time": wall + now - t_start, "iteration_s": iteration_s, **m}
            log.append(row)
            board.append(row)
        bar.set_postfix(success=f"{np.mean([m['train_success'] for m in metrics]):.2f}")
        bad = {d: health.nonfinite_report(m) for d, m in zip(run_dirs, metrics)}
        if any(bad.values()):
            for log, board in zip(logs, boards):
                log.flush()
                board.close()
            raise FloatingPointError(health.stop_message(bad, it + 1, checkpoint.latest_saved(mgrs[0])))
        if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == cfg.iterations:
            for log in logs:  # rows first: a kill between the two leaves rows past the checkpoint, dropped on resume
                log.flush()
            for mgr, s in zip(mgrs, unstack(state, len(seeds))):
                checkpoint.save(mgr, s)
            for board in boards:
                board.flush()
    for log, board, d in zip(logs, boards, run_dirs):
        log.flush()
        board.close()
        if log.rows:
            plots.learning_curve(d)
    for mgr in mgrs:
        mgr.close()
    return metrics
