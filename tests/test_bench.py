"""The benchmarks' bookkeeping: fits, efficiencies, tables, partial JSON, a missing preset.

The timed runs themselves need minutes of CPU even at the tiny preset, so they are run by hand
(`python -m bench.meta_split --preset tiny --repeats 2`, see bench/RESULTS.md), not here.
"""

import json
import subprocess
import time
import types
from typing import NamedTuple

import jax.numpy as jnp
import pytest

from bench import multi_gpu, scaling, time_to_success
from bench.common import Results, print_table


def test_n_meta_fit_recovers_a_line():
    rows = [{"n_meta": n, "step_ms": 3.0 + 0.5 * n} for n in (1, 5, 20)] + [{"n_meta": 50, "skipped": "budget"}]
    fit = scaling.fit_per_update(rows)
    assert fit == pytest.approx({"fixed_ms": 3.0, "per_update_ms": 0.5})
    assert scaling.fit_per_update(rows[:1]) is None


def test_cost_per_task_is_relative_to_the_first_row():
    rows = [{"ms_per_task": 2.0}, {"ms_per_task": 1.0}, {"skipped": "budget"}]
    scaling.relative_cost_per_task(rows)
    assert [r.get("rel_cost_per_task") for r in rows] == [1.0, 0.5, None]


@pytest.mark.parametrize("mode, step_ms, tasks, efficiency", [
    ("weak", [10.0, 12.5], [16, 32], [1.0, 0.8]),  # twice the tasks in 1.25x the time
    ("strong", [10.0, 6.25], [32, 32], [1.0, 0.8]),  # 1.6x faster on 2 devices
])
def test_scaling_efficiency(mode, step_ms, tasks, efficiency):
    rows = [{"devices": d, "step_ms": t, "env_steps_per_s": n / t} for d, t, n in zip((1, 2), step_ms, tasks)]
    multi_gpu.add_efficiency(rows, mode)
    assert [r["efficiency"] for r in rows] == pytest.approx(efficiency)
    assert multi_gpu.skip_reason(64, 32).startswith("only")
    assert multi_gpu.batch_for(mode, 2, 16, 32) == tasks[1]


