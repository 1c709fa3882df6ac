"""The CLIs' persistent compilation cache: where it lives, how it is turned off, and that a second
process of the same run compiles nothing new."""

import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from clitools import ROOT

from leafjax import compile_cache

HOME = {"HOME": "/home/u"}


@pytest.mark.parametrize("environ, folder", [
    (HOME, "/home/u/.cache/leafjax/jax"),
    ({**HOME, "XDG_CACHE_HOME": "/xdg"}, "/xdg/leafjax/jax"),
    ({**HOME, "LEAFJAX_CACHE_DIR": "/c"}, "/c"),
    ({**HOME, "LEAFJAX_CACHE_DIR": "~/c"}, str(Path("~/c").expanduser())),
    ({**HOME, "LEAFJAX_CACHE_DIR": "off"}, None),
    ({**HOME, "LEAFJAX_CACHE_DIR": ""}, None),
    ({**HOME, "LEAFJAX_CACHE_DIR": "off", "JAX_COMPILATION_CACHE_DIR": "/j"}, "/j"),  # jax's own setting wins
])
def test_cache_dir_follows_the_environment(environ, folder):
    assert compile_cache.cache_dir(environ) == folder


def test_started_as_module_reads_the_m_flag():
    assert compile_cache.started_as_module("experiments", ["python", "-m", "experiments.table1", "--x"])
    assert not compile_cache.started_as_module("experiments", ["python", "-m", "bench.time_to_success"])
    assert not compile_cache.started_as_module("experiments", ["pytest", "experiments.table1"])


def cache_entries(folder) -> set[str]:
    return {p.name for p in folder.rglob("*") if p.is_file()}


def first_step_s(run_dir) -> float:
    """Seconds from the training loop's start to the end of its first iteration (its compile included)."""
    with (run_dir / "metrics.csv").open() as f:
        return float(next(csv.DictReader(f))["wall_time"])


@pytest.mark.slow
def test_a_second_train_process_compiles_nothing(tmp_path, tiny_data_dir):
    """Two fresh train.py processes of one config, one after the other: the first fills the cache, the
    second finds every program there (jax logs each hit and miss of the persistent cache)."""
    folder = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items()
           if k not in (compile_cache.JAX_ENV, compile_cache.MIN_TIME_ENV)}  # scripts/test.sh sets them
    env.update(LEAFJAX_CACHE_DIR=str(folder), JAX_DEBUG_LOG_MODULES="jax._src.compiler")
    walls, steps, entries = [], [], []
    for i in range(2):
        t = time.perf_counter()
        # not run_process: it merges os.environ back in, and with it the two settings removed above
        r = subprocess.run([sys.executable, "train.py", "--preset", "tiny", "--iterations", "1", "--run-dir",
                            str(tmp_path / f"run{i}"), "--data-dir", str(tiny_data_dir), "--quiet"],
                           cwd=ROOT, capture_output=True, text=True, timeout=900, env=env)
        walls.append(time.perf_counter() - t)
        assert r.returncode == 0, r.stderr[-3000:]
        steps.append(first_step_s(tmp_path / f"run{i}"))
        entries.append(cache_entries(folder))
        if i == 0:
            assert "PERSISTENT COMPILATION CACHE MISS for 'jit_train_step'" in r.stderr
    print(f"process wall {walls[0]:.1f} s then {walls[1]:.1f} s; first step {steps[0]:.1f} s then {steps[1]:.1f} s")
    assert entries[0], "the first run wrote no cache entry"
    assert entries[1] == entries[0], "the second run compiled programs the first had not"
    assert "Persistent compilation cache hit for 'jit_train_step'" in r.stderr
    assert "PERSISTENT COMPILATION CACHE MISS" not in r.stderr
