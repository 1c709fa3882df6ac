"""Offscreen pictures of a family's scene: ``python -m tasks.render FAMILY [--out PNG]``.

Renders one sampled task after each of ``--steps`` expert steps (0 = the start), side by side, with
the goal object drawn red and the other objects grey.  Needs an offscreen OpenGL: ``MUJOCO_GL=egl``
(Mesa's EGL works on a CPU machine) or ``osmesa``.  MuJoCo reads it when it is first imported,
so ``main`` re-executes itself with ``MUJOCO_GL=egl`` when it is unset.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from PIL import Image

from tasks.base import Task, TaskFamily
from tasks.registry import FAMILIES, family_arg, make

GOAL_RGB = (0.85, 0.15, 0.15)
OTHER_RGB = (0.55, 0.55, 0.55)


def _goal_geoms(family: TaskFamily, task: Task) -> tuple[list[int], int]:
    """The geom ids of all candidate goal objects (in goal-index order), and the goal's."""
    model = family.mj_model
    if hasattr(family, "n_doors"):
        names = [f"door{i}_handle" for i in range(family.n_doors)] + [f"box{j}" for j in range(family.n_boxes)]
        ids = [model.geom(name).id for name in names]
    else:  # point_nav / reacher style: mocap bodies target0, target1, ...
        ids = [int(model.body(f"target{k}").geomadr[0]) for k in range(task.targets.shape[0])]
    return ids, ids[int(task.goal_idx)]


def camera(family: TaskFamily) -> mujoco.MjvCamera:
    """The family's picture camera: the gripper scenes from the front, above; the planar ones from above."""
    cam = mujoco.MjvCamera()
    if hasattr(family, "n_doors"):  # the gripper scenes: from in front of the table, above it
        cam.lookat[:] = (0.0, 0.05, 0.06)
        cam.distance, cam.azimuth, cam.elevation = 1.05, 90.0, -32.0
    else:  # planar scenes: straight down
        cam.lookat[:] = (0.0, 0.0, 0.0)
        cam.distance, cam.azimuth, cam.elevation = 0.65, 90.0, -90.0
    return cam


def task_model(family: TaskFamily, task: Task) -> mujoco.MjModel:
    """A copy of the family's model for pictures of ``task``: laid out for it (e.g. its doors), the
    goal object red, the others grey."""
    model = copy.deepcopy(family.mj_model)
    model.body_pos[:] = np.asarray(family.physics_model(task).body_pos)
    ids, goal = _goal_geoms(family, task)
    for i in ids:  # keep each geom's alpha (point_nav's targets are see-through)
        model.geom_rgba[i, :3] = GOAL_RGB if i == goal else OTHER_RGB
    return model


def render_task(family: TaskFamily, task: Task, key: jax.Array, steps=(0,), width=480, height=360) -> np.ndarray:
    """An RGB image [height, width * len(steps), 3]: the episode of ``task`` after each of
    ``steps`` expert steps (the expert aims without offset)."""
    model = task_model(family, task)
    zero = jnp.zeros((family.goal_dim,))
    step = jax.jit(lambda s: family.step(s, family.expert(s, task, zero)))
    state = family.reset_to_task(key, task)
    renderer = mujoco.Renderer(model, height, width)
    try:
        panels, t = [], 0
        for target in sorted(steps):
            while t < target:
                state, t = step(state), t + 1
            data = mjx.get_data(family.mj_model, state.pipeline_state)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera(family))
            panels.append(renderer.render().copy())
    finally:
        renderer.close()
    return np.concatenate(panels, axis=1)


def save_png(image: np.ndarray, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)


def main(argv=None) -> int:
    if not os.environ.get("MUJOCO_GL"):
        argv = sys.argv[1:] if argv is None else list(argv)
        os.execvpe(sys.executable, [sys.executable, "-m", "tasks.render", *argv], {**os.environ, "MUJOCO_GL": "egl"})
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("family", type=family_arg, help=f"one of: {', '.join(FAMILIES)}")
    parser.add_argument("--out", type=Path, default=None, help="default docs/img/FAMILY.png")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, nargs="+", default=[0], help="expert steps before each panel")
    args = parser.parse_args(argv)
    family = make(args.family)
    key_task, key_reset = jax.random.split(jax.random.PRNGKey(args.seed))
    image = render_task(family, family.sample_task(key_task), key_reset, steps=args.steps)
    out = args.out or Path("docs/img") / f"{args.family}.png"
    save_png(image, out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
