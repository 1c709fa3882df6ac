"""The methods a run can train and evaluate, by name."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    name: str
    kind: str  # "leaf": meta-trained with PPO on the adapted policy; "bc": behaviour cloning
    loss: str | None  # adaptation loss of the inner loop (leaf)
    description: str


METHODS: dict[str, Method] = {
    m.name: m
    for m in [
        Method("leaf-l2", "leaf", "l2", "LeaF with the fixed L2 (behaviour-cloning) adaptation loss"),
        Method("leaf-metric", "leaf", "metric", "LeaF with a learned L2-metric / action-target loss"),
        Method("bc-few", "bc", None, "behaviour cloning from scratch on the task's own demos"),
    ]
}


def get_method(name: str) -> Method:
    from tasks.registry import check_name

    check_name("method", name, METHODS)
    return METHODS[name]
