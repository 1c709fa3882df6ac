"""Demonstrations: flaw functions, the recorder, the 5-fold dataset on disk and its loader.

A demo is recorded by rolling a scripted expert out in MJX with the flaw applied per demo:
``biased`` aims at goal + delta (|delta| fixed, direction drawn once per dataset, ``dataset_bias``), ``noisy`` adds
Gaussian action noise and a random per-demo aim offset, ``truncated`` masks every step from
``steps_left`` on, ``gesture`` uses the family's gesture controller, ``mixed`` draws one of the
family's flaws per demo.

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
from flax import struct

from leafjax import progress
from leafjax.config import DataConfig, data_identity
from tasks.base import TaskFamily

SCHEMA_VERSION = 3  # 2: folds hold a held-out perfect demo per task; 3: gripper tasks hold door_pos
N_FOLDS = 5
FLAWS = {
    "perfect": "the expert's trajectory",
    "biased": "the expert aims at goal + delta; |delta| fixed, direction drawn once per dataset",
    "noisy": "Gaussian action noise plus a random per-demo aim offset",
    "truncated": "steps from steps_left on removed (padded and masked)",
    "gesture": "points at the goal without doing the task (3D families)",
    "mixed": "each demo draws one of the family's flaws",
}
_MIXABLE = ("perfect", "biased", "noisy", "truncated", "gesture")
AIMS_WITH_BIAS = ("biased", "mixed")  # the flaws whose demos (some or all) aim with the dataset's offset
SIZE_FIELDS = ("horizon", "obs_size", "action_size")  # metadata fields checked against the family's sizes()
RECORD_BATCH = 1000  # tasks recorded side by side (one vmap) in the recorder's one jitted call; more: slices of this many


class DemoError(ValueError):
    """A demonstration file that cannot be used; the message names the file and the field."""


@struct.dataclass
class Demos:
    """Demonstrations of one or more tasks: leading axes [..., K demos, T steps]."""

    obs: jax.Array  # [..., K, T, obs]
    actions: jax.Array  # [..., K, T, act]
    mask: jax.Array  # [..., K, T] bool, False past a truncation


def moving_frames(demos: Demos, min_action: float) -> Demos:
    """``demos`` with the frames whose action norm is at most ``min_action`` masked out (0: as is).
    A demo with no such frame left gives the inner loss nothing: that inner step leaves theta be."""
    if min_action <= 0.0:
        return demos
    moving = jnp.linalg.norm(demos.actions, axis=-1) > min_action
    return demos.replace(mask=demos.mask & moving)


@struct.dataclass
class DemoSet:
    """Tasks with their demos, as stored in folds: leading axis N tasks."""

    task: object  # family Task pytree, leaves [N, ...]
    task_id: jax.Array  # [N] int, the task's index in the whole dataset
    demos: Demos  # leaves [N, K, T, ...]
    success: jax.Array  # [N, K] bool
    perfect: Demos  # [N, T, ...] a perfect demo of each task, for meta-imitation's outer loss

    @property
    def n_tasks(self) -> int:
        return int(self.task_id.shape[0])


@struct.dataclass
class DemoFlaw:
    """The flaw of one demo, as the recorder applies it."""

    aim_offset: jax.Array  # [goal_dim] m
    action_noise: jax.Array  # [] std of per-step action noise
    steps_left: jax.Array  # [] int, steps kept
    gesture: jax.Array  # [] bool, use the family's gesture controller


# ---- pure flaw functions --------------------------------------------------------------------
def bias_vector(key: jax.Array, length: float, dim: int) -> jax.Array:
    """A vector of the given length in a uniformly random direction, ``[dim]``."""
    v = jax.random.normal(key, (dim,))
    return length * v / jnp.linalg.norm(v)


def bias_seed(cfg: DataConfig) -> int:
    """The seed a dataset's offset direction is drawn from: ``cfg.bias_seed``, else ``cfg.seed``."""
    return cfg.seed if cfg.bias_seed is None else cfg.bias_seed


