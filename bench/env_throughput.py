"""Raw env throughput: ``jax.jit(jax.vmap(env.step))`` with random actions, per family and batch.

    python -m bench.env_throughput [--families point_nav door ...] [--batch 1024 4096 16384]

One env step is one control step (``n_frames`` physics steps).  Each (family, batch) is compiled
and warmed up, then ``--steps`` steps are timed ``--repeats`` times with
``jax.block_until_ready``; the median is reported.  Prints a table and writes JSON (device kind,
date, rows) to ``--out`` (default ``bench/results/env_throughput.json``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from tasks.registry import FAMILIES, UnknownName, check_name, make

DEFAULT_FAMILIES = ("point_nav", "reacher", "door", "pick", "mixed")


def measure(name: str, batch: int, steps: int, repeats: int, seed: int = 0) -> dict:
    """Env-steps/s of family ``name`` at ``batch`` envs (median over ``repeats`` timed runs)."""
    env = make(name)
    reset = jax.jit(jax.vmap(env.reset))
    step = jax.jit(jax.vmap(env.step))
    key_reset, key_act = jax.random.split(jax.random.PRNGKey(seed))
    state = reset(jax.random.split(key_reset, batch))
    # Random actions drawn ahead of time, so the timed loop is the step alone.
    actions = jax.random.uniform(key_act, (steps, batch, env.action_size), minval=-1.0, maxval=1.0)

    start = time.perf_counter()
    state = jax.block_until_ready(step(state, actions[0]))
    compile_s = time.perf_counter() - start
    for t in range(min(steps, 5)):  # warm-up
        state = step(state, actions[t])
    jax.block_until_ready(state)

    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for t in range(steps):
            state = step(state, actions[t])
        jax.block_until_ready(state)
        times.append(time.perf_counter() - start)
    median = statistics.median(times)
    finite = bool(jnp.all(jnp.isfinite(state.obs)))
    return {
        "family": name,
        "batch": batch,
        "n_frames": env.n_frames,
        "steps_timed": steps,
        "repeats": repeats,
        "median_s": median,
        "env_steps_per_s": batch * steps / median,
        "physics_steps_per_s": batch * steps * env.n_frames / median,
        "compile_s": compile_s,
        "finite": finite,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", nargs="+", default=None, help="default: all of " + " ".join(DEFAULT_FAMILIES))
    parser.add_argument("--batch", nargs="+", type=int, default=[1024, 4096, 16384])
    parser.add_argument("--steps", type=int, default=20, help="env steps per timed run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("bench/results/env_throughput.json"))
    args = parser.parse_args(argv)
    names = args.families or [n for n in DEFAULT_FAMILIES if n in FAMILIES]
    try:
        for name in names:
            check_name("task family", name, FAMILIES)
    except UnknownName as e:
        print(e, file=sys.stderr)
        return 2
    if min(args.batch) < 1 or args.steps < 1 or args.repeats < 1:
        print("--batch, --steps and --repeats must be >= 1", file=sys.stderr)
        return 2

    device = jax.devices()[0]
    rows = []
    print(f"{'family':>10} {'batch':>7} {'env-steps/s':>13} {'physics/s':>13} {'compile s':>10}")
    for name in names:
        for batch in args.batch:
            row = measure(name, batch, args.steps, args.repeats)
            rows.append(row)
            print(
                f"{name:>10} {batch:>7} {row['env_steps_per_s']:>13,.0f} {row['physics_steps_per_s']:>13,.0f}"
                f" {row['compile_s']:>10.1f}" + ("" if row["finite"] else "  NON-FINITE"),
                flush=True,
            )
    result = {
        "device_kind": device.device_kind,
        "platform": device.platform,
        "jax_version": jax.__version__,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
