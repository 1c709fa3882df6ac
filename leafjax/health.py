"""Numerical health of a train step: which quantities hold a NaN or inf, as one in-jit metric.

The step reduces each quantity to one "all finite" bit on device, packed into the ``nonfinite``
metric; the host reads it with the other metrics (no extra sync) and stops the run naming the
quantities and the iteration, before that iteration's state can be checkpointed.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

QUANTITIES = ("loss", "meta-gradient", "theta", "alpha", "phi")


def all_finite(tree) -> jax.Array:
    """Whether every element of every leaf is finite: bool ``[]`` (True for an empty tree)."""
    return jnp.all(jnp.stack([jnp.isfinite(x).all() for x in jax.tree.leaves(tree)] or [jnp.array(True)]))


def nonfinite_flags(loss, meta_gradient, theta, alpha, phi) -> jax.Array:
    """Bit i set where ``QUANTITIES[i]`` holds a NaN or inf: int32 ``[]``.

    Each argument is a pytree; ``meta_gradient`` may be its global norm at each update (``[n_meta]``),
    which is non-finite exactly when an element is (or when the norm itself overflows).
    """
    parts = (loss, meta_gradient, theta, alpha, phi)
    return sum((~all_finite(x)).astype(jnp.int32) << i for i, x in enumerate(parts))


def describe(flags: float) -> list[str]:
    """The names of the quantities whose bit is set in ``flags``."""
    return [q for i, q in enumerate(QUANTITIES) if int(flags) >> i & 1]


def nonfinite_report(metrics: dict[str, float]) -> list[str]:
    """What is non-finite in one run's host metrics: the flagged quantities, else the metric names."""
    return describe(metrics.get("nonfinite", 0)) or sorted(k for k, v in metrics.items() if not np.isfinite(v))


def stop_message(reports: dict, iteration: int, last_checkpoint: str) -> str:
    """One line for a run stopped at ``iteration`` by ``reports`` ({run dir: nonfinite_report})."""
    what = "; ".join(f"{run}: non-finite {', '.join(names)}" for run, names in reports.items() if names)
    return f"{what} at iteration {iteration}; stopped, the last checkpoint ({last_checkpoint}) is intact"
