"""Fig. 5: point_nav demos truncated from the end, 50 -> 10 steps left.

``python -m experiments.fig5_truncation [--seeds 0 1 2] [--episodes 200]``: LeaF meta-trained once
on perfect demos, BC from scratch on each point's demos.  Writes ``results/fig5.png``/``.csv``.
"""

from __future__ import annotations

import argparse

from experiments.sweep import data_points, run_sweep


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--iterations", type=int, default=None, help="override the preset's (smoke tests only)")
    args = p.parse_args()
    steps = [50, 45, 40, 35, 30, 25, 20, 15, 10]
    run_sweep("fig5", "point_nav-perfect", data_points("point_nav-perfect", steps_left=steps), "demo steps left",
              args.seeds, args.episodes,
              iterations=args.iterations)


if __name__ == "__main__":
    main()
