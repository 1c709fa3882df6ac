"""The task-batch axis of the train step sharded over devices with ``jax.sharding``.

One mesh axis, ``tasks``.  The sampled tasks, their demos, rollouts and advantages (every array
with a leading task axis) are constrained to be split along it; parameters, optimiser state,
keys and metrics are replicated, and jit partitions the rest.  Each device adapts, rolls out
and differentiates its own tasks; the mean over tasks in the outer loss becomes an all-reduce of
the gradients, so every device applies the same update.

On one host the mesh spans the local devices.  On several hosts, call
``jax.distributed.initialize()`` first in every process: ``jax.devices()`` then lists every
host's devices and the same code shards the task batch over all of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from leafjax.errors import ConfigError

TASKS = "tasks"


def task_mesh(devices: Sequence[jax.Device] | None = None) -> Mesh:
    """A 1-D mesh named ``tasks`` over ``devices`` (default: every device, all hosts)."""
    return Mesh(np.asarray(jax.devices() if devices is None else devices), (TASKS,))


def check_divisible(tasks_per_batch: int, n_devices: int) -> None:
    """A bad-input error (exit 2 from the CLIs) unless the task batch splits evenly."""
    if tasks_per_batch % n_devices:
        raise ConfigError(
            f"tasks_per_batch={tasks_per_batch} cannot be split over {n_devices} devices: choose a multiple of "
            f"{n_devices}, or make fewer devices visible (CUDA_VISIBLE_DEVICES)"
        )


def mesh_for(cfg) -> Mesh | None:
    """The mesh a run shards its task batch over: every device when there are several
    (``tasks_per_batch`` must divide by their count); None for one device."""
    n = jax.device_count()
    if n == 1:
        return None
    check_divisible(cfg.tasks_per_batch, n)
    return task_mesh()


def task_constraint(mesh: Mesh | None):
    """``shard(tree) -> tree`` splitting every leaf's leading (task) axis over ``mesh``; identity without one."""
    if mesh is None:
        return lambda tree: tree
    spec = NamedSharding(mesh, PartitionSpec(TASKS))
    return lambda tree: jax.lax.with_sharding_constraint(tree, spec)


def replicated(mesh: Mesh) -> NamedSharding:
    return NamedSharding(mesh, PartitionSpec())


def jit_kwargs(mesh: Mesh | None) -> dict:
    """``jax.jit`` arguments pinning a step's inputs and outputs replicated on ``mesh`` ({} without one).

    Pinned outputs keep the state's sharding fixed from one iteration to the next, so the step
    neither retraces nor reshards its donated state.
    """
    if mesh is None:
        return {}
    return {"in_shardings": replicated(mesh), "out_shardings": replicated(mesh)}


def replicate(tree, mesh: Mesh | None):
    """``tree`` copied onto every device of ``mesh`` (unchanged without one)."""
    return tree if mesh is None else jax.device_put(tree, replicated(mesh))
