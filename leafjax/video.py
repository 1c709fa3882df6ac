"""Videos of the adapted policy: ``eval.py RUN_DIR --video out.gif`` (or ``.mp4``).

For each of the first few tasks of the evaluated fold, the run's method adapts on the task's
demonstrations and its (deterministic) policy is rolled out in MJX; every step is then rendered
offscreen with MuJoCo on the CPU: the goal object red, the other objects grey, the demonstrations'
paths drawn in faintly (orange) and the policy's own path so far (blue).  Each frame is labelled
with the task, the step and, at the end, whether the episode succeeded.

Rendering needs an offscreen OpenGL: ``eval.py`` selects ``MUJOCO_GL=egl`` (Mesa's EGL runs on a
CPU machine) when ``--video`` is given and the variable is unset; without one, :class:`NoOffscreenGL`
says what to install.  GIFs are written with Pillow; MP4s need the optional ``imageio-ffmpeg``.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from PIL import Image, ImageDraw

from leafjax import checkpoint
from leafjax.dataset import load_fold
from leafjax.errors import ConfigError
from leafjax.evaluate import adapted_theta, eval_dataset, learner_for, restore_params
from tasks.base import TaskFamily
from tasks.render import camera, task_model

try:  # optional (the video extra): MP4s; a GIF needs only Pillow
    import imageio_ffmpeg
except ImportError:
    imageio_ffmpeg = None

FORMATS = (".gif", ".mp4")
DEMO_RGBA = (1.0, 0.55, 0.1, 0.35)  # faint orange
POLICY_RGBA = (0.1, 0.3, 0.9, 0.9)
PATH_WIDTH = 3.0  # pixels, of the drawn paths (lines: capsules cost llvmpipe ~1 ms each per frame)
HOLD_FRAMES = 5  # the last frame of each episode is repeated, so the outcome can be read


class NoOffscreenGL(RuntimeError):
    """No OpenGL context could be made for offscreen rendering (reported as one line, exit 1)."""


def gl_hint() -> str:
    backend = os.environ.get("MUJOCO_GL") or "unset (glfw, which needs a display)"
    return (f"MUJOCO_GL is {backend}; offscreen rendering needs MUJOCO_GL=egl (Debian/Ubuntu: "
            "apt-get install libegl1 libgl1-mesa-dri) or MUJOCO_GL=osmesa (apt-get install libosmesa6)")


def offscreen_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A MuJoCo renderer without a screen, or NoOffscreenGL naming the fix."""
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as e:  # the GL backends raise many types (ImportError, EGLError, FatalError, ...)
        raise NoOffscreenGL(f"no offscreen OpenGL ({type(e).__name__}: {e}); {gl_hint()}") from None


def check_offscreen_gl() -> None:
    """Fails early (before an evaluation) when no offscreen OpenGL is available."""
    offscreen_renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()


def check_path(out) -> Path:
    """``out`` if it names a format this module writes, else a ConfigError naming the formats."""
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--video {out}: the file must end in {' or '.join(FORMATS)}")
    if out.suffix.lower() == ".mp4" and imageio_ffmpeg is None:
        raise ConfigError(f"--video {out}: MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                          "a .gif needs nothing more")
    return out


# ---- rollout: physics states for the renderer --------------------------------------------------
def episode_states(family: TaskFamily, policy_mean, theta, task, key: jax.Array):
    """One deterministic episode of ``pi_theta``: per step 0..T its qpos ``[T+1, nq]``, mocap_pos
    ``[T+1, nmocap, 3]`` (all a picture needs) and observation ``[T+1, obs]``, and its success ``[]``."""

    def body(state, _):
        nxt = family.step(state, policy_mean(theta, state.obs))
        return nxt, (nxt.pipeline_state.qpos, nxt.pipeline_state.mocap_pos, nxt.obs)

    start = family.reset_to_task(key, task)
    final, steps = jax.lax.scan(body, start, None, length=family.horizon)
    first = (start.pipeline_state.qpos, start.pipeline_state.mocap_pos, start.obs)
    qpos, mocap, obs = (jnp.concatenate([x0[None], xs]) for x0, xs in zip(first, steps))
    return qpos, mocap, obs, family.success(final)


# ---- drawing ---------------------------------------------------------------------------------
def add_path(scene: mujoco.MjvScene, points: np.ndarray, rgba, width: float = PATH_WIDTH) -> None:
    """Appends lines joining successive ``points`` [n, 3] to ``scene`` (as many as it has room for)."""
    for a, b in zip(points[:-1], points[1:]):
        if scene.ngeom >= scene.maxgeom:
            return
        if np.allclose(a, b):
            continue
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                            np.asarray(rgba, np.float32))
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width, a.astype(np.float64), b.astype(np.float64))
        scene.ngeom += 1


