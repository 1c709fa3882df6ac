"""Time to first step of a cold and then a warm ``train.py`` process, through the persistent compilation cache.

    python -m bench.second_run [--preset point_nav-biased] [--iterations 1]

Starts two fresh ``train.py --preset P`` processes one after the other, each in a run directory of
its own, sharing a compilation cache folder that starts empty (``LEAFJAX_CACHE_DIR``; jax's own
``JAX_COMPILATION_CACHE_DIR`` is taken out of their environment) and a data folder that starts
empty: the first process records the dataset and compiles everything, the second finds both.
``first_step_s`` runs from the process's launch to its ``metrics.csv`` being written, which
train.py does right after the first iteration when ``--iterations`` is 1 (interpreter start,
imports, dataset, tracing, compile or cache load, one step); ``loop_first_step_s`` is train.py's
own wall time of that iteration (its trace and compile, or cache load, and the step).  The cache
hits and misses are counted from jax's log (``JAX_DEBUG_LOG_MODULES``).  Writes
``bench/results/second_run_<preset>.json`` after each process.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import Results
from leafjax import compile_cache

ROOT = Path(__file__).resolve().parents[1]
HIT = "Persistent compilation cache hit for"
MISS = "PERSISTENT COMPILATION CACHE MISS for"


def child_env(cache: Path) -> dict:
    """This process's environment with the cache folder ``cache`` and jax's cache log on."""
    env = {k: v for k, v in os.environ.items() if k not in (compile_cache.JAX_ENV, compile_cache.MIN_TIME_ENV)}
    return {**env, compile_cache.ENV: str(cache), "JAX_DEBUG_LOG_MODULES": "jax._src.compiler",
            "PYTHONUNBUFFERED": "1"}


def train_once(preset: str, iterations: int, run_dir: Path, data_dir: Path, cache: Path, timeout: float) -> dict:
    """One fresh train.py process: its times, its cache hits and misses, the cache's entries after it."""
    cmd = [sys.executable, "train.py", "--preset", preset, "--iterations", str(iterations), "--run-dir", str(run_dir),
           "--data-dir", str(data_dir), "--quiet"]
    launched = time.time()
    proc = subprocess.run(cmd, cwd=ROOT, env=child_env(cache), capture_output=True, text=True, timeout=timeout)
    process_s = time.time() - launched
    if proc.returncode != 0:
        raise SystemExit(f"train.py failed ({proc.returncode}): {proc.stderr[-3000:]}")
    metrics = run_dir / "metrics.csv"
    with metrics.open() as f:
        first = next(csv.DictReader(f))
    return {"process_s": process_s, "first_step_s": metrics.stat().st_mtime - launched if iterations == 1 else None,
            "loop_first_step_s": float(first["wall_time"]), "cache_hits": proc.stderr.count(HIT),
            "cache_misses": proc.stderr.count(MISS),
            "train_step_hit": f"{HIT} 'jit_train_step'" in proc.stderr,
            "cache_entries": sum(1 for p in cache.rglob("*") if p.is_file())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="point_nav-biased")
    p.add_argument("--iterations", type=int, default=1, help="iterations per process (1: first_step_s is measured)")
    p.add_argument("--timeout", type=float, default=400.0, help="seconds each process may take")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/second_run_<preset>.json)")
    args = p.parse_args(argv)
    results = Results(f"second_run_{args.preset}", args.out, preset=args.preset, iterations=args.iterations)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for run in ("cold", "warm"):
            row = {"run": run, **train_once(args.preset, args.iterations, tmp / run, tmp / "data", tmp / "cache",
                                            args.timeout)}
            results.add(row)
            print(f"  {run}: first step {row['first_step_s'] or float('nan'):.1f} s after launch (the step "
                  f"itself {row['loop_first_step_s']:.1f} s), process {row['process_s']:.1f} s; cache "
                  f"{row['cache_hits']} hits, {row['cache_misses']} misses", flush=True)
    print("wrote", results.write())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
