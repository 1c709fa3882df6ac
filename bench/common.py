"""Helpers shared by the benchmarks: configs from presets, timing, tables and JSON results."""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import shlex
import statistics
import sys
import time
from pathlib import Path

import jax

RESULTS = Path(__file__).parent / "results"


def median_seconds(fn, *args, repeats: int = 5) -> float:
    """Median wall time of ``fn(*args)`` after one warm-up call (compile excluded)."""
    return timed(fn, *args, repeats=repeats)[1]


def timed(fn, *args, repeats: int = 5):
    """(seconds of the first call, compile included; median seconds of ``repeats`` later calls; the output)."""
    start = time.perf_counter()
    out = jax.block_until_ready(fn(*args))
    first = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t)
    return first, statistics.median(times), out


def device_name() -> str:
    d = jax.devices()[0]
    return f"{d.platform}:{d.device_kind}"


def command_line() -> str:
    """This process's command line as typed (``python -m bench.x ...``), for the JSON beside its figures."""
    return shlex.join(sys.orig_argv)


def write_json(name: str, payload: dict, path: Path | None = None) -> Path:
    out = path or RESULTS / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    # the process's XLA_FLAGS (jax reads them as it starts): they change speed and, on a GPU, whether runs repeat bit for bit
    payload = {"device": device_name(), "device_kind": jax.devices()[0].device_kind, "n_devices": jax.device_count(),
               "date": datetime.date.today().isoformat(), "command": command_line(), "jax": jax.__version__,
               "xla_flags": os.environ.get("XLA_FLAGS", ""), **payload}
    out.write_text(json.dumps(payload, indent=2) + "\n")
    return out


class Results:
    """A benchmark's rows, rewritten to its JSON file after every row so a killed run keeps them."""

    def __init__(self, name: str, path: Path | None = None, **meta):
        self.name, self.path, self.meta, self.rows = name, path, meta, []

    def add(self, row: dict) -> None:
        self.rows.append(row)
        self.write(complete=False)

    def write(self, complete: bool = True) -> Path:
        return write_json(self.name, {**self.meta, "complete": complete, "rows": self.rows}, self.path)


def print_table(rows: list[dict], columns: list[tuple[str, str, str]]) -> None:
    """One line per row; ``columns`` are (key, header, format spec); a missing value prints '-'."""
    widths = [max(len(h), 10) for _, h, _ in columns]
    print("  ".join(h.rjust(w) for (_, h, _), w in zip(columns, widths)))
    for r in rows:
        cells = [format(r[k], f) if r.get(k) is not None else "-" for k, _, f in columns]
        print("  ".join(c.rjust(w) for c, w in zip(cells, widths)), flush=True)


def add_config_args(p: argparse.ArgumentParser, default_preset: str = "point_nav-biased") -> None:
    """--preset and the sizes a benchmark may override (tasks, envs, n_meta)."""
    p.add_argument("--preset", default=default_preset, help="the config to time (`tiny` for a CPU smoke run)")
    p.add_argument("--tasks", type=int, help="tasks per meta-batch (default: the preset's)")
    p.add_argument("--envs", type=int, help="envs per task (default: the preset's)")
    p.add_argument("--n-meta", type=int, help="meta-updates per rollout batch (default: the preset's)")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/<name>.json)")


def config_from(args):
    """The preset with the overrides given on the command line."""
    from leafjax.presets import get_preset

    cfg = get_preset(args.preset)
    overrides = {"tasks_per_batch": args.tasks, "envs_per_task": args.envs, "n_meta": args.n_meta}
    return dataclasses.replace(cfg, **{k: v for k, v in overrides.items() if v is not None})


def env_steps(cfg, family) -> int:
    """Env steps one meta-iteration rolls out: tasks x envs x horizon."""
    return cfg.tasks_per_batch * cfg.envs_per_task * family.horizon


def demo_set(cfg, n_tasks: int):
    """``n_tasks`` tasks of ``cfg``'s dataset, generated in memory (not the 5-fold files)."""
    from leafjax import demos
    from tasks.registry import make

    return demos.generate(make(cfg.data.family), dataclasses.replace(cfg.data, n_tasks=n_tasks))


def start_state(learner, mesh=None, run_dir=None):
    """``train.py``'s starting state for ``learner.cfg`` as one seed, placed on ``mesh``: with
    ``warm_start``, from the stage trained in ``run_dir``."""
    from leafjax import sharding
    from leafjax.start import initial_state
    from leafjax.types import stack

    return sharding.replicate(stack([initial_state(learner, learner.cfg, run_dir)]), mesh)


def time_train_step(learner, train_set, mesh=None, repeats: int = 5) -> dict:
    """The trainer's own jitted step (seed-vmapped, one seed, donated state; sharded over ``mesh``):
    ``compile_s`` (first call, compile included), the median ``step_s`` of ``repeats`` more, and the
    first call's tracing, lowering and XLA compile apart (``phases``: :class:`CompilePhases`)."""
    from leafjax.trainer import fold_in_seeds, jit_train_step

    step = jit_train_step(learner, train_set, mesh)
    state = start_state(learner, mesh)
    keys = [fold_in_seeds(state.key, i) for i in range(repeats + 1)]
    times = []
    with CompilePhases("train_step") as phases:
        for k in keys:
            t = time.perf_counter()
            state, metrics = step(state, k)
            jax.block_until_ready((state, metrics))
            times.append(time.perf_counter() - t)
    return {"compile_s": times[0], "step_s": statistics.median(times[1:]), "phases": phases.seconds}


class Budget:
    """A wall-clock allowance: rows still to start are skipped once it is spent."""

    def __init__(self, seconds: float):
        self.seconds, self.start = seconds, time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def spent(self) -> bool:
        return self.elapsed > self.seconds


# jax.monitoring's events for the three stages of a jitted function's first call
COMPILE_PHASES = {
    "trace_s": "/jax/core/compile/jaxpr_trace_duration",
    "lower_s": "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "compile_s": "/jax/core/compile/backend_compile_duration",  # XLA's compile, or its load from the persistent cache
}


class CompilePhases:
    """``with CompilePhases("train_step") as phases: ...`` then ``phases.seconds``: seconds spent tracing,
    lowering and compiling the jitted functions whose name contains the given one, inside the block."""

    def __init__(self, name: str):
        self.name = name
        self.seconds = dict.fromkeys(COMPILE_PHASES, 0.0)

    def _listen(self, event: str, duration: float, **kw) -> None:
        if self.name in str(kw.get("fun_name", "")):
            for phase, name in COMPILE_PHASES.items():
                self.seconds[phase] += duration if event == name else 0.0

    def __enter__(self) -> CompilePhases:
        jax.monitoring.register_event_duration_secs_listener(self._listen)
        return self

    def __exit__(self, *exc) -> None:
        jax.monitoring.unregister_event_duration_listener(self._listen)


def without_options(argv: list[str], options: set[str]) -> list[str]:
    """``argv`` less each of ``options`` and the values after it (up to the next ``--`` flag)."""
    out, skipping = [], False
    for a in argv:
        if a.startswith("--"):
            skipping = a.split("=")[0] in options
            if skipping:
                continue
        if not skipping:
            out.append(a)
    return out
