"""``--init-from RUN``: theta starts from another run's latest checkpoint (e.g. meta-imitation's);
with ``--init-from-loss`` alpha and phi too, so that the first adaptation is the source's."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from bench.common import start_state
from leafjax import sharding
from leafjax.errors import ConfigError
from leafjax.meta import Learner, loss_name
from leafjax.methods import get_method
from leafjax.runs import run_params
from leafjax.trainer import initial_state, train
from leafjax.types import Demos
from tasks import make


@pytest.mark.slow
def test_init_from_takes_theta_and_refuses_another_shape(tiny_cfg, tmp_path):
    source = dataclasses.replace(tiny_cfg, method="meta-imitation", iterations=2)
    train(source, tmp_path / f"mi{tiny_cfg.seed}", quiet=True)
    _, src = run_params(tmp_path / f"mi{tiny_cfg.seed}")
    theta = src.theta
    cfg = dataclasses.replace(tiny_cfg, method="leaf-critic", init_from=str(tmp_path / "mi{seed}"))
    state = initial_state(Learner(cfg, make(cfg.data.family)), cfg)
    for a, b in zip(jax.tree.leaves(state.params.theta), jax.tree.leaves(theta)):
        np.testing.assert_array_equal(a, b)
    # bench.time_to_success starts from the same state (it once started fresh, ignoring --init-from)
    tts = start_state(Learner(cfg, make(cfg.data.family)), sharding.mesh_for(cfg))
    for a, b in zip(jax.tree.leaves(tts.params), jax.tree.leaves(state.params)):
        np.testing.assert_array_equal(a[0], b)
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
    with pytest.raises(ConfigError, match="names no run directory"):
        initial_state(Learner(other_seed, make(cfg.data.family)), other_seed)
    wider = dataclasses.replace(cfg, hidden=(8,))
    with pytest.raises(ConfigError, match="does not match"):
        initial_state(Learner(wider, make(cfg.data.family)), wider)
    check_init_from_loss(cfg, src)


def check_init_from_loss(cfg, src):
    """leaf-critic and leaf-metric with a linear base start as the meta-imitation source: its alpha, its
    linear loss as Q's or the residual's base, so the same adaptation loss and adapted theta'; other
    pairings are refused with the reason."""
    family = make(cfg.data.family)
    keys = jax.random.split(jax.random.PRNGKey(7), 3)
    demos = Demos(obs=jax.random.normal(keys[0], (2, 6, family.observation_size)),
                  actions=jax.random.normal(keys[1], (2, 6, family.action_size)), mask=jnp.ones((2, 6), bool))
    mu = jax.random.normal(keys[2], (6, family.action_size))
    source_learner = Learner(dataclasses.replace(cfg, method="meta-imitation"), family)
    theirs = source_learner.adapt(src, demos, cfg.inner_steps)
    for method in ("leaf-critic", "leaf-metric"):
        own = dataclasses.replace(cfg, method=method, critic_base="linear", init_from_loss=True)
        learner = Learner(own, family)
        params = initial_state(learner, own).params
        for a, b in zip(jax.tree.leaves((params.alpha, params.phi["linear"])), jax.tree.leaves((src.alpha, src.phi))):
            np.testing.assert_array_equal(a, b)
        demo = jax.tree.map(lambda x: x[0], demos)
        np.testing.assert_allclose(learner.loss.value(params.phi, demo, mu),
                                   source_learner.loss.value(src.phi, demo, mu), rtol=1e-6)
        ours = learner.adapt(params, demos, cfg.inner_steps)
        for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(theirs)):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
        assert any(not np.allclose(a, b) for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(src.theta)))
    with pytest.raises(ConfigError, match="--critic-base linear"):
        l2_base = dataclasses.replace(cfg, init_from_loss=True)
        initial_state(Learner(l2_base, family), l2_base)
    with pytest.raises(ConfigError, match="needs --init-from"):
        alone = dataclasses.replace(cfg, init_from="", init_from_loss=True)
        initial_state(Learner(alone, family), alone)
    with pytest.raises(ConfigError, match=r"loss \(linear\) cannot start this run's \(metric\)"):
        metric = dataclasses.replace(cfg, method="leaf-metric", init_from_loss=True)
        initial_state(Learner(metric, family), metric)


@pytest.mark.parametrize("method", ["leaf-l2", "bc-few", "meta-imitation"])
def test_critic_base_linear_needs_a_learned_base(tiny_cfg, method):
    """--critic-base linear chooses the base of leaf-critic's Q or leaf-metric's residual; a method
    with neither is refused."""
    cfg = dataclasses.replace(tiny_cfg, method=method, critic_base="linear")
    with pytest.raises(ConfigError, match="only leaf-critic and leaf-metric"):
        Learner(cfg, make(cfg.data.family))


@pytest.mark.parametrize(("method", "base", "loss"), [
    ("leaf-critic", "l2", "critic"), ("leaf-critic", "linear", "critic-linear"),
    ("leaf-metric", "l2", "metric"), ("leaf-metric", "linear", "metric-linear"),
    ("leaf-l2", "l2", "l2"), ("bc-few", "l2", "l2"), ("meta-imitation", "l2", "linear"),
])
def test_loss_name_by_method_and_base(tiny_cfg, method, base, loss):
    assert loss_name(get_method(method), dataclasses.replace(tiny_cfg, method=method, critic_base=base)) == loss
