"""Demonstrations in other tools' formats: Minari and robomimic in (``convert --from``), Minari out (``--to``).

Both formats are HDF5 files of episodes:

- **Minari** (a dataset folder ``DIR/data/{main_data.hdf5, metadata.json}``): groups ``episode_<i>``, each with
  ``observations`` [t + 1, ...] (the last one follows the last action), ``actions`` [t, ...], ``rewards``,
  ``terminations``, ``truncations`` and ``infos/<key>`` [t + 1, ...]; a Dict observation space is a group of
  keys under ``observations``.
- **robomimic** (one file): groups ``data/demo_<i>``, each with ``obs/<key>`` [t, ...], ``actions`` [t, ...],
  ``rewards``, ``dones`` and attributes (``num_samples``, ...).

A :class:`Mapping` says where each leafjax field sits inside an episode's group: a path (``infos/goal``) or,
after ``@``, an attribute of the episode's group (``@goal_idx``). It comes from flags or a TOML file
(docs/demos.md). Task fields stored once per step must be constant through the episode (their first row is
used); a per-step ``success`` counts at the episode's last step.

The readers open the HDF5 files with h5py, not through the ``minari`` package: every field's absence, shape,
dtype and value must be reported naming the file, the episode and the field, which needs the raw arrays (the
package asserts, or decodes through gymnasium spaces, before we could say which field is wrong), and a dataset
recorded by any Minari version reads the same way. The exporter writes through ``minari`` itself, so that its
output is a Minari dataset by the package's own definition (``minari.MinariDataset(OUTDIR / "data")`` loads it).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tomllib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from leafjax.dataset import fail, load_folds, read_json_file, read_metadata
from leafjax.episodes import RawEpisode, Spec
from leafjax.errors import DemoError
from tasks.base import TaskFamily

try:  # optional (the interop extra): --from minari and --from robomimic read HDF5 files
    import h5py
except ImportError:
    h5py = None
try:  # optional (the interop extra): --to minari
    import gymnasium
    import minari
    from minari.data_collector import EpisodeBuffer
    from minari.dataset.minari_storage import MinariStorage
except ImportError:
    minari = None

SOURCES = ("npz", "minari", "robomimic")
OBS_GROUP = {"minari": "observations", "robomimic": "obs"}  # where ``--obs-keys`` are looked up
EXTRA_OBS_ROWS = {"minari": 1, "robomimic": 0}  # observations per episode beyond one per action
MINARI_FILE = Path("data/main_data.hdf5")


@dataclasses.dataclass(frozen=True)
class Mapping:
    """Where each field sits inside an episode's group: HDF5 paths, ``@name`` for an attribute of the group."""

    obs: tuple[str, ...]  # concatenated on the last axis in this order
    actions: str
    task: dict[str, str]  # Task field -> path
    mask: str | None = None  # [t] bool; all steps valid when None
    success: str | None = None  # [] or per step [t (+1)] bool; False when None
    optional: frozenset[str] = frozenset()  # fields whose (default) path may be absent from an episode


def default_mapping(source: str, spec: Spec) -> Mapping:
    """Where leafjax's exporter (Minari) and the robomimic convention put each field.

    Minari: ``observations``, ``actions``, ``infos/task/<field>``, ``infos/success`` (if present);
    robomimic: ``obs`` (its only key, else ``--obs-keys``), ``actions``, the attributes ``@task.<field>``."""
    if source == "minari":
        return Mapping(obs=("observations",), actions="actions", task={f: f"infos/task/{f}" for f in spec.task},
                       success="infos/success", optional=frozenset({"success"}))
    return Mapping(obs=("obs",), actions="actions", task={f: f"@task.{f}" for f in spec.task})


def _bad_option(option: str, why: str):
    raise DemoError(f"{option}: {why}")


def parse_task_fields(items: list[str]) -> dict[str, str]:
    """``["goal_idx=@goal", "targets=infos/targets"]`` -> ``{"goal_idx": "@goal", ...}``."""
    pairs = {}
    for item in items:
        field, sep, path = item.partition("=")
        if not sep or not field or not path:
            _bad_option(f"--task-field {item}", "expected FIELD=PATH (e.g. goal_idx=infos/goal_idx, or =@attribute)")
        pairs[field] = path
    return pairs


