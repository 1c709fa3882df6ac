"""The train step's compile time per preset, split into tracing, lowering and XLA's compile.

    python -m bench.compile_time [--presets point_nav-biased door-gesture] [--inner-steps 1 2 5]
                                 [--repeats 2] [--budget-s 400]

Each row builds the trainer's own jitted step (``bench.common.time_train_step``: seed-vmapped,
donated state, the demos an argument) on a training set of one task batch, recorded first and
not timed, and times its first call (trace, lower, compile and one step; the three stages apart,
from ``jax.monitoring``'s events) and the median of ``--repeats`` later steps.  ``--inner-steps``
also sweeps the number of inner steps (the length of the second-order graph) at each preset's
settings otherwise; the rollout's length is the family's horizon, in each row.  Rows not started
within ``--budget-s`` are skipped.  ``--xla-flags=,--xla_gpu_autotune_level=0`` runs every row under each
XLA_FLAGS setting (none, then autotuning off), each in a fresh process (what XLA's GPU autotuning costs the compile, and the step).  Writes ``bench/results/compile_time.json`` after every row.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.common import Budget, Results, demo_set, device_name, print_table, time_train_step, without_options
from leafjax.meta import Learner
from leafjax.presets import get_preset
from tasks.registry import make

COLUMNS = [("preset", "preset", ""), ("inner_steps", "inner", "d"), ("horizon", "horizon", "d"),
           ("first_call_s", "first call s", ".1f"), ("trace_s", "trace s", ".1f"), ("lower_s", "lower s", ".1f"),
           ("compile_s", "compile s", ".1f"), ("step_ms", "step ms", ".1f")]


def configs(presets: list[str], inner_steps: list[int] | None):
    """(preset, config) of every row: each preset as it is, then at each of ``inner_steps``."""
    for preset in presets:
        cfg = get_preset(preset)
        yield preset, cfg
        for k in inner_steps or ():
            if k != cfg.inner_steps:
                yield preset, dataclasses.replace(cfg, inner_steps=k)


def measure(preset: str, cfg, repeats: int) -> dict:
    family = make(cfg.data.family)
    t = time_train_step(Learner(cfg, family), demo_set(cfg, cfg.tasks_per_batch), repeats=repeats)
    return {"preset": preset, "family": family.name, "method": cfg.method, "inner_steps": cfg.inner_steps,
            "horizon": family.horizon, "tasks": cfg.tasks_per_batch, "envs_per_task": cfg.envs_per_task,
            "n_meta": cfg.n_meta, "first_call_s": t["compile_s"], **t["phases"], "step_ms": 1e3 * t["step_s"]}


def with_xla_flags(argv: list[str], flag_sets: list[str], out: Path | None) -> Results:
    """Every row under each of ``flag_sets`` (XLA_FLAGS, '' for none), each set in a fresh process of this
    bench (XLA reads its flags once per process) without a persistent compilation cache: one run, so the
    rows compare."""
    results = Results("compile_time", out, xla_flags=flag_sets)
    rest = [a for a in without_options(argv, {"--xla-flags", "--out"}) if not a.startswith("--xla-flags=")]
    for flags in flag_sets:
        env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
        env["XLA_FLAGS"] = " ".join(filter(None, [os.environ.get("XLA_FLAGS", ""), flags]))
        with tempfile.TemporaryDirectory() as tmp:
            part = Path(tmp) / "part.json"
            subprocess.run([sys.executable, "-m", "bench.compile_time", *rest, "--out", str(part)], env=env, check=True)
            for row in json.loads(part.read_text())["rows"]:
                results.add({**row, "xla_flags": flags})
    return results


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--presets", nargs="+", default=["point_nav-biased", "door-gesture"])
    p.add_argument("--inner-steps", type=int, nargs="+", help="also time each preset at these inner-step counts")
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--budget-s", type=float, default=400.0, help="start no new row after this many seconds")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/compile_time.json)")
    p.add_argument("--xla-flags", metavar="SETS", help="compare these comma-separated XLA_FLAGS settings (empty for "
                   "none), each in a fresh process, e.g. --xla-flags=,--xla_gpu_autotune_level=0")
    args = p.parse_args(argv)
    if args.xla_flags:
        results = with_xla_flags(argv, args.xla_flags.split(","), args.out)
        print_table(results.rows, [("xla_flags", "XLA_FLAGS", ""), *COLUMNS])
        print("wrote", results.write())
        return 0
    results, budget = Results("compile_time", args.out, presets=args.presets), Budget(args.budget_s)
    print(f"device {device_name()}", flush=True)
    for preset, cfg in configs(args.presets, args.inner_steps):
        if budget.spent():
            results.add({"preset": preset, "inner_steps": cfg.inner_steps, "skipped": f"budget of {args.budget_s:.0f} s"})
            continue
        results.add(measure(preset, cfg, args.repeats))
        row = results.rows[-1]
        print(f"  {preset} ({cfg.inner_steps} inner steps): first call {row['first_call_s']:.1f} s, XLA compile "
              f"{row['compile_s']:.1f} s", flush=True)
    print_table(results.rows, COLUMNS)
    print("wrote", results.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