def dataset_bias(cfg: DataConfig, dim: int) -> jax.Array:
    """The offset every ``biased`` demo of a dataset aims with, ``[dim]``: one direction per experiment.
    Its key is the second of the four ``generate`` splits from a seed (``bias_seed``)."""
    return bias_vector(jax.random.split(jax.random.PRNGKey(bias_seed(cfg)), 4)[1], cfg.bias, dim)


def bias_as_trained(trained: DataConfig, meta: dict, dim: int) -> bool | None:
    """Whether a recorded dataset's ``biased`` demos (its ``metadata.json``, ``meta``) aim with the offset of
    the data a run trained on: False for another experiment's demonstrator, None where either has no biased
    demos (Fig. 4's run, trained on perfect demos, has no offset to keep) or the dataset records no config
    (given demos, say)."""
    recorded = meta.get("data_config")
    if trained.flaw not in AIMS_WITH_BIAS or recorded is None or recorded.get("flaw") not in AIMS_WITH_BIAS:
        return None
    return bool(jnp.allclose(dataset_bias(DataConfig(**recorded), dim), dataset_bias(trained, dim)))


def noisy_action(action: jax.Array, key: jax.Array, std: jax.Array) -> jax.Array:
    """``action`` plus N(0, std^2) noise, clipped to the action box [-1, 1]."""
    return jnp.clip(action + std * jax.random.normal(key, action.shape), -1.0, 1.0)


def truncate(demos: Demos, steps_left: jax.Array) -> Demos:
    """Keeps steps ``t < steps_left`` of each demo ``[T, ...]``; later steps are zeroed and masked."""
    keep = (jnp.arange(demos.mask.shape[-1]) < steps_left) & demos.mask
    return Demos(
        obs=jnp.where(keep[..., None], demos.obs, 0.0),
        actions=jnp.where(keep[..., None], demos.actions, 0.0),
        mask=keep,
    )


def family_flaws(family: TaskFamily) -> tuple[str, ...]:
    """The flaws this family supports (gesture needs a ``gesture`` controller)."""
    has_gesture = hasattr(family, "gesture")
    return tuple(f for f in FLAWS if f != "gesture" or has_gesture)


def check_flaw(family: TaskFamily, flaw: str) -> None:
    valid = family_flaws(family)
    if flaw not in valid:
        raise DemoError(f"flaw {flaw!r} is not available for family {family.name!r}; valid: {', '.join(valid)}")


def _single_flaw(kind: str, cfg: DataConfig, key: jax.Array, bias: jax.Array, horizon: int) -> DemoFlaw:
    zero = jnp.zeros_like(bias)
    aim = {"biased": bias, "noisy": cfg.aim_noise * jax.random.normal(key, bias.shape)}.get(kind, zero)
    return DemoFlaw(
        aim_offset=aim,
        action_noise=jnp.asarray(cfg.action_noise if kind == "noisy" else 0.0),
        steps_left=jnp.asarray(cfg.steps_left if kind == "truncated" else horizon),
        gesture=jnp.asarray(kind == "gesture"),
    )


def draw_flaw(family: TaskFamily, cfg: DataConfig, key: jax.Array, bias: jax.Array) -> DemoFlaw:
    """The flaw of one demo; for ``mixed``, one of the family's flaws drawn uniformly."""
    key_kind, key_param = jax.random.split(key)
    if cfg.flaw != "mixed":
        return _single_flaw(cfg.flaw, cfg, key_param, bias, family.horizon)
    kinds = [k for k in _MIXABLE if k in family_flaws(family)]
    options = [_single_flaw(k, cfg, key_param, bias, family.horizon) for k in kinds]
    choice = jax.random.randint(key_kind, (), 0, len(kinds))
    return jax.tree.map(lambda *xs: jnp.stack(xs)[choice], *options)