def test_results_are_written_after_every_row(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_gpu_deterministic_ops=true")  # recorded as the process has it
    out = tmp_path / "r.json"
    results = Results("x", out, preset="tiny")
    results.add({"a": 1.0})
    assert json.loads(out.read_text())["complete"] is False
    results.write()
    payload = json.loads(out.read_text())
    assert payload["complete"] and payload["rows"] == [{"a": 1.0}] and payload["preset"] == "tiny"
    assert payload["xla_flags"] == "--xla_gpu_deterministic_ops=true"
    print_table([{"a": 1.0}, {}], [("a", "a", ".1f")])
    assert capsys.readouterr().out.split() == ["a", "1.0", "-"]


def test_time_to_success_skips_a_missing_preset(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert time_to_success.main(["--preset", "no-such-preset", "--out", str(out)]) == 0
    assert "SKIPPED" in capsys.readouterr().out
    assert json.loads(out.read_text())["status"] == "preset missing"


def test_time_to_success_evaluates_during_training(tmp_path, capsys, tiny_data_dir):
    """The tiny preset end to end: a held-out evaluation after each iteration, an unreachable target."""
    out = tmp_path / "t.json"
    # --max-seconds far above the run's length: on a loaded CI machine the default (210 s) stopped it early
    args = ["--preset", "tiny", "--episodes", "4", "--eval-every", "1", "--target", "1.01", "--max-seconds", "3600",
            "--data-dir", str(tiny_data_dir), "--out", str(out)]
    assert time_to_success.main(args) == 0
    payload = json.loads(out.read_text())
    rows = payload["rows"]
    assert [r["iteration"] for r in rows] == [1, 2, 3]
    assert all(0.0 <= r["heldout_success"] <= 1.0 for r in rows)
    assert all(a["wall_s"] < b["wall_s"] for a, b in zip(rows, rows[1:]))
    assert "time_to_target_s" not in json.dumps(payload)  # never reached, so never claimed
    # the clock counts from the process's start: pytest's start-up and every test before this one
    assert 0 < payload["summary"]["startup_s"] < rows[0]["wall_s"]


def test_process_age_counts_from_the_process_start():
    child = subprocess.Popen(["sleep", "30"])
    try:
        time.sleep(1.0)
        assert 0.95 <= time_to_success.process_age_s(child.pid) <= 5.0
    finally:
        child.kill()
        child.wait()
    assert time_to_success.process_age_s(child.pid) == 0.0  # gone: no /proc entry


def test_time_to_success_row_config_is_the_tables():
    """--row takes the row's settings from the table that trains the preset."""
    from leafjax.presets import get_preset
    cfg = time_to_success.row_config("door-gesture", "leaf-l2", 5)
    assert (cfg.method, cfg.iterations, cfg.seed, cfg.warm_start) == ("leaf-l2", 5, 0, 0)
    assert cfg.data == get_preset("door-gesture").data
    with pytest.raises(SystemExit, match="has rows"):
        time_to_success.row_config("door-gesture", "no-such-row", 5)
    with pytest.raises(SystemExit, match="no table trains"):
        time_to_success.row_config("tiny", "leaf-critic", 5)
    cfg = time_to_success.row_config("pick-gesture", "leaf-critic", 5)  # pick's LeaF rows: the preset's warm start
    assert (cfg.method, cfg.warm_start) == ("leaf-critic", get_preset("pick-gesture").warm_start)


def test_time_to_success_counts_190_of_200_as_095(monkeypatch):
    # float32's mean of 190 ones and 10 zeros is 0.94999999 < 0.95; the rate must come from the count
    class Fold(NamedTuple):  # a pytree, as jit needs
        n_tasks: int
    flags = jnp.concatenate([jnp.ones(190), jnp.zeros(10)]).astype(jnp.float32)
    assert float(flags.mean()) < 0.95
    monkeypatch.setattr(time_to_success.evaluate, "episode_fn", lambda *a: lambda *b: flags)
    learner = types.SimpleNamespace(cfg=types.SimpleNamespace(seed=0, inner_steps=4))
    success = time_to_success.heldout_success_fn(learner, Fold(10), 200)
    assert success(None) == 0.95 and success(None) >= 0.95


def test_time_to_success_passes_its_other_flags_to_each_seed():
    argv = ["--preset", "tiny", "--seeds", "0", "1", "--episodes", "4", "--out=x.json", "--target", "1.01"]
    assert time_to_success.without_options(argv, {"--seeds", "--out"}) == [
        "--preset", "tiny", "--episodes", "4", "--target", "1.01"]


def bench_json(path) -> dict:
    """A benchmark's JSON, checked for what every one must say: the card, the date and the command."""
    payload = json.loads(path.read_text())
    assert payload["device_kind"] and payload["date"] and payload["command"]
    return payload


@pytest.mark.slow
def test_recording_bench_times_the_one_call(tmp_path):
    from bench import recording
    out = tmp_path / "r.json"
    assert recording.main(["--presets", "tiny", "--tasks", "6", "--repeats", "1", "--against-chunked", "--out", str(out)]) == 0
    (row,) = bench_json(out)["rows"]
    assert row["tasks"] == 6 and row["tasks_per_s"] > row["cold_tasks_per_s"] > 0 and row["bit_identical"]


@pytest.mark.slow
def test_env_throughput_reports_each_row_with_its_compile(tmp_path):
    from bench import env_throughput
    out = tmp_path / "e.json"
    args = ["--families", "point_nav", "--batches", "2", "4", "--steps", "2", "--repeats", "1", "--out", str(out)]
    assert env_throughput.main(args) == 0
    rows = bench_json(out)["rows"]
    assert [r["batch"] for r in rows] == [2, 4]
    assert all(r["compile_s"] > 0 and r["env_steps_per_s"] > 0 and r["finite"] for r in rows)


@pytest.mark.slow
def test_env_throughput_skips_a_compile_past_its_cap(tmp_path):
    from bench import env_throughput
    out = tmp_path / "e.json"
    args = ["--families", "point_nav", "--batches", "3", "--cap-s", "0", "--jobs", "1", "--out", str(out)]
    assert env_throughput.main(args) == 0  # (the reset's compile cannot finish in no time)
    (row,) = bench_json(out)["rows"]
    assert "skipped" in row and row["batch"] == 3


@pytest.mark.slow
def test_compile_time_bench_splits_the_first_call(tmp_path):
    from bench import compile_time
    out = tmp_path / "c.json"
    assert compile_time.main(["--presets", "tiny", "--repeats", "1", "--out", str(out)]) == 0
    (row,) = bench_json(out)["rows"]
    assert 0 < row["trace_s"] and 0 < row["compile_s"] < row["first_call_s"]


@pytest.mark.slow
def test_second_run_bench_finds_the_first_runs_programs(tmp_path):
    from bench import second_run
    out = tmp_path / "s.json"
    assert second_run.main(["--preset", "tiny", "--out", str(out)]) == 0
    cold, warm = bench_json(out)["rows"]
    assert cold["cache_misses"] > 0 and warm["cache_misses"] == 0 and warm["train_step_hit"]
    assert warm["cache_entries"] == cold["cache_entries"] and warm["first_step_s"] > 0
