"""The cheapest task must actually learn: point_nav from perfect demos in a short CPU run."""

import dataclasses

import jax
import pytest
from compile_log import OPTIMISED

from leafjax import dataset, evaluate, leaf
from leafjax.dataset import dataset_path
from leafjax.meta import Learner
from leafjax.presets import get_preset
from leafjax.trainer import train_folds
from tasks import make

ITERATIONS = 26
# Half the preset's envs per task and meta-updates per rollout batch: the test took 179 s in a
# fresh clone's suite run against 326 s before (2026-12-17, 2 cores, `pytest --durations`), and
# learns the same: held out 1.0 after 26 iterations against 0.983 (`pytest -s` prints it).
FAST = dict(envs_per_task=10, n_meta=10)


@pytest.mark.slow
def test_point_nav_perfect_learns(tmp_path):
    cfg = dataclasses.replace(
        get_preset("point_nav-perfect"),
        method="leaf-metric",
        iterations=ITERATIONS,
        data=dataclasses.replace(get_preset("point_nav-perfect").data, n_tasks=300),
        data_dir=str(tmp_path),
        **FAST,
    )
    family = make("point_nav")
    learner = Learner(cfg, family)
    path = dataset_path(cfg, family)
    train_set = dataset.load_folds(path, train_folds(cfg), family)
    heldout = dataset.load_fold(path, dataset.HELDOUT_FOLD, family)
    step = jax.jit(leaf.make_train_step(cfg, family), compiler_options=OPTIMISED)
    state = learner.init_state(cfg.seed)
    successes = []
    for it in range(ITERATIONS):
        state, metrics = step(state, jax.random.fold_in(state.key, it), train_set)
        successes.append(float(metrics["train_success"]))

    def heldout_rates(params):
        """Held-out success after the preset's inner steps and with none (one program for both)."""
        s = evaluate.episode_successes(learner, params, heldout, 120, (cfg.inner_steps, 0), jax.random.PRNGKey(1))
        return [float(x) for x in s.mean(0)]

    before, _ = heldout_rates(learner.init_state(cfg.seed).params)
    after, unadapted = heldout_rates(state.params)
    print(f"train success {successes[:3]} -> {successes[-3:]}; held-out before {before}, after {after}, "
          f"unadapted {unadapted}")
    assert max(successes[:3]) < 0.2, successes[:3]
    assert after >= 0.8, (before, after, unadapted, successes[-5:])
    assert after > before + 0.4 and after > unadapted + 0.2, (before, after, unadapted)
