"""Videos of the adapted policy: the effector paths they draw, and ``eval.py --video`` end to end."""

import os

import jax
import numpy as np
import pytest
from clitools import ROOT, error_lines, last_json, run_in_process, run_process

import eval as eval_cli
from tasks.registry import make

CHECKPOINT = ROOT / "checkpoints/point_nav-biased/seed100"


@pytest.mark.parametrize("name, where", [
    ("point_nav", lambda fam, data: np.r_[data.qpos[:2], 0.01]),
    ("reacher", lambda fam, data: np.r_[fam.fingertip(data), 0.01]),
])  # the gripper families' effector is their observation's first 3 entries, as documented there
def test_effector_reads_the_position_out_of_the_observation(name, where):
    fam = make(name)
    key_task, key_start = jax.random.split(jax.random.PRNGKey(3))
    state = jax.jit(fam.reset_to_task)(key_start, fam.sample_task(key_task))
    np.testing.assert_allclose(fam.effector(state.obs), where(fam, state.pipeline_state), atol=1e-5)


@pytest.mark.slow
def test_eval_video_writes_a_gif_of_the_scene(tmp_path, biased_demos_100):
    from PIL import Image

    out = tmp_path / "pn.gif"
    # 60 episodes on 20 tasks: the shapes of test_convert's evaluations, so their compile is reused
    # a real process: MuJoCo picks its OpenGL backend when first imported (eval.py's __main__ asks for EGL)
    r = run_process("eval.py", CHECKPOINT, "--demos", biased_demos_100, "--episodes", "60", "--video", out,
                    "--video-episodes", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    video = last_json(r.stdout)["video"]
    assert video["path"] == str(out) and video["episodes"] == 2
    with Image.open(out) as gif:
        assert gif.size == (400, 300) and gif.n_frames > 50
        gif.seek(30)
        frame = np.asarray(gif.convert("RGB")).astype(int)
    assert frame.std() > 10  # not blank: floor, targets, paths
    r_, g_, b_ = frame[..., 0], frame[..., 1], frame[..., 2]
    red = ((r_ > 150) & (g_ < 90) & (b_ < 90)).sum()  # the goal target
    orange = ((r_ > 200) & (g_ > 110) & (g_ < 200) & (b_ < 120)).sum()  # the demos' paths
    assert red > 50 and orange > 50, (red, orange)


def test_video_without_offscreen_gl_fails_with_one_line(tmp_path):
    if os.environ.get("DISPLAY"):
        pytest.skip("a display is present: glfw may work")
    r = run_process("eval.py", CHECKPOINT, "--video", tmp_path / "x.gif", env={"MUJOCO_GL": "glfw"})
    assert r.returncode == 1
    errors = error_lines(r.stderr)
    assert len(errors) == 1 and "MUJOCO_GL=egl" in errors[0], r.stderr
    assert not (tmp_path / "x.gif").exists()


def test_video_needs_a_known_format(capsys):
    code, _, err = run_in_process(eval_cli.main, [CHECKPOINT, "--video", "out.avi"], capsys)
    assert code == 2 and "must end in .gif or .mp4" in err, err
