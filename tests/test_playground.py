"""tasks/playground.py: a MuJoCo Playground env (FingerTurnHard, its model shipped in the package) as a task
family, stepped on the CPU at a tiny size through leafjax's own recorder (reset, step, expert, success, jitted);
and the worked example, examples/playground_reacher.py (ReacherHard), recorded and meta-trained through train.py."""

from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import struct

suite = pytest.importorskip("mujoco_playground", reason="the playground extra (docs/playground.md) is not installed"
                            ).dm_control_suite

import train  # noqa: E402
from examples import playground_reacher  # noqa: E402
from leafjax.config import DataConfig  # noqa: E402
from leafjax.demos import generate  # noqa: E402
from tasks.playground import PlaygroundFamily  # noqa: E402
from tasks.registry import make  # noqa: E402

REACHER = "examples.playground_reacher:reacher_hard_smoke"  # ReacherHard, 5-step episodes
# The CLI run below records this same dataset (the tiny preset's data with these sizes), so the recorder
# compiled for the demos test serves it too (leafjax.demos caches it per family and config)
REACHER_DATA = DataConfig(family=REACHER, flaw="biased", bias=0.10, n_tasks=10, n_demos=2)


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


@pytest.fixture(scope="module")
def reacher():
    return make(REACHER)  # the instance train.main makes again, in this process


def test_reacher_hard_loads():
    """playground 0.2.0's ReacherHard on mujoco 3.17 (tasks/playground.py's find_body shim)."""
    env = suite.load("ReacherHard", config_overrides={"impl": "jax"})
    assert env.mj_model.nu == 2 and env._radii == pytest.approx(0.025)


def test_reacher_steps_in_jit_and_hides_the_target(reacher):
    assert (reacher.observation_size, reacher.action_size, reacher.horizon, reacher.n_frames) == (8, 2, 5, 8)
    near, far = playground_reacher.TargetTask(jnp.array([0.05, 0.0])), playground_reacher.TargetTask(jnp.array([0.0, 0.2]))

    @jax.jit
    def one_step(task, aim):  # the same start, one expert step toward task.target + aim: (obs before, after, action)
        state = reacher.reset_to_task(jax.random.PRNGKey(0), task)
        action = reacher.expert(state, task, aim)
        return state.obs, reacher.step(state, action).obs, action

    zero = jnp.zeros(2)
    (near_0, near_1, act), (far_0, _, _), (_, _, biased) = one_step(near, zero), one_step(far, zero), one_step(near, jnp.array([0.1, 0.0]))
    np.testing.assert_array_equal(near_0, far_0)  # the observation leaves the target out
    assert not np.allclose(near_0, near_1) and np.isfinite(np.asarray(near_1)).all()
    assert not np.allclose(act, biased)  # a biased demo aims elsewhere


def test_reacher_records_biased_demos(reacher):
    demo_set = generate(reacher, REACHER_DATA)
    assert demo_set.demos.obs.shape == (10, 2, 5, 8) and demo_set.demos.actions.shape == (10, 2, 5, 2)
    assert np.isfinite(np.asarray(demo_set.demos.obs)).all() and np.asarray(demo_set.demos.mask).all()
    radius = np.linalg.norm(np.asarray(demo_set.task.target), axis=-1)
    assert ((radius >= 0.05) & (radius <= 0.2)).all()


@pytest.mark.slow  # about a minute on 2 cores: the train step's compile, MJX physics inside
def test_train_cli_on_the_reacher(reacher, tmp_path):
    """Two iterations of the tiny preset through train.py's main, on the example family named by import path."""
    argv = ["--preset", "tiny", "--data.family", REACHER, "--data.n-tasks", "10", "--data.n-demos", "2",
            "--iterations", "2", "--checkpoint-every", "1", "--run-dir", str(tmp_path / "run"),
            "--data-dir", str(tmp_path / "data"), "--quiet"]
    assert train.main(argv) == 0
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("iteration")