def read_mapping_toml(file: Path) -> dict:
    """A mapping file's settings: ``obs_keys`` or ``obs`` (lists), ``actions``, ``mask``, ``success``, ``[task]``."""
    try:
        settings = tomllib.loads(Path(file).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        fail(file, "mapping", f"not a readable TOML file ({e})")
    known = {"obs", "obs_keys", "actions", "mask", "success", "task"}
    for key, value in settings.items():
        if key not in known:
            fail(file, key, f"not a mapping setting (settings: {', '.join(sorted(known))})")
        expected = {"obs": list, "obs_keys": list, "task": dict}.get(key, str)
        if not isinstance(value, expected) or (expected is not str and not all(
                isinstance(v, str) for v in (value.values() if expected is dict else value))):
            fail(file, key, f"expected {'a list of strings' if expected is list else 'a table of strings' if expected is dict else 'a string'}")
    return settings


def build_mapping(source: str, spec: Spec, settings: dict) -> Mapping:
    """The default mapping of ``source`` with ``settings`` (a TOML file's, then the flags') applied.

    ``settings``: ``obs`` (paths) or ``obs_keys`` (keys of the source's observation group), ``actions``,
    ``mask``, ``success``, ``task`` (field -> path)."""
    mapping = default_mapping(source, spec)
    unknown = sorted(set(settings.get("task", {})) - set(spec.task))
    if unknown:
        _bad_option(f"task field {unknown[0]!r}", f"not a field of {spec.family}'s task (fields: {', '.join(spec.task)})")
    obs = tuple(settings.get("obs") or (f"{OBS_GROUP[source]}/{k}" for k in settings.get("obs_keys", ())))
    given = {k: settings[k] for k in ("actions", "mask", "success") if settings.get(k)}
    return dataclasses.replace(mapping, obs=obs or mapping.obs, task={**mapping.task, **settings.get("task", {})},
                               optional=mapping.optional - set(given), **given)


def _open_hdf5(file: Path):
    if h5py is None:
        raise ModuleNotFoundError("No module named 'h5py'", name="h5py")
    try:
        return h5py.File(file, "r")
    except (OSError, ValueError) as e:
        fail(file, "file", f"not a readable HDF5 file ({' '.join(str(e).split())})")


def _get(group, path: str, where: str):
    """The array at ``path`` in ``group`` (``@name``: the group's attribute); None when absent."""
    if path.startswith("@"):
        value = group.attrs.get(path[1:])
        return None if value is None else np.asarray(value)
    item = group.get(path)
    if item is None:
        return None
    if isinstance(item, h5py.Group):
        keys = list(item.keys())
        if len(keys) != 1 or not isinstance(item[keys[0]], h5py.Dataset):
            fail(where, path, f"a group (keys: {', '.join(keys)}), not an array; name the keys to use "
                              "(for obs, in order: --obs-keys a,b)")
        item = item[keys[0]]
    return item[()]


def _one_value(x: np.ndarray, shape: tuple, t: int, where: str, field: str, last: bool) -> np.ndarray:
    """A field stored once per step (``[t or t + 1, *shape]``) as one value: its first row, which every row
    must equal (a task's parameters), or with ``last`` its last row (a success flag); else ``x`` as is."""
    if x.ndim != len(shape) + 1 or x.shape[1:] != shape or len(x) not in (t, t + 1):
        return x
    if last:
        return x[-1]
    if not (x == x[:1]).all():
        fail(where, field, "varies within the episode; a task's parameters must be constant")
    return x[0]


def episode_arrays(group, mapping: Mapping, spec: Spec, source: str, where: str) -> dict[str, np.ndarray]:
    """An episode's arrays under the names of an episode ``.npz`` (see :class:`leafjax.convert.RawEpisode`)."""
    arrays = {}
    actions = _get(group, mapping.actions, where)
    if actions is None:
        fail(where, mapping.actions, "missing")
    if actions.ndim != 2:
        fail(where, mapping.actions, f"shape {actions.shape}, expected [t, {spec.action_size}]")
    arrays["actions"] = actions
    t = len(actions)
    parts = []
    for path in mapping.obs:
        part = _get(group, path, where)
        if part is None:
            fail(where, path, "missing")
        if part.ndim < 1 or len(part) != t + EXTRA_OBS_ROWS[source]:
            fail(where, path, f"shape {part.shape}, expected {t + EXTRA_OBS_ROWS[source]} rows for the "
                              f"episode's {t} actions")
        parts.append(part[:t].reshape(t, -1))
    dtypes = {p.dtype.kind for p in parts}
    if len(dtypes) > 1:
        fail(where, ",".join(mapping.obs), f"keys of different dtype kinds ({', '.join(sorted(dtypes))})")
    arrays["obs"] = np.concatenate(parts, axis=-1)
    scalars = {"mask": (mapping.mask, None), "success": (mapping.success, ())}
    scalars.update({f"task.{f}": (mapping.task[f], ref.shape) for f, ref in spec.task.items()})
    for key, (path, shape) in scalars.items():
        if path is None:
            continue
        x = _get(group, path, where)
        if x is None:
            if key in mapping.optional:
                continue
            fail(where, path, f"missing (mapped to {key})")
        arrays[key] = x if shape is None else _one_value(x, shape, t, where, path, last=key == "success")
    return arrays


def field_names(mapping: Mapping) -> dict[str, str]:
    """The source's name of each field, as errors say it."""
    names = {"obs": ",".join(mapping.obs), "actions": mapping.actions, "mask": mapping.mask or "mask",
             "success": mapping.success or "success"}
    return {**names, **{f"task.{f}": p for f, p in mapping.task.items()}}


def _numbered(group, prefix: str) -> list[str]:
    """The keys ``<prefix><i>`` of ``group`` in order of ``i`` (``demo_10`` after ``demo_9``)."""
    keys = [k for k in group.keys() if k.startswith(prefix) and k[len(prefix):].isdigit()]
    return sorted(keys, key=lambda k: int(k[len(prefix):]))


def minari_file(src: Path) -> Path:
    """The HDF5 file of a Minari dataset folder (``DIR`` or ``DIR/data``); checks its data format."""
    src = Path(src)
    data = src / "data" if (src / "data").is_dir() else src
    meta_file = data / "metadata.json"
    meta = read_json_file(meta_file, "missing: not a Minari dataset folder (DIR/data/{main_data.hdf5, metadata.json})")
    if meta.get("data_format", "hdf5") != "hdf5":
        fail(meta_file, "data_format", f"is {meta['data_format']!r}; only hdf5 Minari datasets are read")
    if not (data / MINARI_FILE.name).exists():
        fail(data / MINARI_FILE.name, "file", "missing")
    return data / MINARI_FILE.name


def _episode_groups(source: str, src: Path) -> Iterator[tuple[Path, object, str]]:
    """(file, open HDF5 group, episode name) of every episode of ``src``, in order."""
    file = minari_file(src) if source == "minari" else Path(src)
    if not file.is_file():
        fail(file, "file", "not found")
    with _open_hdf5(file) as h5:
        root = h5 if source == "minari" else h5.get("data")
        if root is None:
            fail(file, "data", "missing: not a robomimic file (data/demo_<i>)")
        for name in _numbered(root, "episode_" if source == "minari" else "demo_"):
            yield file, root[name], name


def read_hdf5(source: str, src: Path, spec: Spec, mapping: Mapping) -> list[RawEpisode]:
    """Every episode of a Minari dataset folder or a robomimic file, as :class:`RawEpisode`s."""
    episodes = []
    for file, group, name in _episode_groups(source, src):
        where = f"{file}: episode '{name}'"
        episodes.append(RawEpisode(where, name, episode_arrays(group, mapping, spec, source, where),
                                   field_names(mapping)))
    return episodes


# ---- the exporter ----------------------------------------------------------------------------
def episode_buffers(dataset: Path, family: TaskFamily) -> list:
    """The dataset's demos as Minari episode buffers, in task order, each task's demos in a row.

    Each demo keeps its valid steps (t); Minari's last observation (the one after the last action) is not
    in a leafjax dataset, so the demo's last observation stands in for it and the episode is marked
    truncated there. Rewards are not recorded (zeros). ``infos/task/<field>`` holds the task's parameters
    and ``infos/success`` the demo's success at its last step."""
    demo_set = load_folds(dataset, range(5), family)
    order = np.argsort(np.asarray(demo_set.task_id))
    fields = [f.name for f in dataclasses.fields(demo_set.task)]
    buffers = []
    for i in order:
        task = {f: np.asarray(getattr(demo_set.task, f)[i]) for f in fields}
        for k in range(demo_set.demos.mask.shape[1]):
            t = int(np.asarray(demo_set.demos.mask[i, k]).sum())
            obs = np.asarray(demo_set.demos.obs[i, k, :t])
            success = np.zeros(t + 1, bool)
            success[-1] = bool(demo_set.success[i, k])
            buffers.append(EpisodeBuffer(
                id=len(buffers),
                observations=np.concatenate([obs, obs[-1:]]),
                actions=np.asarray(demo_set.demos.actions[i, k, :t]),
                rewards=np.zeros(t, np.float32),
                terminations=np.zeros(t, bool),
                truncations=np.arange(t) == t - 1,
                infos={"task": {f: np.broadcast_to(v, (t + 1, *v.shape)) for f, v in task.items()},
                       "success": success},
            ))
    return buffers


def export_minari(dataset: Path, out: Path, family: TaskFamily, dataset_id: str | None = None) -> dict:
    """Writes the leafjax dataset folder ``dataset`` as the Minari dataset folder ``out`` (written to a
    temporary folder and renamed into place); returns a summary."""
    if minari is None:
        raise DemoError("--to minari needs the minari package: pip install -e '.[interop]'")
    dataset, out = Path(dataset), Path(out)
    if out.exists():
        fail(out, "OUT_DIR", "already exists; give a new folder")
    meta = read_metadata(dataset, family)
    buffers = episode_buffers(dataset, family)
    obs_size, action_size = buffers[0].observations.shape[-1], buffers[0].actions.shape[-1]
    dataset_id = dataset_id or f"leafjax/{family.name}-{meta['flaw']}-v0"
    tmp = out.with_name(out.name + f".tmp{os.getpid()}")
    tmp.mkdir(parents=True)
    try:
        storage = MinariStorage.new(
            tmp / "data", data_format="hdf5", jpeg_encoding=False,
            observation_space=gymnasium.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32),
            action_space=gymnasium.spaces.Box(-1.0, 1.0, (action_size,), np.float32))
        storage.update_metadata({
            "dataset_id": dataset_id, "minari_version": minari.__version__, "algorithm_name": meta["expert"],
            "description": f"leafjax {family.name} demonstrations (flaw {meta['flaw']}), exported from {dataset}; "
                           "infos/task holds each episode's task parameters; rewards are not recorded",
        })
        storage.update_episodes(buffers)
        tmp.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {"dataset": str(out), "dataset_id": dataset_id, "family": family.name, "episodes": len(buffers)}
