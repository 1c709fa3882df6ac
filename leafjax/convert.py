"""Bring your own demonstrations: ``python -m leafjax.convert SRC_DIR OUT_DIR --family NAME``.

Reads every ``*.npz`` in ``SRC_DIR``, one episode each, and writes the dataset folder that
``eval.py --demos`` and ``train.py --demos`` read (docs/demos.md describes both formats).

An episode file holds ``obs`` [t, obs] and ``actions`` [t, act] (floats, t <= the family's
horizon; shorter episodes are padded and masked, like a truncation), optionally ``mask`` [t] (bool,
a prefix of valid steps) and ``success`` [] (bool), and the task's parameters as ``task.<field>``
with the shapes of the family's Task (point_nav: ``task.targets`` [2, 2], ``task.goal_idx`` []).
Episodes with equal task fields are demos of one task; every task needs the same number of them.
Tasks are numbered in the order of the sorted file names and dealt round-robin into the 5 folds.

Any file that cannot be used stops the conversion with exit status 2 and one line naming the file
and the field.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import zipfile
from pathlib import Path

import jax
import numpy as np

from leafjax import progress
from leafjax.demos import N_FOLDS, Demos, DemoSet, check_array, dataset_metadata, fail, load_folds, sizes, write
from tasks.base import TaskFamily


@dataclasses.dataclass(frozen=True)
class Episode:
    """One validated episode, padded to the family's horizon."""

    file: Path
    task: dict[str, np.ndarray]  # field -> array of the Task's shape and dtype
    obs: np.ndarray  # [T, obs] float32
    actions: np.ndarray  # [T, act] float32
    mask: np.ndarray  # [T] bool
    success: bool

    @property
    def task_key(self) -> tuple:
        return tuple((k, v.tobytes()) for k, v in sorted(self.task.items()))


@dataclasses.dataclass(frozen=True)
class Spec:
    """What an episode file of a family must hold (computed once: a family's sizes are traced)."""

    family: str
    horizon: int
    obs_size: int
    action_size: int
    task: dict[str, np.ndarray]  # each Task field as an example array (its shape and dtype)
    task_type: type

    @classmethod
    def of(cls, family: TaskFamily) -> Spec:
        task = family.sample_task(jax.random.PRNGKey(0))
        return cls(family.name, *sizes(family),
                   {f.name: np.asarray(getattr(task, f.name)) for f in dataclasses.fields(task)}, type(task))


