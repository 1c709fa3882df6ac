"""tasks/playground.py: a MuJoCo Playground env (FingerTurnHard, its model shipped in the package) as a task
family, stepped on the CPU at a tiny size through leafjax's own recorder (reset, step, expert, success, jitted)."""

from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct

suite = pytest.importorskip("mujoco_playground", reason="the playground extra (docs/playground.md) is not installed"
                            ).dm_control_suite

from leafjax.config import DataConfig  # noqa: E402
from leafjax.demos import generate  # noqa: E402
from tasks.playground import PlaygroundFamily  # noqa: E402


@struct.dataclass
class AngleTask:
    angle: jax.Array  # [] rad, where on the spinner's circle the target sits


def place_target(env, data, task: AngleTask):
    """The target where FingerTurn's own reset would put it for ``task.angle``."""
    hinge = data.xanchor[env._hinge_joint_id]
    pos = data.mocap_pos[env._target_mocap_body_id]
    pos = pos.at[0].set(hinge[0] + env._radius * jnp.sin(task.angle)).at[2].set(hinge[2] + env._radius * jnp.cos(task.angle))
    return data.replace(mocap_pos=data.mocap_pos.at[env._target_mocap_body_id].set(pos))


@pytest.fixture(scope="module")
def finger():
    env = suite.load("FingerTurnHard", config_overrides={"impl": "jax"})
    return PlaygroundFamily(
        env, name="finger_turn", horizon=5, goal_dim=1,
        sample_task=lambda key: AngleTask(angle=jax.random.uniform(key, minval=-jnp.pi, maxval=jnp.pi)),
        place_task=place_target,
        success=lambda env, data, task: env._dist_to_target(data) <= 0.0,
        expert=lambda env, state, task, aim: jnp.zeros(env.action_size),
    )


def test_sizes(finger):
    assert (finger.observation_size, finger.action_size, finger.horizon) == (12, 2, 5)


def test_records_truncated_demos_of_its_tasks(finger):
    demo_set = generate(finger, DataConfig(family="finger_turn", flaw="truncated", steps_left=3, n_tasks=2, n_demos=2))
    assert demo_set.demos.obs.shape == (2, 2, 5, 12) and demo_set.demos.actions.shape == (2, 2, 5, 2)
    assert np.asarray(demo_set.demos.mask).sum(-1).tolist() == [[3, 3], [3, 3]]
    assert np.isfinite(np.asarray(demo_set.demos.obs)).all()
    # the observation's target (entries 9-10, relative to the hinge) sits at the task's angle
    target = np.asarray(demo_set.demos.obs[:, 0, 0, 9:11])
    angle = np.asarray(demo_set.task.angle)
    np.testing.assert_allclose(np.arctan2(target[:, 0], target[:, 1]), angle, atol=1e-4)


def test_refuses_the_warp_implementation():
    warp_env = SimpleNamespace(mjx_model=SimpleNamespace(impl=SimpleNamespace(value="warp")))
    with pytest.raises(ValueError, match="impl"):
        PlaygroundFamily(warp_env, name="x", horizon=1, goal_dim=1, sample_task=None, place_task=None,
                         success=None, expert=None)
