"""Fig. 4: point_nav meta-trained on perfect demos, tested with the bias swept 0 -> 20.8 cm.

``python -m experiments.fig4_bias [--seeds 0 1 2] [--episodes 200]``: LeaF adapts with 4 inner
steps; BC is trained from scratch on each point's demos.  Writes ``results/fig4.png``/``.csv``.
"""

from __future__ import annotations

import argparse

import numpy as np

from experiments.sweep import data_points, run_sweep


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--iterations", type=int, default=None, help="override the preset's (smoke tests only)")
    args = p.parse_args()
    biases = [round(float(b), 4) for b in np.linspace(0.0, 0.208, 9)]
    run_sweep("fig4", "point_nav-perfect", data_points("point_nav-perfect", bias=biases), "bias (m)",
              args.seeds, args.episodes,
              iterations=args.iterations)


if __name__ == "__main__":
    main()
