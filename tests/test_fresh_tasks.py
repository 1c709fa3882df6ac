"""experiments.fresh_tasks records a run's dataset config anew with another seed: new tasks, same config."""

import dataclasses
import json

import jax
import numpy as np
import pytest

from experiments import fresh_tasks
from experiments.common import record_dataset
from leafjax import checkpoint
from leafjax.dataset import load_fold
from leafjax.presets import get_preset
from tasks.registry import make


def tiny_run(tmp_path):
    cfg = get_preset("tiny")
    cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, n_tasks=10), data_dir=str(tmp_path / "data"))
    checkpoint.write_config(tmp_path / "seed0", cfg)
    return tmp_path / "seed0", cfg


def test_fresh_dataset_is_the_runs_config_with_the_new_seed(tmp_path):
    run, cfg = tiny_run(tmp_path)
    path = fresh_tasks.fresh_dataset(run, data_seed=cfg.data.seed + 1)
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["data_config"] == {**dataclasses.asdict(cfg.data), "seed": cfg.data.seed + 1}
    family = make(cfg.data.family)
    own = record_dataset(cfg)
    assert own != path
    new_tasks, own_tasks = (jax.tree.leaves(load_fold(d, 4, family).task) for d in (path, own))
    assert not any(np.allclose(a, b) for a, b in zip(new_tasks, own_tasks)
               if np.issubdtype(a.dtype, np.floating))  # new positions, not the run's tasks
    kept = fresh_tasks.fresh_dataset(run, data_seed=cfg.data.seed + 1, keep_bias=True)
    meta = json.loads((kept / "metadata.json").read_text())
    assert meta["data_config"] == {**dataclasses.asdict(cfg.data), "seed": cfg.data.seed + 1, "bias_seed": cfg.data.seed}
    assert kept not in (path, own)
    with pytest.raises(SystemExit, match="is the seed"):
        fresh_tasks.fresh_dataset(run, data_seed=cfg.data.seed)
