"""The task batch sharded over 4 CPU devices trains like one device, and compiles its step once.

jax reads XLA_FLAGS when it starts, so each run is a fresh process (tests/sharded_run.py): one with 4
devices, one with 1.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent

# One AdamW step moves a parameter by up to meta_lr = 0.01.  Sharding changes only the order of
# the cross-task sums (the first gradient agrees to ~1e-7); Adam's sign-like early steps then
# amplify that to ~5e-5 after 2 iterations.  A wrong reduction (e.g. a device's own tasks only)
# differs by a whole step, ~1e-2.
ATOL = 1e-4


def _run(tmp: Path, data_dir, devices: int) -> dict:
    flags = os.environ.get("XLA_FLAGS", "") + (f" --xla_force_host_platform_device_count={devices}" if devices > 1 else "")
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": flags,
           "PYTHONPATH": os.pathsep.join([str(HERE.parent), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, str(HERE / "sharded_run.py"), str(data_dir), str(tmp / f"run{devices}")],
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def sharded(tmp_path_factory, tiny_data_dir):
    tmp = tmp_path_factory.mktemp("sharded")
    return {"sharded": _run(tmp, tiny_data_dir, 4), "one_device": _run(tmp, tiny_data_dir, 1)}


def test_sharded_matches_one_device(sharded):
    four, one = sharded["sharded"], sharded["one_device"]
    assert four["devices"] == 4 and four["split_spec"] == "P('tasks',)" and one["devices"] == 1
    assert four["step"] == one["step"] == 2
    for k, v in one["first_row"].items():
        np.testing.assert_allclose(four["first_row"][k], v, rtol=1e-5, atol=1e-7, err_msg=k)
    with np.load(four["params"]) as a, np.load(one["params"]) as b:
        assert a.files == b.files and a.files
        diff = {k: float(np.abs(a[k] - b[k]).max()) for k in a.files}
    assert all(d < ATOL for d in diff.values()), diff


def test_trainer_loop_compiles_its_step_once(sharded):
    """No retrace after the first iteration, sharded and on one device, through trainer.train."""
    for run in ("sharded", "one_device"):
        assert (sharded[run]["traces"], sharded[run]["compiles"]) == (1, 1), sharded[run]


def test_indivisible_task_batch_is_a_clear_error(sharded):
    assert "tasks_per_batch=6 cannot be split over 4 devices" in sharded["sharded"]["indivisible"]
