"""The ``reacher`` family: jit smoke test, no goal leak, and its scripted expert."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tasks import check, make
from tasks.reacher import REACH, SUCCESS_RADIUS, inverse_kinematics

N_EPISODES = 500
BATCH = 4
OFFSET = 0.10  # m, the biased-demo offset of the paper's Table 1


@pytest.fixture(scope="module")
def env():
    return make("reacher")


@pytest.fixture(scope="module")
def rollout(env):
    """``rollout(keys [B], offsets [B, 2]) -> (success [B], goal distance [B], aim [B, 2], tip [B, 2])``
    after ``env.horizon`` expert steps aimed at ``goal + offset``; one compile serves every test."""

    def episode(key, offset):
        key_task, key_init = jax.random.split(key)
        task = env.sample_task(key_task)
        state = env.reset_to_task(key_init, task)
        state = jax.lax.fori_loop(0, env.horizon, lambda _, s: env.step(s, env.expert(s, task, offset)), state)
        data = state.pipeline_state
        return env.success(state), env.goal_distance(data, task), task.goal + offset, env.fingertip(data)

    return jax.jit(jax.vmap(episode))


@pytest.fixture(scope="module")
def reset_and_step(env):
    return check.reset_and_step(env)


def test_registered_and_sizes(env):
    assert env.name == "reacher" and env.horizon == 50 and env.goal_dim == 2
    assert env.action_size == 2
    assert env.observation_size == 14


def test_jit_vmap_step(env, reset_and_step):
    keys = jax.random.split(jax.random.PRNGKey(0), BATCH)
    tasks = jax.vmap(env.sample_task)(keys)
    actions = jax.random.uniform(jax.random.PRNGKey(1), (BATCH, env.action_size), minval=-1.0, maxval=1.0)
    _, state = reset_and_step(keys, tasks, actions)
    assert state.obs.shape == (BATCH, env.observation_size)
    assert np.all(np.isfinite(state.obs)) and np.all(state.reward <= 0.0)
    np.testing.assert_array_equal(state.info["t"], 1)


def test_no_goal_leak(env, reset_and_step):
    """Swapping which slot is the goal changes neither the first nor a later observation."""
    half = BATCH // 2
    keys = jax.random.split(jax.random.PRNGKey(2), half)
    tasks = jax.vmap(env.sample_task)(keys)
    swapped = tasks.replace(goal_idx=1 - tasks.goal_idx)
    both = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), tasks, swapped)
    actions = jnp.tile(jax.random.uniform(jax.random.PRNGKey(3), (half, 2), minval=-1.0, maxval=1.0), (2, 1))
    first, second = reset_and_step(jnp.concatenate([keys, keys]), both, actions)
    for state in (first, second):
        np.testing.assert_array_equal(state.obs[:half], state.obs[half:])
    assert np.any(second.reward[:half] != second.reward[half:])  # the goal itself did change


def test_inverse_kinematics_is_finite_everywhere():
    for point in ([0.0, 0.0], [REACH, 0.0], [0.5, -0.5], [0.0, 0.1]):
        q = inverse_kinematics(jnp.array(point), jnp.array([4.0, -7.0]))
        assert np.all(np.isfinite(q))


def test_expert_succeeds(rollout):
    keys = jax.random.split(jax.random.PRNGKey(4), N_EPISODES)
    success, distance, _, _ = rollout(keys, jnp.zeros((N_EPISODES, 2)))
    assert np.mean(success) >= 0.99, f"expert success {np.mean(success):.3f}, worst {np.max(distance):.4f} m"


def test_biased_expert_ends_offset_away(rollout):
    keys = jax.random.split(jax.random.PRNGKey(5), N_EPISODES)
    angle = jax.random.uniform(jax.random.PRNGKey(6), (N_EPISODES,), minval=-jnp.pi, maxval=jnp.pi)
    offsets = OFFSET * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)
    success, distance, aim, tip = map(np.asarray, rollout(keys, offsets))
    reachable = np.linalg.norm(aim, axis=-1) < REACH - 0.01
    assert reachable.sum() > N_EPISODES // 2
    assert not success[reachable].any()
    np.testing.assert_allclose(distance[reachable], OFFSET, atol=SUCCESS_RADIUS / 4)
    # Out of reach, it stretches straight towards the aimed point: as near as the arm can get.
    beyond = np.linalg.norm(aim, axis=-1) > REACH
    assert beyond.any() and np.all(np.isfinite(tip))
    miss = np.linalg.norm(tip - aim, axis=-1)
    np.testing.assert_allclose(miss[beyond], np.linalg.norm(aim[beyond], axis=-1) - REACH, atol=1e-3)
