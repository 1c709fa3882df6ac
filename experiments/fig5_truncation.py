"""Fig. 5: point_nav demos truncated from the end, 50 -> 10 steps left.

``python -m experiments.fig5_truncation [--seeds 0 1 2] [--episodes 200]``: LeaF meta-trained once
on perfect demos, BC from scratch on each point's demos.  Writes ``results/fig5.png``/``.csv``.
"""

from experiments.sweep import sweep_main

if __name__ == "__main__":
    sweep_main("fig5", "point_nav-perfect", "steps_left", [50, 45, 40, 35, 30, 25, 20, 15, 10], "demo steps left",
               __doc__)
