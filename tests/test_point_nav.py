"""point_nav: jit, the expert, success, and no goal leak in the observation."""

import jax
import jax.numpy as jnp
import numpy as np

from tasks import make
from tasks.point_nav import OBS_SCALE


def expert_episode(env, key, offset):
    key_task, key_reset = jax.random.split(key)
    task = env.sample_task(key_task)
    state = env.reset_to_task(key_reset, task)
    state = jax.lax.fori_loop(0, env.horizon, lambda _, s: env.step(s, env.expert(s, task, offset)), state)
    return env.success(state), env.goal_distance(state.pipeline_state, task)


def test_expert_succeeds_on_99_percent():
    env = make("point_nav")
    success, _ = jax.jit(jax.vmap(lambda k: expert_episode(env, k, jnp.zeros(2))))(
        jax.random.split(jax.random.PRNGKey(0), 1000)
    )
    assert float(success.mean()) >= 0.99


def test_biased_expert_misses_by_the_bias():
    env = make("point_nav")
    success, dist = jax.jit(jax.vmap(lambda k: expert_episode(env, k, jnp.array([0.06, 0.08]))))(
        jax.random.split(jax.random.PRNGKey(1), 100)
    )
    assert not success.any()
    np.testing.assert_allclose(dist, 0.1, atol=2e-3)


def test_observation_layout_and_no_goal_leak():
    env = make("point_nav")
    task = env.sample_task(jax.random.PRNGKey(2))
    state = env.reset_to_task(jax.random.PRNGKey(3), task)
    other = env.reset_to_task(jax.random.PRNGKey(3), task.replace(goal_idx=1 - task.goal_idx))
    np.testing.assert_array_equal(state.obs, other.obs)
    assert state.obs.shape == (env.observation_size,) == (12,)
    np.testing.assert_allclose(state.obs[4:8], OBS_SCALE * task.targets.ravel(), rtol=1e-6)
    np.testing.assert_allclose(state.obs[8:10], state.obs[4:6] - state.obs[0:2], rtol=1e-5, atol=1e-6)


def test_batched_step_and_reward():
    env = make("point_nav")
    tasks = jax.vmap(env.sample_task)(jax.random.split(jax.random.PRNGKey(4), 8))
    states = jax.jit(jax.vmap(env.reset_to_task))(jax.random.split(jax.random.PRNGKey(5), 8), tasks)
    states = jax.jit(jax.vmap(env.step))(states, jnp.ones((8, 2)))
    dist = jax.vmap(env.goal_distance)(states.pipeline_state, tasks)
    np.testing.assert_allclose(states.reward, -dist, rtol=1e-6)
    assert (states.info["t"] == 1).all() and states.obs.shape == (8, 12)


def test_reset_samples_a_task_like_a_plain_brax_env():
    env = make("point_nav")
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    assert state.obs.shape == (12,) and int(state.info["task"].goal_idx) in (0, 1)