def effector_paths(family: TaskFamily, obs, mask) -> list[np.ndarray]:
    """The effector's path ``[t, 3]`` in each observation sequence ``obs`` [n, T, obs] over its valid
    steps ``mask`` [n, T]; none if the family cannot say where its effector is."""
    try:
        points = np.asarray(family.effector(jnp.asarray(obs)))
    except NotImplementedError:
        return []
    return [p[np.asarray(m, bool)] for p, m in zip(points, mask)]


def label(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` written in its top-left corner."""
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    draw.rectangle((0, 0, 8 + 6 * len(text), 16), fill=(255, 255, 255))
    draw.text((4, 3), text, fill=(0, 0, 0))
    return np.asarray(image)


def render_episode(family: TaskFamily, task, qpos, mocap, demo_paths, own_path, title: str, success: bool,
                   width: int = 400, height: int = 300) -> list[np.ndarray]:
    """The frames ``[height, width, 3]`` of one episode (see the module docstring)."""
    model = task_model(family, task)
    data = mujoco.MjData(model)
    renderer = offscreen_renderer(model, height, width)
    frames, last = [], len(qpos) - 1
    try:
        for t in range(len(qpos)):
            data.qpos[:], data.mocap_pos[:] = qpos[t], mocap[t]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera(family))
            for path in demo_paths:
                add_path(renderer.scene, path, DEMO_RGBA)
            for path in own_path:
                add_path(renderer.scene, path[: t + 1], POLICY_RGBA)
            outcome = f"  {'SUCCESS' if success else 'miss'}" if t == last else ""
            frames.append(label(renderer.render().copy(), f"{title}  step {t}/{last}{outcome}"))
    finally:
        renderer.close()
    return frames + [frames[-1]] * HOLD_FRAMES


def save(frames: list[np.ndarray], out: Path, fps: int) -> None:
    """Writes ``frames`` as a GIF (Pillow) or an MP4 (imageio-ffmpeg), by ``out``'s suffix."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        images = [Image.fromarray(f) for f in frames]
        images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
        return
    height, width = frames[0].shape[:2]
    writer = imageio_ffmpeg.write_frames(str(out), (width, height), fps=fps, macro_block_size=1)
    writer.send(None)
    for f in frames:
        writer.send(np.ascontiguousarray(f))
    writer.close()


# ---- the command ------------------------------------------------------------------------------
def write_video(run_dir, out, fold: int, demos_path=None, inner_steps: int | None = None, episodes: int = 3,
                seed: int = 0, fps: int = 10) -> dict:
    """Renders the adapted policy on the first ``episodes`` tasks of ``fold`` into ``out``.

    Inputs are those of an evaluation that already checked them (eval.py renders after evaluating).
    Returns what the video shows, for eval.py's JSON line.
    """
    out = check_path(out)
    cfg = checkpoint.read_config(run_dir)
    learner = learner_for(cfg)
    family = learner.family
    inner_steps = cfg.inner_steps if inner_steps is None else inner_steps
    stacked, _ = restore_params(learner, [run_dir], [cfg], log=lambda *_: None)
    params = None if stacked is None else jax.tree.map(lambda x: x[0], stacked)
    demo_set = load_fold(eval_dataset(cfg, family, demos_path), fold, family)

    @jax.jit
    def episode(demos_i, task, key):
        theta = adapted_theta(learner, params, demos_i, inner_steps, jax.random.PRNGKey(cfg.seed))
        return episode_states(family, learner.policy_mean, theta, task, key)

    frames, outcomes = [], []
    for e in range(min(episodes, demo_set.n_tasks)):
        pick = lambda x, e=e: x[e]
        demos_e, task = jax.tree.map(pick, demo_set.demos), jax.tree.map(pick, demo_set.task)
        key = jax.random.fold_in(jax.random.PRNGKey(seed), e)
        qpos, mocap, obs, success = jax.device_get(episode(demos_e, task, key))
        title = f"{family.name} {cfg.method}  task {e} of fold {fold}"
        frames += render_episode(family, task, qpos, mocap, effector_paths(family, demos_e.obs, demos_e.mask),
                                 effector_paths(family, obs[None], np.ones((1, len(obs)), bool)), title, bool(success))
        outcomes.append(bool(success))
    save(frames, out, fps)
    return {"path": str(out), "episodes": len(outcomes), "successes": outcomes, "frames": len(frames)}
