"""The dataset recorder: one jitted call per dataset, recording what the chunked recorder did bit for bit.

Until issue 63 a dataset was recorded in chunks of 100 tasks, one jitted call each, from tasks,
flaws and keys drawn eagerly; datasets' names, the shipped checkpoints and every published figure
rest on those bits, so the one-call recorder must give the same arrays.
"""

import dataclasses

import jax
import numpy as np
import pytest
from compile_log import CompileLog

from bench.recording import chunked_recording
from leafjax import demos
from leafjax.config import DataConfig
from tasks.registry import make


def assert_same(new, old):
    for path, a in jax.tree_util.tree_leaves_with_path(new):
        b = next(v for p, v in jax.tree_util.tree_leaves_with_path(old) if p == path)
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=jax.tree_util.keystr(path))


# (family, flaw, RECORD_BATCH): mixed draws a flaw per demo; door's has the gesture controller and per-task
# doors (a minute of compile a program on 2 cores, so door is checked at one batch); 1000: one vmap of all the
# tasks, 3: slices of 3 tasks scanned and a remainder
CASES = [("point_nav", "mixed", 1000), ("point_nav", "mixed", 3), ("door", "gesture", 1000)]


@pytest.mark.parametrize("family_name, flaw, batch", CASES)
def test_one_call_records_what_the_chunks_did(family_name, flaw, batch, monkeypatch):
    family = make(family_name)
    cfg = DataConfig(family=family_name, flaw=flaw, n_tasks=7, n_demos=2, seed=3)
    monkeypatch.setattr(demos, "RECORD_BATCH", batch)
    new = demos.generate(family, cfg)
    old_tasks, old_demos, old_success = chunked_recording(family, cfg, chunk=3)
    assert_same(new.task, old_tasks)
    assert_same(new.demos, jax.tree.map(lambda x: x[:, : cfg.n_demos], old_demos))
    assert_same(new.perfect, jax.tree.map(lambda x: x[:, cfg.n_demos], old_demos))
    np.testing.assert_array_equal(new.success, old_success[:, : cfg.n_demos])


def test_a_dataset_is_one_jitted_call(monkeypatch):
    """The recorder is built once, traced and compiled once and called once, however many tasks."""
    calls = []
    real = demos.recorder

    def counted(family, cfg):
        record = real(family, cfg)
        return lambda *args: calls.append(args) or record(*args)

    monkeypatch.setattr(demos, "recorder", counted)
    monkeypatch.setattr(demos, "RECORD_BATCH", 4)  # more tasks than one slice: still one call
    cfg = DataConfig(family="point_nav", flaw="biased", n_tasks=10, n_demos=2)
    with CompileLog("record_dataset") as log:
        ds = demos.generate(make("point_nav"), cfg)
    assert len(calls) == 1 and (log.traces, log.compiles) == (1, 1)
    assert ds.demos.obs.shape[:2] == (10, 2) and ds.perfect.obs.shape[0] == 10
    with CompileLog("record_dataset") as log:  # another seed and bias, the same shapes: the same program
        demos.generate(make("point_nav"), dataclasses.replace(cfg, seed=1, bias=0.05))
    assert len(calls) == 2 and (log.traces, log.compiles) == (0, 0)
