"""Orbax checkpoints of the whole TrainState, with the config as JSON beside them.

A shipped run dir (``experiments.ship``) holds instead ``params/``: the meta-learned parameters alone
(theta, alpha, phi) and the iteration they come from, which is all an evaluation needs.

Each saved step also gets ``integrity.json`` (the size and sha256 of every file orbax wrote), so
that a truncated, deleted or altered file is found before restoring and named in the warning
that skips it.  Checkpoints written before that record existed are checked by restoring them.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import warnings
from pathlib import Path

import jax
import orbax.checkpoint as ocp

from leafjax.config import Config, from_dict, to_json
from leafjax.errors import ConfigError, RunDirError

INTEGRITY = "integrity.json"
KEEP_CHECKPOINTS = 3  # a run dir's newest checkpoints kept on disk (older ones are deleted)


def config_path(run_dir) -> Path:
    return Path(run_dir) / "config.json"


def write_config(run_dir, cfg: Config) -> None:
    path = config_path(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(to_json(cfg))
    tmp.replace(path)


def read_config(run_dir) -> Config:
    path = config_path(run_dir)
    try:
        return from_dict(json.loads(path.read_text()))
    except (json.JSONDecodeError, TypeError, KeyError) as e:
        raise RunDirError(f"{path}: not a config written by train.py ({type(e).__name__}: {e})") from None
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None


def manager(run_dir) -> ocp.CheckpointManager:
    """``run_dir/checkpoints/``, keeping the newest ``KEEP_CHECKPOINTS``."""
    options = ocp.CheckpointManagerOptions(max_to_keep=KEEP_CHECKPOINTS, create=True)
    return ocp.CheckpointManager(Path(run_dir).absolute() / "checkpoints", options=options,
                                 item_handlers=ocp.StandardCheckpointHandler())


def step_dir(mgr: ocp.CheckpointManager, step: int) -> Path:
    return Path(mgr.directory) / str(step)


def save(mgr: ocp.CheckpointManager, state) -> None:
    """Saves ``state`` under its step, waits until it is on disk, then records its files."""
    step = int(state.step)
    if not mgr.save(step, args=ocp.args.StandardSave(state)):
        raise RuntimeError(f"checkpoint {step_dir(mgr, step)} was not written: that step or a later one exists")
    mgr.wait_until_finished()
    write_integrity(step_dir(mgr, step))


def latest_saved(mgr: ocp.CheckpointManager) -> str:
    """The newest saved iteration, in words."""
    step = mgr.latest_step()
    return "none saved" if step is None else f"iteration {step}"


# ---- integrity of a saved step ---------------------------------------------------------------
def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def file_record(directory: Path) -> dict[str, dict]:
    """``{relative path: {"size", "sha256"}}`` of every file under ``directory`` but the record."""
    return {
        str(p.relative_to(directory)): {"size": p.stat().st_size, "sha256": _sha256(p)}
        for p in sorted(directory.rglob("*"))
        if p.is_file() and not p.name.startswith(INTEGRITY)
    }


def write_integrity(directory: Path) -> None:
    tmp = directory / f"{INTEGRITY}.tmp"
    tmp.write_text(json.dumps(file_record(directory), indent=1))
    tmp.replace(directory / INTEGRITY)


def damage(directory: Path) -> str | None:
    """What is wrong with a saved step's files, or None (also for steps saved without a record)."""
    record_file = directory / INTEGRITY
    if not record_file.exists():
        return None
    try:
        record = json.loads(record_file.read_text())
    except json.JSONDecodeError:
        return f"{INTEGRITY} is unreadable"
    for name, written in record.items():
        path = directory / name
        if not path.is_file():
            return f"{name} is missing"
        if path.stat().st_size != written["size"]:
            return f"{name} is {path.stat().st_size} bytes, {written['size']} were written"
        if _sha256(path) != written["sha256"]:
            return f"{name} differs from what was written (sha256)"
    return None


# ---- parameters only (shipped run dirs) ------------------------------------------------------
PARAMS = "params"


def params_path(run_dir) -> Path:
    return Path(run_dir).absolute() / PARAMS


def save_params(run_dir, params, step: int) -> None:
    """Writes ``params`` (a MetaParams) and ``step`` as ``run_dir/params`` (replaced), with its integrity record."""
    path = params_path(run_dir)
    if path.exists():
        shutil.rmtree(path)
    with ocp.StandardCheckpointer() as ckpt:
        ckpt.save(path, {"params": params, "step": step})
    write_integrity(path)


