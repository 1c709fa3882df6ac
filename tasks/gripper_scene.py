"""The gripper scene (``gripper.xml``), its door layouts, and readouts of its physics state.

Scene: a table plane at z = 0; a two-finger gripper without an arm, moved by x/y/z velocity
servos on slide joints, whose two capsule fingers point forward (+y) and close along world x;
``n_doors`` doors in a row at the back (each a panel on a damped vertical hinge, with a vertical
bar handle in front of it that is free to spin about its own axis); ``n_boxes`` free boxes on the
table in front of the doors.  The gripper position is the grasp centre, midway between the fingers.
``gripper.xml`` holds the scene with 3 doors and 3 boxes; ``scene_model`` drops the ones a family
does not have.

A task's door layout (``door_layout``) places the closed panels left to right across the
workspace's width, at least ``DOOR_GAP`` apart (uniformly over all such rows), each at its own
depth; ``GripperScene.physics_model`` moves the door frames there, so every task is its own scene.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx

from tasks.base import TaskFamily

SCENE_FILE = Path(__file__).with_name("gripper.xml")
N_FRAMES = 2  # physics steps (0.02 s, the file's timestep) per control step: 0.04 s, an episode 4 s

# The numbers that the rewards and experts share with gripper.xml (a test checks they agree).
MAX_SPEED = 0.5  # m/s at |action| = 1
HAND_KV = 20.0  # N s/m: velocity servo gain; time constant hand mass / kv = 0.02 s
FINGER_RADIUS = 0.008  # m: capsule fingers, horizontal along y (pointing forward)
FINGER_HALF = 0.015  # m: half length of a finger's capsule segment
FINGER_OPEN = 0.05  # m: finger axis to grasp centre when fully open (gap 8.4 cm)
FINGER_TRAVEL = FINGER_OPEN - FINGER_RADIUS  # m: closure q at which the fingers touch
HAND_Z_MIN = FINGER_RADIUS + 0.001  # grasp centre height at which the fingers touch z = 0

# Workspace of the grasp centre (the hand's slide joints are limited to it).
WORKSPACE = ((-0.5, 0.5), (-0.35, 0.35), (HAND_Z_MIN, 0.35))

# Doors: hinge at the left edge of each panel, which swings towards the gripper (-y) on opening.
# Per task, the closed panels lie in DOOR_ROW, in slot order from left to right, at least DOOR_GAP
# apart, and each front face at DOOR_Y +- DOOR_Y_JITTER: every handle stays inside the workspace,
# also along the expert's pull, and in mixed clear of the boxes.
N_DOORS = 3
DOOR_ROW = WORKSPACE[0]  # x range of the row of closed panels
DOOR_GAP = 0.02  # m: least gap between neighbouring panels
DOOR_Y = 0.3  # mean front face of the closed panels
DOOR_Y_JITTER = 0.03  # m: each door's depth is uniform in DOOR_Y +- this
DOOR_WIDTH = 0.26
HANDLE_RADIUS = 0.01
HANDLE_HALF = 0.04
HANDLE_OFFSET = (0.22, -0.06, 0.12)  # handle bar centre in the door frame (closed: world axes)

# Boxes: start inside one of N_BOXES columns of the table (a random permutation), so they never
# overlap and an open gripper around one never touches another.
N_BOXES = 3
BOX_HALF = 0.02
BOX_MASS = 0.1
BOX_COLUMNS = (-0.2, 0.0, 0.2)

# The grasp readouts' thresholds.
FINGERS_OPEN = 0.005  # m: closure below which the fingers count as open
FINGERS_STILL = 0.02  # m/s: the grasp is settled (fingers still) before pulling or lifting
CLOSURE_ON_BAR = FINGER_TRAVEL - HANDLE_RADIUS
CLOSURE_ON_BOX = FINGER_TRAVEL - BOX_HALF
BOX_SQUEEZE = (0.01, 0.008)  # m: box_in_hand's closure window, below and above CLOSURE_ON_BOX


@struct.dataclass
class GripperTask:
    door_pos: jax.Array  # [n_doors, 3] hinge-frame positions (m), left to right = observation slot order
    box_pos: jax.Array  # [n_boxes, 3] box start centres (m), in observation slot order
    goal_idx: jax.Array  # [] int32: < n_doors opens that door, else picks box goal_idx - n_doors


def _door_row_slack(n_doors: int) -> float:
    """The free width (m) of DOOR_ROW once ``n_doors`` panels and their least gaps are placed."""
    return DOOR_ROW[1] - DOOR_ROW[0] - n_doors * DOOR_WIDTH - (n_doors - 1) * DOOR_GAP


def _door_row_x(shift: jax.Array) -> jax.Array:
    """Hinge-frame x (the panels' left edges) [n_doors] of the row whose door ``i`` is pushed
    ``shift[i]`` (non-decreasing, within the slack) right of the tightest packing at the left."""
    return DOOR_ROW[0] + jnp.arange(shift.shape[0]) * (DOOR_WIDTH + DOOR_GAP) + shift


def door_layout(key: jax.Array, n_doors: int) -> jax.Array:
    """A random row of doors: hinge-frame positions [n_doors, 3] (m), the foot of each hinge.

    Sorted uniform shifts split the slack into the n_doors + 1 gaps uniformly over the simplex, so
    every non-overlapping row in DOOR_ROW is equally likely; each door's depth is drawn apart.
    """
    key_x, key_y = jax.random.split(key)
    shift = jnp.sort(jax.random.uniform(key_x, (n_doors,), maxval=_door_row_slack(n_doors)))
    y = DOOR_Y + jax.random.uniform(key_y, (n_doors,), minval=-DOOR_Y_JITTER, maxval=DOOR_Y_JITTER)
    return jnp.stack([_door_row_x(shift), y, jnp.zeros(n_doors)], -1)


def mean_door_layout(n_doors: int) -> jax.Array:
    """The expected row of ``door_layout`` [n_doors, 3]: even gaps, every door at DOOR_Y.  The
    scene's model places the doors here; each task's ``physics_model`` moves them."""
    shift = _door_row_slack(n_doors) * jnp.arange(1, n_doors + 1) / (n_doors + 1)
    return jnp.stack([_door_row_x(shift), jnp.full(n_doors, DOOR_Y), jnp.zeros(n_doors)], -1)


def scene_model(n_doors: int, n_boxes: int) -> mujoco.MjModel:
    """The scene with doors ``0 .. n_doors - 1`` and boxes ``0 .. n_boxes - 1`` (0..3 each).

    Doors and boxes are dropped from the file's full scene in ``MjSpec`` rather than added to an
    empty one: the file then opens on its own in MuJoCo's viewer as the mixed scene, and the
    kept elements compile in the file's order, into the same model the generated MJCF gave.
    """
    assert 0 <= n_doors <= N_DOORS and 0 <= n_boxes <= N_BOXES
    spec = mujoco.MjSpec.from_file(str(SCENE_FILE))
    spec.modelname = f"gripper_{n_doors}doors_{n_boxes}boxes"
    doors = [f"door{i}" for i in range(n_doors, N_DOORS)]
    boxes = [f"box{j}" for j in range(n_boxes, N_BOXES)]
    dropped_geoms = {f"{door}_handle" for door in doors} | set(boxes)
    for pair in list(spec.pairs):  # each pair's geom2 is a handle or a box
        if pair.geomname2 in dropped_geoms:
            spec.delete(pair)
    for body in [f"{door}_frame" for door in doors] + boxes:
        spec.delete(spec.body(body))
    # The mean layout as float32 values: the generated MJCF wrote them so.
    for i, pos in enumerate(np.asarray(mean_door_layout(n_doors)).tolist()):
        spec.body(f"door{i}_frame").pos = pos
    return spec.compile()


def _rot_open(v: jax.Array, angle: jax.Array) -> jax.Array:
    """Rotates ``v`` [..., 3] about -z by ``angle`` [...] (the doors' opening direction)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def held_between_fingers(rel: jax.Array, closure: jax.Array, closing: tuple[float, float], half_y: float,
                         half_z: float) -> jax.Array:
    """[n] bool: objects at ``rel`` [n, 3] from the gripper lie between its fingers (within 1.2 cm along x,
    ``half_y`` and ``half_z`` across) while the finger closure is inside ``closing`` (lo, hi): squeezed on them."""
    squeezing = (closure > closing[0]) & (closure < closing[1])
    between = (jnp.abs(rel[:, 0]) < 0.012) & (jnp.abs(rel[:, 1]) < half_y) & (jnp.abs(rel[:, 2]) < half_z)
    return squeezing & between


class GripperScene(TaskFamily):
    """The scene's model with ``n_doors`` doors and ``n_boxes`` boxes, moved per task, and pure
    readouts of its physics state; ``tasks.gripper.GripperFamily`` adds the tasks on it."""

    n_doors: int
    n_boxes: int

    def __init__(self):
        mj_model = scene_model(self.n_doors, self.n_boxes)
        super().__init__(mj_model, n_frames=N_FRAMES)
        qadr = lambda name: int(mj_model.jnt_qposadr[mj_model.joint(name).id])
        vadr = lambda name: int(mj_model.jnt_dofadr[mj_model.joint(name).id])
        self._fingers_q = jnp.array([qadr("finger_l"), qadr("finger_r")])
        self._fingers_v = jnp.array([vadr("finger_l"), vadr("finger_r")])
        self._hinge_q = jnp.array([qadr(f"door{i}") for i in range(self.n_doors)], jnp.int32)
        self._box_q = jnp.array([qadr(f"box{j}") for j in range(self.n_boxes)], jnp.int32)
        # The door frames are static bodies, moved per task through the model's body_pos: MJX places
        # mocap bodies after the kinematic tree, so a hinged door cannot hang on a mocap frame.
        self._door_bodies = jnp.array([mj_model.body(f"door{i}_frame").id for i in range(self.n_doors)], jnp.int32)

    def physics_model(self, task: GripperTask) -> mjx.Model:
        """The scene with its door frames at ``task.door_pos`` (each door's hinge, panel and handle
        follow their frame); without doors, the shared model."""
        if self.n_doors == 0:
            return self.mjx_model
        body_pos = self.mjx_model.body_pos.at[self._door_bodies].set(task.door_pos)
        return self.mjx_model.replace(body_pos=body_pos)

    def gripper_pos(self, data: mjx.Data) -> jax.Array:
        """The grasp centre [3] (the hand's slide joints are world coordinates)."""
        return data.qpos[:3]

    def closure(self, data: mjx.Data) -> jax.Array:
        """Mean finger travel from fully open [] (m); ``FINGER_TRAVEL`` is fully closed."""
        return jnp.mean(data.qpos[self._fingers_q])

    def door_angles(self, data: mjx.Data) -> jax.Array:
        return data.qpos[self._hinge_q]

    def handle_pos(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """Handle bar centres [n_doors, 3], exact for the current joint positions."""
        offset = jnp.broadcast_to(jnp.array(HANDLE_OFFSET), (self.n_doors, 3))
        return task.door_pos + _rot_open(offset, self.door_angles(data))

    def handle_closed(self, task: GripperTask) -> jax.Array:
        """Handle bar centres [n_doors, 3] with every door of ``task`` closed."""
        return task.door_pos + jnp.array(HANDLE_OFFSET)

    def handle_displacement(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """[n_doors] distance of each handle from its closed position (m)."""
        return jnp.linalg.norm(self.handle_pos(data, task) - self.handle_closed(task), axis=-1)

    def box_pos(self, data: mjx.Data) -> jax.Array:
        """Box centres [n_boxes, 3]."""
        return data.qpos[self._box_q[:, None] + jnp.arange(3)]

    def box_in_hand(self, data: mjx.Data) -> jax.Array:
        """[n_boxes] bool: the box is between the fingers, which are closed on it."""
        closing = (CLOSURE_ON_BOX - BOX_SQUEEZE[0], CLOSURE_ON_BOX + BOX_SQUEEZE[1])
        return held_between_fingers(self.box_pos(data) - self.gripper_pos(data), self.closure(data), closing,
                                    BOX_HALF + FINGER_HALF, BOX_HALF)

    def box_held(self, data: mjx.Data) -> jax.Array:
        """[n_boxes] bool: in hand and off the table."""
        return self.box_in_hand(data) & (self.box_pos(data)[:, 2] > BOX_HALF + 0.01)

    def handle_in_hand(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """[n_doors] bool: the handle bar is between the fingers, which are closed on it."""
        return held_between_fingers(self.handle_pos(data, task) - self.gripper_pos(data), self.closure(data),
                                    (CLOSURE_ON_BAR - 0.004, FINGER_TRAVEL - 0.003), HANDLE_RADIUS + FINGER_HALF,
                                    HANDLE_HALF)

    def fingers_open(self, data: mjx.Data) -> jax.Array:
        return self.closure(data) < FINGERS_OPEN

    def fingers_still(self, data: mjx.Data) -> jax.Array:
        return jnp.abs(jnp.mean(data.qvel[self._fingers_v])) < FINGERS_STILL
