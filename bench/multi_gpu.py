"""Sharded train step over 1..N local devices: weak scaling (fixed tasks per device) or strong
scaling (fixed total task batch).

    python -m bench.multi_gpu --mode weak --tasks-per-device 32 [--devices 1 2 4 8]
    python -m bench.multi_gpu --mode strong --tasks 128 [--devices 1 2 4 8]

Each row shards the task batch over the first d devices with the trainer's own sharded step
(:mod:`leafjax.sharding`; a 1-device mesh for d = 1) and times it (compile apart, median of
``--repeats``).  Efficiency: weak t(1) / t(d) (1.0 = d times the tasks in the same time);
strong t(1) / (d t(d)) (1.0 = d times faster).  Device counts above ``jax.device_count()``, or
that do not divide the batch, are skipped with the reason.  Runs on one device (a single row).
Writes ``bench/results/multi_gpu.json`` after every row.
"""

from __future__ import annotations

import argparse
import dataclasses

import jax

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
from leafjax import sharding
from leafjax.meta import Learner
from tasks.registry import make

COLUMNS = [("devices", "devices", "d"), ("tasks", "tasks", "d"), ("compile_s", "compile s", ".1f"),
           ("step_ms", "step ms", ".2f"), ("env_steps_per_s", "env-steps/s", ".3g"), ("speedup", "speedup", ".2f"),
           ("efficiency", "efficiency", ".2f")]


def batch_for(mode: str, devices: int, tasks_per_device: int, tasks: int) -> int:
    return tasks_per_device * devices if mode == "weak" else tasks


def skip_reason(devices: int, tasks: int) -> str | None:
    if devices > jax.device_count():
        return f"only {jax.device_count()} devices"
    if tasks % devices:
        return f"{tasks} tasks do not split over {devices} devices"
    return None


def add_efficiency(rows: list[dict], mode: str) -> None:
    """Speedup (throughput over the first row's) and scaling efficiency of every measured row."""
    done = [r for r in rows if "step_ms" in r]
    if not done:
        return
    base = done[0]
    for r in done:
        r["speedup"] = r["env_steps_per_s"] / base["env_steps_per_s"]
        ratio = base["step_ms"] / r["step_ms"]
        r["efficiency"] = ratio if mode == "weak" else ratio * base["devices"] / r["devices"]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_args(p)
    p.add_argument("--mode", choices=["weak", "strong"], default="weak")
    p.add_argument("--tasks-per-device", type=int, default=32, help="weak scaling: tasks on each device")
    p.add_argument("--devices", type=int, nargs="+", help="device counts (default 1, 2, 4, ... up to all)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--budget-s", type=float, default=170.0, help="start no new row after this many seconds")
    args = p.parse_args(argv)
    budget = Budget(args.budget_s)
    cfg = config_from(args)
    family = make(cfg.data.family)
    counts = args.devices or [d for d in (1, 2, 4, 8, 16) if d <= jax.device_count()]
    batches = {d: batch_for(args.mode, d, args.tasks_per_device, cfg.tasks_per_batch) for d in counts}
    results = Results("multi_gpu", args.out, preset=args.preset, mode=args.mode, config=dataclasses.asdict(cfg))
    print(f"device {device_name()} x {jax.device_count()}; {args.preset}, {args.mode} scaling over {counts} devices: "
          f"tasks {[batches[d] for d in counts]}, {cfg.envs_per_task} envs, n_meta {cfg.n_meta}", flush=True)
    train_set = demo_set(cfg, max(batches.values()))
    rows = []
    for d in counts:
        c = dataclasses.replace(cfg, tasks_per_batch=batches[d])
        row = {"devices": d, "tasks": c.tasks_per_batch}
        reason = skip_reason(d, c.tasks_per_batch) or (f"budget of {args.budget_s:.0f} s spent" if budget.spent()
                                                       else None)
        if reason:
            row["skipped"] = reason
        else:
            t = time_train_step(Learner(c, family), train_set, sharding.task_mesh(jax.devices()[:d]), args.repeats)
            row.update(compile_s=t["compile_s"], step_ms=1e3 * t["step_s"],
                       env_steps_per_s=env_steps(c, family) / t["step_s"])
        rows.append(row)
        results.add(row)
        print(f"  {d} devices, {c.tasks_per_batch} tasks: " + (row.get("skipped") or f"{row['step_ms']:.2f} ms/step"),
              flush=True)
    add_efficiency(rows, args.mode)
    print()
    print_table(rows, COLUMNS)
    print("wrote", results.write())


if __name__ == "__main__":
    main()
