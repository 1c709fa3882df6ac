import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false")

import dataclasses  # noqa: E402

import pytest  # noqa: E402

from leafjax.presets import get_preset  # noqa: E402


@pytest.fixture(scope="session")
def tiny_cfg(tmp_path_factory):
    """The CI preset with its dataset in a temporary folder."""
    cfg = get_preset("tiny")
    return dataclasses.replace(cfg, data_dir=str(tmp_path_factory.mktemp("data")))


@pytest.fixture(scope="session")
def biased_demos_100(tmp_path_factory):
    """A dataset of 100 point_nav tasks (20 per fold) with the shipped checkpoints' flaw: demos biased
    by 10 cm, dataset seed 0 (so the same bias direction)."""
    from leafjax.config import DataConfig
    from leafjax.demos import ensure_dataset
    from tasks.registry import make

    return ensure_dataset(make("point_nav"), DataConfig(flaw="biased", bias=0.10, n_tasks=100),
                          tmp_path_factory.mktemp("biased100"))
