"""Episodes as a conversion source holds them, and what an episode of a family must hold: the types
:mod:`leafjax.convert` validates and :mod:`leafjax.interop`'s readers produce."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from leafjax.dataset import sizes
from tasks.base import TaskFamily


@dataclasses.dataclass(frozen=True)
class RawEpisode:
    """One episode as a source holds it, before validation: the arrays of an episode file.

    ``arrays`` has the keys of an episode ``.npz`` (``obs`` [t, obs], ``actions`` [t, act], optionally
    ``mask`` [t] and ``success`` [], and ``task.<field>``); ``names`` maps each key to the source's own
    name of that field (an HDF5 path, say), which the errors say instead.
    """

    where: str
    name: str
    arrays: dict[str, np.ndarray]
    names: dict[str, str] = dataclasses.field(default_factory=dict)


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
