"""A run compiles its train step once, and an evaluation its episodes once, however many iterations
or chunks they take (a recompile per iteration would cost a compile's ~30 s each on a CPU)."""

import dataclasses

import pytest
from compile_log import CompileLog

from leafjax import evaluate
from leafjax.trainer import train


@pytest.fixture(scope="module")
def compile_counts(tiny_cfg, tmp_path_factory):
    """A 3-iteration tiny run, then the same run resumed to 5 iterations: (traces, compiles) of each's step."""
    run_dir = tmp_path_factory.mktemp("compile_once") / "run"
    counts = []
    for iterations in (3, 5):
        with CompileLog("train_step") as log:
            train(dataclasses.replace(tiny_cfg, iterations=iterations), run_dir, quiet=True)
        counts.append((log.traces, log.compiles))
    return run_dir, counts


@pytest.mark.slow
def test_the_train_step_compiles_once_per_run(compile_counts):
    _, (fresh, _) = compile_counts
    assert fresh == (1, 1)


@pytest.mark.slow
def test_a_resumed_run_compiles_its_step_once(compile_counts, capsys):
    run_dir, (_, resumed) = compile_counts
    assert resumed == (1, 1)
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir() if p.name.isdigit())[-1] == "5"


@pytest.mark.slow
def test_an_evaluation_compiles_once_over_its_chunks(compile_counts, monkeypatch):
    run_dir, _ = compile_counts
    monkeypatch.setattr(evaluate, "EVAL_CHUNK", 5)  # 12 episodes: 3 chunks, the last one padded
    evaluate._seeds_fn.cache_clear()  # an earlier test's evaluation of these shapes would hold the compile
    with CompileLog("run") as log:
        (result,) = evaluate.evaluate_runs([run_dir], episodes=12)
    assert result["episodes"] == 12
    assert (log.traces, log.compiles) == (1, 1)
