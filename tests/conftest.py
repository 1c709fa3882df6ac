import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# The suite is compile-bound on a CPU, so XLA compiles at backend optimisation level 0.
# `python -m bench.xla_level` (the tiny preset's trainer step, 2026-12-17, 2 cores): first call,
# trace and compile, 30.6 s against 33.1 s at the default level; then 0.119 s a step against 0.042.
# In the suite (`pytest --durations`) the door checks (test_gripper's door family,
# test_shipped_door) took 273 s on two workers against 391 s in that morning's whole-suite run;
# test_gripper's mixed family, whose rollouts weigh more than their compile, ran slower (left so).
# The learning test, whose 26 iterations would run about 3 times as long, asks for the default
# level on its train step (compile_log.OPTIMISED).  Subprocesses inherit this.
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false --xla_backend_optimization_level=0")
# The CLIs turn on a persistent compilation cache under ~/.cache by default (leafjax.compile_cache):
# not from the tests, which use only the one scripts/test.sh names ($JAX_COMPILATION_CACHE_DIR wins).
os.environ.setdefault("LEAFJAX_CACHE_DIR", "off")

import dataclasses  # noqa: E402

import pytest  # noqa: E402

from leafjax.presets import get_preset  # noqa: E402


def shared_tmp(tmp_path_factory) -> Path:
    """A temporary folder that every pytest-xdist worker of this run sees (the workers' own
    base folders lie side by side in it), this process's base folder without workers."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session")
def tiny_data_dir(tmp_path_factory) -> Path:
    """The data folder holding the CI preset's dataset, recorded once for the whole run (the first
    worker to take the lock records it, the others wait for it), then read by every test and CLI
    run of the tiny preset.  Tests that damage demos work on copies of it."""
    import fcntl

    from leafjax.dataset import ensure_dataset
    from tasks.registry import make

    cfg = get_preset("tiny")
    root = shared_tmp(tmp_path_factory)
    data_dir = root / "tiny-data"
    with open(root / "tiny-data.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        ensure_dataset(make(cfg.data.family), cfg.data, data_dir)
    return data_dir


@pytest.fixture(scope="session")
def tiny_cfg(tiny_data_dir):
    """The CI preset with its (shared, already recorded) dataset."""
    return dataclasses.replace(get_preset("tiny"), data_dir=str(tiny_data_dir))


@pytest.fixture(scope="session")
def biased_demos_100(tmp_path_factory):
    """A dataset of 100 point_nav tasks (20 per fold) with the shipped checkpoints' flaw: demos biased
    by 10 cm, dataset seed 0 (so the same bias direction)."""
    from leafjax.config import DataConfig
    from leafjax.dataset import ensure_dataset
    from tasks.registry import make

    return ensure_dataset(make("point_nav"), DataConfig(flaw="biased", bias=0.10, n_tasks=100),
                          tmp_path_factory.mktemp("biased100"))
