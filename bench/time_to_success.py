"""Wall time until held-out success first reaches a target (0.95), compile and dataset included.

    python -m bench.time_to_success --preset point_nav-biased [--method M | --row KEY] [--target 0.95]
                                    [--eval-every 10] [--episodes 200] [--max-seconds 210] [--data-dir DIR]
                                    [--seeds 0 1 2]

Trains the preset as ``train.py`` does (the trainer's jitted step, sharded when there are
several devices; no checkpoints) and every ``--eval-every`` iterations evaluates the current
parameters in-process on the held-out fold (``leafjax.evaluate``: adapt on each task's demos,
roll the mean action out, ``--episodes`` episodes, the same episodes each time).  The clock
starts when the process starts (the interpreter's start-up and the imports included) and
includes generating the dataset (into a fresh temporary folder unless ``--data-dir`` names one
that already holds it: the output says which), every compile, the training and the
evaluations; ``time_to_target_s`` is read when the first evaluation at or above the target
finishes, and ``..._excluding_eval_s`` subtracts the time spent evaluating.  The evaluation
compiles in a thread beside the train step's first call (one evaluation of the first
parameters, its result dropped), so its compile is mostly hidden in that step's time.  The
run stops at the target, at the preset's iterations, or when ``--max-seconds`` have passed.
An unknown preset is reported and skipped (exit 0).  ``--row KEY`` trains a table row's config instead of the preset's (the table
whose preset it is, e.g. ``--preset door-gesture --row leaf-l2``).  A warm-started preset
(pick-gesture) trains its first stage inside the clock (``warm_start_s``), as train.py does.  Writes
``bench/results/time_to_success_<preset>[_<method> | _row-<key>][_seed<S>].json`` after every evaluation.

The summary keeps the parts apart: ``startup_s`` (interpreter and imports), ``dataset_s`` (recording,
with ``record_compile``: the recorder's trace, lowering and compile), ``first_step_s`` (loading,
the train step's compile, ``train_step_compile`` apart, and one step) and ``training_s`` (the
iterations after the first, evaluations excluded).  ``--seeds 0 1 2`` runs each training seed in a
fresh process of its own, one after the other, without a persistent compilation cache (cold), and
writes a JSON of their summaries too.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp

from bench.common import RESULTS, CompilePhases, Results, device_name, start_state, without_options
from leafjax import dataset, evaluate, sharding
from leafjax.dataset import dataset_name, dataset_path
from leafjax.meta import Learner
from leafjax.methods import get_method
from leafjax.presets import PRESETS, get_preset, with_method
from leafjax.start import warm_start_config, warm_start_dir
from leafjax.trainer import fold_in_seeds, jit_train_step, train_seeds, training_set
from tasks.registry import make


def process_age_s(pid: int | str = "self") -> float:
    """Seconds since process ``pid`` (this one) started, from Linux's ``/proc`` (0 where there is none),
    so that the clock counts the interpreter's start and the imports too."""
    try:
        # the 22nd field of stat, the start in clock ticks after boot; the 2nd, (name), may hold spaces
        start_ticks = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return 0.0


class Clock:
    """Seconds since the process started, with the time spent evaluating kept apart."""

    def __init__(self):
        self.start, self.eval_s = time.perf_counter() - process_age_s(), 0.0

    @property
    def wall(self) -> float:
        return time.perf_counter() - self.start


def prepare_data(cfg, family) -> dict:
    """Generates (or finds) the dataset; how long it took (the recorder's trace, lowering and compile
    apart: ``record_dataset``) and which it was."""
    t = time.perf_counter()
    generated = not (Path(cfg.data_dir) / dataset_name(cfg.data) / "metadata.json").exists()
    with CompilePhases("record_dataset") as phases:
        path = dataset_path(cfg, family)
    return {"path": path, "dataset_generated": generated, "dataset_s": time.perf_counter() - t,
            "record_compile": phases.seconds}


def heldout_success_fn(learner: Learner, heldout, episodes: int):
    """``success(params) -> rate`` on the held-out fold, the same episodes every call."""
    fn = jax.jit(evaluate.episode_fn(learner, heldout.n_tasks, episodes, (learner.cfg.inner_steps,)))
    seed_key, key, ep = jax.random.PRNGKey(learner.cfg.seed), jax.random.PRNGKey(1), jnp.arange(episodes)
    # the rate from the count (190 / 200 == 0.95 exactly), not float32's mean (0.94999999 < 0.95)
    return lambda params: evaluate.summarise(fn(params, seed_key, key, heldout, ep))["success_rate"]


def in_background(fn, *args) -> concurrent.futures.Future:
    """``fn(*args)`` in a thread of its own; its future."""
    pool = concurrent.futures.ThreadPoolExecutor(1)
    future = pool.submit(fn, *args)
    pool.shutdown(wait=False)
    return future


