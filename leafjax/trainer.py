"""The training driver: Python loops over iterations, logs and checkpoints; the step is jitted."""

from __future__ import annotations

import csv
import time
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from leafjax import checkpoint, demos
from leafjax.config import Config
from leafjax.demos import N_FOLDS
from leafjax.meta import Learner
from tasks.registry import make


def train_folds(cfg: Config) -> list[int]:
    return [k for k in range(N_FOLDS) if k != cfg.heldout_fold]


def dataset_path(cfg: Config, family) -> Path:
    return demos.ensure_dataset(family, cfg.data, cfg.data_dir)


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

    def flush(self) -> None:
        if not self.rows:
            return
        tmp = self.path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(self.rows[-1]))
            writer.writeheader()
            writer.writerows(self.rows)
        tmp.replace(self.path)


def train(cfg: Config, run_dir, quiet: bool = False) -> dict:
    """Meta-trains ``cfg`` into ``run_dir``, resuming from its latest checkpoint; returns the last metrics."""
    run_dir = Path(run_dir)
    family = make(cfg.data.family)
    learner = Learner(cfg, family)
    checkpoint.write_config(run_dir, cfg)
    path = dataset_path(cfg, family)
    if learner.method.kind != "leaf":
        if not quiet:
            print(f"{cfg.method} has no meta-training: eval.py trains it on each task's demos")
        return {}
    train_set = demos.load_folds(path, train_folds(cfg), family)
    mgr = checkpoint.manager(run_dir, cfg.keep_checkpoints)
    state = learner.init_state(cfg.seed)
    restored, step = checkpoint.restore_latest(mgr, state)
    if restored is not None:
        state = restored
        if not quiet:
            print(f"resuming {run_dir} from iteration {step}")
    start = int(state.step)
    log = MetricsLog(run_dir / "metrics.csv", start)
    train_step = jax.jit(learner.make_train_step(train_set), donate_argnums=0)
    t0 = time.perf_counter() - (float(log.rows[-1]["wall_time"]) if log.rows else 0.0)
    metrics = {}
    bar = tqdm(range(start, cfg.iterations), initial=start, total=cfg.iterations, disable=quiet,
               desc=f"{cfg.method} {cfg.data.family}-{cfg.data.flaw}", unit="it")
    for it in bar:
        state, metrics = train_step(state, jax.random.fold_in(state.key, it))
        metrics = {k: float(v) for k, v in jax.device_get(metrics).items()}
        log.append({"iteration": it + 1, "wall_time": time.perf_counter() - t0, **metrics})
        bar.set_postfix(success=f"{metrics['train_success']:.2f}", ret=f"{metrics['train_return']:.2f}")
        if not np.isfinite(list(metrics.values())).all():
            log.flush()
            bad = [k for k, v in metrics.items() if not np.isfinite(v)]
            raise FloatingPointError(f"non-finite {', '.join(bad)} at iteration {it + 1}; last checkpoint kept")
        if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == cfg.iterations:
            checkpoint.save(mgr, state)
            log.flush()
    log.flush()
    mgr.close()
    return metrics
