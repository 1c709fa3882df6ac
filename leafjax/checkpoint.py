"""Orbax checkpoints of the whole TrainState, with the config as JSON beside them."""

from __future__ import annotations

import warnings
from pathlib import Path

import jax
import orbax.checkpoint as ocp

from leafjax.config import Config, from_dict, to_json


def config_path(run_dir) -> Path:
    return Path(run_dir) / "config.json"


def write_config(run_dir, cfg: Config) -> None:
    path = config_path(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(to_json(cfg))
    tmp.replace(path)


def read_config(run_dir) -> Config:
    import json

    return from_dict(json.loads(config_path(run_dir).read_text()))


def manager(run_dir, keep: int) -> ocp.CheckpointManager:
    options = ocp.CheckpointManagerOptions(max_to_keep=keep, create=True)
    return ocp.CheckpointManager(Path(run_dir).absolute() / "checkpoints", options=options)


def save(mgr: ocp.CheckpointManager, state, wait: bool = True) -> None:
    """Saves ``state`` under its step; waits until it is on disk unless ``wait`` is off (then orbax
    writes it in the background: ``mgr.wait_until_finished()`` or ``mgr.close()`` ends that)."""
    mgr.save(int(state.step), args=ocp.args.StandardSave(state))
    if wait:
        mgr.wait_until_finished()


def restore_latest(mgr: ocp.CheckpointManager, target, max_step: int | None = None):
    """The newest checkpoint (at most ``max_step``) that restores into ``target``'s structure.

    Returns (state, step), or (None, None).  A damaged checkpoint is skipped with a warning
    naming it, falling back to older ones.
    """
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, target)
    steps = [s for s in mgr.all_steps() if max_step is None or s <= max_step]
    for step in sorted(steps, reverse=True):
        try:
            return mgr.restore(step, args=ocp.args.StandardRestore(abstract)), step
        except Exception as e:  # orbax raises many types for damaged files
            warnings.warn(f"skipping damaged checkpoint {mgr.directory / str(step)}: {type(e).__name__}: {e}")
    return None, None
