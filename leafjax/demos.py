"""Demonstrations: flaw functions and the recorder (the dataset on disk: :mod:`leafjax.dataset`).

A demo is recorded by rolling a scripted expert out in MJX with the flaw applied per demo:
``biased`` aims at goal + delta (|delta| fixed, direction drawn once per dataset, ``dataset_bias``), ``noisy`` adds
Gaussian action noise and a random per-demo aim offset, ``truncated`` masks every step from
``steps_left`` on, ``gesture`` uses the family's gesture controller, ``mixed`` draws one of the
family's flaws per demo.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
from flax import struct

from leafjax import progress
from leafjax.config import DataConfig
from leafjax.errors import DemoError
from leafjax.types import Demos, DemoSet
from tasks.base import TaskFamily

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
NOISY_ACTION_STD = 0.1  # noisy: std of the Gaussian noise added to each executed action (action units)
NOISY_AIM_STD = 0.02  # noisy: std of a random per-demo aim offset (m)
RECORD_BATCH = 1000  # tasks recorded side by side (one vmap) in the recorder's one jitted call; more: slices of this many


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
    known = {f.name for f in dataclasses.fields(DataConfig)}  # an older dataset records fields since made constants
    recorded = DataConfig(**{k: v for k, v in recorded.items() if k in known})
    return bool(jnp.allclose(dataset_bias(recorded, dim), dataset_bias(trained, dim)))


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
    aim = {"biased": bias, "noisy": NOISY_AIM_STD * jax.random.normal(key, bias.shape)}.get(kind, zero)
    return DemoFlaw(
        aim_offset=aim,
        action_noise=jnp.asarray(NOISY_ACTION_STD if kind == "noisy" else 0.0),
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


