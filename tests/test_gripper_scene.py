"""The gripper scenes are the ones the shipped checkpoints and datasets were made in.

``tests/data/gripper_{door,pick,mixed}.xml`` are the MJCF that ``tasks.gripper.build_scene``
generated at commit 14ae1ef, before the scene became ``tasks/gripper.xml``; each family's compiled
model must equal the model compiled from that text in every array and option.
``tests/data/gripper_trajectories.npz`` holds, from the same commit (CPU, this suite's XLA flags),
a reset and ``N_STEPS`` steps with fixed actions of each family, with the expert's and the
gesture's action and the reward at every state; the families must reproduce them bit for bit.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from tasks import gripper_scene as S
from tasks.gripper import Door, GripperConfig
from tasks.registry import make

DATA = Path(__file__).parent / "data"
FAMILIES = ("door", "pick", "mixed")
N_STEPS = 8


def _model_fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Every array of ``model`` and of its option, statistic and visual structs, by name."""
    fields = {}
    for prefix, obj in (("", model), ("opt.", model.opt), ("stat.", model.stat)):
        for name in dir(obj):
            if name.startswith("_"):
                continue
            value = getattr(obj, name)
            if isinstance(value, (np.ndarray, int, float, bytes)):
                fields[prefix + name] = np.asarray(value)
    for group in ("global_", "quality", "headlight", "map", "scale", "rgba"):
        struct = getattr(model.vis, group)
        for name in dir(struct):
            value = getattr(struct, name)
            if not name.startswith("_") and isinstance(value, (np.ndarray, int, float)):
                fields[f"vis.{group}.{name}"] = np.asarray(value)
    return fields


def trajectory(name: str) -> dict[str, np.ndarray]:
    """Reset and ``N_STEPS`` steps with fixed actions: observations [N_STEPS + 1, obs], rewards,
    successes, qpos and qvel after each step, and the expert's and gesture's action at each state."""
    family = make(name)
    task = family.sample_task(jax.random.PRNGKey(3))
    actions = jax.random.uniform(jax.random.PRNGKey(4), (N_STEPS, 4), minval=-1.0, maxval=1.0)
    zero = jnp.zeros(3)

    def run():
        def record(state):
            return {
                "obs": state.obs,
                "reward": state.reward,
                "success": state.metrics["success"],
                "qpos": state.pipeline_state.qpos,
                "qvel": state.pipeline_state.qvel,
                "expert": family.expert(state, task, zero),
                "gesture": family.gesture(state, task, zero),
            }

        state = family.reset_to_task(jax.random.PRNGKey(5), task)

        def step(state, action):
            state = family.step(state, action)
            return state, record(state)

        _, steps = jax.lax.scan(step, state, actions)
        return jax.tree.map(lambda first, rest: jnp.concatenate([first[None], rest]), record(state), steps)

    return {k: np.asarray(v) for k, v in jax.jit(run)().items()}


@pytest.mark.parametrize("name", FAMILIES)
def test_model_is_the_one_the_checkpoints_were_trained_in(name):
    old = _model_fields(mujoco.MjModel.from_xml_path(str(DATA / f"gripper_{name}.xml")))
    new = _model_fields(make(name).mj_model)
    assert old.keys() == new.keys()
    nan_ok = lambda a: np.issubdtype(a.dtype, np.floating)
    differ = [k for k in old if old[k].shape != new[k].shape or not np.array_equal(old[k], new[k], nan_ok(old[k]))]
    assert not differ, differ
    assert len(old) > 300  # every array of the model was compared, names and ids included


@pytest.mark.parametrize("name", FAMILIES)
def test_trajectory_is_the_one_the_datasets_were_recorded_with(name):
    with np.load(DATA / "gripper_trajectories.npz") as recorded:
        expected = {k.split("/", 1)[1]: recorded[k] for k in recorded.files if k.startswith(name + "/")}
    got = trajectory(name)
    assert expected.keys() == got.keys()
    for k in expected:
        np.testing.assert_array_equal(got[k], expected[k], err_msg=k)
    assert np.abs(np.diff(got["qpos"], axis=0)).max() > 0.01  # the actions did move the hand


def test_scene_file_agrees_with_the_constants_the_rewards_and_experts_use():
    model = mujoco.MjModel.from_xml_path(str(S.SCENE_FILE))
    for axis, name in enumerate(("hand_x", "hand_y", "hand_z")):
        assert tuple(model.joint(name).range) == S.WORKSPACE[axis]
    assert model.joint("finger_l").range[1] == model.joint("finger_r").range[1] == S.FINGER_TRAVEL
    assert model.body("finger_r").pos[0] == -model.body("finger_l").pos[0] == S.FINGER_OPEN
    assert tuple(model.geom("finger_l").size[:2]) == (S.FINGER_RADIUS, S.FINGER_HALF)
    for vel in ("vx", "vy", "vz"):
        assert model.actuator(vel).gainprm[0] == S.HAND_KV * S.MAX_SPEED and model.actuator(vel).biasprm[2] == -S.HAND_KV
    for i in range(S.N_DOORS):
        assert 2 * model.geom(f"door{i}_panel").size[0] == S.DOOR_WIDTH
        assert tuple(model.body(f"door{i}_handle").pos) == S.HANDLE_OFFSET
        assert tuple(model.geom(f"door{i}_handle").size[:2]) == (S.HANDLE_RADIUS, S.HANDLE_HALF)
    for j in range(S.N_BOXES):
        assert tuple(model.geom(f"box{j}").size) == (S.BOX_HALF,) * 3
        assert model.body(f"box{j}").mass[0] == S.BOX_MASS and model.body(f"box{j}").pos[0] == S.BOX_COLUMNS[j]


def test_a_family_carries_its_config_overrides():
    assert make("door").config == Door.default_config() == GripperConfig()
    uncapped = make("door", door_progress_cap=1.0)
    assert uncapped.config == GripperConfig(door_progress_cap=1.0) and uncapped.door_progress_cap == 1.0
    assert make("pick", config=GripperConfig(pick_radius=0.03)).config.pick_radius == 0.03
