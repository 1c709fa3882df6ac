"""Table 2: door opening and pick-and-place from demos that only gesture, every method.

``python -m experiments.table2 [--stage train|eval|render] [--families door pick] [--rows ...]`` trains each
row from its family's ``*-gesture`` preset under the protocol (``experiments.seeds``: fresh seeds 100-104,
held-out fold 4) and rebuilds ``results/table2.md``, ``results/table2.json`` and the bar chart
``results/table2.png`` from ``results/seeds``: one row per row of the paper's table, the last leaf-critic
on door from mixed demos (each demo one of perfect, biased, noisy, truncated or gesture; the
``door-mixed`` preset).  On
pick the LeaF rows are warm-started by a meta-imitation stage, as the paper did for picking (the
``pick-gesture`` preset).  What the settings were found with is in docs/experiment-log.md.
"""

from experiments.table import Row, Table, main

TABLE2 = Table(
    name="table2",
    title="Table 2: learning from gesture demonstrations (held-out fold)",
    presets={"door": "door-gesture", "pick": "pick-gesture"},
    rows=[
        Row("learning from scratch (few-shot)", "bc-few", {"door": 0, "pick": 0}),
        Row("learning from scratch (many)", "bc-many", {"door": 0, "pick": 0}),
        Row("meta-imitation", "meta-imitation", {"door": 14, "pick": 0}),
        Row("LeaF, L2 loss", "leaf-l2", {"door": 0, "pick": 0}),
        Row("LeaF, learned metric", "leaf-metric", {"door": 100, "pick": 100}),
        Row("LeaF, learned critic", "leaf-critic", {"door": 100, "pick": 100}),
        Row("LeaF, learned critic, mixed demos", "leaf-critic", {"door": 100}, presets={"door": "door-mixed"}),
    ],
)

if __name__ == "__main__":
    main(TABLE2, __doc__)
