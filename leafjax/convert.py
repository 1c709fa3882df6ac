"""Bring your own demonstrations: ``python -m leafjax.convert [--from npz|minari|robomimic] SRC OUT --family NAME``,
and share ours: ``python -m leafjax.convert --to minari DATASET OUT``.

Reads the source's episodes and writes the dataset folder that ``eval.py --demos`` and ``train.py --demos``
read (docs/demos.md describes the formats). ``--from npz`` (the default): every ``*.npz`` in ``SRC``, one
episode each. ``--from minari`` (a Minari dataset folder) and ``--from robomimic`` (an HDF5 file): their
episodes, with a field mapping from flags or a TOML file (:mod:`leafjax.interop`).

An episode holds ``obs`` [t, obs] and ``actions`` [t, act] (floats, t <= the family's
horizon; shorter episodes are padded and masked, like a truncation), optionally ``mask`` [t] (bool,
a prefix of valid steps) and ``success`` [] (bool), and the task's parameters as ``task.<field>``
with the shapes of the family's Task (point_nav: ``task.targets`` [2, 2], ``task.goal_idx`` []).
Episodes with equal task fields are demos of one task; every task needs the same number of them.
Tasks are numbered in the order of the episodes (sorted file names) and dealt round-robin into the 5 folds.

Any episode that cannot be used stops the conversion with exit status 2 and one line naming the file
(and episode) and the field, and nothing is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from leafjax import progress
from leafjax.dataset import N_FOLDS, check_array, dataset_metadata, fail, load_folds, write
from leafjax.episodes import RawEpisode, Spec
from leafjax.errors import ConfigError
from leafjax.interop import SOURCES, build_mapping, export_minari, parse_task_fields, read_hdf5, read_mapping_toml
from leafjax.types import Demos, DemoSet
from tasks.base import TaskFamily
from tasks.registry import FAMILIES, family_arg, make


@dataclasses.dataclass(frozen=True)
class Episode:
    """One validated episode, padded to the family's horizon."""

    where: str  # the file (and episode, for a file of many) it came from, as errors name it
    name: str  # its short name (the file's, or the episode's in a file of many)
    task: dict[str, np.ndarray]  # field -> array of the Task's shape and dtype
    obs: np.ndarray  # [T, obs] float32
    actions: np.ndarray  # [T, act] float32
    mask: np.ndarray  # [T] bool
    success: bool

    @property
    def task_key(self) -> tuple:
        return tuple((k, v.tobytes()) for k, v in sorted(self.task.items()))