def restore_params(run_dir, target):
    """``run_dir/params`` restored into ``target``'s structure (a MetaParams): (params, step), or None
    where the run dir has no such folder.  Damage or arrays that do not fit ``target`` raise
    :class:`RunDirError`: a shipped run has no older checkpoint to fall back to."""
    path = params_path(run_dir)
    if not path.exists():
        return None
    problem = damage(path)
    if problem:
        raise RunDirError(f"{path}: {problem}")
    abstract = {"params": jax.tree.map(ocp.utils.to_shape_dtype_struct, target), "step": 0}
    with ocp.StandardCheckpointer() as ckpt:
        mismatch = shape_mismatch(ckpt.metadata(path).item_metadata, {"params": abstract["params"]})
        if mismatch:
            raise RunDirError(f"{path}: {mismatch}: the run's config does not match its parameters")
        restored = ckpt.restore(path, abstract)
    return restored["params"], int(restored["step"])


# ---- restoring -------------------------------------------------------------------------------
def _leaf_name(path) -> str:
    """A key path as orbax names the array: ``params.theta.mlp.params.Dense_0.kernel``."""
    return ".".join(str(getattr(k, "name", getattr(k, "key", getattr(k, "idx", k)))) for k in path)


def shape_mismatch(stored, target) -> str | None:
    """The first array of ``target`` whose shape the stored metadata tree lacks, or None."""
    shapes = {m.name: tuple(m.shape) for m in jax.tree.leaves(stored)}
    for path, leaf in jax.tree_util.tree_leaves_with_path(target):
        name = _leaf_name(path)
        if shapes.get(name) != tuple(leaf.shape):
            have = "absent" if name not in shapes else f"shape {shapes[name]}"
            return f"field '{name}': {have} in the checkpoint, shape {tuple(leaf.shape)} for config.json"
    return None


def _short(e: Exception) -> str:
    return f"{type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''}"


def restore_latest(mgr: ocp.CheckpointManager, target, max_step: int | None = None):
    """The newest checkpoint (at most ``max_step``) that restores into ``target``'s structure.

    Returns (state, step), or (None, None).  A damaged checkpoint is skipped with a warning
    naming it and what is wrong, falling back to older ones; a checkpoint whose arrays do not
    fit ``target`` (the run's config) raises :class:`RunDirError`.
    """
    abstract = jax.tree.map(ocp.utils.to_shape_dtype_struct, target)
    steps = [s for s in mgr.all_steps() if max_step is None or s <= max_step]
    for step in sorted(steps, reverse=True):
        where = step_dir(mgr, step)
        problem = damage(where)
        if problem is None:
            try:
                mismatch = shape_mismatch(mgr.item_metadata(step), abstract)
            except Exception as e:  # orbax raises many types for damaged metadata
                problem = _short(e)
            else:
                if mismatch:
                    raise RunDirError(f"{where}: {mismatch}: the run's config does not match its checkpoints")
        if problem is None:
            try:
                return mgr.restore(step, args=ocp.args.StandardRestore(abstract)), step
            except Exception as e:  # orbax raises many types for damaged files
                problem = _short(e)
        warnings.warn(f"skipping damaged checkpoint {where}: {problem}", stacklevel=2)
    return None, None


def set_aside_newer(mgr: ocp.CheckpointManager, step: int) -> list[Path]:
    """Moves the checkpoints newer than ``step`` (the one a run resumes from: newer ones were
    skipped as damaged) to ``checkpoints.skipped/``, so the resumed run can save those steps again."""
    moved = []
    for s in sorted(x for x in mgr.all_steps() if x > step):
        dest = Path(mgr.directory).parent / "checkpoints.skipped" / str(s)
        n = 1
        while dest.exists():
            dest, n = dest.with_name(f"{s}-{n}"), n + 1
        dest.parent.mkdir(exist_ok=True)
        shutil.move(step_dir(mgr, s), dest)
        warnings.warn(f"moved checkpoint {step_dir(mgr, s)}, newer than the resumed iteration {step}, to {dest}",
                      stacklevel=2)
        moved.append(dest)
    if moved:
        mgr.reload()
    return moved
