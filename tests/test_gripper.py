"""The 3D gripper families: physics sanity, experts and gestures, and no goal leak.

MJX contact scenes are slow on a CPU, and each compile of a 100-step rollout costs tens of
seconds, so every family is rolled out once, in one jitted call (a module-scoped fixture), over a
batch that mixes the expert, the gesture and scripted waypoint programs; the tests read from it.
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from leafjax.dataset import N_FOLDS, fold_of
from tasks import gripper as G
from tasks import gripper_scene as S
from tasks.check import rollout_policy
from tasks.registry import make

T = G.HORIZON
EXPERT, GESTURE, WAYPOINTS = 0, 1, 2
N_EPISODES = {"door": 12, "pick": 12, "mixed": 12}  # expert (and as many gesture) episodes


def _waypoint_action(family, state, target, grip):
    pos = family.gripper_pos(state.pipeline_state)
    vel = jnp.clip(G.EXPERT_GAIN * (target - pos) / G.MAX_SPEED, -1.0, 1.0)
    return jnp.concatenate([vel, grip[None]])


def _run(family, tasks, keys, modes, targets, grips):
    """Episodes [B]: the expert, the gesture, or P-control through ``targets`` [B, T, 3] with
    ``grips`` [B, T] (by ``modes`` [B])."""

    def episode(task, key, mode, target, grip):
        def policy(state, _):
            t = state.info["t"]
            zero = jnp.zeros(3)
            action = jnp.where(mode == EXPERT, family.expert(state, task, zero), family.gesture(state, task, zero))
            return jnp.where(mode == WAYPOINTS, _waypoint_action(family, state, target[t], grip[t]), action)

        return rollout_policy(family, task, key, policy)

    return jax.jit(jax.vmap(episode))(tasks, keys, modes, targets, grips)


def _stack(tasks):
    return jax.tree.map(lambda *x: jnp.stack(x), *tasks)


def _hold(point, n=T):
    return jnp.broadcast_to(jnp.asarray(point, jnp.float32), (n, 3))


def _path(*segments):
    """Concatenates (target [3] or [n, 3], grip, n_steps) segments into targets [T, 3], grips [T]."""
    targets, grips = [], []
    for target, grip, n in segments:
        target = jnp.asarray(target, jnp.float32)
        targets.append(jnp.broadcast_to(target, (n, 3)) if target.ndim == 1 else target)
        grips.append(jnp.full((n,), grip, jnp.float32))
    targets, grips = jnp.concatenate(targets), jnp.concatenate(grips)
    assert targets.shape == (T, 3), targets.shape
    return targets, grips


def _ramp(start, end, n):
    return jnp.linspace(jnp.asarray(start, jnp.float32), jnp.asarray(end, jnp.float32), n)


def _packed_right_layout(n_doors):
    """The doors pushed as far right and as deep as ``door_layout`` goes: far from the MJCF's
    mean layout (hinge frames 4.5 to 13.5 cm right and 3 cm deeper), the last handle near the
    workspace's edge."""
    shift = jnp.full((n_doors,), S._door_row_slack(n_doors))
    y = jnp.full((n_doors,), S.DOOR_Y + S.DOOR_Y_JITTER)
    return jnp.stack([S._door_row_x(shift), y, jnp.zeros(n_doors)], -1)


