"""Train-step time against the task batch and against n_meta, on one device.

    python -m bench.scaling [--preset point_nav-biased] [--sweep tasks n_meta]
                            [--task-values 16 32 64 128 256] [--n-meta-values 1 5 20 50]

Each row compiles the trainer's own jitted step for that config (compile time reported apart),
then takes the median of ``--repeats`` steps.  The task sweep keeps the preset's n_meta and
reports the cost per task relative to the smallest batch (1.0 = linear; below 1 the device is
not yet full, so a bigger batch is nearly free).  The n_meta sweep keeps the preset's task batch
and fits ``step = fixed + n_meta x per_update``.  Rows not started within ``--budget-s`` are
skipped, so one call stays within a device call.  Writes ``bench/results/scaling.json`` after
every row.  Multi-device scaling: ``bench.multi_gpu``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from bench.common import (
    Budget,
    Results,
    add_config_args,
    config_from,
    demo_set,
    device_name,
    env_steps,
    print_table,
    time_train_step,
)
from leafjax.meta import Learner
from tasks.registry import make

FIELDS = {"tasks": "tasks_per_batch", "n_meta": "n_meta"}
COLUMNS = [("sweep", "sweep", ""), ("value", "value", "d"), ("compile_s", "compile s", ".1f"),
           ("step_ms", "step ms", ".2f"), ("env_steps_per_s", "env-steps/s", ".3g"),
           ("ms_per_task", "ms/task", ".3f"), ("rel_cost_per_task", "rel cost/task", ".2f")]


def measure(cfg, family, train_set, repeats: int) -> dict:
    t = time_train_step(Learner(cfg, family), train_set, repeats=repeats)
    return {"tasks": cfg.tasks_per_batch, "n_meta": cfg.n_meta, "compile_s": t["compile_s"],
            "step_ms": 1e3 * t["step_s"], "env_steps_per_s": env_steps(cfg, family) / t["step_s"],
            "ms_per_task": 1e3 * t["step_s"] / cfg.tasks_per_batch}


def relative_cost_per_task(rows: list[dict]) -> None:
    """Each row's time per task over the first measured row's (1.0: the step grows linearly)."""
    done = [r for r in rows if "ms_per_task" in r]
    for r in done:
        r["rel_cost_per_task"] = r["ms_per_task"] / done[0]["ms_per_task"]


def fit_per_update(rows: list[dict]) -> dict | None:
    """Least-squares ``step_ms = fixed_ms + n_meta * per_update_ms`` over the n_meta rows."""
    done = [r for r in rows if "step_ms" in r]
    if len(done) < 2:
        return None
    per_update, fixed = np.polyfit([r["n_meta"] for r in done], [r["step_ms"] for r in done], 1)
    return {"fixed_ms": float(fixed), "per_update_ms": float(per_update)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_args(p)
    p.add_argument("--sweep", nargs="+", choices=list(FIELDS), default=list(FIELDS))
    p.add_argument("--task-values", type=int, nargs="+", default=[16, 32, 64, 128, 256])
    p.add_argument("--n-meta-values", type=int, nargs="+", default=[1, 5, 20, 50])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--budget-s", type=float, default=170.0, help="start no new row after this many seconds")
    args = p.parse_args(argv)
    budget = Budget(args.budget_s)
    cfg = config_from(args)
    family = make(cfg.data.family)
    values = {"tasks": args.task_values, "n_meta": args.n_meta_values}
    results = Results("scaling", args.out, preset=args.preset, config=dataclasses.asdict(cfg))
    print(f"device {device_name()}; {args.preset}: {cfg.envs_per_task} envs x {family.horizon} steps per task; "
          f"task sweep at n_meta {cfg.n_meta}, n_meta sweep at {cfg.tasks_per_batch} tasks", flush=True)
    train_set = demo_set(cfg, max([cfg.tasks_per_batch, *values["tasks"]]))
    for sweep in args.sweep:
        rows = []
        for v in values[sweep]:
            row = {"sweep": sweep, "value": v}
            if budget.spent():
                row["skipped"] = f"budget of {args.budget_s:.0f} s spent"
            else:
                row.update(measure(dataclasses.replace(cfg, **{FIELDS[sweep]: v}), family, train_set, args.repeats))
            rows.append(row)
            results.add(row)
            print(f"  {sweep} {v}: " + (row.get("skipped") or f"{row['step_ms']:.2f} ms/step, "
                                        f"compile {row['compile_s']:.1f} s"), flush=True)
        if sweep == "tasks":
            relative_cost_per_task(rows)
        else:
            results.meta["n_meta_fit"] = fit = fit_per_update(rows)
            if fit:
                print(f"  n_meta fit: step = {fit['fixed_ms']:.2f} ms + n_meta x {fit['per_update_ms']:.3f} ms")
    print()
    print_table(results.rows, COLUMNS)
    print("wrote", results.write())


if __name__ == "__main__":
    main()