def train_until(cfg, args, clock: Clock, results: Results) -> dict:
    startup_s = clock.wall  # the interpreter's start, the imports and the arguments
    family = make(cfg.data.family)
    learner = Learner(cfg, family)
    data = prepare_data(cfg, family)
    print(f"dataset {'generated' if data['dataset_generated'] else 'found'} in {data['dataset_s']:.1f} s",
          flush=True)
    ready = clock.wall
    train_set = training_set(learner, cfg)
    success = heldout_success_fn(learner, dataset.load_fold(data["path"], dataset.HELDOUT_FOLD, family), args.episodes)
    mesh = sharding.mesh_for(cfg)
    stage_dir = Path(tempfile.mkdtemp(prefix="leafjax-tts-"))
    if cfg.warm_start:  # the recipe's first stage, timed with the rest (trained as train.py does)
        t = clock.wall
        train_seeds(warm_start_config(cfg), [cfg.seed], [warm_start_dir(stage_dir)], quiet=True)
        data["warm_start_s"] = clock.wall - t
        print(f"warm-start stage ({cfg.warm_start} iterations) trained in {data['warm_start_s']:.1f} s", flush=True)
    step = jit_train_step(learner, train_set, mesh)
    state = start_state(learner, mesh, stage_dir)
    shutil.rmtree(stage_dir)
    # one evaluation of the first parameters, its result dropped, so that the evaluation compiles beside
    # the train step's first call (the slices are copies: the step donates the state)
    eval_compiled = in_background(success, jax.tree.map(lambda x: x[0], state.params))
    summary = {"startup_s": startup_s, "dataset_generated": data["dataset_generated"], "dataset_s": data["dataset_s"],
               "record_compile": data["record_compile"], "warm_start_s": data.get("warm_start_s"), "reached": False, "stopped_by": "iterations",
               "first_step_s": None}
    it, phases = -1, CompilePhases("train_step")
    for it in range(cfg.iterations):
        with phases:
            state, metrics = step(state, fold_in_seeds(state.key, it))
            train_success = float(metrics["train_success"][0])
        if it == 0:
            summary["first_step_s"] = clock.wall - ready  # loading + compile + one step
            summary["train_step_compile"] = dict(phases.seconds)
            trained_from = clock.wall
        if (it + 1) % args.eval_every == 0 or it + 1 == cfg.iterations:
            t = time.perf_counter()
            eval_compiled.result()
            rate = success(jax.tree.map(lambda x: x[0], state.params))
            clock.eval_s += time.perf_counter() - t
            row = {"iteration": it + 1, "wall_s": clock.wall, "wall_excluding_eval_s": clock.wall - clock.eval_s,
                   "train_success": train_success, "heldout_success": rate}
            results.add(row)
            print(f"  it {it + 1:5d}  {row['wall_s']:7.1f} s  train {train_success:.2f}  held-out {rate:.3f}",
                  flush=True)
            if rate >= args.target:
                summary.update(reached=True, stopped_by="target", iterations_to_target=it + 1,
                               time_to_target_s=row["wall_s"], time_to_target_excluding_eval_s=row["wall_excluding_eval_s"])
                break
        if clock.wall > args.max_seconds:
            summary["stopped_by"] = f"--max-seconds {args.max_seconds:.0f}"
            break
    summary.update(iterations_run=it + 1, wall_s=clock.wall, eval_s=clock.eval_s)
    if it >= 0:  # the iterations after the first (which holds the compile), evaluations excluded
        summary["training_s"] = clock.wall - trained_from - clock.eval_s
    return summary


def row_config(preset: str, key: str, iterations: int | None):
    """The config of row ``key`` of the table that trains ``preset`` (its seed-0 cell)."""
    from experiments.table import cell_config
    from experiments.tables import TABLES
    for table in TABLES:
        family = {v: k for k, v in table.presets.items()}.get(preset)
        if family is not None:
            keys = [r.key for r in table.rows]
            if key not in keys:
                raise SystemExit(f"--row {key!r}: {table.name} has rows {', '.join(keys)}")
            return dataclasses.replace(cell_config(table, family, table.row(key), iterations), seed=0)
    raise SystemExit(f"--row: no table trains preset {preset!r}")


