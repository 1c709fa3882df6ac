"""Dataset recording speed: tasks/s of the one-call recorder (``leafjax.demos.recorder``), per preset.

    python -m bench.recording [--presets point_nav-biased door-gesture] [--tasks N] [--repeats 3]

For each preset's dataset (``--tasks`` tasks, default the preset's), the recorder's jitted call is
traced and lowered, compiled, then called ``--repeats`` times (``block_until_ready``); each is timed
apart.  ``tasks_per_s`` is the tasks over the median call, ``cold_tasks_per_s`` over the whole first
use (trace, lower, compile and one call: what a run that records its dataset pays).
``--against-chunked`` also records each dataset the way it was recorded before issue 63 (a jitted
call per 100 tasks, :func:`chunked_recording`): its cold tasks/s, and whether the arrays are the
same bit for bit on this card.  Writes ``bench/results/recording.json`` after every row.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import jax
import numpy as np

from bench.common import Results, device_name, print_table
from leafjax import demos, progress
from leafjax.presets import get_preset
from tasks.registry import make

COLUMNS = [("preset", "preset", ""), ("tasks", "tasks", "d"), ("lower_s", "trace+lower s", ".2f"),
           ("compile_s", "compile s", ".2f"), ("record_s", "record s", ".3f"), ("tasks_per_s", "tasks/s", ".0f"),
           ("cold_tasks_per_s", "cold tasks/s", ".0f"), ("chunked_cold_tasks_per_s", "old cold tasks/s", ".0f"),
           ("bit_identical", "same bits", "")]


def seconds(fn, *args):
    """(seconds of ``fn(*args)`` until its output is ready, the output)."""
    t = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    return time.perf_counter() - t, out


OLD_CHUNK = 100  # tasks per jitted call of the recorder before issue 63


def chunked_recording(family, cfg, chunk: int = OLD_CHUNK):
    """The recorder before issue 63, the baseline: inputs drawn op by op, then ``jit(vmap(one task's
    demos))`` over chunks of ``chunk`` tasks (the last padded), each a call.  (tasks, Demos [N, K + 1, ...],
    success [N, K + 1]) as numpy arrays."""
    tasks, flaws, keys = demos.recording_inputs(family, cfg, jax.random.PRNGKey(cfg.seed),
                                                demos.dataset_bias(cfg, family.goal_dim))
    record = jax.jit(jax.vmap(demos.task_recorder(family, cfg)))
    recorded = progress.map_chunks(lambda idx: record(*jax.tree.map(lambda x: x[idx], (tasks, flaws, keys))),
                                   cfg.n_tasks, chunk, desc="recording in chunks (the old way)", unit="task")
    return (jax.device_get(tasks), *recorded)


def same_arrays(a, b) -> bool:
    """Whether two pytrees hold the same arrays, bit for bit."""
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


def against_chunked(family, cfg, recorded) -> dict:
    """The old recorder's time on the same dataset (its first use: a compile and every chunk's call), and
    whether it recorded the same arrays as the one call did (``recorded``)."""
    t, old = seconds(chunked_recording, family, cfg)
    return {"chunked_cold_s": t, "chunked_cold_tasks_per_s": cfg.n_tasks / t, "bit_identical": same_arrays(recorded, old)}


def measure(preset: str, n_tasks: int | None, repeats: int, check: bool) -> dict:
    """One preset's row: the recorder's lowering, compile and call times for its dataset."""
    cfg = get_preset(preset).data
    cfg = dataclasses.replace(cfg, n_tasks=n_tasks or cfg.n_tasks)
    family = make(cfg.family)
    demos.check_recording(family, cfg)
    args = (jax.random.PRNGKey(cfg.seed), demos.dataset_bias(cfg, family.goal_dim))
    lower_s, lowered = seconds(demos.recorder(family, cfg).lower, *args)
    compile_s, compiled = seconds(lowered.compile)
    timed = [seconds(compiled, *args) for _ in range(repeats)]
    calls = [t for t, _ in timed]
    record_s = statistics.median(calls)
    demos_per_task = cfg.n_demos + 1  # the held-out perfect demo rides along
    old = against_chunked(family, cfg, timed[0][1]) if check else {}
    return {**old, "preset": preset, "family": cfg.family, "flaw": cfg.flaw, "tasks": cfg.n_tasks,
            "demos_per_task": demos_per_task, "horizon": family.horizon, "lower_s": lower_s, "compile_s": compile_s,
            "first_call_s": calls[0], "record_s": record_s, "tasks_per_s": cfg.n_tasks / record_s,
            "env_steps_per_s": cfg.n_tasks * demos_per_task * family.horizon / record_s,
            "cold_tasks_per_s": cfg.n_tasks / (lower_s + compile_s + calls[0]), "record_batch": demos.RECORD_BATCH}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--presets", nargs="+", default=["point_nav-biased", "door-gesture"])
    p.add_argument("--tasks", type=int, help="tasks per dataset (default: each preset's)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--against-chunked", action="store_true",
                   help=f"also record each dataset the old way ({OLD_CHUNK} tasks a call): its time and whether the "
                        "arrays are the same bit for bit")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/recording.json)")
    args = p.parse_args(argv)
    results = Results("recording", args.out, presets=args.presets)
    print(f"device {device_name()}", flush=True)
    for preset in args.presets:
        results.add(measure(preset, args.tasks, args.repeats, args.against_chunked))
        row = results.rows[-1]
        print(f"  {preset}: {row['tasks_per_s']:.0f} tasks/s"
              + (f"; the old way {row['chunked_cold_tasks_per_s']:.0f} tasks/s cold, bit-identical: "
                 f"{row['bit_identical']}" if args.against_chunked else ""), flush=True)
    print_table(results.rows, COLUMNS)
    print("wrote", results.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
