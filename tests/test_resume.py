"""A run stopped and restarted from its checkpoint ends bit-identical to an uninterrupted one."""

import csv
import dataclasses

import jax
import numpy as np
import pytest
from compile_log import CompileLog

from leafjax import checkpoint
from leafjax.meta import Learner
from leafjax.trainer import TIMING_COLUMNS, train
from tasks import make


def final_params(run_dir, cfg):
    learner = Learner(cfg, make(cfg.data.family))
    state, step = checkpoint.restore_latest(checkpoint.manager(run_dir, cfg.keep_checkpoints), learner.init_state(0))
    return state, step


@pytest.mark.slow
def test_resume_is_bit_identical(tiny_cfg, tmp_path):
    cfg = dataclasses.replace(tiny_cfg, iterations=4, checkpoint_every=1)
    train(cfg, tmp_path / "straight", quiet=True)
    train(dataclasses.replace(cfg, iterations=2), tmp_path / "stopped", quiet=True)
    with CompileLog("train_step") as log:
        train(cfg, tmp_path / "stopped", quiet=True)  # the same command again: resumes at 2
    assert (log.traces, log.compiles) == (1, 1)  # the restored state does not retrace the step
    a, step_a = final_params(tmp_path / "straight", cfg)
    b, step_b = final_params(tmp_path / "stopped", cfg)
    assert step_a == step_b == 4
    diffs = [float(np.max(np.abs(np.asarray(x) - np.asarray(y)))) for x, y in
             zip(jax.tree.leaves(a), jax.tree.leaves(b))]
    assert max(diffs) == 0.0
    def rows(run_dir):  # metrics.csv without its timing columns
        with (run_dir / "metrics.csv").open() as f:
            return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]

    assert rows(tmp_path / "straight") == rows(tmp_path / "stopped")
