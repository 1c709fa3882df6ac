"""Table 2: door opening and pick-and-place from demos that only gesture, every method.

``python -m experiments.table2 [--seeds 0 1 2] [--episodes 200] [--families door pick] [--rows ...]``
trains each row from its family's ``*-gesture`` preset on the GPU, evaluates each seed on the
held-out fold and writes ``results/table2.md``, ``results/table2.json`` and the bar chart
``results/table2.png``.  The last row meta-trains
and tests leaf-critic on door with mixed demos (each demo one of perfect, biased, noisy, truncated
or gesture).  On pick the LeaF rows start theta from the meta-imitation row's run of the same seed
(``--init-from``), as the paper did for picking; alpha and phi start fresh.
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
        Row("LeaF, learned metric", "leaf-metric", {"door": 100, "pick": 100}, init_from={"pick": "meta-imitation"}),
        Row("LeaF, learned critic", "leaf-critic", {"door": 100, "pick": 100}, init_from={"pick": "meta-imitation"}),
        Row("LeaF, learned critic, mixed demos", "leaf-critic", {"door": 100}, flaw="mixed"),
    ],
)

if __name__ == "__main__":
    main(TABLE2, __doc__)