def _scenarios(name, family, key):
    """(label, task, mode, targets, grips) for the family's batch."""
    n = N_EPISODES[name]
    n_goals = family.n_doors + family.n_boxes
    keys = jax.random.split(key, n)
    base = [family.sample_task(k).replace(goal_idx=jnp.int32(i % n_goals)) for i, k in enumerate(keys)]
    idle_t, idle_g = _hold((0.0, -0.25, 0.2)), jnp.full((T,), -1.0)
    out = [(f"expert{i}", task, EXPERT, idle_t, idle_g) for i, task in enumerate(base)]
    out += [(f"gesture{i}", task, GESTURE, idle_t, idle_g) for i, task in enumerate(base)]
    task = base[0]
    if name == "pick":
        box = np.asarray(task.box_pos[0])
        above, lifted = box + [0, 0, 0.07], box + [0, 0, 0.12]
        for grip, label in ((1.0, "lift_closed"), (-1.0, "lift_open")):
            out.append(
                (
                    label,
                    task,
                    WAYPOINTS,
                    *_path(
                        (above, -1.0, 25),
                        (box, -1.0, 20),
                        (box, grip, 10),
                        (_ramp(box, lifted, 25), grip, 25),
                        (lifted, grip, 20),
                    ),
                )
            )
        out.append(("rest", task, WAYPOINTS, idle_t, idle_g))
    if name == "door":
        # Pull door 2's handle along its arc to 0.6 rad (a handle displacement of 13 cm), in a
        # layout that is not the model's default.
        task = task.replace(door_pos=_packed_right_layout(family.n_doors))
        handle = np.asarray(family.handle_closed(task)[2])
        arc = np.asarray(S._rot_open(jnp.broadcast_to(jnp.array(S.HANDLE_OFFSET), (30, 3)), jnp.linspace(0, 0.6, 30)))
        arc = arc + handle - np.array(S.HANDLE_OFFSET)
        front = handle - [0, G.PRE_GRASP, 0]
        for grip, label in ((1.0, "pull_closed"), (-1.0, "pull_open")):
            out.append(
                (
                    label,
                    task,
                    WAYPOINTS,
                    *_path(
                        (front, -1.0, 25), (handle, -1.0, 20), (handle, grip, 10), (arc, grip, 30), (arc[-1], grip, 15)
                    ),
                )
            )
    if name == "mixed":
        # The same waypoint program (grab box 0 and lift it, then go to a handle) under every goal.
        box = np.asarray(task.box_pos[0])
        handle = np.asarray(family.handle_closed(task)[2])
        program = _path(
            (box + [0, 0, 0.07], -1.0, 20),
            (box, -1.0, 15),
            (box, 1.0, 10),
            (box + [0, 0, 0.1], 1.0, 15),
            (handle - [0, 0.05, 0], -1.0, 40),
        )
        for g in range(n_goals):
            out.append((f"leak{g}", task.replace(goal_idx=jnp.int32(g)), WAYPOINTS, *program))
    return out


@functools.cache
def _results(name):
    family = make(name)
    scen = _scenarios(name, family, jax.random.PRNGKey(7))
    labels = [s[0] for s in scen]
    tasks = _stack([s[1] for s in scen])
    modes = jnp.array([s[2] for s in scen])
    targets = jnp.stack([s[3] for s in scen])
    grips = jnp.stack([s[4] for s in scen])
    # One reset key for every episode, so that the no-leak episodes start identically.
    keys = jnp.broadcast_to(jax.random.PRNGKey(3), (len(scen), 2))
    rollout = _run(family, tasks, keys, modes, targets, grips)
    rollout = jax.tree.map(np.asarray, rollout)
    return family, labels, tasks, rollout


def _episodes(labels, prefix):
    return np.array([i for i, label in enumerate(labels) if label.startswith(prefix)])


def _obs_slices(family):
    """Slices of the observation: gripper pos, object positions [n_objects, 3] (in metres)."""
    return lambda obs: (np.asarray(family.effector(obs)), np.asarray(family.obs_objects(obs)))


@pytest.mark.parametrize("name,size", [("door", 26), ("pick", 26), ("mixed", 44)])
def test_family_compiles_and_steps(name, size):
    family, labels, _, rollout = _results(name)
    assert family.observation_size == size
    assert family.action_size == 4
    assert rollout.obs.shape == (len(labels), T, size)
    assert np.isfinite(rollout.obs).all() and np.isfinite(rollout.reward).all()


@pytest.mark.parametrize("name", ["door", "pick", "mixed"])
def test_expert_succeeds_and_gesture_does_not(name):
    _, labels, _, rollout = _results(name)
    expert = rollout.success[_episodes(labels, "expert"), -1]
    gesture = rollout.success[_episodes(labels, "gesture")]
    assert expert.mean() >= 0.9, expert
    assert not gesture.any(), "a gesture achieved the task"


def test_pick_reward_pays_the_placed_bonus_exactly_while_success_holds():
    """The expert's reward jumps by ``PLACED_BONUS`` at the step its success starts (the distance
    terms move by far less in one step) and stays without such a jump while success holds."""
    family, labels, _, rollout = _results("pick")
    experts = _episodes(labels, "expert")
    success, reward = rollout.success[experts], rollout.reward[experts]
    jump, on = np.diff(reward, axis=1), np.diff(success, axis=1)
    assert (on > 0).any(), "no expert episode reached success"
    assert (jump[on > 0] > G.PLACED_BONUS - 0.05).all(), jump[on > 0]
    assert (np.abs(jump[(on == 0) & (success[:, 1:] > 0)]) < 0.05).all()


def test_box_resting_on_table_stays_put():
    family, labels, _, rollout = _results("pick")
    _, objects = _obs_slices(family)(rollout.obs[_episodes(labels, "rest")[0]])
    drift = np.abs(objects - objects[0]).max()
    assert drift < 5e-4, drift


