"""Table 1: success from demos biased by 10 cm, point_nav and reacher, every method, >= 3 seeds.

``python -m experiments.table1 [--stage train|eval|render] [--families point_nav reacher] [--rows bc-few ...]``
trains each method from its family's ``*-biased`` preset under the protocol (``experiments.seeds``: fresh
seeds 100-104, held-out fold 4) and rebuilds ``results/table1.md``, ``results/table1.json`` and the bar
chart ``results/table1.png`` from ``results/seeds``; ``--quiet`` hides the progress bars.

meta-imitation-masked is the paper's "half of the state space" variant: meta-trained only on tasks
whose goal lies in the left half of the plane (x < 0), evaluated on all held-out tasks.
"""

from experiments.table import Row, Table, main

TABLE1 = Table(
    name="table1",
    title="Table 1: demos biased by 10 cm (held-out fold)",
    presets={"point_nav": "point_nav-biased", "reacher": "reacher-biased"},
    rows=[
        Row("learning from scratch (few-shot)", "bc-few", {"point_nav": 0, "reacher": 0}),
        Row("learning from scratch (many)", "bc-many", {"point_nav": 0, "reacher": 0}),
        Row("meta-imitation", "meta-imitation", {"point_nav": 100, "reacher": 90}),
        Row("meta-imitation (masked-states)", "meta-imitation-masked", {"point_nav": 100, "reacher": 60}),
        Row("LeaF (ours)", "leaf-metric", {"point_nav": 100, "reacher": 90}),
    ],
)

if __name__ == "__main__":
    main(TABLE1, __doc__)
