"""``reacher``: a 2-link planar arm, a goal and a distractor within its reach.

The arm's base is at the origin; its links are ``LINK_LENGTH`` = 0.12 m each (reach 0.24 m) and
its two hinges turn about z.  Targets are uniform (by area) in the annulus
``TARGET_RADII`` = [0.08, 0.22] m around the base, at any angle: never on top of the base, and
always within reach with 2 cm to spare.  Start angles: shoulder uniform in [-pi, pi], elbow
uniform in [-2.5, 2.5] rad.

Observation (14): cos/sin of both joints, joint velocities (in units of ``MAX_JOINT_SPEED``), both
target positions in slot order and the fingertip->target deltas for each (in units of
``OBS_SCALE`` per metre, so the reachable disc is the unit disc).  The goal's slot is random, so
nothing in the observation says which target is the goal.
Action: the commanded joint velocities in [-1, 1]^2, times ``MAX_JOINT_SPEED`` rad/s (velocity
servos).  Reward: minus the fingertip-goal distance in metres.  Success: the fingertip within
2 cm of the goal at the end of the 50-step episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from tasks.base import SlotLayout, TargetsTask, TaskFamily, on_plane, planar_scene, targets_layout, velocity_servo

LINK_LENGTH = 0.12  # m, both links
REACH = 2 * LINK_LENGTH
TARGET_RADII = (0.08, 0.22)  # m: targets are uniform by area in this annulus around the base
START_ELBOW = 2.5  # rad: the elbow starts uniform in [-2.5, 2.5] (the shoulder in [-pi, pi])
MAX_JOINT_SPEED = 2.0  # rad/s at |action| = 1
SERVO_GAIN = 0.05  # N m s/rad: torque = SERVO_GAIN * (MAX_JOINT_SPEED * ctrl - qvel)
SUCCESS_RADIUS = 0.02  # m
OBS_SCALE = 1.0 / REACH
EXPERT_GAIN = 4.0  # 1/s: the expert commands joint velocity = gain * joint-angle error
N_TARGETS = 2

# Velocity servos: with the arm's inertia (at most ~2e-3 kg m^2 about the shoulder, arm straight)
# the joints settle at MAX_JOINT_SPEED * ctrl within a time constant of at most ~0.04 s;
# implicitfast integrates the servos' velocity feedback implicitly, so the 0.02 s step is stable.
# The arm lies in the horizontal plane, so gravity exerts no torque about its hinges.  No contacts
# are needed.  The targets are mocap bodies placed at reset so that renders show them.
_XML = planar_scene(
    "reacher",
    f"""
    <body name="link1" pos="0 0 0.01">
      <joint name="shoulder" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 {LINK_LENGTH} 0 0" size="0.01" mass="0.05" rgba="0.2 0.4 0.9 1"/>
      <body name="link2" pos="{LINK_LENGTH} 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 {LINK_LENGTH} 0 0" size="0.01" mass="0.05" rgba="0.2 0.4 0.9 1"/>
        <site name="fingertip" pos="{LINK_LENGTH} 0 0" size="0.012" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
