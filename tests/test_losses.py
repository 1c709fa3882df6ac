"""The adaptation losses: the learned ones start as L2 (or as their linear base), and the inner step
carries phi's gradient."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from leafjax.adapt import init_alpha, make_adapt
from leafjax.losses import LOSSES, l2_value, masked_mean
from leafjax.networks import init_policy, make_policy
from leafjax.types import Demos, MetaParams

OBS, ACT, T = 5, 2, 6


def demo(key) -> Demos:
    k1, k2 = jax.random.split(key)
    mask = jnp.arange(T) < 4  # the last two steps are padding
    return Demos(obs=jax.random.normal(k1, (T, OBS)), actions=jax.random.normal(k2, (T, ACT)), mask=mask)


def test_masked_mean_ignores_padding():
    assert float(masked_mean(jnp.array([1.0, 3.0, 100.0]), jnp.array([True, True, False]))) == 2.0


def test_l2_by_hand():
    d = Demos(obs=jnp.zeros((2, OBS)), actions=jnp.array([[1.0, 0.0], [0.0, 2.0]]), mask=jnp.array([True, True]))
    mu = jnp.array([[0.0, 0.0], [0.0, 0.0]])
    assert float(l2_value({}, d, mu)) == pytest.approx((1.0 + 4.0) / 2)


@pytest.mark.parametrize("name", ["metric", "critic"])
def test_learned_losses_equal_l2_at_init(name):
    d = demo(jax.random.PRNGKey(0))
    mu = jax.random.normal(jax.random.PRNGKey(1), (T, ACT))
    phi = LOSSES[name].init(jax.random.PRNGKey(2), OBS, ACT, 8)
    np.testing.assert_allclose(LOSSES[name].value(phi, d, mu), l2_value({}, d, mu), rtol=1e-6)


@pytest.mark.parametrize("name", ["critic-linear", "metric-linear"])
def test_linear_based_losses_equal_their_linear_base_at_init(name):
    """critic-linear's Q and metric-linear's residual are DAML's linear loss (its W, b) plus an MLP that
    starts at 0: the loss, by hand, of a given W and b."""
    d = demo(jax.random.PRNGKey(0))
    mu = jax.random.normal(jax.random.PRNGKey(1), (T, ACT))
    phi = LOSSES[name].init(jax.random.PRNGKey(2), OBS, ACT, 8)
    w = jax.random.normal(jax.random.PRNGKey(3), (ACT, ACT + OBS))
    phi = {**phi, "linear": {"w": w, "b": jnp.array([0.5, -1.0])}}
    f = np.concatenate([mu, d.obs], -1) @ np.asarray(w).T + np.array([0.5, -1.0])
    by_hand = np.sum(f[:4] ** 2) / 4  # the 4 valid steps
    np.testing.assert_allclose(LOSSES[name].value(phi, d, mu), by_hand, rtol=1e-5)
    np.testing.assert_allclose(LOSSES["linear"].value(phi["linear"], d, mu), by_hand, rtol=1e-5)


def test_metric_linear_by_hand():
    """Once its MLP's last layer is off 0, metric-linear is mean_t |W [mu_t, s*_t] + b + MLP_t|^2 over the
    valid steps, MLP_t = tanh([s*_t, a*_t, mu_t] K0 + b0) K1 + b1; its MLP is metric's (same layout)."""
    d = demo(jax.random.PRNGKey(0)).replace(mask=jnp.array([True, False, True, True, False, True]))
    mu = jax.random.normal(jax.random.PRNGKey(1), (T, ACT))
    phi = LOSSES["metric-linear"].init(jax.random.PRNGKey(2), OBS, ACT, 3)
    assert jax.tree.map(jnp.shape, phi["params"]) == jax.tree.map(jnp.shape, LOSSES["metric"].init(
        jax.random.PRNGKey(2), OBS, ACT, 3)["params"])
    w = np.array([[1.0, 0.0, 0.5, 0.0, 0.0, -1.0, 0.0], [0.0, -2.0, 0.0, 0.25, 0.0, 0.0, 1.0]])
    b, k1, b1 = np.array([0.5, -1.0]), np.array([[1.0, -1.0], [0.5, 0.0], [0.0, 2.0]]), np.array([0.1, -0.2])
    phi = {"params": {**phi["params"], "Dense_1": {"kernel": jnp.array(k1), "bias": jnp.array(b1)}},
           "linear": {"w": jnp.array(w), "b": jnp.array(b)}}
    k0, b0 = (np.asarray(phi["params"]["Dense_0"][n]) for n in ("kernel", "bias"))
    obs, act, mu_np = np.asarray(d.obs), np.asarray(d.actions), np.asarray(mu)
    mlp = np.tanh(np.concatenate([obs, act, mu_np], -1) @ k0 + b0) @ k1 + b1
    f = np.concatenate([mu_np, obs], -1) @ w.T + b + mlp
    by_hand = np.sum(f[[0, 2, 3, 5]] ** 2) / 4  # the 4 valid steps
    np.testing.assert_allclose(LOSSES["metric-linear"].value(phi, d, mu), by_hand, rtol=1e-5)
    assert not np.isclose(by_hand, LOSSES["linear"].value(phi["linear"], d, mu), rtol=1e-3)


