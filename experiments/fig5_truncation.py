"""Fig. 5: point_nav demos truncated from the end, 50 -> 2 steps left.

``python -m experiments.fig5_truncation [--seeds 0 1 2] [--episodes 200] [--preset P]``: LeaF meta-trained
once on perfect demos, BC from scratch on each point's demos.  Writes ``results/fig5.png``/``.csv``.
The demonstrator is ``point_nav-perfect-slow-direct``'s: at a third of the scripted expert's pace and
time-optimal at it (top speed until the last step), in success after a median 17 steps, as the paper's
expert hangs over the goal once it is there (README, Figs. 4 and 5).  ``--preset point_nav-perfect``
gives the scripted expert's figure (``results/fig5_point_nav-perfect.*``; in success after a median 7
steps, its P-control slowing all the way in, which BC extrapolates), ``--preset point_nav-perfect-slow``
the slow P-controller's.  The paper's sweep ends at 10 steps left; ours goes on to 2.
"""

from experiments.sweep import sweep_main

if __name__ == "__main__":
    sweep_main("fig5", "point_nav-perfect-slow-direct", "steps_left", [50, 45, 40, 35, 30, 25, 20, 15, 10, 8, 6, 4, 2],
               "demo steps left", __doc__)