def test_closed_gripper_carries_box_and_open_one_does_not():
    family, labels, tasks, rollout = _results("pick")
    split = _obs_slices(family)
    for label, should_lift in (("lift_closed", True), ("lift_open", False)):
        e = labels.index(label)
        pos, objects = split(rollout.obs[e])
        start = np.asarray(tasks.box_pos[e, 0])
        lift = objects[-1, 0, 2] - start[2]
        closure = float(family.obs_closure(rollout.obs[e, -1]))
        if should_lift:
            assert lift > 0.08, lift
            assert np.linalg.norm(objects[-1, 0] - pos[-1]) < 0.015
            # the closed fingers stopped on the box: its width, inside box_in_hand's squeeze window
            assert S.CLOSURE_ON_BOX - S.BOX_SQUEEZE[0] < closure < S.CLOSURE_ON_BOX + S.BOX_SQUEEZE[1], closure
        else:
            assert abs(lift) < 0.01, lift
            assert closure < S.FINGERS_OPEN, closure


def test_pulled_handle_opens_its_door_only_at_a_non_default_layout():
    family, labels, tasks, rollout = _results("door")
    split = _obs_slices(family)
    default = family.mj_model.body_pos[np.asarray(family._door_bodies)]
    for label, should_open in (("pull_closed", True), ("pull_open", False)):
        e = labels.index(label)
        task = jax.tree.map(lambda x, e=e: x[e], tasks)
        assert np.linalg.norm(np.asarray(task.door_pos) - default, axis=-1).min() > 0.05
        _, handles = split(rollout.obs[e])
        moved = np.linalg.norm(handles[-1] - np.asarray(family.handle_closed(task)), axis=-1)
        if should_open:
            assert moved[2] > 0.10, moved
            assert moved[0] < 1e-3 and moved[1] < 1e-3, moved
        else:
            assert moved.max() < 0.01, moved


def test_observation_shows_each_tasks_door_layout():
    family, labels, tasks, rollout = _results("door")
    experts = _episodes(labels, "expert")
    _, handles = _obs_slices(family)(rollout.obs[experts, 0])  # [E, n_doors, 3] at the start
    closed = np.asarray(jax.vmap(family.handle_closed)(jax.tree.map(lambda x: x[experts], tasks)))
    np.testing.assert_allclose(handles, closed, atol=1e-5)
    # Every episode starts from the same state: only the layouts differ, and so do the handles.
    layouts = np.asarray(tasks.door_pos[experts])
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert np.abs(layouts[a] - layouts[b]).max() > 0.01
        assert np.abs(handles[a] - handles[b]).max() > 0.01


def test_door_layouts_do_not_overlap_and_keep_handles_in_the_workspace():
    """Over many layouts (and the extremes): panels left to right at least DOOR_GAP apart inside
    DOOR_ROW, and every handle inside the workspace from closed to the expert's pull angle."""
    n = S.N_DOORS
    sampled = jax.vmap(lambda k: S.door_layout(k, n))(jax.random.split(jax.random.PRNGKey(0), 2000))
    left_packed = _packed_right_layout(n).at[:, 0].add(-S._door_row_slack(n))
    layouts = np.concatenate([np.asarray(sampled), np.stack([_packed_right_layout(n), left_packed])])
    edges = layouts[:, :, 0]
    assert (np.diff(edges, axis=1) >= S.DOOR_WIDTH + S.DOOR_GAP - 1e-6).all()
    assert edges.min() >= S.DOOR_ROW[0] - 1e-6 and edges.max() + S.DOOR_WIDTH <= S.DOOR_ROW[1] + 1e-6
    assert np.abs(layouts[:, :, 1] - S.DOOR_Y).max() <= S.DOOR_Y_JITTER + 1e-6
    angles = jnp.linspace(0.0, G.DOOR_OPEN_ANGLE, 8)
    arc = np.asarray(S._rot_open(jnp.broadcast_to(jnp.array(S.HANDLE_OFFSET), (8, 3)), angles))
    handles = layouts[:, :, None, :] + arc  # [layouts, doors, angles, 3]
    for axis, (low, high) in enumerate(S.WORKSPACE):
        assert low <= handles[..., axis].min() and handles[..., axis].max() <= high, axis


