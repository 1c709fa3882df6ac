"""Fig. 4: point_nav meta-trained on perfect demos, tested with the bias swept 0 -> 20.8 cm.

``python -m experiments.fig4_bias [--seeds 0 1 2] [--episodes 200]``: LeaF adapts with 4 inner
steps; BC is trained from scratch on each point's demos.  Writes ``results/fig4.png``/``.csv``.
"""

import numpy as np

from experiments.sweep import sweep_main

if __name__ == "__main__":
    biases = [round(float(b), 4) for b in np.linspace(0.0, 0.208, 9)]
    sweep_main("fig4", "point_nav-perfect", "bias", biases, "bias (m)", __doc__)