def seeds_apart(argv: list[str], args, name: str) -> int:
    """Each of ``args.seeds`` in a fresh ``python -m bench.time_to_success`` process, one after the other,
    with no persistent compilation cache (cold); a JSON of every seed's summary beside theirs."""
    out = args.out or RESULTS / f"{name}.json"
    results = Results(name, out, preset=args.preset, row=args.row, seeds=args.seeds, target=args.target)
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    for seed in args.seeds:
        seed_out = out.with_name(f"{out.stem}_seed{seed}.json")
        cmd = [sys.executable, "-m", "bench.time_to_success", *without_options(argv, {"--seeds", "--out"}),
               "--seeds", str(seed), "--out", str(seed_out)]
        print(f"== seed {seed}: {shlex.join(cmd)}", flush=True)
        code = subprocess.run(cmd, env=env, check=False).returncode
        summary = json.loads(seed_out.read_text()).get("summary", {}) if seed_out.exists() else {}
        results.add({"seed": seed, "exit": code, "json": str(seed_out), **summary})
    reached = [r["time_to_target_s"] for r in results.rows if r.get("reached")]
    print(f"held-out success >= {args.target} on {len(reached)} of {len(args.seeds)} seeds"
          + (f", at most {max(reached):.1f} s from a cold start" if reached else ""))
    print("wrote", results.write())
    return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="point_nav-biased")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--method", help="another method than the preset's (e.g. leaf-critic on door-gesture)")
    how.add_argument("--row", help="a table row's config (its key, e.g. leaf-critic on pick-gesture: Table 2's)")
    p.add_argument("--target", type=float, default=0.95, help="held-out success rate to reach")
    p.add_argument("--eval-every", type=int, default=10, help="iterations between held-out evaluations")
    p.add_argument("--episodes", type=int, default=200, help="held-out episodes per evaluation")
    p.add_argument("--max-seconds", type=float, default=210.0, help="stop training after this much wall time")
    p.add_argument("--iterations", type=int, help="at most this many iterations (default: the preset's)")
    p.add_argument("--data-dir", help="dataset folder (default: a fresh temporary one, so generation is timed)")
    p.add_argument("--seeds", type=int, nargs="+", help="training seeds (default: the config's); several: each in "
                   "a fresh process of its own, cold, one after the other, and a JSON of all of them")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/time_to_success_<preset>.json)")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = p.parse_args(argv)
    clock = Clock()
    variant = f"row-{args.row}" if args.row else args.method
    name = f"time_to_success_{args.preset}" + (f"_{variant}" if variant else "")
    if args.seeds and len(args.seeds) > 1:
        return seeds_apart(argv, args, name)
    name += f"_seed{args.seeds[0]}" if args.seeds else ""
    if args.preset not in PRESETS:
        print(f"SKIPPED: preset {args.preset!r} does not exist (yet); known: {', '.join(PRESETS)}")
        print("wrote", Results(name, args.out, preset=args.preset, status="preset missing").write())
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        cfg = row_config(args.preset, args.row, args.iterations) if args.row else get_preset(args.preset, args.iterations)
        cfg = dataclasses.replace(cfg, data_dir=args.data_dir or tmp)
        if args.method:
            cfg = with_method(cfg, get_method(args.method).name)
        if args.seeds:
            cfg = dataclasses.replace(cfg, seed=args.seeds[0])
        results = Results(name, args.out, preset=args.preset, row=args.row, target=args.target, episodes=args.episodes,
                          eval_every=args.eval_every, config=dataclasses.asdict(cfg))
        print(f"device {device_name()} x {jax.device_count()}; {args.preset} ({cfg.method}, {cfg.iterations} "
              f"iterations at most, {args.max_seconds:.0f} s cap); held-out fold {dataset.HELDOUT_FOLD}", flush=True)
        summary = train_until(cfg, args, clock, results)
    results.meta["summary"] = summary
    if summary["reached"]:
        print(f"held-out success >= {args.target} after {summary['iterations_to_target']} iterations: "
              f"{summary['time_to_target_s']:.1f} s wall from the process's start (start-up and imports "
              f"{summary['startup_s']:.1f} s, dataset {'generation' if summary['dataset_generated'] else 'loading'} "
              f"{summary['dataset_s']:.1f} s, compiles and evaluations included; "
              f"{summary['time_to_target_excluding_eval_s']:.1f} s without the evaluations)")
    else:
        print(f"held-out success {args.target} NOT reached in {summary['iterations_run']} iterations, "
              f"{summary['wall_s']:.1f} s (stopped by {summary['stopped_by']})")
    print(f"first step (loading, compile and one step) {summary['first_step_s'] or 0:.1f} s; "
          f"evaluations {summary['eval_s']:.1f} s")
    rec, step = summary["record_compile"], summary.get("train_step_compile", {})
    print(f"apart: dataset {summary['dataset_s']:.1f} s (its recorder's trace+lower {rec['trace_s'] + rec['lower_s']:.1f} s, "
          f"compile {rec['compile_s']:.1f} s); train step trace+lower {step.get('trace_s', 0) + step.get('lower_s', 0):.1f} s, "
          f"compile {step.get('compile_s', 0):.1f} s; training after the first step {summary.get('training_s', 0):.1f} s")
    print("wrote", results.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
