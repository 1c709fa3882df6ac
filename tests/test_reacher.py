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


def test_miss_analysis_of_the_shipped_run_is_consistent():
    """experiments.reacher_misses on the shipped seed 0 (its dataset is regenerated if absent): the
    final miss vector's length is the last goal distance, and the arm ends nearer the goal than it
    starts in most episodes."""
    from experiments.reacher_misses import final_misses

    distance, miss, separation = final_misses("checkpoints/table1/reacher/leaf-metric/seed0", 20)
    assert distance.shape == (20, 50) and miss.shape == separation.shape == (20, 2)
    np.testing.assert_allclose(np.linalg.norm(miss, axis=1), distance[:, -1], rtol=1e-4)
    assert np.mean(distance[:, -1] < distance[:, 0]) >= 0.8


def test_slot_choice_of_the_shipped_run_is_consistent():
    """experiments.slot_choice on the shipped seed 0: with two slots the goal's weight is the largest
    exactly when it is over one half, the adapted scores choose the goal in most episodes, and the
    episodes where they choose it succeed more often than the others."""
    from experiments.slot_choice import slot_choice

    goal_weight, right, success, ends, targets, goal_idx = slot_choice(
        "checkpoints/table1/reacher/leaf-metric/seed0", None, None, 40)
    assert goal_weight.shape == right.shape == success.shape == goal_idx.shape == (40,)
    assert ends.shape == (40, 2) and targets.shape == (40, 2, 2)
    # biased demos end near goal + the dataset's bias (10 cm), within the arm's reach and the expert's noise
    bias = np.median(ends - targets[np.arange(40), goal_idx], axis=0)
    assert 0.07 < np.linalg.norm(bias) < 0.13
    np.testing.assert_array_equal(right, goal_weight > 0.5)
    assert right.mean() >= 0.7
    assert success[right].mean() >= 0.7
    if (~right).any():
        assert success[right].mean() > success[~right].mean()


def test_end_rules_by_hand():
    """Demos that end 8 cm to the right of the goal: the nearest end is the distractor in the first
    episode (it lies 2 cm from the end), the goal in the others; subtracting the fold's median
    offset (8 cm) finds the goal in all three."""
    from experiments.slot_choice import end_rules, goal_separation

    targets = np.array([[[0.0, 0.0], [0.1, 0.0]], [[0.3, 0.3], [0.0, 0.3]], [[-0.2, 0.0], [0.2, 0.0]]])
    goal_idx = np.array([0, 0, 1])
    ends = targets[np.arange(3), goal_idx] + np.array([0.08, 0.0])
    rules = end_rules(ends, targets, goal_idx)
    np.testing.assert_array_equal(rules["nearest end"], [False, True, True])
    np.testing.assert_array_equal(rules["bias-corrected"], [True, True, True])
    np.testing.assert_allclose(goal_separation(targets, goal_idx), [0.1, 0.3, 0.4])
