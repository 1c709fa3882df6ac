"""Dataset folders on disk: writing, reading and validating them, and their 5 folds.

On disk a dataset is a folder: ``metadata.json`` and ``fold_{k}.npz`` for k in 0..4, each with
``task.<field>`` [N, ...], ``task_id`` [N], ``obs`` [N, K, T, obs], ``actions`` [N, K, T, act],
``mask`` [N, K, T] and ``success`` [N, K] (whether that demo achieved its task), and one more
perfect demo of each task from another start state, ``perfect.obs`` [N, T, obs],
``perfect.actions`` and ``perfect.mask``: only meta-imitation's outer objective uses it (it
needs perfect demonstrations at meta-training time); nothing at test time does.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import shutil
import zipfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from leafjax import demos
from leafjax.config import Config, DataConfig, data_identity
from leafjax.errors import DemoError
from leafjax.types import Demos, DemoSet
from tasks.base import TaskFamily

SCHEMA_VERSION = 3  # 2: folds hold a held-out perfect demo per task; 3: gripper tasks hold door_pos
N_FOLDS = 5
HELDOUT_FOLD = 4  # the fold no run trains on: what eval.py scores by default
SIZE_FIELDS = ("horizon", "obs_size", "action_size")  # metadata fields checked against the family's sizes()


def fold_of(task_id: np.ndarray) -> np.ndarray:
    """The fold of each task: tasks are dealt round-robin, so no task is in two folds."""
    return np.asarray(task_id) % N_FOLDS


def split_folds(demo_set: DemoSet) -> list[DemoSet]:
    folds = fold_of(np.asarray(demo_set.task_id))
    return [jax.tree.map(lambda x, k=k: np.asarray(x)[folds == k], demo_set) for k in range(N_FOLDS)]



def dataset_name(cfg: DataConfig) -> str:
    """A folder name that changes whenever anything that shapes the demos changes."""
    identity = {"schema_version": SCHEMA_VERSION, **data_identity(cfg)}
    digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
    return f"{cfg.family}-{cfg.flaw}-{digest[:10]}"


def dataset_metadata(family: TaskFamily, flaw: str, expert: str, seed, n_tasks: int, n_demos: int, **extra) -> dict:
    """``metadata.json`` of a dataset folder, generated or converted; ``extra`` fields are appended."""
    return {
        "schema_version": SCHEMA_VERSION,
        "family": family.name,
        "flaw": flaw,
        "expert": expert,
        "seed": seed,
        "n_tasks": n_tasks,
        "n_demos": n_demos,
        **dict(zip(SIZE_FIELDS, sizes(family))),
        "n_folds": N_FOLDS,
        **extra,
    }


def metadata(family: TaskFamily, cfg: DataConfig) -> dict:
    return dataset_metadata(
        family, cfg.flaw, f"tasks.{family.name} scripted expert", cfg.seed, cfg.n_tasks, cfg.n_demos,
        flaw_params={"bias": cfg.bias, "action_noise": demos.NOISY_ACTION_STD, "aim_noise": demos.NOISY_AIM_STD,
                     "steps_left": cfg.steps_left},
        data_config=dataclasses.asdict(cfg),
    )


def _fold_arrays(fold: DemoSet) -> dict[str, np.ndarray]:
    arrays = {f"task.{f.name}": np.asarray(getattr(fold.task, f.name)) for f in dataclasses.fields(fold.task)}
    arrays.update(
        task_id=np.asarray(fold.task_id),
        obs=np.asarray(fold.demos.obs, np.float32),
        actions=np.asarray(fold.demos.actions, np.float32),
        mask=np.asarray(fold.demos.mask, bool),
        success=np.asarray(fold.success, bool),
        **{f"perfect.{k}": np.asarray(getattr(fold.perfect, k)) for k in ("obs", "actions", "mask")},
    )
    return arrays


def save(path: Path, family: TaskFamily, cfg: DataConfig, demo_set: DemoSet) -> None:
    """Writes a generated dataset's folder (see :func:`write`)."""
    write(path, demo_set, metadata(family, cfg))


def write(path: Path, demo_set: DemoSet, meta: dict) -> None:
    """Writes a dataset folder atomically (a temp folder renamed into place): its 5 folds and ``meta``."""
    path = Path(path)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.mkdir(parents=True, exist_ok=False)
    for k, fold in enumerate(split_folds(demo_set)):
        np.savez(tmp / f"fold_{k}.npz", **_fold_arrays(fold))
    (tmp / "metadata.json").write_text(json.dumps(meta, indent=2))
    try:
        tmp.rename(path)
    except OSError:  # e.g. ``path`` exists and is not empty: leave no temp folder behind
        shutil.rmtree(tmp)
        raise


def ensure_dataset(family: TaskFamily, cfg: DataConfig, data_dir: str | Path) -> Path:
    """The dataset folder for ``cfg`` under ``data_dir``, generated on first use."""
    path = Path(data_dir) / dataset_name(cfg)
    if not (path / "metadata.json").exists():
        try:
            save(path, family, cfg, demos.generate(family, cfg))
        except OSError:
            if not (path / "metadata.json").exists():
                raise
            # another process (a run started beside this one) wrote the same dataset first;
            # generation is deterministic in ``cfg``, so its copy is this one
    return path


def fail(file: Path, field: str, why: str):
    raise DemoError(f"{file}: field '{field}': {why}")


def read_json_file(file: Path, missing: str = "file not found") -> dict:
    """``file``'s JSON object; a missing or unreadable file is a DemoError naming it (``missing`` says why)."""
    if not file.exists():
        fail(file, file.name, missing)
    try:
        return json.loads(file.read_text())
    except json.JSONDecodeError as e:
        fail(file, file.name, f"not valid JSON ({e})")