""",
    'type="box" size="0.015 0.015 0.015"',
    0.01,
    [velocity_servo("shoulder", SERVO_GAIN, MAX_JOINT_SPEED), velocity_servo("elbow", SERVO_GAIN, MAX_JOINT_SPEED)],
)


ReacherTask = TargetsTask  # targets [2, 2]


def wrap_angle(angle: jax.Array) -> jax.Array:
    """``angle`` wrapped into [-pi, pi)."""
    return (angle + jnp.pi) % (2 * jnp.pi) - jnp.pi


def inverse_kinematics(point: jax.Array, qpos: jax.Array) -> jax.Array:
    """The joint angles ``[2]`` that put the fingertip nearest ``point`` ``[2]`` (m).

    Of the two elbow solutions it returns the one nearest ``qpos`` ``[2]`` (wrapped L1 distance,
    which the expert's P-control decreases monotonically, so its choice does not flip mid-way).
    A point out of reach gives the straight arm pointing at it; no input gives NaNs.
    """
    cos_elbow = (jnp.sum(point**2) - 2 * LINK_LENGTH**2) / (2 * LINK_LENGTH**2)
    elbow = jnp.arccos(jnp.clip(cos_elbow, -1.0, 1.0)) * jnp.array([1.0, -1.0])  # [2] solutions
    shoulder = jnp.arctan2(point[1], point[0]) - jnp.arctan2(
        LINK_LENGTH * jnp.sin(elbow), LINK_LENGTH * (1 + jnp.cos(elbow))
    )
    solutions = jnp.stack([shoulder, elbow], axis=-1)  # [2 solutions, 2 joints]
    distance = jnp.sum(jnp.abs(wrap_angle(solutions - qpos)), axis=-1)
    return solutions[jnp.argmin(distance)]


class Reacher(TaskFamily):
    name = "reacher"
    horizon = 50
    goal_dim = 2

    def __init__(self):
        super().__init__(mujoco.MjModel.from_xml_string(_XML), n_frames=5)
        self._fingertip = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_SITE, "fingertip")

    @property
    def slot_layout(self) -> SlotLayout:
        return targets_layout(self.observation_size, N_TARGETS, 2)

    def sample_task(self, key: jax.Array) -> ReacherTask:
        key_r, key_angle, key_goal = jax.random.split(key, 3)
        inner, outer = TARGET_RADII
        radius = jnp.sqrt(jax.random.uniform(key_r, (N_TARGETS,), minval=inner**2, maxval=outer**2))
        angle = jax.random.uniform(key_angle, (N_TARGETS,), minval=-jnp.pi, maxval=jnp.pi)
        targets = radius[:, None] * jnp.stack([jnp.cos(angle), jnp.sin(angle)], axis=-1)
        return ReacherTask(targets=targets, goal_idx=jax.random.randint(key_goal, (), 0, N_TARGETS))

    def init_data(self, key: jax.Array, task: ReacherTask) -> mjx.Data:
        qpos = jax.random.uniform(
            key, (2,), minval=jnp.array([-jnp.pi, -START_ELBOW]), maxval=jnp.array([jnp.pi, START_ELBOW])
        )
        mocap = jnp.concatenate([task.targets, jnp.full((N_TARGETS, 1), 0.01)], axis=-1)
        data = mjx.make_data(self.mjx_model).replace(qpos=qpos, mocap_pos=mocap)
        return mjx.forward(self.mjx_model, data)

    def fingertip(self, data: mjx.Data) -> jax.Array:
        """The fingertip's planar position ``[2]`` (m)."""
        return data.site_xpos[self._fingertip, :2]

    def effector(self, obs: jax.Array) -> jax.Array:
        """The fingertip ``[..., 3]``: the first target's position minus the fingertip's delta to it."""
        return on_plane((obs[..., 6:8] - obs[..., 10:12]) / OBS_SCALE, 0.01)

    def observe(self, data: mjx.Data, task: ReacherTask) -> jax.Array:
        deltas = task.targets - self.fingertip(data)
        return jnp.concatenate([
            jnp.cos(data.qpos),
            jnp.sin(data.qpos),
            data.qvel / MAX_JOINT_SPEED,
            OBS_SCALE * task.targets.ravel(),
            OBS_SCALE * deltas.ravel(),
        ])

    def goal_distance(self, data: mjx.Data, task: ReacherTask) -> jax.Array:
        return jnp.linalg.norm(self.fingertip(data) - task.goal)

    def reward(self, data: mjx.Data, action: jax.Array, task: ReacherTask) -> jax.Array:
        return -self.goal_distance(data, task)

    def is_success(self, data: mjx.Data, task: ReacherTask) -> jax.Array:
        return self.goal_distance(data, task) < SUCCESS_RADIUS

    def expert(self, state, task: ReacherTask, aim_offset: jax.Array) -> jax.Array:
        """P-control on the joint angles that put the fingertip at ``goal + aim_offset``.

        The angles come from analytic IK (the elbow solution nearest the current configuration);
        the arm settles there and halts, or, for a point out of reach, points straight at it.
        """
        qpos = state.pipeline_state.qpos
        error = wrap_angle(inverse_kinematics(task.goal + aim_offset, qpos) - qpos)
        return jnp.clip(EXPERT_GAIN * error / MAX_JOINT_SPEED, -1.0, 1.0)
