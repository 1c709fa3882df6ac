"""Run by ``tests/test_sharding.py`` in a fresh process, once with 4 CPU devices (XLA_FLAGS set before
jax starts) and once with one: the tiny preset trained 2 iterations by ``trainer.train``, its task
batch sharded over every device there is.  Prints one JSON line: the devices, iteration 1's metrics,
how often the run traced and compiled its train step, and where it saved theta, alpha and phi
(``OUT_DIR/params.npz``); with 4 devices also the sharding evidence and the indivisible batch's error.

    XLA_FLAGS=--xla_force_host_platform_device_count=4 python tests/sharded_run.py DATA_DIR OUT_DIR
"""

from __future__ import annotations

import csv
import dataclasses
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from compile_log import CompileLog

from leafjax import checkpoint, sharding
from leafjax.errors import ConfigError
from leafjax.meta import Learner
from leafjax.presets import get_preset
from leafjax.trainer import train
from tasks import make

N_DEVICES = 4


def split_output_spec() -> str:
    """The sharding ``task_constraint`` gives a [4 tasks, 3] array: evidence that it splits the task axis."""
    shard = sharding.task_constraint(sharding.task_mesh())
    out = jax.jit(lambda x: shard(x) * 2.0)(jnp.ones((N_DEVICES, 3)))
    return str(out.sharding.spec)


def indivisible_error(cfg) -> str:
    try:
        sharding.mesh_for(dataclasses.replace(cfg, tasks_per_batch=N_DEVICES + 2))
    except ConfigError as e:
        return str(e)
    return ""


def trained_params(cfg, run_dir: Path):
    with CompileLog("train_step") as log:
        train(cfg, run_dir, quiet=True)
    learner = Learner(cfg, make(cfg.data.family))
    mgr = checkpoint.manager(run_dir)
    state, step = checkpoint.restore_latest(mgr, learner.init_state(cfg.seed))
    mgr.close()
    return state.params, step, {"traces": log.traces, "compiles": log.compiles}


def first_row(run_dir: Path) -> dict:
    """Iteration 1's metrics (computed before any meta-update: the rollouts and the first loss)."""
    with (run_dir / "metrics.csv").open() as f:
        row = next(csv.DictReader(f))
    return {k: float(row[k]) for k in ("train_success", "train_return", "loss_first")}


def main(data_dir: str, out_dir: str) -> None:
    assert jax.device_count() in (1, N_DEVICES), jax.devices()
    cfg = dataclasses.replace(get_preset("tiny"), method="leaf-metric", iterations=2, checkpoint_every=2,
                              data_dir=data_dir)  # leaf-metric: phi is not empty
    result = {"devices": jax.device_count()}
    if jax.device_count() == N_DEVICES:
        result |= {"split_spec": split_output_spec(), "indivisible": indivisible_error(cfg)}
    run_dir = Path(out_dir)
    params, step, counts = trained_params(cfg, run_dir)
    np.savez(run_dir / "params.npz", **{f"{k}/{i}": np.asarray(leaf) for k in ("theta", "alpha", "phi")
                                        for i, leaf in enumerate(jax.tree.leaves(getattr(params, k)))})
    result |= {"step": step, **counts, "first_row": first_row(run_dir), "params": str(run_dir / "params.npz")}
    print(json.dumps(result))


if __name__ == "__main__":
    main(*sys.argv[1:3])
