"""point_nav: jit, the expert, success, and no goal leak in the observation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tasks import check, make
from tasks.point_nav import OBS_SCALE

BATCH = 8  # tasks of the reset-and-step tests (one compile serves both)


@pytest.fixture(scope="module")
def env():
    return make("point_nav")


@pytest.fixture(scope="module")
def expert_episodes(env):
    """``(keys [B], offsets [B, 2]) -> (success [B], goal distance [B])`` after ``env.horizon``
    expert steps aimed at ``goal + offset``; one compile serves both expert tests."""

    def episode(key, offset):
        key_task, key_reset = jax.random.split(key)
        task = env.sample_task(key_task)
        state = env.reset_to_task(key_reset, task)
        state = jax.lax.fori_loop(0, env.horizon, lambda _, s: env.step(s, env.expert(s, task, offset)), state)
        return env.success(state), env.goal_distance(state.pipeline_state, task)

    return jax.jit(jax.vmap(episode))


@pytest.fixture(scope="module")
def reset_and_step(env):
    return check.reset_and_step(env)


def test_expert_succeeds_on_99_percent(expert_episodes):
    success, _ = expert_episodes(jax.random.split(jax.random.PRNGKey(0), 1000), jnp.zeros((1000, 2)))
    assert float(success.mean()) >= 0.99


def test_biased_expert_misses_by_the_bias(expert_episodes):
    offsets = jnp.tile(jnp.array([0.06, 0.08]), (1000, 1))  # 10 cm
    success, dist = expert_episodes(jax.random.split(jax.random.PRNGKey(1), 1000), offsets)
    assert not success.any()
    np.testing.assert_allclose(dist, 0.1, atol=2e-3)


def test_observation_layout_and_no_goal_leak(env, reset_and_step):
    """The same start with the goal in the other slot gives the same observation."""
    half = BATCH // 2
    tasks = jax.vmap(env.sample_task)(jax.random.split(jax.random.PRNGKey(2), half))
    swapped = tasks.replace(goal_idx=1 - tasks.goal_idx)
    both = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), tasks, swapped)
    keys = jnp.tile(jax.random.split(jax.random.PRNGKey(3), half), (2, 1))
    state, _ = reset_and_step(keys, both, jnp.zeros((BATCH, 2)))
    np.testing.assert_array_equal(state.obs[:half], state.obs[half:])
    assert state.obs.shape == (BATCH, env.observation_size) == (BATCH, 12)
    np.testing.assert_allclose(state.obs[:half, 4:8], OBS_SCALE * tasks.targets.reshape(half, 4), rtol=1e-6)
    np.testing.assert_allclose(state.obs[:, 8:10], state.obs[:, 4:6] - state.obs[:, 0:2], rtol=1e-5, atol=1e-6)


def test_batched_step_and_reward(env, reset_and_step):
    tasks = jax.vmap(env.sample_task)(jax.random.split(jax.random.PRNGKey(4), BATCH))
    _, states = reset_and_step(jax.random.split(jax.random.PRNGKey(5), BATCH), tasks, jnp.ones((BATCH, 2)))
    dist = jax.vmap(env.goal_distance)(states.pipeline_state, tasks)
    np.testing.assert_allclose(states.reward, -dist, rtol=1e-6)
    assert (states.info["t"] == 1).all() and states.obs.shape == (BATCH, 12)


def test_reset_samples_a_task_like_a_plain_brax_env(env):
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    assert state.obs.shape == (12,) and int(state.info["task"].goal_idx) in (0, 1)