def read_metadata(path: Path, family: TaskFamily) -> dict:
    file = Path(path) / "metadata.json"
    meta = read_json_file(file)
    for key in ("schema_version", "family", "flaw"):
        if key not in meta:
            fail(file, key, "missing")
    if meta["schema_version"] != SCHEMA_VERSION:
        fail(file, "schema_version", f"is {meta['schema_version']!r}, expected {SCHEMA_VERSION}")
    if meta["family"] != family.name:
        fail(file, "family", f"is {meta['family']!r}, expected {family.name!r}")
    for key, size in zip(SIZE_FIELDS, sizes(family)):
        if key in meta and meta[key] != size:
            fail(file, key, f"is {meta[key]!r}, but family {family.name!r} has {size}")
    return meta


@functools.cache
def sizes(family: TaskFamily) -> tuple[int, int, int]:
    """(horizon, observation size, action size); asked once per family (the observation size traces a reset)."""
    return family.horizon, family.observation_size, family.action_size


def check_array(file: Path, name: str, x: np.ndarray, shape: tuple, kinds: str) -> None:
    if x.dtype.kind not in kinds:
        fail(file, name, f"dtype {x.dtype} (expected kind {kinds!r})")
    if x.shape != shape:
        fail(file, name, f"shape {x.shape}, expected {shape}")
    if x.dtype.kind == "f" and not np.isfinite(x).all():
        fail(file, name, "contains NaN or inf")


def load_fold(path: Path, fold: int, family: TaskFamily) -> DemoSet:
    """Loads and validates one fold; every failure names the file and the field."""
    read_metadata(path, family)
    file = Path(path) / f"fold_{fold}.npz"
    if not file.exists():
        fail(file, f"fold_{fold}", "file not found")
    try:
        with np.load(file) as z:
            arrays = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        fail(file, f"fold_{fold}", f"unreadable ({e})")
    for name in ("task_id", "obs", "actions", "mask"):
        if name not in arrays:
            fail(file, name, "missing")
    obs = arrays["obs"]
    if obs.ndim != 4:
        fail(file, "obs", f"shape {obs.shape}, expected [N, K, T, obs]")
    n, k, t, _ = obs.shape
    if n == 0:
        fail(file, "obs", "the fold holds no tasks")
    horizon, obs_size, action_size = sizes(family)
    check_array(file, "obs", obs, (n, k, horizon, obs_size), "f")
    check_array(file, "actions", arrays["actions"], (n, k, horizon, action_size), "f")
    check_array(file, "mask", arrays["mask"], (n, k, t), "b")
    check_array(file, "task_id", arrays["task_id"], (n,), "iu")
    if "success" in arrays:
        check_array(file, "success", arrays["success"], (n, k), "b")
    if not arrays["mask"][..., 0].all():
        fail(file, "mask", "a demo has no valid first step")
    if (np.diff(arrays["mask"].astype(np.int8), axis=-1) > 0).any():
        fail(file, "mask", "valid steps must be a prefix (a truncation), found a gap")
    template = family.sample_task(jax.random.PRNGKey(0))
    fields = {}
    for f in dataclasses.fields(template):
        name = f"task.{f.name}"
        if name not in arrays:
            fail(file, name, "missing")
        ref = np.asarray(getattr(template, f.name))
        check_array(file, name, arrays[name], (n, *ref.shape), ref.dtype.kind)
        fields[f.name] = jnp.asarray(arrays[name], ref.dtype)
    success = arrays.get("success", np.zeros((n, k), bool))
    return DemoSet(
        perfect=_perfect_demos(file, arrays, n, family),
        task=type(template)(**fields),
        task_id=jnp.asarray(arrays["task_id"]),
        demos=Demos(obs=jnp.asarray(obs), actions=jnp.asarray(arrays["actions"]), mask=jnp.asarray(arrays["mask"])),
        success=jnp.asarray(success),
    )


def _perfect_demos(file: Path, arrays: dict, n: int, family: TaskFamily) -> Demos:
    """The optional held-out perfect demos; absent (user datasets) means all-masked zeros."""
    t, o, a = sizes(family)
    if "perfect.obs" not in arrays:
        return Demos(obs=jnp.zeros((n, t, o)), actions=jnp.zeros((n, t, a)), mask=jnp.zeros((n, t), bool))
    for name, shape, kinds in (("obs", (n, t, o), "f"), ("actions", (n, t, a), "f"), ("mask", (n, t), "b")):
        if f"perfect.{name}" not in arrays:
            fail(file, f"perfect.{name}", "missing")
        check_array(file, f"perfect.{name}", arrays[f"perfect.{name}"], shape, kinds)
    return Demos(**{k: jnp.asarray(arrays[f"perfect.{k}"]) for k in ("obs", "actions", "mask")})


def has_perfect_demos(demo_set: DemoSet) -> bool:
    return bool(np.asarray(demo_set.perfect.mask).any())


def concat(sets: list[DemoSet]) -> DemoSet:
    return jax.tree.map(lambda *xs: jnp.concatenate(xs), *sets)


def load_folds(path: Path, folds, family: TaskFamily) -> DemoSet:
    """Loads and concatenates the given folds."""
    return concat([load_fold(path, k, family) for k in folds])


def dataset_path(cfg: Config, family) -> Path:
    """The run's dataset: ``cfg.demos`` when given, else the one ``cfg.data`` names (generated on first use)."""
    return Path(cfg.demos) if cfg.demos else ensure_dataset(family, cfg.data, cfg.data_dir)
