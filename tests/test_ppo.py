"""GAE, returns, the clipped surrogate and the linear baseline against hand-computed values."""

import jax.numpy as jnp
import numpy as np
import pytest

from leafjax import ppo


def test_gae_matches_hand_computation():
    rewards = jnp.array([1.0, 2.0, 3.0])
    values = jnp.array([0.5, 1.0, 1.5])
    # deltas: 1 + .9*1 - .5 = 1.4; 2 + .9*1.5 - 1 = 2.35; 3 - 1.5 = 1.5 (no value after the end)
    # A2 = 1.5; A1 = 2.35 + .72*1.5 = 3.43; A0 = 1.4 + .72*3.43 = 3.8696
    adv, targets = ppo.gae(rewards, values, gamma=0.9, lam=0.8)
    np.testing.assert_allclose(adv, [3.8696, 3.43, 1.5], rtol=1e-6)
    np.testing.assert_allclose(targets, [4.3696, 4.43, 3.0], rtol=1e-6)


def test_gae_with_lambda_one_is_return_minus_value():
    rewards = jnp.array([[1.0, 0.0], [0.0, 1.0], [2.0, 1.0]])  # [T=3, E=2]
    values = jnp.array([[0.3, 0.1], [0.2, 0.0], [0.1, -0.5]])
    adv, _ = ppo.gae(rewards, values, gamma=0.5, lam=1.0)
    returns = ppo.discounted_returns(rewards, 0.5)
    # returns by hand: env0: 1 + .5*0 + .25*2 = 1.5, 0 + .5*2 = 1, 2; env1: 0 + .5 + .25 = .75, 1.5, 1
    np.testing.assert_allclose(returns, [[1.5, 0.75], [1.0, 1.5], [2.0, 1.0]], rtol=1e-6)
    np.testing.assert_allclose(adv, returns - values, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(
    "logp, adv, expected",
    [
        # ratio 1: the surrogate is the advantage itself
        (0.0, 1.0, 1.0),
        # ratio 2 > 1.2 with A > 0: clipped to 1.2 * A
        (np.log(2.0), 1.0, 1.2),
        # ratio 2 with A < 0: the unclipped 2 * A is the smaller (pessimistic) one
        (np.log(2.0), -1.0, -2.0),
        # ratio 0.5 < 0.8 with A > 0: unclipped 0.5 is smaller
        (np.log(0.5), 1.0, 0.5),
        # ratio 0.5 with A < 0: clipped 0.8 * -1 is smaller
        (np.log(0.5), -1.0, -0.8),
    ],
)
def test_clipped_surrogate_single_sample(logp, adv, expected):
    loss = ppo.clipped_surrogate(jnp.array([logp]), jnp.array([0.0]), jnp.array([adv]), clip=0.2)
    np.testing.assert_allclose(loss, -expected, rtol=1e-6)


def test_clipped_surrogate_averages():
    logp = jnp.log(jnp.array([1.0, 2.0]))
    loss = ppo.clipped_surrogate(logp, jnp.zeros(2), jnp.array([1.0, -1.0]), clip=0.2)
    np.testing.assert_allclose(loss, -(1.0 - 2.0) / 2, rtol=1e-6)


def test_linear_baseline_fits_a_function_of_its_features():
    rng = np.random.default_rng(0)
    obs = jnp.asarray(rng.normal(size=(10, 6, 3)), jnp.float32)  # [T, E, obs]
    t = jnp.arange(10.0)[:, None] / 10
    target = 2.0 * obs[..., 0] - obs[..., 1] ** 2 + 3.0 * t - 1.0
    values = ppo.linear_baseline(obs, target, reg=1e-8)
    np.testing.assert_allclose(values, target, atol=1e-3)


def test_normalise():
    x = ppo.normalise(jnp.array([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_allclose([x.mean(), x.std()], [0.0, 1.0], atol=1e-6)
