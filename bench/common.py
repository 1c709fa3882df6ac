"""Timing helpers shared by the benchmarks: warm up, then the median of repeats."""

from __future__ import annotations

import datetime
import json
import statistics
import time
from pathlib import Path

import jax


def median_seconds(fn, *args, repeats: int = 5) -> float:
    """Median wall time of ``fn(*args)`` after one warm-up call (compile excluded)."""
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def device_name() -> str:
    d = jax.devices()[0]
    return f"{d.platform}:{d.device_kind}"


def write_json(name: str, payload: dict) -> Path:
    out = Path(__file__).parent / "results" / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    payload = {"device": device_name(), "date": datetime.date.today().isoformat(), "jax": jax.__version__, **payload}
    out.write_text(json.dumps(payload, indent=2))
    return out
