"""The methods a run can train and evaluate, by name: each a kind of algorithm (what training and
evaluation do: :mod:`leafjax.algorithms`), an adaptation loss and the tasks it meta-trains on."""

from __future__ import annotations

from dataclasses import dataclass

from tasks.registry import check_name


@dataclass(frozen=True)
class Method:
    name: str
    kind: str  # a key of leafjax.algorithms.ALGORITHMS: leaf | meta-imitation | bc-few | bc-many
    loss: str | None  # adaptation loss of the inner loop (meta-learned kinds)
    description: str
    region: str = "all"  # "left": meta-train only on tasks whose goal lies in the left half (x < 0)


METHODS: dict[str, Method] = {
    m.name: m
    for m in [
        Method("leaf-l2", "leaf", "l2", "LeaF with the fixed L2 (behaviour-cloning) adaptation loss"),
        Method("leaf-metric", "leaf", "metric", "LeaF with a learned L2-metric / action-target loss"),
        Method("leaf-critic", "leaf", "critic", "LeaF with a learned critic Q_phi(s*, a*, mu) as the adaptation loss"),
        Method("meta-imitation", "meta-imitation", "linear",
               "DAML-style: learned linear loss inside, BC of theta' on a held-out perfect demo outside"),
        Method("meta-imitation-masked", "meta-imitation", "linear",
               "meta-imitation meta-trained only on tasks whose goal is in the left half (Table 1)", region="left"),
        Method("bc-few", "bc-few", None, "behaviour cloning from scratch on the task's own demos"),
        Method("bc-many", "bc-many", None, "behaviour cloning from scratch on every training demo of the family"),
    ]
}


def get_method(name: str) -> Method:
    check_name("method", name, METHODS)
    return METHODS[name]
