"""Fig. 5: point_nav demos truncated from the end, 50 -> 2 steps left.

``python -m experiments.fig5_truncation [--seeds 0 1 2] [--episodes 200]``: LeaF meta-trained once
on perfect demos, BC from scratch on each point's demos.  Writes ``results/fig5.png``/``.csv``.
The paper's sweep ends at 10 steps left; ours goes on to 2, because our scripted expert is in
success after a median 7 steps (``python -m experiments.expert_noise --family point_nav --noise 0``),
where the paper's BC dropped once fewer than 29 of 50 were left: the points below 10 are where our
demos stop short of the goal.
"""

from experiments.sweep import sweep_main

if __name__ == "__main__":
    sweep_main("fig5", "point_nav-perfect", "steps_left", [50, 45, 40, 35, 30, 25, 20, 15, 10, 8, 6, 4, 2], "demo steps left",
               __doc__)
