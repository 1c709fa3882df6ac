"""``--init-from RUN``: theta starts from another run's latest checkpoint (e.g. meta-imitation's)."""

import dataclasses

import jax
import numpy as np
import pytest

from leafjax.cli import BadInput
from leafjax.meta import Learner
from leafjax.trainer import initial_state, run_theta, train
from tasks import make


@pytest.mark.slow
def test_init_from_takes_theta_and_refuses_another_shape(tiny_cfg, tmp_path):
    source = dataclasses.replace(tiny_cfg, method="meta-imitation", iterations=2)
    train(source, tmp_path / f"mi{tiny_cfg.seed}", quiet=True)
    theta = run_theta(tmp_path / f"mi{tiny_cfg.seed}")
    cfg = dataclasses.replace(tiny_cfg, method="leaf-critic", init_from=str(tmp_path / "mi{seed}"))
    state = initial_state(Learner(cfg, make(cfg.data.family)), cfg)
    for a, b in zip(jax.tree.leaves(state.params.theta), jax.tree.leaves(theta)):
        np.testing.assert_array_equal(a, b)
    # --no-init-from-log-std: the mean's weights from the source, the log-std at this run's init_log_std
    own_std = dataclasses.replace(cfg, init_from_log_std=False, init_log_std=-2.0)
    mixed = initial_state(Learner(own_std, make(cfg.data.family)), own_std).params.theta
    np.testing.assert_array_equal(mixed["log_std"], np.full_like(theta["log_std"], -2.0))
    assert not np.array_equal(theta["log_std"], mixed["log_std"])
    for a, b in zip(jax.tree.leaves({**mixed, "log_std": theta["log_std"]}), jax.tree.leaves(theta)):
        np.testing.assert_array_equal(a, b)
    fresh = Learner(source, make(cfg.data.family)).init_state(source.seed).params.theta
    assert any(not np.array_equal(a, b) for a, b in zip(jax.tree.leaves(theta), jax.tree.leaves(fresh)))
    other_seed = dataclasses.replace(cfg, seed=tiny_cfg.seed + 1)  # "{seed}" names mi1, which does not exist
    with pytest.raises(BadInput, match="names no run directory"):
        initial_state(Learner(other_seed, make(cfg.data.family)), other_seed)
    wider = dataclasses.replace(cfg, hidden=(8,))
    with pytest.raises(BadInput, match="does not match"):
        initial_state(Learner(wider, make(cfg.data.family)), wider)