@pytest.mark.parametrize("name", ["metric", "metric-linear", "critic", "critic-linear", "linear"])
def test_adapted_policy_depends_on_phi(name):
    """d theta' / d phi != 0: the learned loss shapes the inner step (second order)."""
    hidden = (8,)
    mean = make_policy(ACT, hidden, 0.1)
    theta = init_policy(jax.random.PRNGKey(3), OBS, ACT, hidden, 0.1, -1.0)
    loss = LOSSES[name]
    phi = loss.init(jax.random.PRNGKey(4), OBS, ACT, 8)
    adapt = make_adapt(mean, loss, grad_clip=10.0, first_order=False)
    d = jax.tree.map(lambda x: x[None], demo(jax.random.PRNGKey(5)))
    probe = jax.random.normal(jax.random.PRNGKey(6), (3, OBS))

    def out(phi):
        params = MetaParams(theta=theta, alpha=init_alpha(theta, 2, 0.1), phi=phi)
        return jnp.sum(mean(adapt(params, d, 2), probe) ** 2)

    g = jax.grad(out)(phi)
    assert sum(float(jnp.sum(x**2)) for x in jax.tree.leaves(g)) > 0.0


def test_inner_min_action_adapts_as_on_the_moving_frames_alone():
    """make_adapt(min_action=m) gives the theta' that adapting on the demo with its still frames
    masked gives, and differs from adapting on every frame."""
    hidden = (8,)
    mean = make_policy(ACT, hidden, 0.1)
    theta = init_policy(jax.random.PRNGKey(3), OBS, ACT, hidden, 0.1, -1.0)
    d = demo(jax.random.PRNGKey(5))
    d = d.replace(actions=d.actions.at[1].set(0.01))  # frame 1 is still
    params = MetaParams(theta=theta, alpha=init_alpha(theta, 2, 0.1), phi={})
    moving = make_adapt(mean, LOSSES["l2"], 10.0, False, min_action=0.1)(params, jax.tree.map(lambda x: x[None], d), 2)
    masked = d.replace(mask=d.mask.at[1].set(False))
    by_hand = make_adapt(mean, LOSSES["l2"], 10.0, False)(params, jax.tree.map(lambda x: x[None], masked), 2)
    every = make_adapt(mean, LOSSES["l2"], 10.0, False)(params, jax.tree.map(lambda x: x[None], d), 2)
    for a, b, c in zip(jax.tree.leaves(moving), jax.tree.leaves(by_hand), jax.tree.leaves(every)):
        np.testing.assert_allclose(a, b, rtol=1e-6)
    assert any(not np.allclose(a, c) for a, c in zip(jax.tree.leaves(moving), jax.tree.leaves(every)))
