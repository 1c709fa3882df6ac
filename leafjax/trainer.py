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
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from leafjax import checkpoint, demos, plots
from leafjax.config import Config
from leafjax.demos import N_FOLDS, DemoError
from leafjax.logs import TensorBoardLog
from leafjax.meta import Learner, select_region
from tasks.registry import make


def train_folds(cfg: Config) -> list[int]:
    return [k for k in range(N_FOLDS) if k != cfg.heldout_fold]


def dataset_path(cfg: Config, family, demos_path=None) -> Path:
    """``demos_path`` (a dataset folder given by the user), else the config's, generated on first use."""
    return Path(demos_path) if demos_path else demos.ensure_dataset(family, cfg.data, cfg.data_dir)


def training_set(learner: Learner, cfg: Config, demos_path=None) -> demos.DemoSet:
    """The training folds' tasks the method meta-trains on, checked for what it needs."""
    family = learner.family
    path = dataset_path(cfg, family, demos_path)
    train_set = select_region(demos.load_folds(path, train_folds(cfg), family), learner.method.region)
    if learner.method.kind == "meta-imitation" and not demos.has_perfect_demos(train_set):
        raise DemoError(f"{path}: field 'perfect.obs': meta-imitation needs perfect demos")
    return train_set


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


def stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def unstack(tree, n: int):
    return [jax.tree.map(lambda x, i=i: x[i], tree) for i in range(n)]


def restore_seeds(learner: Learner, cfgs: list[Config], mgrs):
    """Each seed's state at the newest step that every seed has (fresh states if none)."""
    fresh = [learner.init_state(c.seed) for c in cfgs]
    latest = [checkpoint.restore_latest(m, f)[1] for m, f in zip(mgrs, fresh)]
    if any(step is None for step in latest):
        return fresh, 0
    step = min(latest)
    return [checkpoint.restore_latest(m, f, max_step=step)[0] for m, f in zip(mgrs, fresh)], step


def train(cfg: Config, run_dir, quiet: bool = False, demos_path=None) -> dict:
    """Meta-trains ``cfg`` into ``run_dir``, resuming from its latest checkpoint; returns the last metrics.

    ``demos_path``: a dataset folder to train on instead of the config's generated one."""
    return train_seeds(cfg, [cfg.seed], [run_dir], quiet, demos_path)[0]


def train_seeds(cfg: Config, seeds: list[int], run_dirs: list, quiet: bool = False, demos_path=None) -> list[dict]:
    """Trains one config under several seeds at once (a vmapped seed axis), one run dir each."""
    cfgs = [dataclasses.replace(cfg, seed=s) for s in seeds]
    run_dirs = [Path(d) for d in run_dirs]
    family = make(cfg.data.family)
    learner = Learner(cfg, family)
    for c, d in zip(cfgs, run_dirs):
        checkpoint.write_config(d, c)
    dataset_path(cfg, family, demos_path)
    if not learner.method.meta_learned and learner.method.kind != "bc-many":
        if not quiet:
            print(f"{cfg.method} has no meta-training: eval.py trains it on each task's demos")
        return [{} for _ in seeds]
    train_set = training_set(learner, cfg, demos_path)
    mgrs = [checkpoint.manager(d, cfg.keep_checkpoints) for d in run_dirs]
    states, start = restore_seeds(learner, cfgs, mgrs)
    if start:  # said even with --quiet: a resumed run must never pass for a fresh one
        print(f"resuming {', '.join(map(str, run_dirs))} from iteration {start}")
    if learner.method.kind == "bc-many":
        if not start:
            fitted = jax.jit(jax.vmap(learner.make_bc_many(train_set)))(stack(states))
            for mgr, s in zip(mgrs, unstack(fitted, len(seeds))):
                checkpoint.save(mgr, s)
        return [{} for _ in seeds]
    logs = [MetricsLog(d / "metrics.csv", start) for d in run_dirs]
    boards = [TensorBoardLog(d, start) for d in run_dirs]
    train_step = jax.jit(jax.vmap(learner.make_train_step(train_set)), donate_argnums=0)
    state = stack(states)
    t0 = time.perf_counter() - logs[0].wall_time
    t_prev = time.perf_counter()
    metrics = [{} for _ in seeds]
    bar = tqdm(range(start, cfg.iterations), initial=start, total=cfg.iterations, disable=quiet,
               desc=f"{cfg.method} {cfg.data.family}-{cfg.data.flaw}", unit="it")
    for it in bar:
        keys = jax.vmap(jax.random.fold_in, (0, None))(state.key, it)
        state, batch_metrics = train_step(state, keys)
        host = jax.device_get(batch_metrics)
        metrics = [{k: float(v[i]) for k, v in host.items()} for i in range(len(seeds))]
        now = time.perf_counter()
        wall, iteration_s, t_prev = now - t0, now - t_prev, now
        for log, board, m in zip(logs, boards, metrics):
            row = {"iteration": it + 1, "wall_time": wall, "iteration_s": iteration_s, **m}
            log.append(row)
            board.append(row)
        bar.set_postfix(success=f"{np.mean([m['train_success'] for m in metrics]):.2f}")
        bad = sorted({k for m in metrics for k, v in m.items() if not np.isfinite(v)})
        if bad:
            for log, board in zip(logs, boards):
                log.flush()
                board.close()
            raise FloatingPointError(f"non-finite {', '.join(bad)} at iteration {it + 1}; last checkpoint kept")
        if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == cfg.iterations:
            for mgr, s in zip(mgrs, unstack(state, len(seeds))):
                checkpoint.save(mgr, s)
            for log, board in zip(logs, boards):
                log.flush()
                board.flush()
    for log, board, d in zip(logs, boards, run_dirs):
        log.flush()
        board.close()
        if log.rows:
            plots.learning_curve(d)
    for mgr in mgrs:
        mgr.close()
    return metrics