# ---- recording ------------------------------------------------------------------------------
def demonstrator(family: TaskFamily, gain: float = 1.0):
    """The family's expert ``(state, task, aim_offset) -> action`` with its feedback gain times ``gain``."""
    if gain == 1.0:
        return family.expert
    if not family.expert_has_gain:
        raise DemoError(f"expert gain {gain:g} (--data.expert-gain): {family.name}'s expert has no feedback gain to "
                        "scale; use 1")
    if not gain > 0:
        raise DemoError(f"expert gain {gain:g} (--data.expert-gain): must be above 0 (1: the expert's own gain)")
    return functools.partial(family.expert, gain=gain)


def record_demo(family: TaskFamily, task, flaw: DemoFlaw, key: jax.Array,
                speed: float = 1.0, gain: float = 1.0) -> tuple[Demos, jax.Array]:
    """Rolls the (flawed) expert out for one episode of ``task``: ``Demos`` [T, ...] and success.
    ``speed`` scales each action the demonstrator commands (its pace), before any action noise;
    ``gain`` its feedback gain (:func:`demonstrator`)."""
    key_reset, key_noise = jax.random.split(key)
    uses_gesture = hasattr(family, "gesture")
    expert = demonstrator(family, gain)

    def body(state, key_t):
        action = expert(state, task, flaw.aim_offset)
        if uses_gesture:
            action = jnp.where(flaw.gesture, family.gesture(state, task, flaw.aim_offset), action)
        action = noisy_action(speed * action, key_t, flaw.action_noise)
        return family.step(state, action), (state.obs, action)

    state = family.reset_to_task(key_reset, task)
    keys = jax.random.split(key_noise, family.horizon)
    final, (obs, actions) = jax.lax.scan(body, state, keys)
    demos = Demos(obs=obs, actions=actions, mask=jnp.ones(family.horizon, bool))
    return truncate(demos, flaw.steps_left), family.success(final)


def recording_inputs(family: TaskFamily, cfg: DataConfig, seed_key: jax.Array, bias: jax.Array):
    """What each demo of the dataset is recorded from: (tasks [N, ...], flaws [N, K + 1, ...], keys
    [N, K + 1, 2]); column K of each task is its held-out perfect demo.  ``seed_key`` is
    ``PRNGKey(cfg.seed)``, ``bias`` the dataset's offset (:func:`dataset_bias`)."""
    key_tasks, _, key_flaw, key_demo = jax.random.split(seed_key, 4)  # the 2nd: dataset_bias's
    tasks = jax.vmap(family.sample_task)(jax.random.split(key_tasks, cfg.n_tasks))
    shape = (cfg.n_tasks, cfg.n_demos)
    flaws = jax.vmap(jax.vmap(lambda k: draw_flaw(family, cfg, k, bias)))(jax.random.split(key_flaw, shape))
    # Each task's perfect demo rides along as one more demo, so that one program (one trace and one
    # compile of the physics) records both.
    perfect_flaw = _single_flaw("perfect", cfg, key_flaw, bias, family.horizon)
    flaws = jax.tree.map(lambda f, p: jnp.concatenate([f, jnp.broadcast_to(p, (cfg.n_tasks, 1) + p.shape)], 1),
                         flaws, perfect_flaw)
    keys = jnp.concatenate([jax.random.split(key_demo, shape),
                            jax.random.split(jax.random.fold_in(key_demo, 1), cfg.n_tasks)[:, None]], 1)
    return tasks, flaws, keys


def task_recorder(family: TaskFamily, cfg: DataConfig):
    """``record(task, flaws [D, ...], keys [D, 2]) -> (Demos [D, T, ...], success [D])``: one task's demos."""
    one = lambda task, flaw, key: record_demo(family, task, flaw, key, cfg.expert_speed, cfg.expert_gain)
    return jax.vmap(one, in_axes=(None, 0, 0))


