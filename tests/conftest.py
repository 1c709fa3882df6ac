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