@pytest.mark.parametrize("name", ["door", "mixed"])
def test_task_model_puts_doors_and_handles_at_the_task_layout(name):
    """The task's model places each door frame at ``door_pos`` and each handle body where
    ``handle_closed`` says (MuJoCo's C forward on the task's body_pos: an MJX compile costs 30 s
    here; the pull test shows MJX's dynamics follow the same model)."""
    family = make(name)
    task = family.sample_task(jax.random.PRNGKey(0)).replace(door_pos=_packed_right_layout(family.n_doors))
    model = copy.deepcopy(family.mj_model)
    model.body_pos[:] = np.asarray(family.physics_model(task).body_pos)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    handles = np.array([model.body(f"door{i}_handle").id for i in range(family.n_doors)])
    np.testing.assert_allclose(data.xpos[np.asarray(family._door_bodies)], task.door_pos, atol=1e-6)
    np.testing.assert_allclose(data.xpos[handles], family.handle_closed(task), atol=1e-6)


@pytest.mark.parametrize("name", ["door", "pick", "mixed"])
def test_dataset_tasks_are_distinct_so_no_task_is_in_two_folds(name):
    """Tasks drawn as ``leafjax.demos.generate`` draws them (one key per task id), dealt into folds:
    no held-out task is (within 1 mm of) a training task, comparing every task parameter."""
    family, n = make(name), 1000
    tasks = jax.vmap(family.sample_task)(jax.random.split(jax.random.PRNGKey(0), n))
    params = np.concatenate([np.asarray(x, np.float64).reshape(n, -1) for x in jax.tree.leaves(tasks)], axis=1)
    folds = fold_of(np.arange(n))
    for k in range(N_FOLDS):
        held_out, train = params[folds == k], params[folds != k]
        nearest = np.abs(held_out[:, None] - train[None]).max(-1).min()
        assert nearest > 1e-3, (k, nearest)


def test_observation_does_not_reveal_goal():
    family, labels, _, rollout = _results("mixed")
    leak = _episodes(labels, "leak")
    assert len(leak) == family.n_doors + family.n_boxes
    obs = rollout.obs[leak]
    np.testing.assert_array_equal(obs, np.broadcast_to(obs[0], obs.shape))
    # The program did move things, so the check is not vacuous; the rewards differ per goal.
    assert np.abs(obs[0, -1] - obs[0, 0]).max() > 0.1
    assert np.ptp(rollout.reward[leak, -1]) > 0


def test_door_progress_cap_pays_the_opening_past_success_up_to_the_cap():
    """The door reward's progress term, by hand: the goal handle 10 / 22 / 30 cm out pays 0.5 / 1.1 / 1.25
    at the family's default cap of 1.25 and 0.5 / 1 / 1 at a cap of 1 (weight 2); the reach term is the same."""
    door, capped = make("door", door_progress_cap=1.0), make("door")
    assert door.door_progress_cap == 1.0 and capped.door_progress_cap == G.GripperConfig().door_progress_cap == 1.25
    task = dataclasses.replace(door.sample_task(jax.random.PRNGKey(0)), goal_idx=jnp.int32(1))
    data = door.init_data(jax.random.PRNGKey(1), task)
    radius = np.hypot(*S.HANDLE_OFFSET[:2])  # the handle's distance from its hinge axis
    action = jnp.zeros(4)
    for shift, extra in ((0.10, 0.0), (0.22, 0.2), (0.30, 0.5)):
        angle = 2 * np.arcsin(shift / (2 * radius))
        opened = data.replace(qpos=data.qpos.at[door._hinge_q[1]].set(angle))
        assert float(door.handle_displacement(opened, task)[1]) == pytest.approx(shift, abs=1e-5)
        gain = float(capped.reward(opened, action, task) - door.reward(opened, action, task))
        assert gain == pytest.approx(extra, abs=1e-5), shift


def test_the_door_progress_cap_is_the_families_own_and_leaves_pick_alone():
    """A run's family is its registry default (the cap 1.25 with doors); pick has no doors, so its
    reward is the same at any cap."""
    from leafjax.config import Config, DataConfig
    from leafjax.meta import family_of

    for name in ("door", "mixed"):
        assert family_of(Config(data=DataConfig(family=name))).door_progress_cap == 1.25
    pick, other = make("pick"), make("pick", door_progress_cap=1.0)
    task = pick.sample_task(jax.random.PRNGKey(0))
    data = pick.init_data(jax.random.PRNGKey(1), task)
    lifted = data.replace(qpos=data.qpos.at[pick._box_q[task.goal_idx] + 2].add(0.05))
    for d in (data, lifted):
        assert float(pick.reward(d, jnp.zeros(4), task)) == float(other.reward(d, jnp.zeros(4), task))
