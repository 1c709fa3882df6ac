"""What each kind of method does, in one registry: the only place a method's ``kind`` is looked at.

A method (:mod:`leafjax.methods`) names a kind, its adaptation loss and its task region; the kind
names an :class:`Algorithm`, the functions its training and its evaluation call.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from leafjax import bc, leaf, meta_imitation
from leafjax.methods import get_method


@dataclass(frozen=True)
class Algorithm:
    """A kind's functions.  ``adapt(learner, params, demos [K, T, ...], inner_steps, key) -> theta`` is
    the policy evaluated on a task; ``describe(cfg, inner_steps)`` says how it was made.  A
    meta-learned kind has ``make_train_step(cfg, family, shard) -> train_step(state, key, data)``,
    run once per iteration; a kind fitted once before evaluation has ``make_fit(learner, train_set)
    -> fit(state) -> state``; a kind with neither trains nothing before evaluation."""

    adapt: Callable
    describe: Callable
    make_train_step: Callable | None = None
    make_fit: Callable | None = None
    needs_perfect: bool = False  # its training reads each task's perfect demo

    @property
    def meta_learned(self) -> bool:
        """Whether it meta-trains over iterations (and its inner-step count is bounded by the run's)."""
        return self.make_train_step is not None

    @property
    def trains(self) -> bool:
        """Whether train.py writes it parameters (a checkpoint evaluation restores)."""
        return self.meta_learned or self.make_fit is not None


ALGORITHMS: dict[str, Algorithm] = {
    "leaf": Algorithm(leaf.adapt, leaf.describe, make_train_step=leaf.make_train_step),
    "meta-imitation": Algorithm(leaf.adapt, leaf.describe, make_train_step=meta_imitation.make_train_step,
                                needs_perfect=True),
    "bc-few": Algorithm(bc.adapt_few, bc.describe_few),
    "bc-many": Algorithm(bc.adapt_many, bc.describe_many, make_fit=bc.make_fit),
}


def algorithm(method: str) -> Algorithm:
    """The algorithm of the method named ``method`` (an unknown name fails listing the valid ones)."""
    return ALGORITHMS[get_method(method).kind]
