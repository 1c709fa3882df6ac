"""Raw env throughput: ``jax.jit(jax.vmap(env.step))`` with random actions, per family and batch.

    python -m bench.env_throughput [--families door pick mixed] [--batches 1024 4096 16384]

One env step is one control step (``n_frames`` physics steps).  Every env of a batch has its own
sampled task, so a family with per-task physics (``physics_model``: door and mixed move their doors)
steps a batch of models, as training does.  Compiling dominates a run, so every (family, batch)
step, and each family's reset at its largest batch (smaller batches take a slice of its states),
is compiled ahead of time, ``--jobs`` at a time in threads (XLA compiles outside the GIL; the
rows' ``compile_s`` are then wall times under that contention).  Then each is warmed up and
``--steps`` steps are timed ``--repeats`` times with ``jax.block_until_ready``; the median is
reported.  Prints a table under the device's name and writes JSON (device, date, rows) to
``--out`` (default ``bench/results/env_throughput_{platform}.json``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jax
import jax.numpy as jnp

from bench.common import device_name
from tasks.base import TaskFamily
from tasks.registry import FAMILIES, UnknownName, check_name, make

DEFAULT_FAMILIES = ("point_nav", "reacher", "door", "pick", "mixed")
DEFAULT_BATCHES = (1024, 4096, 16384)
WARMUP_STEPS = 5


def _keys(batch: int) -> jax.ShapeDtypeStruct:
    return jax.eval_shape(lambda: jax.random.split(jax.random.PRNGKey(0), batch))


def compile_reset(env: TaskFamily, batch: int):
    """``jit(vmap(env.reset))`` compiled for ``batch`` keys, and its compile time (s)."""
    start = time.perf_counter()
    compiled = jax.jit(jax.vmap(env.reset)).lower(_keys(batch)).compile()
    return compiled, time.perf_counter() - start


def compile_step(env: TaskFamily, batch: int):
    """``jit(vmap(env.step))`` compiled for ``batch`` envs, and its compile time (s)."""
    start = time.perf_counter()
    state = jax.eval_shape(jax.vmap(env.reset), _keys(batch))
    action = jax.ShapeDtypeStruct((batch, env.action_size), jnp.float32)
    compiled = jax.jit(jax.vmap(env.step)).lower(state, action).compile()
    return compiled, time.perf_counter() - start


def has_per_task_physics(env: TaskFamily) -> bool:
    """Whether a task gets a model of its own rather than the family's shared one."""
    return env.physics_model(env.sample_task(jax.random.PRNGKey(0))) is not env.mjx_model


def time_steps(step, state, actions: jax.Array, repeats: int) -> tuple[float, object]:
    """Median seconds of ``len(actions)`` steps from ``state`` (after a warm-up), and the last state."""
    for t in range(min(len(actions), WARMUP_STEPS)):
        state = step(state, actions[t])
    jax.block_until_ready(state)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for action in actions:
            state = step(state, action)
        jax.block_until_ready(state)
        times.append(time.perf_counter() - start)
    return statistics.median(times), state


def measure(name: str, batch: int, step, compile_s: float, states, steps: int, repeats: int, seed: int = 0) -> dict:
    """One row: env-steps/s of family ``name`` at ``batch`` envs, from the first ``batch`` of ``states``."""
    env = make(name)
    state = jax.tree.map(lambda x: x[:batch], states)
    # Random actions drawn ahead of time, so the timed loop is the step alone.
    actions = jax.random.uniform(jax.random.PRNGKey(seed), (steps, batch, env.action_size), minval=-1.0, maxval=1.0)
    median, state = time_steps(step, state, actions, repeats)
    return {
        "family": name,
        "batch": batch,
        "per_task_physics": has_per_task_physics(env),
        "n_frames": env.n_frames,
        "steps_timed": steps,
        "repeats": repeats,
        "median_s": median,
        "env_steps_per_s": batch * steps / median,
        "physics_steps_per_s": batch * steps * env.n_frames / median,
        "compile_s": compile_s,
        "finite": bool(jnp.all(jnp.isfinite(state.obs))),
    }


def compile_all(names, batches, jobs: int):
    """Compiles every family's reset (at the largest batch) and step (at each batch) in ``jobs``
    threads: ({name: (reset, s)}, {(name, batch): (step, s)})."""
    envs = {name: make(name) for name in names}  # built here: the registry's cache is not locked
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        resets = {n: pool.submit(compile_reset, envs[n], max(batches)) for n in names}
        steps = {(n, b): pool.submit(compile_step, envs[n], b) for n in names for b in batches}
        return {k: f.result() for k, f in resets.items()}, {k: f.result() for k, f in steps.items()}


def format_row(row: dict) -> str:
    return (
        f"{row['family']:>10} {row['batch']:>7} {'yes' if row['per_task_physics'] else 'no':>9}"
        f" {row['env_steps_per_s']:>13,.0f} {row['physics_steps_per_s']:>13,.0f} {row['compile_s']:>10.1f}"
        + ("" if row["finite"] else "  NON-FINITE")
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=list(DEFAULT_FAMILIES), help="registered family names")
    parser.add_argument("--batches", "--batch", nargs="+", type=int, default=list(DEFAULT_BATCHES))
    parser.add_argument("--steps", type=int, default=20, help="env steps per timed run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=min(8, os.cpu_count() or 1), help="concurrent compiles")
    parser.add_argument("--out", type=Path, default=None, help="default bench/results/env_throughput_{platform}.json")
    args = parser.parse_args(argv)
    try:
        for name in args.families:
            check_name("task family", name, FAMILIES)
    except UnknownName as e:
        print(e, file=sys.stderr)
        return 2
    if min(args.batches) < 1 or args.steps < 1 or args.repeats < 1 or args.jobs < 1:
        print("--batches, --steps, --repeats and --jobs must be >= 1", file=sys.stderr)
        return 2

    start = time.perf_counter()
    device = jax.devices()[0]
    print(
        f"device {device_name()}, jax {jax.__version__}; compiling {len(args.families) * (len(args.batches) + 1)}"
        f" functions, {args.jobs} at a time",
        flush=True,
    )
    resets, steps = compile_all(args.families, args.batches, args.jobs)
    print(f"compiled in {time.perf_counter() - start:.0f} s", flush=True)
    print(f"{'family':>10} {'batch':>7} {'per-task':>9} {'env-steps/s':>13} {'physics/s':>13} {'compile s':>10}")
    rows = []
    for name in args.families:
        reset, _ = resets[name]
        states = reset(jax.random.split(jax.random.PRNGKey(0), max(args.batches)))
        for batch in args.batches:
            step, compile_s = steps[name, batch]
            rows.append(measure(name, batch, step, compile_s, states, args.steps, args.repeats))
            print(format_row(rows[-1]), flush=True)
    result = {
        "device": device_name(),
        "device_kind": device.device_kind,
        "platform": device.platform,
        "jax_version": jax.__version__,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "compile_jobs": args.jobs,
        "wall_s": time.perf_counter() - start,
        "rows": rows,
    }
    out = args.out or Path("bench/results") / f"env_throughput_{device.platform}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out} ({result['wall_s']:.0f} s in all)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
