"""A run directory in use is locked: a second train.py on it exits 2 naming the holder; a lock whose
process is gone is taken over with a warning (:mod:`leafjax.runlock`)."""

import csv
import os
import subprocess
import sys
import time

import pytest
from clitools import ROOT, error_lines, run_process

from leafjax import runlock

ITERATIONS = 30  # long enough that the first run is still training when the second one asks


def gone_pid() -> int:
    """The pid of a process that has ended (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_held_lock_refuses_a_second_holder_naming_the_pid(tmp_path):
    with runlock.locked([tmp_path / "run"]):
        # a second open file of the lock conflicts even within one process (flock is per open file)
        with pytest.raises(runlock.RunDirLocked, match=f"process {os.getpid()} is training into it"):
            runlock.acquire(tmp_path / "run")
        assert runlock.lock_path(tmp_path / "run").read_text() == f"{os.getpid()}\n"
    assert not runlock.lock_path(tmp_path / "run").exists()  # released at the end
    with runlock.locked([tmp_path / "run"]):  # and can be taken again
        pass


def test_the_lock_is_released_when_the_block_raises(tmp_path):
    with pytest.raises(KeyError), runlock.locked([tmp_path / "run"]):
        raise KeyError("a run that fails")
    runlock.release(tmp_path / "run", runlock.acquire(tmp_path / "run"))


def test_a_lock_whose_process_is_gone_is_taken_over_with_a_warning(tmp_path, capsys):
    stale = gone_pid()
    (tmp_path / "run").mkdir()
    runlock.lock_path(tmp_path / "run").write_text(f"{stale}\n")  # as a SIGKILLed run leaves it
    with runlock.locked([tmp_path / "run"]):
        assert runlock.lock_path(tmp_path / "run").read_text() == f"{os.getpid()}\n"
    err = capsys.readouterr().err
    assert f"taking over the lock of process {stale}, which is gone" in err and err.startswith("warning")


def wait_for(path, proc, timeout: float = 600) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert proc.poll() is None, f"the run ended before {path} appeared: {proc.communicate()}"
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.01)


@pytest.mark.slow
def test_a_second_training_of_a_run_dir_in_use_exits_2_naming_the_first(tmp_path, tiny_data_dir):
    from leafjax.checkpoint import read_config
    from leafjax.evaluate import learner_for
    from leafjax.runs import latest_state

    run_dir = tmp_path / "run"
    args = ["train.py", "--preset", "tiny", "--run-dir", run_dir, "--data-dir", tiny_data_dir, "--quiet",
            "--iterations", str(ITERATIONS)]
    # no persistent compile cache for the first run, so that it compiles (tens of seconds) while the second starts
    env = {**os.environ, "JAX_ENABLE_COMPILATION_CACHE": "false"}
    first = subprocess.Popen([sys.executable, *map(str, args)], cwd=ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    try:
        wait_for(runlock.lock_path(run_dir), first)
        second = run_process(*args)
        out, err = first.communicate(timeout=900)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second.returncode == 2, second.stderr
    (line,) = error_lines(second.stderr)
    assert f"process {first.pid} is training into it" in line and str(run_dir) in line
    assert first.returncode == 0, err
    rows = list(csv.DictReader((run_dir / "metrics.csv").open()))
    assert [int(r["iteration"]) for r in rows] == list(range(1, ITERATIONS + 1))
    cfg = read_config(run_dir)
    assert latest_state(learner_for(cfg), run_dir, cfg)[1] == ITERATIONS  # its last checkpoint restores
    assert not runlock.lock_path(run_dir).exists()
