"""Raw env throughput: ``jax.jit(jax.vmap(env.step))`` with random actions, per family and batch.

    python -m bench.env_throughput [--families door pick mixed] [--batches 1024 4096 16384]
                                   [--jobs 2] [--cap-s 150] [--budget-s 480]

One env step is one control step (``n_frames`` physics steps).  Every env of a batch has its own
sampled task, so a family with per-task physics (``physics_model``: door and mixed move their doors)
steps a batch of models, as training does.  Each family compiles its reset once (at its largest
batch; smaller batches take a slice of its states) and its step once per batch, lazily: the
compiles run in the background ``--jobs`` at a time in the order they are needed (family by
family, batches ascending), and each (family, batch) is measured and printed as soon as its step
has compiled: warmed up, then ``--steps`` steps timed ``--repeats`` times with
``jax.block_until_ready``, the median reported.  Compiling and stepping are separate columns
(``compile_s`` is the step's compile wall time, under the other compiles' contention when
``--jobs`` > 1).  A compile not done within ``--cap-s`` of being waited for is reported as
skipped, and so is every row once ``--budget-s`` have passed, so that one call always returns
its rows.  Writes JSON (card, date, command line, rows) to ``--out`` (default
``bench/results/env_throughput_{platform}.json``) after every row.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import threading
import time
from concurrent.futures import Future, TimeoutError
from pathlib import Path

import jax
import jax.numpy as jnp

from bench.common import Budget, Results, device_name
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


def in_thread(slots: threading.Semaphore, fn, *args) -> Future:
    """``fn(*args)`` in a daemon thread once one of ``slots`` is free; its future.  Daemon: a compile
    still running when the benchmark is done must not keep the process alive."""
    future = Future()

    def run():
        with slots:
            try:
                future.set_result(fn(*args))
            except BaseException as e:  # noqa: BLE001  (handed to the waiting thread)
                future.set_exception(e)

    threading.Thread(target=run, daemon=True).start()
    return future


def start_compiles(names, batches, jobs: int):
    """Every family's reset (at the largest batch) and step (at each batch), compiling in the background
    ``jobs`` at a time in the order they are needed: ({name: future}, {(name, batch): future}) of
    (compiled, seconds)."""
    envs = {name: make(name) for name in names}  # built here: the registry's cache is not locked
    slots, resets, steps = threading.Semaphore(jobs), {}, {}
    for n in names:
        resets[n] = in_thread(slots, compile_reset, envs[n], max(batches))
        for b in sorted(batches):
            steps[n, b] = in_thread(slots, compile_step, envs[n], b)
    return resets, steps


def wait(future: Future, cap_s: float, budget: Budget):
    """The future's (compiled, seconds), or the reason it is not there within ``cap_s`` (or the budget)."""
    if budget.spent():
        return None, f"budget of {budget.seconds:.0f} s spent"
    try:
        return future.result(timeout=min(cap_s, max(1.0, budget.seconds - budget.elapsed))), None
    except TimeoutError:
        return None, f"compile not done after {cap_s:.0f} s (cap) or the budget"


def format_row(row: dict) -> str:
    if "skipped" in row:
        return f"{row['family']:>10} {row['batch']:>7}  skipped: {row['skipped']}"
    return (
        f"{row['family']:>10} {row['batch']:>7} {'yes' if row['per_task_physics'] else 'no':>9}"
        f" {row['env_steps_per_s']:>13,.0f} {row['physics_steps_per_s']:>13,.0f} {row['compile_s']:>10.1f}"
        + ("" if row["finite"] else "  NON-FINITE")
    )


def family_rows(name, batches, resets, steps, args, budget: Budget):
    """The rows of family ``name``, one per batch, each as soon as it is measured (or skipped)."""
    reset, why = wait(resets[name], args.cap_s, budget)
    states = None if reset is None else reset[0](jax.random.split(jax.random.PRNGKey(0), max(batches)))
    for batch in sorted(batches):
        step, why_step = (None, why and f"reset: {why}") if reset is None else wait(steps[name, batch], args.cap_s,
                                                                                    budget)
        if step is None:
            yield {"family": name, "batch": batch, "skipped": why_step}
            continue
        row = measure(name, batch, step[0], step[1], states, args.steps, args.repeats)
        yield {**row, "reset_compile_s": reset[1]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=list(DEFAULT_FAMILIES), help="registered family names")
    parser.add_argument("--batches", "--batch", nargs="+", type=int, default=list(DEFAULT_BATCHES))
    parser.add_argument("--steps", type=int, default=20, help="env steps per timed run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--jobs", type=int, default=2, help="compiles at a time (the next ones while one is measured)")
    parser.add_argument("--cap-s", type=float, default=150.0, help="longest wait for one compile")
    parser.add_argument("--budget-s", type=float, default=480.0, help="skip every row not measured by then")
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

    budget, device = Budget(args.budget_s), jax.devices()[0]
    out = args.out or Path("bench/results") / f"env_throughput_{device.platform}.json"
    results = Results("env_throughput", out, compile_jobs=args.jobs, cap_s=args.cap_s, budget_s=args.budget_s)
    print(f"device {device_name()}, jax {jax.__version__}; compiling {len(args.families) * (len(args.batches) + 1)}"
          f" functions, {args.jobs} at a time, each row printed as it is measured", flush=True)
    resets, steps = start_compiles(args.families, args.batches, args.jobs)
    print(f"{'family':>10} {'batch':>7} {'per-task':>9} {'env-steps/s':>13} {'physics/s':>13} {'compile s':>10}")
    for name in args.families:
        for row in family_rows(name, args.batches, resets, steps, args, budget):
            results.add(row)
            print(format_row(row), flush=True)
    results.meta["wall_s"] = budget.elapsed
    print(f"wrote {results.write()} ({budget.elapsed:.0f} s in all)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # a compile past its cap may still run in its thread: leave without waiting for it