def _load_npz(file: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(file, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        fail(file, "file", f"not a readable .npz ({e})")


def read_npz_folder(src: Path) -> list[RawEpisode]:
    """Every ``*.npz`` of ``src`` in sorted order, one episode each (``--from npz``)."""
    if not src.is_dir():
        fail(src, "SRC_DIR", "not a folder")
    files = sorted(src.glob("*.npz"))
    if not files:
        fail(src, "SRC_DIR", "holds no .npz files")
    return [RawEpisode(str(f), f.name, _load_npz(f)) for f in files]


def pad(x: np.ndarray, horizon: int) -> np.ndarray:
    """``x`` [t, ...] zero-padded to [horizon, ...]."""
    return np.concatenate([x, np.zeros((horizon - len(x), *x.shape[1:]), x.dtype)])


def check_episode(raw: RawEpisode, spec: Spec) -> Episode:
    """Validates one episode; a problem raises DemoError naming the file (and episode) and the field."""
    arrays, file = raw.arrays, raw.where
    name = lambda key: raw.names.get(key, key)
    for key in ("obs", "actions"):
        if key not in arrays:
            fail(file, name(key), "missing")
    obs = arrays["obs"]
    horizon = spec.horizon
    if obs.ndim != 2 or not 1 <= len(obs) <= horizon:
        fail(file, name("obs"), f"shape {obs.shape}, expected [t, {spec.obs_size}] with 1 <= t <= {horizon}")
    t = len(obs)
    check_array(file, name("obs"), obs, (t, spec.obs_size), "f")
    check_array(file, name("actions"), arrays["actions"], (t, spec.action_size), "f")
    if np.abs(arrays["actions"]).max() > 1.0 + 1e-6:
        fail(file, name("actions"), f"outside the action box [-1, 1] (max |a| {np.abs(arrays['actions']).max():.3g})")
    mask = arrays.get("mask", np.ones(t, bool))
    check_array(file, name("mask"), mask, (t,), "b")
    if not mask[0] or (np.diff(mask.astype(np.int8)) > 0).any():
        fail(file, name("mask"), "valid steps must be a prefix starting at step 0")
    unknown = sorted(k for k in arrays if k.startswith("task.") and k[5:] not in spec.task)
    if unknown:
        fail(file, name(unknown[0]), f"not a field of {spec.family}'s task (fields: {', '.join(spec.task)})")
    task = {}
    for field, ref in spec.task.items():
        key = f"task.{field}"
        if key not in arrays:
            fail(file, name(key), f"missing (shape {list(ref.shape)}, {ref.dtype})")
        kinds = "iu" if ref.dtype.kind in "iu" else ref.dtype.kind
        check_array(file, name(key), arrays[key], ref.shape, kinds)
        task[field] = arrays[key].astype(ref.dtype)
    success = arrays.get("success", np.zeros((), bool))
    check_array(file, name("success"), success, (), "b")
    return Episode(where=raw.where, name=raw.name, task=task, obs=pad(obs.astype(np.float32), horizon),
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
            fail(group[0].where, "task", f"this task has {len(group)} episodes but the task of {tasks[0][0].name} "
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
            quiet: bool = False, read: Callable[[Path, Spec], list[RawEpisode]] | None = None) -> dict:
    """Converts ``src``'s episodes into the dataset folder ``out``; returns its metadata.

    ``read(src, spec)`` lists the source's episodes (default: a folder of episode ``.npz`` files).
    Every episode is validated before anything is written, and the folder is written atomically,
    so a bad input leaves nothing behind."""
    src, out = Path(src), Path(out)
    if out.exists():
        fail(out, "OUT_DIR", "already exists; give a new folder")
    spec = Spec.of(family)
    raws = (read or (lambda path, _: read_npz_folder(path)))(src, spec)
    if not raws:
        fail(src, "episodes", "the source holds no episodes")
    episodes = [check_episode(r, spec) for r in progress.bar(raws, desc="checking episodes", disable=quiet)]
    tasks = group_by_task(episodes)
    if len(tasks) < N_FOLDS:
        fail(src, "task", f"{len(tasks)} distinct tasks; at least {N_FOLDS} are needed (one per fold)")
    meta = dataset_metadata(family, flaw, source or f"converted from {src}", None, len(tasks), len(tasks[0]),
                            converted_from=str(src))
    write(out, demo_set(tasks, spec), meta)
    load_folds(out, range(N_FOLDS), family)  # the written folds pass the loader's own checks
    return meta


def mapping_settings(args) -> dict:
    """The mapping's settings from ``--mapping FILE.toml``, then the flags (which win)."""
    settings = read_mapping_toml(args.mapping) if args.mapping else {}
    if args.obs_keys:
        settings = {k: v for k, v in settings.items() if k != "obs"}
        settings["obs_keys"] = [k for k in args.obs_keys.split(",") if k]
    for key in ("actions", "mask", "success"):
        if getattr(args, f"{key}_field"):
            settings[key] = getattr(args, f"{key}_field")
    settings["task"] = {**settings.get("task", {}), **parse_task_fields(args.task_field)}
    return settings


def dataset_family(path: Path) -> str:
    """The family a leafjax dataset folder's metadata names."""
    file = Path(path) / "metadata.json"
    if not file.exists():
        fail(file, "metadata.json", "file not found (not a leafjax dataset folder)")
    try:
        return json.loads(file.read_text())["family"]
    except (json.JSONDecodeError, KeyError, TypeError):
        fail(file, "family", "missing or unreadable")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m leafjax.convert", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("src", type=Path, help="the episodes: a folder of .npz files (--from npz), a Minari dataset "
                                          "folder (--from minari), a robomimic .hdf5 file (--from robomimic); "
                                          "with --to, a leafjax dataset folder")
    p.add_argument("out", type=Path, help="the folder to write (must not exist)")
    direction = p.add_mutually_exclusive_group()
    direction.add_argument("--from", dest="fmt", choices=SOURCES, default="npz", help="the format of SRC (default npz)")
    direction.add_argument("--to", choices=("minari",), default=None,
                           help="export the leafjax dataset SRC as the Minari dataset folder OUT")
    p.add_argument("--family", type=family_arg, default=None,
                   help=f"one of: {', '.join(FAMILIES)}, or module:Class (required unless --to)")
    p.add_argument("--flaw", default="unknown", help="a label for the demos' flaw, stored in metadata.json")
    p.add_argument("--source", default="", help="who or what recorded them, stored in metadata.json")
    m = p.add_argument_group("field mapping (--from minari or robomimic; docs/demos.md)")
    m.add_argument("--mapping", type=Path, default=None, help="a TOML file of the settings below")
    m.add_argument("--obs-keys", default="", help="keys of the observation group to concatenate, in order: a,b")
    m.add_argument("--actions-field", default="", help="path of the actions (default actions)")
    m.add_argument("--mask-field", default="", help="path of a [t] bool valid-step mask (default: all valid)")
    m.add_argument("--success-field", default="", help="path of the success flag ([] or per step: its last)")
    m.add_argument("--task-field", action="append", default=[], metavar="FIELD=PATH",
                   help="where a Task field is: a path (targets=infos/targets) or an attribute (goal_idx=@goal)")
    p.add_argument("--dataset-id", default=None, help="--to minari: the Minari dataset id (default leafjax/FAMILY-FLAW-v0)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    if args.to:
        summary = export_minari(args.src, args.out, make(args.family or dataset_family(args.src)), args.dataset_id)
        print(json.dumps(summary))
        return 0
    if not args.family:
        raise ConfigError("--family NAME is required (the family the demos are of)")
    family = make(args.family)
    settings = mapping_settings(args)
    read = None
    if args.fmt != "npz":
        mapping = build_mapping(args.fmt, Spec.of(family), settings)
        read = lambda src, spec: read_hdf5(args.fmt, src, spec, mapping)
    elif any(settings.get(k) for k in ("obs_keys", "obs", "actions", "mask", "success", "task")):
        raise ConfigError("the field mapping (--mapping, --obs-keys, --*-field) is for --from minari or robomimic")
    meta = convert(args.src, args.out, family, args.flaw, args.source, args.quiet, read)
    print(json.dumps({"dataset": str(args.out), **{k: meta[k] for k in ("family", "flaw", "n_tasks", "n_demos")}}))
    return 0


if __name__ == "__main__":
    from leafjax.cli import run_main

    run_main(main)
