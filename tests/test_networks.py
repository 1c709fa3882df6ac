"""The slots policy: its layout, its mixing by hand, its symmetry, and bad --policy input."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from leafjax import networks
from leafjax.errors import ConfigError
from leafjax.meta import Learner
from tasks import make
from tasks.base import targets_layout
from tasks.registry import UnknownName

HIDDEN = (16, 16)


def test_targets_layout_of_the_reacher_observation():
    # reacher: cos q (0, 1), sin q (2, 3), qdot (4, 5), targets (6-9), deltas (10-13)
    layout = targets_layout(14, 2, 2)
    assert layout.inputs == ((0, 1, 2, 3, 4, 5, 6, 7, 10, 11), (0, 1, 2, 3, 4, 5, 8, 9, 12, 13))
    assert layout.keys == ((6, 7), (8, 9))
    assert make("reacher").slot_layout == layout
    # point_nav: position (0, 1), velocity (2, 3), targets (4-7), deltas (8-11)
    assert make("point_nav").slot_layout.inputs[1] == (0, 1, 2, 3, 6, 7, 10, 11)


@pytest.fixture(scope="module")
def slots():
    layout = targets_layout(14, 2, 2)
    theta = networks.init_policy(jax.random.PRNGKey(0), 14, 2, HIDDEN, 0.5, -1.0, layout)
    theta = {**theta, "score": jax.tree.map(lambda x: x + 0.3, theta["score"])}  # scores that differ by slot
    return layout, theta, networks.make_policy(2, HIDDEN, 0.5, layout)


def test_slots_mean_is_the_score_weighted_mix_of_the_slot_actions(slots):
    layout, theta, mean = slots
    obs = jax.random.normal(jax.random.PRNGKey(1), (5, 14))
    mlp = networks.policy_module(2, HIDDEN, 0.5)
    scorer = networks.score_module(HIDDEN, 0.5)
    act = [mlp.apply(theta["mlp"], obs[:, list(idx)]) for idx in layout.inputs]  # [5, 2] each
    logit = [scorer.apply(theta["score"], obs[:, list(idx)])[:, 0] for idx in layout.keys]
    w0 = 1.0 / (1.0 + jnp.exp(logit[1] - logit[0]))  # softmax of two logits
    expected = w0[:, None] * act[0] + (1 - w0[:, None]) * act[1]
    np.testing.assert_allclose(mean(theta, obs), expected, rtol=1e-5, atol=1e-6)
    assert float(jnp.min(jnp.abs(w0 - 0.5))) > 1e-3  # the weights are not trivially equal


def test_slots_mean_ignores_the_order_of_the_slots(slots):
    _, theta, mean = slots
    obs = jax.random.normal(jax.random.PRNGKey(2), (7, 14))
    swap = jnp.array([0, 1, 2, 3, 4, 5, 8, 9, 6, 7, 12, 13, 10, 11])
    np.testing.assert_allclose(mean(theta, obs), mean(theta, obs[:, swap]), rtol=1e-5, atol=1e-6)


def test_slots_gradient_reaches_the_scores(slots):
    layout, theta, mean = slots
    obs = jax.random.normal(jax.random.PRNGKey(3), (7, 14))
    g = jax.grad(lambda th: jnp.sum(mean(th, obs) ** 2))(theta)
    assert all(float(jnp.abs(x).max()) > 0 for x in jax.tree.leaves(g["score"]))


def test_policy_errors_name_the_problem(tiny_cfg):
    with pytest.raises(UnknownName, match="unknown policy 'bogus'; valid: mlp, slots"):
        Learner(dataclasses.replace(tiny_cfg, policy="bogus"), make("point_nav"))
    with pytest.raises(ConfigError, match="door family's observation lists no target slots"):
        Learner(dataclasses.replace(tiny_cfg, policy="slots"), make("door"))
