"""The trainer's step compiled at XLA backend optimisation level 0 against XLA's default (2).

    python -m bench.xla_level [--preset tiny] [--tasks N] [--envs N] [--n-meta N] [--repeats N]

The test suite compiles at level 0 (tests/conftest.py) because it is compile-bound on a CPU; this
measures the trade in one run: for each level a fresh process (jax reads XLA_FLAGS when it starts)
times the trainer's jitted step (``bench.common.time_train_step``: the first call, trace and
compile included, then the median of ``--repeats`` calls).  Writes ``bench/results/xla_level.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys

from bench.common import Results, add_config_args, config_from, demo_set, print_table, time_train_step

LEVELS = (0, 2)


def child(args) -> None:
    """In a process whose XLA_FLAGS set the level: one JSON line of the step's timings."""
    from leafjax.meta import Learner
    from tasks.registry import make

    cfg = config_from(args)
    print(json.dumps(time_train_step(Learner(cfg, make(cfg.data.family)), demo_set(cfg, cfg.tasks_per_batch),
                                     repeats=args.repeats)))


def at_level(level: int, argv: list[str]) -> dict:
    flags = f"{os.environ.get('XLA_FLAGS', '')} --xla_backend_optimization_level={level}"
    proc = subprocess.run([sys.executable, "-m", "bench.xla_level", "--child", *argv], capture_output=True, text=True,
                          env={**os.environ, "XLA_FLAGS": flags}, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"level {level}: {proc.stderr[-2000:]}")
    return {"level": level, **json.loads(proc.stdout.strip().splitlines()[-1])}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_args(p, default_preset="tiny")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    argv = sys.argv[1:] if argv is None else argv
    args = p.parse_args(argv)
    if args.child:
        return child(args)
    results = Results("xla_level", args.out, preset=args.preset, config=dataclasses.asdict(config_from(args)))
    for level in LEVELS:
        results.add(at_level(level, argv))
    base = results.rows[-1]
    rows = [{**r, "compile_ratio": r["compile_s"] / base["compile_s"], "step_ratio": r["step_s"] / base["step_s"]}
            for r in results.rows]
    print_table(rows, [("level", "level", "d"), ("compile_s", "first call s", ".1f"), ("step_s", "step s", ".3f"),
                       ("compile_ratio", "first/level 2", ".2f"), ("step_ratio", "step/level 2", ".2f")])
    results.meta["summary"] = rows
    print("wrote", results.write())


if __name__ == "__main__":
    main()