def _load_npz(file: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(file, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        fail(file, "file", f"not a readable .npz ({e})")


def pad(x: np.ndarray, horizon: int) -> np.ndarray:
    """``x`` [t, ...] zero-padded to [horizon, ...]."""
    return np.concatenate([x, np.zeros((horizon - len(x), *x.shape[1:]), x.dtype)])


def read_episode(file: Path, spec: Spec) -> Episode:
    """Validates one episode file; a problem raises DemoError naming the file and the field."""
    arrays = _load_npz(file)
    for name in ("obs", "actions"):
        if name not in arrays:
            fail(file, name, "missing")
    obs = arrays["obs"]
    horizon = spec.horizon
    if obs.ndim != 2 or not 1 <= len(obs) <= horizon:
        fail(file, "obs", f"shape {obs.shape}, expected [t, {spec.obs_size}] with 1 <= t <= {horizon}")
    t = len(obs)
    check_array(file, "obs", obs, (t, spec.obs_size), "f")
    check_array(file, "actions", arrays["actions"], (t, spec.action_size), "f")
    if np.abs(arrays["actions"]).max() > 1.0 + 1e-6:
        fail(file, "actions", f"outside the action box [-1, 1] (max |a| {np.abs(arrays['actions']).max():.3g})")
    mask = arrays.get("mask", np.ones(t, bool))
    check_array(file, "mask", mask, (t,), "b")
    if not mask[0] or (np.diff(mask.astype(np.int8)) > 0).any():
        fail(file, "mask", "valid steps must be a prefix starting at step 0")
    unknown = sorted(k for k in arrays if k.startswith("task.") and k[5:] not in spec.task)
    if unknown:
        fail(file, unknown[0], f"not a field of {spec.family}'s task (fields: {', '.join(spec.task)})")
    task = {}
    for name, ref in spec.task.items():
        if f"task.{name}" not in arrays:
            fail(file, f"task.{name}", f"missing (shape {list(ref.shape)}, {ref.dtype})")
        kinds = "iu" if ref.dtype.kind in "iu" else ref.dtype.kind
        check_array(file, f"task.{name}", arrays[f"task.{name}"], ref.shape, kinds)
        task[name] = arrays[f"task.{name}"].astype(ref.dtype)
    success = arrays.get("success", np.zeros((), bool))
    check_array(file, "success", success, (), "b")
    return Episode(file=file, task=task, obs=pad(obs.astype(np.float32), horizon),
                   actions=pad(arrays["actions"].astype(np.float32), horizon), mask=pad(mask, horizon),
                   success=bool(success))


def group_by_task(episodes: list[Episode]) -> list[list[Episode]]:
    """Episodes with equal task fields, in order of first appearance; all groups of one size."""
    groups: dict[tuple, list[Episode]] = {}
    for ep in episodes:
        groups.setdefault(ep.task_key, []).append(ep)
    tasks = list(groups.values())
    k = len(tasks[0])
    for group in tasks:
        if len(group) != k:
            fail(group[0].file, "task", f"this task has {len(group)} episodes but the task of {tasks[0][0].file.name} "
                  f"has {k}; every task needs the same number")
    return tasks


def demo_set(tasks: list[list[Episode]], spec: Spec) -> DemoSet:
    """The tasks as one DemoSet [N, K, T, ...] (no held-out perfect demos: all masked)."""
    n, t = len(tasks), spec.horizon
    stack = lambda get: np.stack([np.stack([get(ep) for ep in group]) for group in tasks])
    task = spec.task_type(**{name: np.stack([group[0].task[name] for group in tasks]) for name in spec.task})
    return DemoSet(
        task=task,
        task_id=np.arange(n),
        demos=Demos(obs=stack(lambda e: e.obs), actions=stack(lambda e: e.actions), mask=stack(lambda e: e.mask)),
        success=stack(lambda e: e.success),
        perfect=Demos(obs=np.zeros((n, t, spec.obs_size), np.float32),
                      actions=np.zeros((n, t, spec.action_size), np.float32), mask=np.zeros((n, t), bool)),
    )


def convert(src: Path, out: Path, family: TaskFamily, flaw: str = "unknown", source: str = "",
            quiet: bool = False) -> dict:
    """Converts ``src``'s episode files into the dataset folder ``out``; returns its metadata."""
    src, out = Path(src), Path(out)
    if not src.is_dir():
        fail(src, "SRC_DIR", "not a folder")
    if out.exists():
        fail(out, "OUT_DIR", "already exists; give a new folder")
    files = sorted(src.glob("*.npz"))
    if not files:
        fail(src, "SRC_DIR", "holds no .npz files")
    spec = Spec.of(family)
    episodes = [read_episode(f, spec) for f in progress.bar(files, desc="reading episodes", disable=quiet)]
    tasks = group_by_task(episodes)
    if len(tasks) < N_FOLDS:
        fail(src, "task", f"{len(tasks)} distinct tasks; at least {N_FOLDS} are needed (one per fold)")
    meta = dataset_metadata(family, flaw, source or f"converted from {src}", None, len(tasks), len(tasks[0]),
                            converted_from=str(src))
    write(out, demo_set(tasks, spec), meta)
    load_folds(out, range(N_FOLDS), family)  # the written folds pass the loader's own checks
    return meta


def main(argv: list[str]) -> int:
    from tasks.registry import FAMILIES, family_arg, make

    p = argparse.ArgumentParser(prog="python -m leafjax.convert", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("src", type=Path, help="folder of per-episode .npz files")
    p.add_argument("out", type=Path, help="dataset folder to write (must not exist)")
    p.add_argument("--family", type=family_arg, required=True, help=f"one of: {', '.join(FAMILIES)}")
    p.add_argument("--flaw", default="unknown", help="a label for the demos' flaw, stored in metadata.json")
    p.add_argument("--source", default="", help="who or what recorded them, stored in metadata.json")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    args = p.parse_args(argv)
    meta = convert(args.src, args.out, make(args.family), args.flaw, args.source, args.quiet)
    print(json.dumps({"dataset": str(args.out), **{k: meta[k] for k in ("family", "flaw", "n_tasks", "n_demos")}}))
    return 0


if __name__ == "__main__":
    from leafjax.cli import run_main

    run_main(main)