def recorder(family: TaskFamily, cfg: DataConfig):
    """``record(seed_key, bias) -> (tasks [N, ...], Demos [N, K + 1, T, ...], success [N, K + 1])``: the
    whole dataset as one jitted call, the tasks sampled inside it; up to ``RECORD_BATCH`` tasks side by
    side (one vmap), more in slices of that many (a scan inside the same call).  Datasets that differ
    only in what are arguments here (the seed, the bias) share one compile (Fig. 4 sweeps the bias)."""
    return _recorder(family, dataclasses.replace(cfg, seed=0, bias_seed=None, bias=0.0), RECORD_BATCH)


@functools.cache
def _recorder(family: TaskFamily, cfg: DataConfig, max_batch: int):
    per_task = task_recorder(family, cfg)

    def record_dataset(seed_key, bias):
        tasks, flaws, keys = recording_inputs(family, cfg, seed_key, bias)
        batch = min(max_batch, cfg.n_tasks)
        return tasks, *jax.lax.map(lambda x: per_task(*x), (tasks, flaws, keys), batch_size=batch)

    return jax.jit(record_dataset)


def check_recording(family: TaskFamily, cfg: DataConfig) -> None:
    """Fails with a clear message, before anything is recorded, on a setting the demonstrator cannot take."""
    check_flaw(family, cfg.flaw)
    if not cfg.expert_speed > 0:
        raise DemoError(f"--data.expert-speed {cfg.expert_speed}: must be above 0 (1: the expert's own pace)")
    demonstrator(family, cfg.expert_gain)


def generate(family: TaskFamily, cfg: DataConfig) -> DemoSet:
    """Samples ``cfg.n_tasks`` tasks and records ``cfg.n_demos`` flawed demos and one perfect demo of each."""
    check_recording(family, cfg)
    seed_key, bias = jax.random.PRNGKey(cfg.seed), dataset_bias(cfg, family.goal_dim)
    with progress.bar(total=cfg.n_tasks, desc=f"recording {family.name} {cfg.flaw} demos", unit="task") as bar:
        tasks, everything, success = jax.block_until_ready(recorder(family, cfg)(seed_key, bias))
        bar.update(cfg.n_tasks)
    demos = jax.tree.map(lambda x: x[:, : cfg.n_demos], everything)
    perfect = jax.tree.map(lambda x: x[:, cfg.n_demos], everything)
    return DemoSet(task=tasks, task_id=jnp.arange(cfg.n_tasks), demos=demos, success=success[:, : cfg.n_demos],
                   perfect=perfect)


def fold_of(task_id: np.ndarray) -> np.ndarray:
    """The fold of each task: tasks are dealt round-robin, so no task is in two folds."""
    return np.asarray(task_id) % N_FOLDS


def split_folds(demo_set: DemoSet) -> list[DemoSet]:
    folds = fold_of(np.asarray(demo_set.task_id))
    return [jax.tree.map(lambda x, k=k: np.asarray(x)[folds == k], demo_set) for k in range(N_FOLDS)]


# ---- disk format ----------------------------------------------------------------------------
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
        flaw_params={k: getattr(cfg, k) for k in ("bias", "action_noise", "aim_noise", "steps_left")},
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
            save(path, family, cfg, generate(family, cfg))
        except OSError:
            if not (path / "metadata.json").exists():
                raise
            # another process (a run started beside this one) wrote the same dataset first;
            # generation is deterministic in ``cfg``, so its copy is this one
    return path


def fail(file: Path, field: str, why: str):
    raise DemoError(f"{file}: field '{field}': {why}")


def read_metadata(path: Path, family: TaskFamily) -> dict:
    file = Path(path) / "metadata.json"
    if not file.exists():
        fail(file, "metadata.json", "file not found")
    try:
        meta = json.loads(file.read_text())
    except json.JSONDecodeError as e:
        fail(file, "metadata.json", f"not valid JSON ({e})")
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
